"""What `swarm launch` is told to do: typed options, built by the command line from its flags."""

from __future__ import annotations

from dataclasses import dataclass

from swarm.live import checks
from swarm.live.options import RAFT_STATE_MODES, RaftStateMode


@dataclass(frozen=True)
class LaunchOptions:
    """A live launch: the world and one AUV process per scenario AUV, on loopback."""

    scenario: str | None = None  # default: configs/table1.toml of the checkout
    rerun: str = "spawn"  # spawn | web | save:PATH | off
    speed: float = 1.0  # sim seconds per wall second
    latency: float | None = None  # ms, one-way, on every inter-AUV link
    jitter: float | None = None  # ms
    loss: float | None = None  # probability
    partition: str | None = None  # start partitioned, "1,2|3,4,5"
    duration: float | None = None  # sim seconds to run (default: the scenario's)
    swarm: str | None = None  # swarm id (default: a fresh unique one)
    json: bool = False  # print the result as one JSON object
    method: str | None = None
    seed: int | None = None
    overrides: tuple[str, ...] = ()  # KEY=VALUE scenario overrides (--set)
    keep_running: bool = False  # run until `duration` even after the mission's end
    quiet: bool = False  # no status line or event lines
    raft_state: RaftStateMode = "fsync"

    def __post_init__(self) -> None:
        checks.rerun_mode("--rerun", self.rerun)
        checks.positive("--speed", self.speed)
        checks.faults(self.latency, self.jitter, self.loss)
        checks.positive("--duration", self.duration)
        checks.seed("--seed", self.seed)
        if self.raft_state not in RAFT_STATE_MODES:
            raise ValueError(f"--raft-state: expected one of {RAFT_STATE_MODES}")
