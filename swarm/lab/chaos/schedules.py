"""Random fault schedules for `swarm chaos`: how they are drawn, and the post-heal bound.

A schedule has a fault phase (10-20 s: crashes and restarts, some aimed at
whoever leads; loss 0-50 %, latency 0-500 ms, jitter, duplication,
reordering, partitions that heal, sometimes leaving a bridge node) and then
a healed phase: every node up, no partition, no loss, duplication or
reordering (latency and jitter stay). `heal_bound` says how soon after the
heal a leader acknowledged by a majority must exist.

Acoustic timings (`ChaosConfig.acoustic`, built by `acoustic_config`): the
same shapes counted in TDMA cycles (a fault phase of 10-20 cycles, downtimes
and partitions up to 8), over the channel of `acoustic`: node positions drawn
per schedule, a frame loss per receiver drawn in the channel's range at the
start and at each change, sometimes one directed link far worse ("extra
loss", drawn in [max_loss, 1)); no latency, jitter, duplication or
reordering beyond the frames' own timing. The water does not heal: after the
heal the schedule's first loss stays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.consensus import ConsensusConfig
from agents.consensus.config import on_cycle
from swarm.lab.chaos.acoustic import AcousticChannel
from swarm.net.faults import FaultEvent
from world.params import param


@dataclass(frozen=True)
class ChaosConfig:
    """How random schedules are drawn and how long they run."""

    members: int = param(5, min=3, max=9, help="nodes in the simulated swarm")
    fault_phase_min_s: float = param(10.0, min=1.0, unit="s", help="shortest fault phase")
    fault_phase_max_s: float = param(20.0, min=1.0, unit="s", help="longest fault phase")
    settle_s: float = param(
        2.0,
        min=0.0,
        unit="s",
        help="after the post-heal leader is acknowledged, keep checking invariants this long",
    )
    propose_period_s: float = param(
        1.0, min=0.05, unit="s", help="leaders propose a task this often"
    )
    max_latency_s: float = param(0.5, min=0.0, unit="s", help="link latency is drawn in [0, this)")
    max_jitter_s: float = param(0.1, min=0.0, unit="s", help="link jitter is drawn in [0, this)")
    max_loss: float = param(0.5, min=0.0, max=1.0, help="link loss is drawn in [0, this)")
    max_duplicate: float = param(0.1, min=0.0, max=1.0, help="duplication drawn in [0, this)")
    max_reorder: float = param(0.2, min=0.0, max=1.0, help="reorder probability in [0, this)")
    reorder_delay_s: float = param(0.3, min=0.0, unit="s", help="extra delay of reordered copies")
    max_link_changes: int = param(2, min=0, help="times the default link faults change mid-phase")
    asymmetric_link_p: float = param(
        0.3, min=0.0, max=1.0, help="probability of one directed link with faults of its own"
    )
    max_crashes: int = param(3, min=0, help="node crashes per schedule, drawn in [0, this]")
    leader_crash_p: float = param(
        0.6, min=0.0, max=1.0, help="share of crashes aimed at whoever leads then (failover)"
    )
    max_downtime_s: float = param(
        8.0,
        min=0.1,
        unit="s",
        help="a crashed node restarts after up to this long (or at the heal)",
    )
    max_partitions: int = param(2, min=0, help="partitions per schedule, drawn in [0, this]")
    max_partition_s: float = param(8.0, min=0.1, unit="s", help="a partition lasts up to this")
    bridge_p: float = param(
        0.2, min=0.0, max=1.0, help="probability a partition leaves one node in no group (a bridge)"
    )
    liveliness_hints: bool = param(True, help="report crashes to peers via RaftNode.peer_lost")
    heal_attempts: int = param(
        3, min=1, help="election attempts the post-heal bound allows (split votes, disruptions)"
    )
    write_s: float = param(
        0.0,
        min=0.0,
        unit="s",
        help="how long a node's write of its hard state takes (persisted restarts): requests and"
        " heartbeats fly during it, the node answers nothing until it ends, and a crash during it"
        " restarts the node from the state before; 0 writes at once, between two events",
    )
    restart_mode: str = param(
        "persisted",
        choices=("persisted", "amnesia"),
        help="how a crashed node comes back: 'persisted' restores its hard state (term, vote,"
        " task register) as a live node does from its state file; 'amnesia' starts it fresh,"
        " which is unsafe and shows that the invariants catch it",
    )
    acoustic: AcousticChannel | None = param(
        None,
        help="None: LAN-like links (the fault model's latency, jitter, loss, liveliness hints);"
        " a channel: TDMA frames over water (see `swarm.lab.chaos.acoustic`); build the whole"
        " config with `acoustic_config`",
    )

    @property
    def unit_s(self) -> float:
        """The unit the schedules' short fixed times count in: 1 s, or one TDMA cycle."""
        return 1.0 if self.acoustic is None else self.acoustic.cycle_s


