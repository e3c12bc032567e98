"""`swarm node auv --id N`: one AUV's agent as an asyncio process on a Zenoh bus.

The node runs the same `AuvAgent` through the same `AuvHost` as the
in-process runner; only the bus and the clock differ.

Clock. Consensus timeouts are in sim seconds, and failover must not wait for
the world's next tick, so the node keeps its own clock: the sim time of the
newest observation, extrapolated with this process's monotonic clock times
the speed (`SimClock`). It never runs backwards (Raft's timers assume so);
the agent starts when the first observation arrives, which also puts every
AUV of a launch on the world's time from its first tick, and a restarted node
straight onto the mission's current time.

Timers. A `DeadlineTimer` calls `AuvHost.on_timer` at the agent's next
deadline (`AuvAgent.next_timer_at`: an election, a heartbeat, a vote resend,
a state message, a hunting round), and every `TIMER_S` sim seconds at least,
so elections and heartbeats are not quantised by world ticks; every handled
message or liveliness change pulls it in if it brought a deadline nearer. A
peer's liveliness token vanishing is passed to the agent at once
(`on_peer_lost`).

Acoustic channel. With an acoustic modem (`comms.modem` other than "ideal")
the node's peer traffic (its `state` and `raft` keys) goes through its own
modem and MAC to the world, which is the ocean, and comes back as frames the
world's medium delivered (`swarm.live.modem_link`, `swarm.live.ocean`). Then no
liveliness change reaches the agent: at sea nothing tells a vehicle that
another's computer died, so a silent AUV is found by its silence alone. The
tokens still serve the world (a dead computer stops its thrusters) and the
operator's tools.

Frames. When the scenario's comms resolve to the acoustic frame protocol
(`comms.protocol` "frames", or "auto" with an acoustic modem) the host is the
in-process runner's `FramedAuvHost`: the agent's consensus messages wait in its
`FrameLink`, and once per cycle, `frame_lead_s` before the AUV's own slot (the
host's `next_due`, which the node's timer follows), one authenticated frame
leaves through the modem on the node's `frame` key, the only key that crosses
the water; frames the world delivers (the other AUVs', the surface node's with
the target fix, and whatever a foreign modem sent) go to the host, which refuses
and counts a forged, replayed or stale one. Consensus is timed in cycles, as
in-process (`swarm.mission.wiring.agent_params`). The states and heartbeats the
world gets straight are its own copy, as in-process; no AUV listens to them.

End. The node exits 0 when the world publishes the mission's result (or on
SIGTERM, or when its launcher goes), and 3 when the world reports its vehicle
failed per the scenario.

Restart. The node keeps its Raft hard state (term, vote, task register) in
its state file (`swarm.live.raft_store`, by default `auvN.raft` in the swarm's run
directory), written whenever it changes and before the messages that depend
on it are sent. A restarted process restores it and rejoins as a follower
with its promises intact; PreVote and the leader lease stop it from
disturbing the running leader. If the file is missing on a restart, or
unreadable, the node says so and starts fresh, but neither votes nor stands
for one full election timeout (see `RaftNode`'s lost_state).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from agents.auv import AuvAgent
from agents.comms import Frame
from agents.consensus import HardState
from agents.messages import Observation
from swarm.live.common import (
    EXIT_VEHICLE_FAILED,
    Lifetime,
    load_auth,
    load_for_node,
    node_seed,
    parse_partition,
    run_node,
    tls_files,
    transport_key,
)
from swarm.live.deadline_timer import DeadlineTimer
from swarm.live.modem_link import ModemLink, frame_lead_s
from swarm.live.options import AuvOptions
from swarm.live.raft_store import RaftStore, StateFileError, state_file_path
from swarm.mission.comms import (
    frame_key,
    frame_nodes,
    frame_schedule,
    make_frame_link,
    make_modem,
)
from swarm.mission.frame_host import FramedAuvHost
from swarm.mission.hosts import AuvHost
from swarm.mission.paths import runtime_dir
from swarm.mission.wiring import agent_params
from swarm.net.authcodec import make_codec
from swarm.net.bus import WORLD_ID, Handler, Keys, key_matches
from swarm.net.faults import FaultModel
from swarm.net.messages import (
    OPERATOR_ID,
    FailNotice,
    MissionResult,
    Netem,
    NodeStatus,
    OceanRx,
    OceanTx,
    apply_netem,
    counts,
    link_faults,
    result_key,
    status_key,
)
from swarm.net.zenohbus import ZenohBus, open_session

TIMER_S = 0.5  # sim seconds between timer calls at most (the agent names its deadlines)
STATUS_PERIOD_S = 0.25  # wall seconds between node status messages
MAX_LATENCY_SAMPLES = 256  # per status message
CLOCK_SLACK_WALL_S = 0.5  # an observation may be this far (wall s, times speed) ahead of the clock


class SimClock:
    """Sim time extrapolated from the newest observation; monotonic non-decreasing."""

    def __init__(self, speed: float, monotonic: Callable[[], float] = time.monotonic) -> None:
        """`monotonic` is the wall clock it extrapolates with (a fake one in the tests)."""
        self.speed = speed
        self._mono = monotonic
        self._start = monotonic()
        self._base_t: float | None = None
        self._base_mono = self._start
        self._last = 0.0

    @property
    def synced(self) -> bool:
        return self._base_t is not None

    def observe(self, t: float) -> bool:
        """An observation stamped with sim time t has just arrived; False if implausible.

        Once synced, a stamp ahead of this clock by more than a small slack
        (scheduling jitter: CLOCK_SLACK_WALL_S of wall time at this speed, at
        least 0.5 sim s) is not the world's time: the world never runs ahead of
        a clock that extrapolates it, it only lags. Such an observation is
        refused, so no sequence of messages can drag the consensus timers
        forward. A stamp behind the clock is accepted and never turns it back.
        """
        first = self._base_t is None
        if not first and t > self.now() + max(0.5, CLOCK_SLACK_WALL_S * self.speed):
            return False
        self._base_t = t
        self._base_mono = self._mono()
        if first:
            self._last = t  # nothing has used the clock yet: adopt the world's time outright
        return True

    def now(self) -> float:
        mono = self._mono()
        if self._base_t is None:
            return (mono - self._start) * self.speed
        t = self._base_t + (mono - self._base_mono) * self.speed
        if t > self._last:
            self._last = t
        return self._last


class _HostBus:
    """The bus as the AuvHost sees it: its observation handler runs behind the node's clock
    tap, and with an acoustic modem its peer traffic goes through the modem both ways."""

    def __init__(self, bus: ZenohBus, obs_key: str, node: AuvNode) -> None:
        self._bus = bus
        self._obs_key = obs_key
        self._node = node
        self.node_id = bus.node_id
        self._peer_exprs = (
            node.keys.state("*"),
            node.keys.raft(node.id, "*"),
            node.keys.raft("all", "*"),
            node.keys.frame("*"),
        )

    def publish(self, key: str, payload: bytes) -> None:
        link = self._node.link
        if link is not None and link.carries(key):
            if link.world_copy(key):
                self._bus.publish(key, payload)  # the world's own copy, for viewers and scores
            link.offer(key, payload)
            return
        self._bus.publish(key, payload)

    def subscribe(self, key_expr: str, handler: Handler) -> None:
        if key_expr == self._obs_key:
            self._node.host_obs_handler = handler
        elif self._node.link is not None and key_expr in self._peer_exprs:
            self._node.peer_handlers.append((key_expr, handler))  # fed by the modem
        else:
            self._bus.subscribe(key_expr, handler)


class AuvNode:
    """One AUV process: agent, host, clock, timers and status."""

    def __init__(self, opts: AuvOptions, loop: asyncio.AbstractEventLoop) -> None:
        self.opts = opts
        self.loop = loop
        loaded = load_for_node(opts)
        s = loaded.config
        ids = [a.id for a in s.auvs]
        if opts.id not in ids:
            raise ValueError(f"--id {opts.id}: the scenario has AUVs {ids}")
        self.id = opts.id
        self.seed = s.seed if opts.seed is None else opts.seed
        self.speed = float(opts.speed)  # validated by the options
        method = opts.method or s.method
        self.loaded_comms = s.comms
        self.ids = ids
        self.dt = s.world.dt_s
        # Who owns a slot of the frame protocol's cycle: the AUVs and the surface node.
        self.frame_nodes = frame_nodes(s.comms, ids, s.sensing.target_fix_period_s)
        params = agent_params(s, self.id, method, self.seed, publish_plan=opts.plans)
        self.auth = load_auth(opts, f"AUV{self.id}")  # a bad key stops us before anything opens
        zenoh_key = transport_key(opts, self.auth)
        self.store = self._open_store(opts)
        hard_state, lost_state = self._restore(opts)
        self.agent = AuvAgent(params, loaded.chart, hard_state=hard_state, lost_state=lost_state)
        self.keys = Keys(opts.swarm)
        self.clock = SimClock(self.speed)
        self.faults = FaultModel(
            node_seed(self.seed, self.id, 0xFA),
            link_faults(s.network, opts.latency, opts.jitter, opts.loss),
        )
        if opts.partition:
            self.faults.partition(parse_partition(opts.partition))
        self.session = open_session(
            opts.listen,
            opts.connect,
            mode=opts.zenoh_mode,
            transport_key=zenoh_key,
            tls=tls_files(opts.tls),
        )
        self.bus = ZenohBus(
            self.session,
            self.id,
            loop,
            self.faults,
            clock=self.clock.now,
            speed=self.speed,
            keys=self.keys,
        )
        self.codec = make_codec(opts.swarm, self.auth)
        # decodes obs for the clock (its own replay window); the host counts drops
        self._tap_codec = make_codec(opts.swarm, self.auth)
        self.host_obs_handler: Handler | None = None
        self.host: AuvHost | None = None
        self.nonces: set[int] = set()
        self.seq = 0
        self._view: tuple[str, int, int | None] = ("", -1, None)
        self.leader_since = time.monotonic()
        self.lifetime: Lifetime | None = None
        self.timer = DeadlineTimer(loop, self._on_timer, self._deadline_ahead, TIMER_S, self.speed)
        self.bus.subscribe(self.keys.obs(self.id), self._on_obs)
        self.bus.subscribe(self.keys.control("netem"), self._on_netem)
        self.bus.subscribe(self.keys.control("fail"), self._on_fail)
        self.bus.subscribe(result_key(self.keys), self._on_result)
        self.bus.on_peer_lost = self._on_peer_lost
        self.bus.on_peer_up = self._on_peer_up
        self.bus.after_dispatch = self._after_dispatch
        self.link: ModemLink | None = None
        self.peer_handlers: list[tuple[str, Handler]] = []
        if s.comms.acoustic:
            self._open_modem(ids)

    # --- the acoustic modem -------------------------------------------------------------
    def _open_modem(self, ids: list[int]) -> None:
        comms = self.loaded_comms
        profile = comms.profile()
        # With frames, the TDMA slots are the frame protocol's (the surface node has one).
        slots = self.frame_nodes if comms.frames else ids
        modem = make_modem(comms, self.id, slots, self.seed, profile.airtime_s)
        self.link = ModemLink(
            self.id,
            ids,
            self.keys,
            modem,
            self.clock.now,
            self._schedule,
            self._send_frame,
            self._deliver_acoustic,
            frames=comms.frames,
        )
        self.bus.subscribe(self.keys.ocean_rx(self.id), self._on_ocean_rx)

    def _schedule(self, t: float, fn: Callable[[], None]) -> asyncio.TimerHandle:
        """Call `fn` when the node's clock reaches sim time `t` (the MAC's plan)."""
        return self.loop.call_later(max(0.0, t - self.clock.now()) / self.speed, fn)

    def _send_frame(self, frame: Frame, t_start: float) -> None:
        """A frame's start: hand it to the world, which is the ocean."""
        f = frame
        msg = OceanTx(t_start, f.msg_id, f.index, f.count, f.key, f.dsts, f.chunk)
        self.seq += 1
        self.bus.publish(self.keys.ocean_tx(self.id), self.codec.encode(msg, self.id, self.seq))

    def _on_ocean_rx(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None or self.link is None:
            return
        m = r.msg
        if r.sender != WORLD_ID or not isinstance(m, OceanRx) or m.src == self.id:
            self._count("mismatched")
            return
        self.link.receive(Frame(m.src, m.msg_id, m.index, m.count, m.key, (self.id,), m.chunk))

    def _deliver_acoustic(self, src: int, key: str, payload: bytes) -> None:
        """A whole message crossed the water: the network faults apply on top, as on the
        memory hub, then the host's peer handlers get it as from the bus."""
        faults = self.faults
        stats = self.bus.stats
        if not faults.is_up(src) or not faults.is_up(self.id):
            stats["dropped_down"] += 1
            return
        now = self.clock.now()
        times = faults.deliveries(src, self.id, now)
        if not times:
            stats["dropped_fault"] += 1
            return
        for t in times:
            delay = (t - now) / self.speed
            if delay <= 0.0:
                self._dispatch_acoustic(key, payload)
            else:
                self.loop.call_later(delay, self._dispatch_acoustic, key, payload)

    def _dispatch_acoustic(self, key: str, payload: bytes) -> None:
        if self.lifetime is not None and self.lifetime.stopped.is_set():
            return
        handled = False
        for expr, handler in self.peer_handlers:
            if not key_matches(expr, key):
                continue
            handled = True
            try:
                handler(key, payload)
            except Exception:  # noqa: BLE001 - a node survives anything it is sent
                self.bus.stats["handler_error"] += 1
                if self.bus.stats["handler_error"] == 1:
                    traceback.print_exc(file=sys.stderr)
        if not handled:
            self._count("ocean_unrouted")
            return
        self.bus.stats["delivered_acoustic"] += 1
        self._after_dispatch()

    # --- the persisted Raft state ------------------------------------------------------
    def _open_store(self, opts: AuvOptions) -> RaftStore | None:
        if opts.raft_state == "off":
            return None
        if opts.state_file:
            path = Path(opts.state_file)
        else:
            path = state_file_path(runtime_dir() / opts.swarm, self.id)
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        return RaftStore(path, opts.swarm, self.id, fsync=opts.raft_state == "fsync")

    def _restore(self, opts: AuvOptions) -> tuple[HardState | None, bool]:
        """(hard state to start from, whether it was lost), saying on stderr which."""
        say = f"AUV{self.id}:"
        if self.store is None:
            print(f"{say} Raft state not persisted (--raft-state off): unsafe", file=sys.stderr)
            return None, False
        wait = "neither voting nor standing for one election timeout"
        try:
            hs = self.store.load()
        except StateFileError as e:
            print(f"{say} {e}; starting fresh, {wait}", file=sys.stderr)
            return None, True
        if hs is None:
            if opts.restarted:
                print(
                    f"{say} restarted but no state file at {self.store.path}; starting fresh,"
                    f" {wait}",
                    file=sys.stderr,
                )
                return None, True
            print(f"{say} first start, Raft state in {self.store.path}", file=sys.stderr)
            return None, False
        print(
            f"{say} restored Raft state from {self.store.path}: term {hs.term}, vote"
            f" {hs.voted_for}, task stamp ({hs.task_term}, {hs.task_version})",
            file=sys.stderr,
        )
        return hs, False

    # --- inputs ------------------------------------------------------------------------
    def _on_obs(self, key: str, payload: bytes) -> None:
        # The clock's own codec (and replay window): the host decodes the same payload again
        # and counts what it drops; before there is a host, the tap's drops count instead.
        r = self._tap_codec.decode(payload)
        tap = self._tap_codec.dropped
        if tap:
            if self.host is None:
                self.codec.dropped.update(tap)
            tap.clear()
        if r is not None and r.sender == WORLD_ID and isinstance(r.msg, Observation):
            if r.msg.t < 0.0 or not self.clock.observe(r.msg.t):
                self._count("clock_jump")
                return  # not the world's time: not handed to the agent either
            if self.host is None and self.clock.synced:
                self._start_host()
        if self.host is not None and self.host_obs_handler is not None:
            self.host_obs_handler(key, payload)

    def _start_host(self) -> None:
        """The first observation: the agent joins the mission on the world's time."""
        bus = _HostBus(self.bus, self.keys.obs(self.id), self)
        persist = self.store.save if self.store is not None else None
        comms = self.loaded_comms
        if not comms.frames:
            self.host = AuvHost(self.agent, bus, self.codec, self.keys, self.clock.now, persist)
            return
        key = frame_key(self.opts.swarm, self.auth.key if self.auth is not None else None)
        self.host = FramedAuvHost(
            self.agent,
            bus,
            self.codec,
            self.keys,
            self.clock.now,
            make_frame_link(comms, self.id, self.ids, key, len(self.frame_nodes)),
            frame_schedule(comms, self.id, self.frame_nodes),
            lead_s=frame_lead_s(self.dt, self.speed),
            persist=persist,
        )

    def _on_peer_lost(self, peer: int) -> None:
        if self.host is None or peer == WORLD_ID:
            return
        if self.link is not None:  # under water nothing tells of a dead computer: silence will
            self.link.stats["liveliness_ignored"] += 1
            return
        self.host.on_peer_lost(peer)

    def _on_peer_up(self, peer: int) -> None:
        # Before the agent starts, tokens seen are of processes already running: no news.
        if self.host is None or peer == WORLD_ID:
            return
        if self.link is not None:
            self.link.stats["liveliness_ignored"] += 1
            return
        self.host.on_peer_joined(peer)

    def _on_netem(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None:
            return
        if not isinstance(r.msg, Netem):
            self._count("mismatched")
            return
        if r.msg.nonce in self.nonces:
            return
        if len(self.nonces) > 4096:
            self.nonces.clear()
        self.nonces.add(r.msg.nonce)
        try:
            apply_netem(self.faults, r.msg)
        except (ValueError, TypeError):
            self._count("invalid_netem")

    def _on_fail(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None:
            return
        if not isinstance(r.msg, FailNotice) or r.sender != WORLD_ID:
            self._count("mismatched")
            return
        if r.msg.node == self.id and self.lifetime is not None:
            print(
                f"AUV{self.id}: vehicle failed at t={r.msg.t:.1f} s; stopping",
                file=sys.stderr,
            )
            self.lifetime.stop("vehicle failed", EXIT_VEHICLE_FAILED)

    def _on_result(self, key: str, payload: bytes) -> None:
        """The world published the mission's result: nothing is left to do."""
        r = self.codec.decode(payload)
        if r is None:
            return
        if not isinstance(r.msg, MissionResult) or r.sender != WORLD_ID:
            self._count("mismatched")
            return
        if self.lifetime is not None:
            self.lifetime.stop("mission over")

    def _count(self, what: str) -> None:
        if self.host is not None:
            self.host.drops[what] += 1
        else:
            self.codec.dropped[what] += 1

    # --- status ------------------------------------------------------------------------
    def _check_view(self) -> None:
        """Publish a status at once when role, term or leader change (failover timing)."""
        r = self.agent.raft
        view = (r.role, r.term, r.leader_id)
        if view != self._view:
            if view[2] != self._view[2]:
                self.leader_since = time.monotonic()
            self._view = view
            self.publish_status()

    def dropped(self) -> dict[str, int]:
        d = dict(self.host.dropped) if self.host is not None else dict(self.codec.dropped)
        for k in ("dropped_fault", "dropped_down", "handler_error"):
            if self.bus.stats[k]:
                d[k] = self.bus.stats[k]
        return d

    def status(self) -> NodeStatus:
        r = self.agent.raft
        o = self.agent.obs
        lat = self.bus.take_latencies()[-MAX_LATENCY_SAMPLES:]
        split = self.bus.take_latency_split()[-MAX_LATENCY_SAMPLES:]
        return NodeStatus(
            pid=os.getpid(),
            t=self.clock.now(),
            role=r.role,
            term=r.term,
            leader=r.leader_id if r.leader_id is not None else -1,
            leader_since=self.leader_since,
            has_quorum=r.has_quorum,
            pose=(o.x, o.y, o.phi, o.v) if o is not None else None,
            peers=tuple(sorted(self.bus.peers)),
            dropped=counts(self.dropped()),
            latency_ms=tuple(round(x, 3) for x in lat),
            transit_ms=tuple(round(a, 3) for a, _ in split),
            hop_ms=tuple(round(b, 3) for _, b in split),
            mode=self.agent.mode if self.host is not None else "waiting",
            restarted=bool(self.opts.restarted),
            comms=counts(self.comms_counters()) if self.link is not None else (),
        )

    def comms_counters(self) -> dict[str, int]:
        """The modem's counters and, with the frame protocol, the frames composed and heard
        (the refused ones, frame_bad_tag and the like, are among the host's drops)."""
        out = self.link.counters() if self.link is not None else {}
        host = self.host
        if isinstance(host, FramedAuvHost):
            for k, v in host.link.stats.items():
                if not k.startswith("frame_"):
                    out[k] = v
        return out

    def publish_status(self) -> None:
        self.seq += 1
        msg = self.status()
        self.bus.publish(status_key(self.keys, self.id), self.codec.encode(msg, self.id, self.seq))

    # --- tasks -------------------------------------------------------------------------
    def _deadline_ahead(self) -> float:
        """Sim seconds to the host's next deadline (inf before the agent starts): the
        agent's timers and, with the frame protocol, the next frame's composition."""
        if self.host is None:
            return float("inf")
        return self.host.next_due - self.clock.now()

    def _on_timer(self) -> None:
        host = self.host
        if host is not None:
            try:
                host.on_timer()
            except Exception:  # noqa: BLE001 - count and go on, like a bad message
                self.bus.stats["handler_error"] += 1
                if self.bus.stats["handler_error"] == 1:
                    traceback.print_exc(file=sys.stderr)
            self._check_view()

    def _after_dispatch(self) -> None:
        self._check_view()
        self.timer.pull_in()

    async def status_loop(self) -> None:
        while True:
            self.publish_status()
            await asyncio.sleep(STATUS_PERIOD_S)

    async def run(self, lifetime: Lifetime) -> int:
        self.lifetime = lifetime
        tasks = [self.loop.create_task(self.status_loop())]
        self.timer.start()
        try:
            await lifetime.wait()
        finally:
            self.timer.stop()
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(asyncio.CancelledError):
                    await t
        return lifetime.exit_code

    def close(self) -> None:
        if self.link is not None:
            self.link.close()
        self.bus.close()
        with contextlib.suppress(Exception):
            self.session.close()


def run_auv_node(opts: AuvOptions) -> int:
    """Run one AUV node until its mission ends, it is stopped, or its launcher goes."""
    return run_node(AuvNode, opts)


__all__ = ["OPERATOR_ID", "AuvNode", "SimClock", "run_auv_node"]
