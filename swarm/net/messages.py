"""Wire messages of the live runtime: status, results and operator commands.

The agents' own messages (observations, commands, states, consensus) live in
agents/; these are what only a live swarm needs: the world's and each AUV
node's status for `swarm launch` and `swarm status`, the mission result, and
the operator's fault-injection and restart requests. Frozen dataclasses with
codec-friendly annotations only (what `swarm.net.codec` can validate), registered in
`swarm.net.codec.default_message_types`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from swarm.net.bus import Keys
from swarm.net.faults import FaultEvent, FaultModel, LinkFaults

OPERATOR_ID = -1  # sender id of the CLI and the launcher (not a node)


@dataclass(frozen=True)
class Count:
    """One named counter (drop reasons travel as a tuple of these)."""

    name: str
    n: int


@dataclass(frozen=True)
class Pose:
    """A vehicle's true pose as the world integrates it."""

    id: int
    x: float
    y: float
    phi: float
    v: float


@dataclass(frozen=True)
class CommsCounts:
    """One AUV's acoustic counters as the world's medium counts them (its receptions)."""

    auv: int
    counts: tuple[Count, ...]


@dataclass(frozen=True)
class WorldStatus:
    """World -> all, a few times a second: where the mission stands."""

    KIND: ClassVar[str] = "live.world"
    pid: int
    t: float
    tick: int
    speed: float
    started: bool  # False while waiting for the AUVs to join
    behind_s: float  # how far stepping lags the wall-clock pace (wall seconds)
    target: tuple[float, float]
    encirclement_error_m: float | None
    done: bool
    outcome: str  # "" while running, then "encircled" | "target_escaped" | "timeout"
    poses: tuple[Pose, ...] = ()
    leader: int = -1  # as the AUVs' state messages report it; -1 unknown
    term: int = 0
    dropped: tuple[Count, ...] = ()
    # The ocean, with an acoustic modem ("" for the ideal one): the medium's counts, the
    # time its water carried at least one frame (sim s), and what each AUV received.
    comms_modem: str = ""
    comms_mac: str = ""
    comms_busy_s: float = 0.0
    comms_medium: tuple[Count, ...] = ()
    comms_rx: tuple[CommsCounts, ...] = ()
    comms_protocol: str = ""  # "frames" (the acoustic frame protocol) or "messages"


@dataclass(frozen=True)
class NodeStatus:
    """AUV node -> all, a few times a second and on every role/leader change."""

    KIND: ClassVar[str] = "live.node"
    pid: int
    t: float  # the node's clock (sim seconds)
    role: str
    term: int
    leader: int  # -1 when unknown
    # CLOCK_MONOTONIC (seconds, shared by all processes of this machine) at which the node
    # last changed its view of the leader: lets a benchmark time failover to the event.
    leader_since: float
    has_quorum: bool
    pose: tuple[float, float, float, float] | None  # x, y, phi, v of its last observation
    peers: tuple[int, ...]  # node ids whose liveliness tokens it sees
    dropped: tuple[Count, ...] = ()
    latency_ms: tuple[float, ...] = ()  # state-message latencies measured since the last status
    # the same messages' split (ms): put -> Zenoh's callback here, callback -> handler
    transit_ms: tuple[float, ...] = ()
    hop_ms: tuple[float, ...] = ()
    mode: str = ""
    restarted: bool = False
    # With an acoustic modem: its queue and MAC (frames sent, overflow, deferred, bytes
    # offered and sent) and the frames and messages it put back together.
    comms: tuple[Count, ...] = ()


@dataclass(frozen=True)
class OceanTx:
    """AUV -> world: one frame its modem starts sending now; the world is the ocean.

    When the MAC planned it to start, and the fields of `agents.comms.Frame` but its
    sender (the envelope's): the message's number and this fragment's place in it,
    the bus key the message was published on, the AUVs it is addressed to, and the
    fragment's bytes (an authenticated envelope of the sender, or a piece of one).
    """

    KIND: ClassVar[str] = "live.ocean_tx"
    t_start: float  # the MAC's planned start on the node's clock (sim s), before the tx delay
    msg_id: int
    index: int
    count: int
    key: str
    dsts: tuple[int, ...]
    chunk: bytes


@dataclass(frozen=True)
class OceanRx:
    """World -> AUV: a frame of `src` that the medium delivered to this AUV's modem."""

    KIND: ClassVar[str] = "live.ocean_rx"
    src: int
    msg_id: int
    index: int
    count: int
    key: str
    chunk: bytes


@dataclass(frozen=True)
class Netem:
    """Operator -> all nodes: change the network faults while the swarm runs.

    None fields leave the current default link setting unchanged. `partition`
    replaces any previous partition; `heal` removes it. Times in sim seconds.
    """

    KIND: ClassVar[str] = "live.netem"
    nonce: int
    loss: float | None = None
    latency_s: float | None = None
    jitter_s: float | None = None
    partition: tuple[tuple[int, ...], ...] = ()
    heal: bool = False
    crash: tuple[int, ...] = ()
    restart: tuple[int, ...] = ()
    duplicate: float | None = None
    reorder: float | None = None
    reorder_delay_s: float | None = None
    src: int = -1  # src and dst >= 0: the link fields apply to that directed link only
    dst: int = -1


