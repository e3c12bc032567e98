"""`swarm chaos`: random fault schedules against the consensus layer alone, on a virtual clock.

Each schedule is a discrete-event simulation (a heap of (time, seq, event))
of five `RaftNode`s talking through a `FaultModel`. Timers are event driven:
a node is ticked exactly at its `next_deadline`, so idle time costs nothing.
A schedule has a fault phase (10-20 s: crashes and restarts, some aimed at
whoever leads; loss 0-50 %, latency 0-500 ms, jitter, duplication,
reordering, partitions that heal, sometimes leaving a bridge node) and then
a healed phase: every node up, no partition, no loss, duplication or
reordering (latency and jitter stay). Leaders propose a new random TaskState
every `propose_period_s` so replication is exercised. Messages stay Python
objects (no codec): this checks the protocol, not the wire format.

Restarts. A crashed node comes back as a restarted process would
(`restart_mode`): `persisted` builds a new `RaftNode` from the hard state the
old one last exposed, which is what a live node has on disk, since it writes
the hard state after every call that changed it and before sending anything;
`amnesia` builds a fresh node, with no persisted state and no wait, as live
nodes did before they persisted it. Amnesia breaks Raft's safety, and the
invariants below catch it; it is kept to show that they do.

Invariants, checked after every event:
- election safety: at most one leader per term, over the whole run;
- lease safety: no two up leaders both hold a lease (`RaftNode.lease_expiry`)
  at the same moment;
- register safety: no two nodes ever hold different task states under the
  same (task_term, task_version) stamp;
- durability: a new leader of term T holds, before it re-publishes, a stamp
  at least the highest stamp of an earlier term that a leader had seen
  acknowledged by a majority (the single-register form of Raft's leader
  completeness; a late leader of a lower term need not know a later term's
  plan, and is deposed by it);
- liveness after heal: a leader acknowledged by a majority within
  `heal_bound_s` of the heal (see `heal_bound`).

Measured: failover, from the crash of a majority-acknowledged leader to a
new leader (higher term) acknowledged by a majority, in simulated ms, under
whatever faults are active then; and split_vote_rate, the fraction of
elections (terms in which some node became a candidate) that never had a
leader. A crash is reported to the other nodes as a lost liveliness token
(`RaftNode.peer_lost`) after the link's delay, as Zenoh does when a process
dies; partitions are left to the election timers.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from agents.consensus import LEADER, ConsensusConfig, RaftNode
from agents.consensus.node import CANDIDATE
from agents.task import TaskState
from swarm.net.faults import FaultEvent, FaultModel, FaultSchedule
from world.params import param

EXAMPLES_KEPT = 5
_DELIVER, _TICK, _FAULT, _PROPOSE, _HINT, _RESTART, _HEAL, _HEAL_CHECK, _END = range(9)
_MISSING = object()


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
    restart_mode: str = param(
        "persisted",
        choices=("persisted", "amnesia"),
        help="how a crashed node comes back: 'persisted' restores its hard state (term, vote,"
        " task register) as a live node does from its state file; 'amnesia' starts it fresh,"
        " which is unsafe and shows that the invariants catch it",
    )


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
    """
    d = chaos.max_latency_s + chaos.max_jitter_s
    e = consensus.election_timeout_max_s
    return e + chaos.heal_attempts * (e + 4 * d) + 2 * d


@dataclass(frozen=True)
class ChaosSchedule:
    """One random fault schedule.

    Events use FaultSchedule's actions; a crash's `node` may be "leader"
    (whoever leads at that moment) and its `downtime_s` says when it restarts
    (if still within the fault phase; the heal restarts everyone). Events at
    or after `fault_phase_s` are ignored.
    """

    fault_phase_s: float
    events: tuple[FaultEvent, ...]


@dataclass
class ScheduleOutcome:
    """What one schedule showed."""

    violations: list[str] = field(default_factory=list)
    failovers_s: list[float] = field(default_factory=list)
    failovers_unresolved: int = 0
    elections: int = 0
    leaderless_elections: int = 0
    heal_to_leader_s: float | None = None
    sim_time_s: float = 0.0
    events: int = 0


def _random_link(rng: np.random.Generator, c: ChaosConfig) -> dict[str, float]:
    return {
        "latency_s": float(rng.uniform(0, c.max_latency_s)),
        "jitter_s": float(rng.uniform(0, c.max_jitter_s)),
        "loss": float(rng.uniform(0, c.max_loss)),
        "duplicate": float(rng.uniform(0, c.max_duplicate)),
        "reorder": float(rng.uniform(0, c.max_reorder)),
        "reorder_delay_s": c.reorder_delay_s,
    }


