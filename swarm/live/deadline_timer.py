"""The live AUV node's timer: called at the agent's next deadline, not on a fixed grid.

The agent's deadlines (the consensus node's: a hinted poll's confirm time, a
vote resend, the next heartbeat or election; the next state message; the
leader's next hunting round) move with every message and liveliness change.
Polling them every 20 ms acted up to 20 ms late (of a 45 ms failover) and
cost a quarter of an idle AUV process's CPU in wake-ups, so the timer sleeps
until the next deadline, and the node calls `pull_in` after each message or
liveliness change, which moves the timer earlier if the deadline came nearer.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

REARM_SLACK_S = 0.0005  # loop seconds: a deadline this much nearer is not worth re-arming
MIN_STEP_S = 0.001  # caller's seconds: the soonest a call comes after the last


class DeadlineTimer:
    """Calls `fire` on `loop` `ahead()` from now, and at least every `period`.

    `ahead()` gives the time to the next deadline in the caller's (sim)
    seconds (inf for none, <= 0 for one already due); `speed` converts those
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
        """Caller's seconds to the next call if armed now: to the deadline, within limits.

        At most one period (a safety net: the deadline is the caller's word),
        at least MIN_STEP_S, so a deadline already due fires at once without
        spinning the loop if the caller does not act on it.
        """
        return min(self._period, max(MIN_STEP_S, self._ahead()))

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
