"""The live AUV node's timer: every `period` at most, sooner when a deadline is nearer.

The consensus node's deadlines (a hinted poll's confirm time, a vote resend,
the next heartbeat) move with every message and liveliness change. A timer
re-armed only when it fires would act on them up to one period late (20 ms
of a 45 ms failover), so the node calls `pull_in` after each of them and the
timer moves earlier when the new deadline is nearer than the armed one.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

REARM_SLACK_S = 0.0005  # loop seconds: a deadline this much nearer is not worth re-arming


class DeadlineTimer:
    """Calls `fire` on `loop`, `period` after the last call or `ahead()` from now if sooner.

    `ahead()` gives the time to the next deadline in the caller's (sim)
    seconds, or a value <= 0 or >= period for none; `speed` converts those
    seconds to the loop's.
    """

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        fire: Callable[[], None],
        ahead: Callable[[], float],
        period: float,
        speed: float = 1.0,
    ) -> None:
        self._loop = loop
        self._fire = fire
        self._ahead = ahead
        self._period = period
        self._speed = speed
        self._handle: asyncio.TimerHandle | None = None

    @property
    def when(self) -> float | None:
        """The loop time of the next call, or None when stopped."""
        return None if self._handle is None else self._handle.when()

    def step(self) -> float:
        """Caller's seconds to the next call if armed now."""
        ahead = self._ahead()
        return max(0.001, ahead) if 0.0 < ahead < self._period else self._period

    def start(self) -> None:
        """Arm (or re-arm) for one step from now."""
        self._arm(earlier_only=False)

    def pull_in(self) -> None:
        """Re-arm if a deadline is now nearer than the armed call; no-op when stopped."""
        if self._handle is not None:
            self._arm(earlier_only=True)

    def stop(self) -> None:
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None

    def _arm(self, earlier_only: bool) -> None:
        when = self._loop.time() + self.step() / self._speed
        armed = self._handle
        if armed is not None:
            if earlier_only and when >= armed.when() - REARM_SLACK_S:
                return
            armed.cancel()
        self._handle = self._loop.call_at(when, self._on_due)

    def _on_due(self) -> None:
        self._handle = None
        try:
            self._fire()
        finally:
            self._arm(earlier_only=False)