def acoustic_config(channel: AcousticChannel, **changes: object) -> ChaosConfig:
    """The chaos settings for `channel`: the default schedule shapes counted in its cycles.

    Leaders propose every 1.5 cycles (so some frames carry a proposal that
    replaced the periodic heartbeat, and some do not); no liveliness hints.
    """
    c = channel.cycle_s
    values: dict[str, object] = {
        "fault_phase_min_s": 10.0 * c,
        "fault_phase_max_s": 20.0 * c,
        "settle_s": 2.0 * c,
        "propose_period_s": 1.5 * c,
        "max_latency_s": 0.0,
        "max_jitter_s": 0.0,
        "max_loss": channel.max_loss,
        "max_duplicate": 0.0,
        "max_reorder": 0.0,
        "reorder_delay_s": 0.0,
        "max_downtime_s": 8.0 * c,
        "max_partition_s": 8.0 * c,
        "liveliness_hints": False,
        "members": channel.slots,
        "acoustic": channel,
    }
    values.update(changes)
    return ChaosConfig(**values)


def default_consensus(chaos: ChaosConfig) -> ConsensusConfig:
    """The consensus timings a run uses unless told: counted in cycles on acoustic timings."""
    if chaos.acoustic is None:
        return ConsensusConfig()
    return on_cycle(ConsensusConfig(), chaos.acoustic.cycle_s)


def heal_bound(consensus: ConsensusConfig, chaos: ChaosConfig) -> float:
    """Time after the heal by which a majority-acknowledged leader must exist.

    With D = max_latency_s + max_jitter_s the worst one-way delay once healed,
    and E = election_timeout_max_s: within E every stale lease has expired
    and some timer has fired. One attempt takes a pre-vote round trip, a vote
    round trip (4 D) and a heartbeat round trip (2 D) to be acknowledged; a
    failed attempt (split vote, or a leader deposed by a node that brings a
    higher term out of a partition) costs at most E + 4 D before the next
    timer fires. Allowing `heal_attempts` attempts:
        bound = E + heal_attempts * (E + 4 D) + 2 D.
    Randomised timeouts make any bound probabilistic; this one leaves room for
    two failed attempts in a row.

    Acoustic: D is a message's worst wait for its sender's next slot (one
    cycle) plus the frame's airtime and the longest flight (a slot at most).
    """
    ch = chaos.acoustic
    if ch is not None:
        d = ch.cycle_s + ch.frame_s + ch.max_spread_m / ch.sound_speed_m_s
    else:
        d = chaos.max_latency_s + chaos.max_jitter_s
    e = consensus.election_timeout_max_s
    return e + chaos.heal_attempts * (e + 4 * d) + 2 * d


@dataclass(frozen=True)
class ChaosSchedule:
    """One random fault schedule.

    Events use FaultSchedule's actions; a crash's `node` may be "leader"
    (whoever leads at that moment) and its `downtime_s` says when it restarts
    (if still within the fault phase; the heal restarts everyone). Events at
    or after `fault_phase_s` are ignored. Acoustic schedules also place the
    nodes (`positions`, in node id order, m) and keep `healed_loss` after the heal.
    """

    fault_phase_s: float
    events: tuple[FaultEvent, ...]
    positions: tuple[tuple[float, float], ...] = ()
    healed_loss: float = 0.0


def _random_link(rng: np.random.Generator, c: ChaosConfig) -> dict[str, float]:
    return {
        "latency_s": float(rng.uniform(0, c.max_latency_s)),
        "jitter_s": float(rng.uniform(0, c.max_jitter_s)),
        "loss": float(rng.uniform(0, c.max_loss)),
        "duplicate": float(rng.uniform(0, c.max_duplicate)),
        "reorder": float(rng.uniform(0, c.max_reorder)),
        "reorder_delay_s": c.reorder_delay_s,
    }