def random_schedule(rng: np.random.Generator, c: ChaosConfig) -> ChaosSchedule:
    """Draw one fault schedule."""
    members = list(range(1, c.members + 1))
    tf = float(rng.uniform(c.fault_phase_min_s, max(c.fault_phase_min_s, c.fault_phase_max_s)))
    events = [FaultEvent(0.0, "link", _random_link(rng, c))]
    for _ in range(int(rng.integers(0, c.max_link_changes + 1))):
        events.append(FaultEvent(float(rng.uniform(0, tf)), "link", _random_link(rng, c)))
    if rng.random() < c.asymmetric_link_p:
        src, dst = (int(x) for x in rng.choice(members, 2, replace=False))
        args = {"src": src, "dst": dst, **_random_link(rng, c)}
        events.append(FaultEvent(float(rng.uniform(0, tf)), "link", args))
    for _ in range(int(rng.integers(0, c.max_crashes + 1))):
        target: int | str = (
            "leader" if rng.random() < c.leader_crash_p else int(rng.choice(members))
        )
        args = {"node": target, "downtime_s": float(rng.uniform(0.2, c.max_downtime_s))}
        events.append(FaultEvent(float(rng.uniform(0.5, tf)), "crash", args))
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
        events.append(FaultEvent(t0, "partition", {"groups": groups}))
        events.append(FaultEvent(min(tf, t0 + float(rng.uniform(0.5, c.max_partition_s))), "heal"))
    events.sort(key=lambda e: e.t)
    return ChaosSchedule(tf, tuple(events))


