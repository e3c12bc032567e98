"""One chaos schedule run: five `RaftNode`s on a virtual clock, talking through a `FaultModel`.

Each schedule is a discrete-event simulation (a heap of (time, seq, event))
of the nodes talking through the fault model. Timers are event driven: a
node is ticked exactly at its `next_deadline`, so idle time costs nothing.
The schedule's faults apply during its fault phase; at the heal every node
comes back and loss, duplication, reordering and partitions end (latency and
jitter stay). Leaders propose a new random TaskState every
`propose_period_s` so replication is exercised. Messages stay Python objects
(no codec): this checks the protocol, not the wire format. After every event
the touched node is shown to `Invariants` (see `invariants`).

Restarts. A crashed node comes back as a restarted process would
(`restart_mode`): `persisted` builds a new `RaftNode` from the hard state on
its disk; `amnesia` builds a fresh node, with no persisted state and no wait,
as live nodes did before they persisted it. Amnesia breaks Raft's safety, and
the invariants catch it; it is kept to show that they do.

Writes (`write_s`). A live node writes its hard state after every call that
changed it; its requests and heartbeats leave before the write, its answers
(votes, pre-votes, acknowledgements) after it, and the write blocks its
process (`swarm.mission.hosts.AuvHost`). With write_s > 0 the cluster does the
same: what reaches a writing node waits until the write ends, and a node that
crashes during its write restarts from the state before it, with its
requests already out. With write_s = 0 (the default) the write is instant and
every message leaves at once, as before the host sent requests first.

A crash is reported to the other nodes as a lost liveliness token
(`RaftNode.peer_lost`) after the link's delay, as Zenoh does when a process
dies: never lost to the injected message loss (`FaultModel.transport_delivery`),
but not across a partition; partitions are left to the election timers. A
restart is reported the same way as a token appearing (`RaftNode.peer_joined`).

Acoustic timings (`ChaosConfig.acoustic`, see `swarm.lab.chaos.acoustic`).
What a node sends waits in its `Outbox` for its next TDMA frame, which leaves
at its slot's start (one frame per cycle); each receiver hears the frame or
loses it with one draw of the fault model (`FaultModel.deliveries` at the
departure: its loss and partitions, no latency), and hears it at departure +
airtime + flight, every message for it in the frame's order. A crash drops
the outbox (a frame already in the water still arrives). No liveliness hints.
Writes keep their meaning: answers join the outbox only when the write ends.
`log`, if given, receives a `FrameRecord` per frame sent.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from agents.consensus import ANSWERS, LEADER, ConsensusConfig, RaftNode
from agents.task import TaskState
from swarm.lab.chaos.acoustic import FrameRecord, Outbox
from swarm.lab.chaos.invariants import Invariants
from swarm.lab.chaos.schedules import ChaosConfig, ChaosSchedule, default_consensus, heal_bound
from swarm.net.faults import FaultEvent, FaultModel, FaultSchedule

(
    _DELIVER,
    _TICK,
    _FAULT,
    _PROPOSE,
    _HINT,
    _RESTART,
    _HEAL,
    _HEAL_CHECK,
    _END,
    _JOIN,
    _WRITTEN,
    _FRAME,
    _HEAR,
) = range(13)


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


def simulate(
    schedule: ChaosSchedule,
    seed: int,
    consensus: ConsensusConfig | None = None,
    chaos: ChaosConfig | None = None,
    log: list[FrameRecord] | None = None,
) -> ScheduleOutcome:
    """Run one schedule to the end of its healed phase, checking invariants on every event.

    `log` (acoustic timings only) receives every frame sent, as a `FrameRecord`.
    """
    cfg = chaos if chaos is not None else ChaosConfig()
    cc = consensus if consensus is not None else default_consensus(cfg)
    rng = np.random.default_rng(seed)
    ids = tuple(range(1, cfg.members + 1))
    node_seed, model_seed = (int(x) for x in rng.integers(0, 2**31, 2))
    channel = cfg.acoustic

    def made(node: RaftNode) -> RaftNode:
        """A node as its host runs it: under water its elections start in its own slot."""
        if channel is not None:
            node.align_to_slots(channel.cycle_s, (node.node_id - 1) * channel.slot_s)
        return node

    nodes = [None] + [made(RaftNode(i, ids, cc, seed=node_seed)) for i in ids]
    boots = [0] * (cfg.members + 1)  # restarts so far, to give each process its own stream
    peers = [()] + [tuple(j for j in ids if j != i) for i in ids]
    model = FaultModel(model_seed)
    deliveries = model.deliveries
    bound = heal_bound(cc, cfg)
    t_cap = schedule.fault_phase_s + bound + cfg.settle_s + 1.0

    heap: list[tuple] = []
    push = heapq.heappush
    seq = itertools.count()
    armed = [math.inf] * (cfg.members + 1)
    now = 0.0

    def settle(t: float) -> None:  # a leader is acknowledged after the heal: end soon
        push(heap, (t + cfg.settle_s, next(seq), _END, 0, None))

    inv = Invariants(nodes, ids, bound, settle)
    check = inv.observe
    write_s = cfg.write_s
    disk = [None] + [n.hard_state for n in nodes[1:]]  # each node's state file
    busy_until = [-math.inf] * (cfg.members + 1)  # the end of a node's write in progress
    held: list[list[tuple[int, object]]] = [[] for _ in range(cfg.members + 1)]

    def send(src: int, envs: list) -> None:
        for env in envs:
            msg = env.msg
            for dst in peers[src] if env.to is None else (env.to,):
                for td in deliveries(src, dst, now):
                    push(heap, (td, next(seq), _DELIVER, dst, msg))

    def send_around_write(src: int, envs: list) -> None:
        """Node src's messages of one call, as its host sends them around its write."""
        state = nodes[src].hard_state
        if state == disk[src]:
            send(src, envs)
            return
        send(src, [e for e in envs if not isinstance(e.msg, ANSWERS)])
        busy_until[src] = now + write_s
        answers = [e for e in envs if isinstance(e.msg, ANSWERS)]
        push(heap, (now + write_s, next(seq), _WRITTEN, src, (boots[src], state, answers)))

    outboxes = [Outbox() for _ in range(cfg.members + 1)]
    frame_at = [math.inf] * (cfg.members + 1)  # departure of each node's pending frame
    last_frame = [-math.inf] * (cfg.members + 1)  # departure of each node's last frame
    if channel is not None:
        pos = schedule.positions
        if len(pos) != cfg.members:
            raise ValueError(f"an acoustic schedule places {cfg.members} nodes, got {len(pos)}")
        arrival = [[0.0] * (cfg.members + 1) for _ in range(cfg.members + 1)]
        for i in ids:
            for j in ids:
                arrival[i][j] = channel.frame_s + channel.flight_s(pos[i - 1], pos[j - 1])

    def enqueue(src: int, envs: list) -> None:
        """Acoustic: node src's messages wait for its next frame."""
        if not envs:
            return
        box = outboxes[src]
        for env in envs:
            box.add(now, env)
        if frame_at[src] == math.inf:
            t = channel.departure(src - 1, now, after=last_frame[src])
            frame_at[src] = t
            push(heap, (t, next(seq), _FRAME, src, boots[src]))

    def send_frame(src: int) -> None:
        """Node src's frame leaves now: each peer hears it (or not) after its flight."""
        frame_at[src] = math.inf
        last_frame[src] = now
        carried = outboxes[src].take(now, channel.redate_heartbeats)
        heard = []
        for dst in peers[src]:
            msgs = [e.msg for _, e in carried if e.to is None or e.to == dst]
            if msgs and deliveries(src, dst, now):
                t = now + arrival[src][dst]
                heard.append((dst, t))
                push(heap, (t, next(seq), _HEAR, dst, msgs))
        if log is not None:
            log.append(FrameRecord(src, now, tuple(carried), tuple(heard)))

    if channel is not None:
        send = enqueue

    emit = send_around_write if write_s > 0.0 else send

    def hold(i: int, kind: int, what: object) -> bool:
        """Keep an event for node i while it writes; True if held."""
        if now < busy_until[i]:
            held[i].append((kind, what))
            return True
        return False

    def observe(i: int) -> None:
        check(i, now)
        if now < busy_until[i]:
            return  # writing: its timer is armed again when the write ends
        d = nodes[i].next_deadline
        if d < armed[i]:
            armed[i] = d
            push(heap, (d, next(seq), _TICK, i, None))

    def tell_peers(i: int, kind: int) -> None:
        """Node i's liveliness token vanished (_HINT) or appeared (_JOIN): the transport
        tells every peer it can reach, after that link's delay."""
        if not cfg.liveliness_hints:
            return
        for j in peers[i]:
            td = model.transport_delivery(i, j, now)
            if td is not None:
                push(heap, (td, next(seq), kind, j, i))

    def crash(i: int, downtime: float) -> None:
        n = nodes[i]
        if not n.up:
            return
        inv.crashed(i, now)
        tell_peers(i, _HINT)
        n.crash()
        busy_until[i] = -math.inf  # a write in progress never ends: the disk keeps the old state
        held[i].clear()
        outboxes[i].clear()  # what had not left yet never will
        frame_at[i] = math.inf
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
            nodes[i] = made(RaftNode(i, ids, cc, seed=seed_i))
        else:
            saved = disk[i] if write_s > 0.0 else old.hard_state
            nodes[i] = made(RaftNode(i, ids, cc, seed=seed_i, hard_state=saved))
        disk[i] = nodes[i].hard_state  # read back only with write_s > 0
        inv.restarted(i)
        tell_peers(i, _JOIN)
        # The new process starts its clock now: its first call arms its timers from now
        # (a node never called reports a deadline of 0.0, which would run time backwards).
        emit(i, nodes[i].tick(now))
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
        if t < now:  # the harness itself is broken: stop rather than report nonsense
            raise AssertionError(f"event at t={t} scheduled before the current time {now}")
        now = t
        n_events += 1
        if kind == _DELIVER:  # the hot path: `observe` inlined here and for ticks
            n = nodes[a]
            if n.up and not (write_s and hold(a, kind, b)):
                emit(a, n.receive(b, now))
                check(a, now)
                d = n.next_deadline
                if d < armed[a]:
                    armed[a] = d
                    push(heap, (d, next(seq), _TICK, a, None))
        elif kind == _HEAR:  # acoustic: a frame reaches node a; b: the messages for it
            n = nodes[a]
            if n.up:
                for msg in b:
                    if write_s and hold(a, _DELIVER, msg):
                        continue
                    emit(a, n.receive(msg, now))
                    observe(a)
        elif kind == _FRAME:
            if nodes[a].up and boots[a] == b and frame_at[a] == now:
                send_frame(a)
        elif kind == _TICK:
            if armed[a] != t:
                continue
            armed[a] = math.inf
            n = nodes[a]
            if write_s and now < busy_until[a]:
                continue  # re-armed when the write ends
            emit(a, n.tick(now))
            check(a, now)
            d = n.next_deadline
            if d < math.inf:
                armed[a] = d
                push(heap, (d, next(seq), _TICK, a, None))
        elif kind == _PROPOSE:
            for i in ids:
                n = nodes[i]
                if n.up and n.role == LEADER:
                    x, y = rng.random(2).tolist()  # drawn even if skipped: one stream
                    if write_s and now < busy_until[i]:
                        continue  # busy writing: it proposes next period
                    task = TaskState(t=now, target_xy=(500.0 * x, 500.0 * y), reason="chaos")
                    emit(i, n.propose(task, now))
                    observe(i)
            push(heap, (now + cfg.propose_period_s, next(seq), _PROPOSE, 0, None))
        elif kind == _HINT:
            n = nodes[a]
            if n.up and not (write_s and hold(a, kind, b)):
                emit(a, n.peer_lost(b, now))
                observe(a)
        elif kind == _JOIN:
            n = nodes[a]
            if n.up and not (write_s and hold(a, kind, b)):
                n.peer_joined(b, now)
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
                dataclasses.replace(
                    model.default, loss=schedule.healed_loss, duplicate=0.0, reorder=0.0
                )
            )
            inv.healed(now)
            for i in ids:
                restart(i)
            push(heap, (now + bound, next(seq), _HEAL_CHECK, 0, None))
            for i in ids:
                if nodes[i].up:
                    observe(i)
        elif kind == _WRITTEN:
            boot, state, answers = b
            if not nodes[a].up or boots[a] != boot:
                continue  # it crashed while writing: the write never ended
            disk[a] = state
            busy_until[a] = -math.inf
            send(a, answers)
            # A timer that fell due during the write fires first, then what came meanwhile,
            # in arrival order (so every call sees its deadlines already served).
            armed[a] = math.inf
            d = max(nodes[a].next_deadline, now)
            if d < math.inf:
                armed[a] = d
                push(heap, (d, next(seq), _TICK, a, None))
            for held_kind, what in held[a]:
                push(heap, (now, next(seq), held_kind, a, what))
            held[a].clear()
        elif kind == _HEAL_CHECK:
            if inv.overdue(now):
                break
        elif kind == _END:
            break
    return ScheduleOutcome(
        violations=inv.violations,
        failovers_s=inv.failovers_s,
        failovers_unresolved=inv.failovers_unresolved,
        elections=inv.elections,
        leaderless_elections=inv.leaderless_elections,
        heal_to_leader_s=inv.heal_to_leader_s,
        sim_time_s=now,
        events=n_events,
    )


__all__ = ["ScheduleOutcome", "simulate"]