@dataclass(frozen=True)
class RestartRequest:
    """Operator -> launcher: respawn this AUV's process."""

    KIND: ClassVar[str] = "live.restart"
    nonce: int
    node: int


@dataclass(frozen=True)
class FailNotice:
    """World -> AUV: your vehicle failed (a scenario [[failures]] entry); its computer stops."""

    KIND: ClassVar[str] = "live.fail"
    node: int
    t: float


@dataclass(frozen=True)
class LeaderChange:
    t: float
    leader: int
    term: int


@dataclass(frozen=True)
class CollisionEvent:
    t: float
    kind: str
    ids: tuple[int, ...]


@dataclass(frozen=True)
class MissionResult:
    """World -> all at the end: the fields of swarm.sim.runner.RunResult a world can know."""

    KIND: ClassVar[str] = "live.result"
    scenario: str
    method: str
    seed: int
    success: bool
    outcome: str
    capture_time_s: float | None
    travel_distance_m: float
    turning_cost_rad: float
    min_separation_m: float | None
    collisions: int
    collision_events: tuple[CollisionEvent, ...]
    sim_time_s: float
    wall_time_s: float
    failed_auvs: tuple[int, ...]
    leaders: tuple[LeaderChange, ...]
    final_encirclement_error_m: float | None

    def to_json(self) -> dict[str, Any]:
        """The same JSON shape as RunResult.to_json for the fields both have."""
        d = dataclasses.asdict(self)
        d["collision_events"] = [
            {"t": c.t, "kind": c.kind, "ids": list(c.ids)} for c in self.collision_events
        ]
        d["leaders"] = [{"t": x.t, "leader": x.leader, "term": x.term} for x in self.leaders]
        d["failed_auvs"] = list(self.failed_auvs)
        return d


MESSAGE_TYPES: tuple[type, ...] = (
    WorldStatus,
    NodeStatus,
    Netem,
    RestartRequest,
    FailNotice,
    MissionResult,
    OceanTx,
    OceanRx,
)


# --- keys the live runtime adds to the swarm's key space ----------------------------------
def status_key(keys: Keys, node: int | str) -> str:
    return f"{keys.root}/status/{node}"


def world_status_key(keys: Keys) -> str:
    return f"{keys.root}/world/status"


def result_key(keys: Keys) -> str:
    return f"{keys.root}/world/result"


def counts(d: Mapping[str, int]) -> tuple[Count, ...]:
    return tuple(Count(str(k)[:64], int(v)) for k, v in sorted(d.items()) if v)


def apply_netem(model: FaultModel, m: Netem) -> None:
    """Apply one operator request to a node's fault model; ValueError if it is out of range."""
    changes = {k: getattr(m, k) for k in _LINK_FIELDS if getattr(m, k) is not None}
    if changes:
        if m.src >= 0 and m.dst >= 0:
            # replace() validates the ranges (LinkFaults.__post_init__)
            model.set_link(m.src, m.dst, dataclasses.replace(model.link(m.src, m.dst), **changes))
        else:
            model.set_default(dataclasses.replace(model.default, **changes))
    if m.partition:
        model.partition([set(g) for g in m.partition])
    if m.heal:
        model.heal()
    for n in m.crash:
        model.crash(n)
    for n in m.restart:
        model.restart(n)


_LINK_FIELDS = ("loss", "latency_s", "jitter_s", "duplicate", "reorder", "reorder_delay_s")


def netem_of_event(event: FaultEvent, nonce: int) -> Netem:
    """A scenario [[faults]] event as the operator message every node applies."""
    a = event.args
    if event.action == "partition":
        return Netem(nonce, partition=tuple(tuple(g) for g in a["groups"]))
    if event.action == "heal":
        return Netem(nonce, heal=True)
    if event.action == "crash":
        return Netem(nonce, crash=(int(a["node"]),))
    if event.action == "restart":
        return Netem(nonce, restart=(int(a["node"]),))
    fields = {k: float(a[k]) for k in _LINK_FIELDS if k in a}
    return Netem(nonce, src=int(a.get("src", -1)), dst=int(a.get("dst", -1)), **fields)


def link_faults(
    base: LinkFaults, latency_ms: float | None, jitter_ms: float | None, loss: float | None
) -> LinkFaults:
    """The scenario's default link faults with command-line overrides (ms -> s)."""
    changes: dict[str, float] = {}
    if latency_ms is not None:
        changes["latency_s"] = latency_ms / 1000.0
    if jitter_ms is not None:
        changes["jitter_s"] = jitter_ms / 1000.0
    if loss is not None:
        changes["loss"] = loss
    return dataclasses.replace(base, **changes) if changes else base


def describe_netem(m: Netem) -> str:
    """One line for humans: what an operator message changes."""
    parts = []
    if m.loss is not None:
        parts.append(f"loss {m.loss:g}")
    for name, v in (("latency", m.latency_s), ("jitter", m.jitter_s)):
        if v is not None:
            parts.append(f"{name} {v * 1000:g} ms")
    if m.src >= 0 and m.dst >= 0:
        parts.append(f"on link {m.src}->{m.dst}")
    if m.partition:
        parts.append("partition " + "|".join(",".join(map(str, g)) for g in m.partition))
    if m.heal:
        parts.append("healed")
    if m.crash:
        parts.append(f"crash {list(m.crash)}")
    if m.restart:
        parts.append(f"restart {list(m.restart)}")
    return ", ".join(parts) or "no change"
