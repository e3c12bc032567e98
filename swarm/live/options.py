"""What a live node is told to do: typed options, built by the command line from its flags.

The nodes take these dataclasses, not an `argparse.Namespace`, so a caller
other than the CLI (a test, a supervisor of another kind) builds a node from
plain values, every option is named and typed in one place, and a bad value
is refused when the options are made, with the flag's name in the message.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

from swarm.live import checks
from swarm.net.tls import check_endpoints

ZenohMode = Literal["peer", "client"]
RaftStateMode = Literal["fsync", "off"]
RAFT_STATE_MODES: tuple[RaftStateMode, ...] = ("fsync", "off")


@dataclass(frozen=True)
class NodeOptions:
    """Options every live node shares (`swarm node world|auv`, passed on by `swarm launch`)."""

    scenario: str
    swarm: str
    method: str | None = None
    seed: int | None = None
    speed: float = 1.0  # sim seconds per wall second
    listen: tuple[str, ...] = ()  # Zenoh endpoints to listen on
    connect: tuple[str, ...] = ()  # Zenoh endpoints to connect to
    mode: ZenohMode | None = None  # None: peer when listening, else client
    latency: float | None = None  # ms, one-way, on every link
    jitter: float | None = None  # ms
    loss: float | None = None  # probability
    partition: str | None = None  # "1,2|3,4,5"
    overrides: tuple[str, ...] = ()  # KEY=VALUE scenario overrides (--set)
    parent_fd: int | None = None  # read end of the launcher's lifetime pipe
    key_file: str | None = None  # the swarm's key; None: messages are not authenticated
    zenoh_auth: bool = False  # also authenticate Zenoh transports (user/password from the key)
    tls: str | None = None  # a host's TLS directory (`swarm tls`): mutual TLS on every link

    def __post_init__(self) -> None:
        checks.positive("--speed", self.speed)
        check_endpoints([*self.listen, *self.connect], self.tls is not None)
        checks.faults(self.latency, self.jitter, self.loss)
        checks.seed("--seed", self.seed)
        if self.parent_fd is not None and self.parent_fd < 0:
            raise ValueError(f"--parent-fd: expected a file descriptor >= 0, got {self.parent_fd}")

    @property
    def zenoh_mode(self) -> ZenohMode:
        """Peer when the node listens; client otherwise (a router routes for clients, while
        peers that listen nowhere cannot be reached by the peers a router introduces)."""
        if self.mode is not None:
            return self.mode
        return "peer" if self.listen else "client"


@dataclass(frozen=True)
class WorldOptions(NodeOptions):
    """`swarm node world`."""

    rerun: str = "off"  # spawn | web | save:PATH | off
    duration: float | None = None  # sim seconds to run (default: the scenario's)
    result_file: str | None = None  # write the result JSON here, not stdout
    join_timeout: float = 30.0  # wall seconds to wait for every AUV before starting
    keep_running: bool = False  # run until `duration` even after the mission's end

    def __post_init__(self) -> None:
        super().__post_init__()
        checks.rerun_mode("--rerun", self.rerun)
        checks.positive("--duration", self.duration)
        checks.positive("--join-timeout", self.join_timeout)


@dataclass(frozen=True)
class AuvOptions(NodeOptions):
    """`swarm node auv --id N`."""

    id: int = 0  # AUV id, from the scenario
    plans: bool = False  # publish planner views for a viewer
    restarted: bool = False  # started again by `swarm restart`: expects its state file
    raft_state: RaftStateMode = "fsync"
    state_file: str | None = None  # default: auvN.raft in the swarm's run directory

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.raft_state not in RAFT_STATE_MODES:
            raise ValueError(
                f"--raft-state: expected one of {RAFT_STATE_MODES}, got {self.raft_state!r}"
            )


O = TypeVar("O", bound=NodeOptions)
RENAMED = {"overrides": "set"}  # option field -> argparse dest, where they differ


def options_from_args(cls: type[O], args: argparse.Namespace) -> O:
    """Build `cls` from parsed flags: each field from the flag of the same name."""
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        dest = RENAMED.get(f.name, f.name)
        if hasattr(args, dest):
            v = getattr(args, dest)
            values[f.name] = tuple(v) if isinstance(v, list) else v
    return cls(**values)
