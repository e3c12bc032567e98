"""Checks of the values a live run is given, shared by `swarm node` and `swarm launch`.

Each raises ValueError naming the flag, so a bad value is one line and exit
status 2 before anything starts, instead of a child that crashes later (a NaN
latency in a timer) or a run that never ends (an infinite duration).
"""

from __future__ import annotations

import math

from swarm.mission.scenario import MAX_SEED

RERUN_MODES = "spawn | web | save:PATH | off"


def _number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def positive(flag: str, v: float | None) -> None:
    """None or a finite number > 0 (speeds, durations, timeouts)."""
    if v is not None and not (_number(v) and v > 0):
        raise ValueError(f"{flag}: expected a finite number > 0, got {v}")


def non_negative(flag: str, v: float | None) -> None:
    """None or a finite number >= 0 (latency, jitter in ms)."""
    if v is not None and not (_number(v) and v >= 0):
        raise ValueError(f"{flag}: expected a finite number >= 0, got {v}")


def probability(flag: str, v: float | None) -> None:
    """None or a number in [0, 1]."""
    if v is not None and not (_number(v) and 0 <= v <= 1):
        raise ValueError(f"{flag}: expected a probability in [0, 1], got {v}")


def seed(flag: str, v: int | None) -> None:
    """None or an int in 0..2**53 (the wire's int range; see swarm.mission.scenario.MAX_SEED)."""
    if v is not None and not (type(v) is int and 0 <= v <= MAX_SEED):
        raise ValueError(f"{flag}: expected an integer in 0..2**53, got {v}")


def rerun_mode(flag: str, mode: str) -> None:
    """One of the viewer modes; `save:` needs a path."""
    if mode not in ("spawn", "web", "off") and not (mode.startswith("save:") and mode[5:]):
        raise ValueError(f"{flag}: expected {RERUN_MODES}, got {mode!r}")


def faults(latency: float | None, jitter: float | None, loss: float | None) -> None:
    """The link fault options every live command shares."""
    non_negative("--latency", latency)
    non_negative("--jitter", jitter)
    probability("--loss", loss)