def simulate(
    schedule: ChaosSchedule,
    seed: int,
    consensus: ConsensusConfig | None = None,
    chaos: ChaosConfig | None = None,
) -> ScheduleOutcome:
    """Run one schedule to the end of its healed phase, checking invariants on every event."""
    cc = consensus if consensus is not None else ConsensusConfig()
    cfg = chaos if chaos is not None else ChaosConfig()
    rng = np.random.default_rng(seed)
    ids = tuple(range(1, cfg.members + 1))
    node_seed, model_seed = (int(x) for x in rng.integers(0, 2**31, 2))
    nodes = [None] + [RaftNode(i, ids, cc, seed=node_seed) for i in ids]
    boots = [0] * (cfg.members + 1)  # restarts so far, to give each process its own stream
    peers = [()] + [tuple(j for j in ids if j != i) for i in ids]
    model = FaultModel(model_seed)
    deliveries = model.deliveries
    out = ScheduleOutcome()
    bound = heal_bound(cc, cfg)
    t_cap = schedule.fault_phase_s + bound + cfg.settle_s + 1.0

    heap: list[tuple] = []
    push = heapq.heappush
    seq = itertools.count()
    armed = [math.inf] * (cfg.members + 1)
    stamp = [(0, 0)] * (cfg.members + 1)
    leader_of: dict[int, int] = {}
    candidate_terms: set[int] = set()
    registry: dict[tuple[int, int], object] = {(0, 0): None}
    committed: dict[int, int] = {}  # term -> highest version its leader saw majority-acked
    now = 0.0
    # Failover bookkeeping: (crash time, crashed leader's term) while waiting.
    pending: list[tuple[float, int]] = []
    heal = {"t": math.inf, "done": False}

    def violation(text: str) -> None:
        out.violations.append(f"t={now:.3f}s: {text}")

    def send(src: int, envs: list) -> None:
        for env in envs:
            msg = env.msg
            for dst in peers[src] if env.to is None else (env.to,):
                for td in deliveries(src, dst, now):
                    push(heap, (td, next(seq), _DELIVER, dst, msg))

    def observe(i: int) -> None:
        n = nodes[i]
        role = n.role
        if role == LEADER:
            term = n.term
            prev = leader_of.get(term)
            if prev is None:
                leader_of[term] = i
                earlier = max(((t, v) for t, v in committed.items() if t < term), default=(0, 0))
                if stamp[i] < earlier:
                    violation(
                        f"node {i} leads term {term} from stamp {stamp[i]}, older than the"
                        f" majority-acknowledged {earlier}"
                    )
            elif prev != i:
                violation(f"two leaders in term {term}: nodes {prev} and {i}")
            acked_version = n.acked_version
            if acked_version > committed.get(term, 0):
                committed[term] = acked_version
            if (pending or (now >= heal["t"] and not heal["done"])) and n.has_quorum:
                acknowledged(i, term)
            lease = n.lease_expiry
            if lease > now:
                for j in ids:
                    other = nodes[j]
                    if j != i and other.up and other.role == LEADER and other.lease_expiry > now:
                        violation(
                            f"leases overlap: node {i} (term {term}) and node {j}"
                            f" (term {other.term}) both hold one"
                        )
        elif role == CANDIDATE:
            candidate_terms.add(n.term)
        key = (n.task_term, n.task_version)
        if key != stamp[i]:
            stamp[i] = key
            task = n.task
            seen = registry.get(key, _MISSING)
            if seen is _MISSING:
                registry[key] = task
            elif seen is not task and seen != task:
                violation(f"node {i} holds a different task state for stamp {key}")
        d = n.next_deadline
        if d < armed[i]:
            armed[i] = d
            push(heap, (d, next(seq), _TICK, i, None))

    def acknowledged(i: int, term: int) -> None:
        if pending and term > pending[0][1]:
            out.failovers_s.append(now - pending[0][0])
            pending.clear()
        if now >= heal["t"] and not heal["done"]:
            heal["done"] = True
            out.heal_to_leader_s = now - heal["t"]
            push(heap, (now + cfg.settle_s, next(seq), _END, 0, None))

    def crash(i: int, downtime: float) -> None:
        n = nodes[i]
        if not n.up:
            return
        if n.role == LEADER and n.has_quorum and not pending:
            pending.append((now, n.term))
        if cfg.liveliness_hints:
            for j in peers[i]:
                ts = deliveries(i, j, now)
                if ts:
                    push(heap, (ts[0], next(seq), _HINT, j, i))
        n.crash()
        model.crash(i)
        armed[i] = math.inf
        if now + downtime < schedule.fault_phase_s:
            push(heap, (now + downtime, next(seq), _RESTART, i, None))

    def restart(i: int) -> None:
        old = nodes[i]
        if old.up:
            return
        model.restart(i)
        boots[i] += 1
        seed_i = node_seed + 1_000_003 * boots[i]
        if cfg.restart_mode == "amnesia":
            nodes[i] = RaftNode(i, ids, cc, seed=seed_i)
        else:
            nodes[i] = RaftNode(i, ids, cc, seed=seed_i, hard_state=old.hard_state)
        stamp[i] = (-1, -1)  # the new object's register is checked again
        observe(i)

    for ev in schedule.events:
        if ev.t < schedule.fault_phase_s:  # the healed phase is fault-free by definition
            push(heap, (ev.t, next(seq), _FAULT, 0, ev))
    push(heap, (cfg.propose_period_s, next(seq), _PROPOSE, 0, None))
    push(heap, (schedule.fault_phase_s, next(seq), _HEAL, 0, None))
    for i in ids:
        observe(i)

    pop = heapq.heappop
    n_events = 0
    while heap:
        t, _, kind, a, b = pop(heap)
        if t > t_cap:
            break
        now = t
        n_events += 1
        if kind == _DELIVER:
            n = nodes[a]
            if n.up:
                send(a, n.receive(b, now))
                observe(a)
        elif kind == _TICK:
            if armed[a] != t:
                continue
            armed[a] = math.inf
            send(a, nodes[a].tick(now))
            observe(a)
        elif kind == _PROPOSE:
            for i in ids:
                n = nodes[i]
                if n.up and n.role == LEADER:
                    x, y = rng.random(2).tolist()
                    task = TaskState(t=now, target_xy=(500.0 * x, 500.0 * y), reason="chaos")
                    send(i, n.propose(task, now))
                    observe(i)
            push(heap, (now + cfg.propose_period_s, next(seq), _PROPOSE, 0, None))
        elif kind == _HINT:
            n = nodes[a]
            if n.up:
                send(a, n.peer_lost(b, now))
                observe(a)
        elif kind == _FAULT:
            ev: FaultEvent = b
            if ev.action == "crash":
                target = ev.args["node"]
                if target == "leader":
                    leaders = [i for i in ids if nodes[i].up and nodes[i].role == LEADER]
                    if not leaders:
                        continue
                    target = max(leaders, key=lambda i: nodes[i].term)
                crash(int(target), float(ev.args.get("downtime_s", math.inf)))
            elif ev.action == "restart":
                restart(int(ev.args["node"]))
            else:
                FaultSchedule.apply(model, ev)
        elif kind == _RESTART:
            restart(a)
        elif kind == _HEAL:
            model.heal()
            model.clear_links()
            model.set_default(
                dataclasses.replace(model.default, loss=0.0, duplicate=0.0, reorder=0.0)
            )
            heal["t"] = now
            for i in ids:
                restart(i)
            push(heap, (now + bound, next(seq), _HEAL_CHECK, 0, None))
            for i in ids:
                if nodes[i].up:
                    observe(i)
        elif kind == _HEAL_CHECK:
            if not heal["done"]:
                violation(f"no leader acknowledged by a majority within {bound:.1f} s of the heal")
                break
        elif kind == _END:
            break
    out.sim_time_s = now
    out.events = n_events
    out.failovers_unresolved = len(pending)
    out.elections = len(candidate_terms)
    out.leaderless_elections = sum(1 for term in candidate_terms if term not in leader_of)
    return out