def _crash_events(
    rng: np.random.Generator, c: ChaosConfig, members: list[int], tf: float
) -> list[FaultEvent]:
    u = c.unit_s
    events = []
    for _ in range(int(rng.integers(0, c.max_crashes + 1))):
        target: int | str = (
            "leader" if rng.random() < c.leader_crash_p else int(rng.choice(members))
        )
        args = {"node": target, "downtime_s": float(rng.uniform(0.2 * u, c.max_downtime_s))}
        events.append(FaultEvent(float(rng.uniform(0.5 * u, tf)), "crash", args))
    return events


def _partition_events(
    rng: np.random.Generator, c: ChaosConfig, members: list[int], tf: float
) -> list[FaultEvent]:
    events = []
    for _ in range(int(rng.integers(0, c.max_partitions + 1))):
        order = [int(x) for x in rng.permutation(members)]
        if rng.random() < c.bridge_p:
            order = order[:-1]
        n_groups = 3 if len(order) >= 3 and rng.random() < 0.2 else 2
        cuts = sorted(
            int(x) for x in rng.choice(np.arange(1, len(order)), n_groups - 1, replace=False)
        )
        groups = [order[a:b] for a, b in zip([0, *cuts], [*cuts, len(order)], strict=True)]
        t0 = float(rng.uniform(0, tf))
        length = float(rng.uniform(0.5 * c.unit_s, c.max_partition_s))
        events.append(FaultEvent(t0, "partition", {"groups": groups}))
        events.append(FaultEvent(min(tf, t0 + length), "heal"))
    return events


def random_schedule(rng: np.random.Generator, c: ChaosConfig) -> ChaosSchedule:
    """Draw one fault schedule (an acoustic one if `c.acoustic` is set)."""
    if c.acoustic is not None:
        return _random_acoustic_schedule(rng, c, c.acoustic)
    members = list(range(1, c.members + 1))
    tf = float(rng.uniform(c.fault_phase_min_s, max(c.fault_phase_min_s, c.fault_phase_max_s)))
    events = [FaultEvent(0.0, "link", _random_link(rng, c))]
    for _ in range(int(rng.integers(0, c.max_link_changes + 1))):
        events.append(FaultEvent(float(rng.uniform(0, tf)), "link", _random_link(rng, c)))
    if rng.random() < c.asymmetric_link_p:
        src, dst = (int(x) for x in rng.choice(members, 2, replace=False))
        args = {"src": src, "dst": dst, **_random_link(rng, c)}
        events.append(FaultEvent(float(rng.uniform(0, tf)), "link", args))
    events += _crash_events(rng, c, members, tf)
    events += _partition_events(rng, c, members, tf)
    events.sort(key=lambda e: e.t)
    return ChaosSchedule(tf, tuple(events))


def _random_acoustic_schedule(
    rng: np.random.Generator, c: ChaosConfig, ch: AcousticChannel
) -> ChaosSchedule:
    members = list(range(1, c.members + 1))
    tf = float(rng.uniform(c.fault_phase_min_s, max(c.fault_phase_min_s, c.fault_phase_max_s)))
    positions = ch.positions(rng)
    base = float(rng.uniform(ch.min_loss, ch.max_loss))
    events = [FaultEvent(0.0, "link", {"loss": base})]
    for _ in range(int(rng.integers(0, c.max_link_changes + 1))):
        loss = float(rng.uniform(ch.min_loss, ch.max_loss))
        events.append(FaultEvent(float(rng.uniform(0, tf)), "link", {"loss": loss}))
    if rng.random() < c.asymmetric_link_p:  # extra loss: one directed path far worse
        src, dst = (int(x) for x in rng.choice(members, 2, replace=False))
        args = {"src": src, "dst": dst, "loss": float(rng.uniform(ch.max_loss, 1.0))}
        events.append(FaultEvent(float(rng.uniform(0, tf)), "link", args))
    events += _crash_events(rng, c, members, tf)
    events += _partition_events(rng, c, members, tf)
    events.sort(key=lambda e: e.t)
    return ChaosSchedule(tf, tuple(events), positions=positions, healed_loss=base)


__all__ = [
    "ChaosConfig",
    "ChaosSchedule",
    "acoustic_config",
    "default_consensus",
    "heal_bound",
    "random_schedule",
]
