"""The live node's timer: period at most, pulled in by nearer deadlines, never late."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator

import pytest

from swarm.live.deadline_timer import DeadlineTimer


class Deadline:
    """A settable time to the next deadline, in the caller's seconds."""

    def __init__(self) -> None:
        self.ahead = float("inf")

    def __call__(self) -> float:
        return self.ahead


@pytest.fixture
def loop() -> Iterator[asyncio.AbstractEventLoop]:
    """A loop that is never run: the tests read the times the timer arms on it."""
    lp = asyncio.new_event_loop()
    yield lp
    lp.close()


def test_armed_one_period_ahead_without_a_deadline(loop: asyncio.AbstractEventLoop) -> None:
    timer = DeadlineTimer(loop, lambda: None, Deadline(), period=0.02)
    before = loop.time()
    timer.start()
    assert before + 0.02 <= timer.when <= loop.time() + 0.02
    timer.stop()


def test_a_nearer_deadline_pulls_the_armed_call_in_and_a_farther_one_does_not(
    loop: asyncio.AbstractEventLoop,
) -> None:
    deadline = Deadline()
    timer = DeadlineTimer(loop, lambda: None, deadline, period=0.02)
    timer.start()
    armed = timer.when
    deadline.ahead = 0.05  # beyond the period: the periodic call stays
    timer.pull_in()
    assert timer.when == armed
    deadline.ahead = 0.004
    before = loop.time()
    timer.pull_in()
    assert before + 0.004 <= timer.when <= loop.time() + 0.004
    assert timer.when < armed
    timer.stop()


def test_speed_scales_the_callers_seconds_to_the_loops(loop: asyncio.AbstractEventLoop) -> None:
    deadline = Deadline()
    timer = DeadlineTimer(loop, lambda: None, deadline, period=0.02, speed=4.0)
    deadline.ahead = 0.008
    before = loop.time()
    timer.start()
    assert before + 0.002 <= timer.when <= loop.time() + 0.002
    timer.stop()


def test_fires_at_the_pulled_in_deadline_then_rearms_for_the_next() -> None:
    deadline = Deadline()
    fired: list[float] = []

    async def scenario() -> None:
        loop = asyncio.get_running_loop()

        def fire() -> None:
            fired.append(loop.time())
            deadline.ahead = float("inf")  # the node acted on it

        timer = DeadlineTimer(loop, fire, deadline, period=10.0)  # a period that never comes
        timer.start()
        deadline.ahead = 0.01
        timer.pull_in()
        await asyncio.sleep(0.2)
        assert timer.when is not None and timer.when > loop.time() + 5.0  # back on the period
        timer.stop()
        assert timer.when is None

    asyncio.run(scenario())
    assert len(fired) == 1


def test_pull_in_after_stop_does_not_restart(loop: asyncio.AbstractEventLoop) -> None:
    deadline = Deadline()
    timer = DeadlineTimer(loop, lambda: None, deadline, period=0.02)
    timer.start()
    timer.stop()
    deadline.ahead = 0.001
    timer.pull_in()
    assert timer.when is None


def test_a_failing_callback_still_rearms() -> None:
    deadline = Deadline()

    async def scenario() -> DeadlineTimer:
        loop = asyncio.get_running_loop()
        loop.set_exception_handler(lambda _loop, _ctx: None)

        def fire() -> None:
            raise RuntimeError("boom")

        timer = DeadlineTimer(loop, fire, deadline, period=10.0)
        deadline.ahead = 0.001
        timer.start()
        await asyncio.sleep(0.05)
        deadline.ahead = float("inf")
        return timer

    timer = asyncio.run(scenario())
    assert timer.when is not None  # armed again despite the error