def _percentiles_ms(samples_s: list[float]) -> dict[str, float | int | None]:
    if not samples_s:
        return {"p50": None, "p95": None, "max": None, "count": 0}
    a = np.asarray(samples_s) * 1000.0
    return {
        "p50": round(float(np.percentile(a, 50)), 1),
        "p95": round(float(np.percentile(a, 95)), 1),
        "max": round(float(a.max()), 1),
        "count": int(a.size),
    }


def run_chaos(
    schedules: int,
    seed: int,
    progress: Callable[[int, int], None] | None = None,
    *,
    consensus: ConsensusConfig | None = None,
    chaos: ChaosConfig | None = None,
) -> dict:
    """Run `schedules` random schedules; deterministic for `seed` (schedule i uses (seed, i))."""
    cc = consensus if consensus is not None else ConsensusConfig()
    cfg = chaos if chaos is not None else ChaosConfig()
    start = time.perf_counter()
    violations = 0
    examples: list[str] = []
    failovers: list[float] = []
    heal_times: list[float] = []
    unresolved = elections = leaderless = 0
    sim_time = 0.0
    events = 0
    for k in range(schedules):
        rng = np.random.default_rng((seed, k))
        schedule = random_schedule(rng, cfg)
        res = simulate(schedule, int(rng.integers(0, 2**63)), cc, cfg)
        violations += len(res.violations)
        for v in res.violations:
            if len(examples) < EXAMPLES_KEPT:
                examples.append(f"schedule {k}: {v}")
        failovers.extend(res.failovers_s)
        unresolved += res.failovers_unresolved
        elections += res.elections
        leaderless += res.leaderless_elections
        if res.heal_to_leader_s is not None:
            heal_times.append(res.heal_to_leader_s)
        sim_time += res.sim_time_s
        events += res.events
        if progress is not None:
            progress(k + 1, schedules)
    return {
        "schedules": schedules,
        "seed": seed,
        "violations": violations,
        "violation_examples": examples,
        "failover_ms": _percentiles_ms(failovers),
        "failovers_unresolved": unresolved,
        "split_vote_rate": round(leaderless / elections, 4) if elections else 0.0,
        "elections": elections,
        "heal_to_leader_ms": _percentiles_ms(heal_times),
        "heal_bound_s": round(heal_bound(cc, cfg), 3),
        "sim_time_s": round(sim_time, 1),
        "events": events,
        "wall_time_s": round(time.perf_counter() - start, 2),
        "consensus": dataclasses.asdict(cc),
        "liveliness_hints": cfg.liveliness_hints,
        "restart_mode": cfg.restart_mode,
    }


def format_chaos_report(result: dict) -> str:
    """A short human summary of `run_chaos`'s result."""
    f = result["failover_ms"]
    h = result.get("heal_to_leader_ms", {})

    def ms(v: float | None) -> str:
        return "-" if v is None else f"{v:.0f} ms"

    ok = "OK" if result["violations"] == 0 else "FAILED"
    lines = [
        f"chaos: {result['schedules']} schedules, seed {result['seed']}, "
        f"{result['restart_mode']} restarts: {ok}, {result['violations']} invariant violations",
        f"  failover (leader crash -> new leader acked by a majority, {f['count']} crashes): "
        f"p50 {ms(f['p50'])}, p95 {ms(f['p95'])}, max {ms(f['max'])}",
        f"  elections: {result['elections']}, "
        f"split-vote rate {100 * result['split_vote_rate']:.1f} %",
    ]
    if h:
        lines.append(
            f"  after heal, leader acked within: p50 {ms(h['p50'])}, p95 {ms(h['p95'])}, "
            f"max {ms(h['max'])} (bound {result['heal_bound_s']:.1f} s)"
        )
    lines.append(
        f"  simulated {result['sim_time_s']:.0f} s in {result['wall_time_s']:.1f} s wall time"
    )
    for ex in result["violation_examples"]:
        lines.append(f"  violation: {ex}")
    return "\n".join(lines)


__all__ = [
    "ChaosConfig",
    "ChaosSchedule",
    "ScheduleOutcome",
    "format_chaos_report",
    "heal_bound",
    "random_schedule",
    "run_chaos",
    "simulate",
]
