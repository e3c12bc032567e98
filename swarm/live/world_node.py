"""`swarm node world`: the world as one asyncio process on a Zenoh bus.

The world owns simulated time. It steps `World` at a fixed rate, dt of sim
time per dt/speed of wall time (a fixed-rate loop: a late tick is stepped at
once; when it falls more than `MAX_BEHIND_S` behind it stops trying to catch
up and reports the lag in its status). Each tick it publishes what every AUV
senses through the same `WorldHost` the in-process runner uses, then
integrates one step with the newest commands (a command therefore acts one
tick after the observation that caused it, as on a real vehicle).

Before the mission starts it waits (up to --join-timeout) for every AUV's
liveliness token, so a launch does not lose its first seconds to process
start-up. A crashed AUV computer stops its thrusters: when a token vanishes
the world zeroes that vehicle's command. Scenario failures ([[failures]])
mark the vehicle failed and tell its node to stop; scenario network faults
([[faults]]) are applied at their sim times on every node through the same
operator message `swarm netem` sends. At the end the world publishes the
result, writes it as JSON to --result-file (what `swarm launch` prints) and
exits 0.

Ocean. With an acoustic modem (`comms.modem` other than "ideal") the world is
also the water between the AUVs (`swarm.live.ocean`): each AUV node hands it the
frames its modem starts (`Keys.ocean_tx`), and it delivers each frame the medium
lets through to each receiver at its arrival time (`Keys.ocean_rx`), plus a hold
of HOLD_WALL_S wall seconds that lets a frame handed over late still start when
its MAC planned (see `swarm.live.ocean`). Its status
carries the medium's counts, the utilisation and each AUV's receptions, and the
result file a `comms` object.

Frames. When the AUVs speak the acoustic frame protocol (`comms.protocol`
"frames", or "auto" with an acoustic modem) the world also runs the surface node
(`swarm.mission.surface`), as the in-process runner does: the tracker's fix leaves
the observations and goes out once per cycle as a frame in the surface node's own
slot, through a modem of its own, from the buoy's position. And the water is
open: raw bytes published on a frame key (`auv/<swarm>/frame/<n>`, no envelope,
no swarm key needed) enter it as a frame of a modem that is not the swarm's,
sent from the target's position (the enemy's own modem), one at a time; the
AUVs' frame tags and replay guards are all that stands between it and them.

Viewer. The world streams to the Rerun viewer through a `Viewer` it is handed
(`run_world_node(opts, start_viewer)`): the command line, which sits above
both, passes the Rerun recorder's constructor, so this runtime never imports
the viewer package. A viewer that fails to start or to log is switched off
with one line; it never stops the world. A viewer with a `draw_acoustic`
method is subscribed to the ocean's transmissions and receptions
(`Ocean.observers`: "tx" and "rx" info dicts).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

from agents.comms import Frame, wire
from agents.comms.link import SURFACE_ID
from agents.methods import get_method
from swarm.live.common import (
    Lifetime,
    load_auth,
    load_for_node,
    node_seed,
    parse_partition,
    run_node,
    tls_files,
    transport_key,
)
from swarm.live.modem_link import ModemLink, frame_lead_s
from swarm.live.ocean import FOREIGN_ID, HOLD_WALL_S, Ocean, TickClock
from swarm.live.options import WorldOptions
from swarm.mission.comms import (
    frame_key,
    frame_nodes,
    frame_schedule,
    make_medium,
    make_modem,
    surface_position,
)
from swarm.mission.comms_meter import LOSS_CAUSES
from swarm.mission.files import write_private
from swarm.mission.hosts import WorldHost, claimed_sender
from swarm.mission.supervisor import MissionSupervisor, outcome_of
from swarm.mission.surface import SurfaceNode
from swarm.mission.wiring import world_setup
from swarm.net.authcodec import make_codec
from swarm.net.bus import WORLD_ID, Keys
from swarm.net.codec import Received
from swarm.net.faults import FaultModel
from swarm.net.messages import (
    CommsCounts,
    FailNotice,
    MissionResult,
    Netem,
    NodeStatus,
    OceanRx,
    OceanTx,
    Pose,
    WorldStatus,
    apply_netem,
    counts,
    describe_netem,
    link_faults,
    netem_of_event,
    result_key,
    status_key,
    world_status_key,
)
from swarm.net.zenohbus import ZenohBus, open_session, src_of
from world.simulation import World

STATUS_PERIOD_S = 0.25  # wall seconds between world status messages
MAX_BEHIND_S = 0.5  # beyond this lag (wall s) the loop gives up catching up


class Viewer(Protocol):
    """What the world node needs of a live viewer."""

    def log_tick(self) -> None: ...

    def note(self, kind: str, text: str) -> None: ...

    def close(self) -> None: ...


# (mode, world, world host, scenario name) -> a started viewer; raises if it cannot start.
StartViewer = Callable[[str, World, WorldHost, str], Viewer]


class WorldNode:
    """The world's loop, host and bookkeeping for one live mission."""

    def __init__(
        self,
        opts: WorldOptions,
        loop: asyncio.AbstractEventLoop,
        start_viewer: StartViewer | None = None,
    ) -> None:
        self.opts = opts
        self._start_viewer_with = start_viewer
        self.loop = loop
        self.loaded = load_for_node(opts)
        s = self.loaded.config
        self.seed = s.seed if opts.seed is None else opts.seed
        self.method = opts.method or s.method
        get_method(self.method)
        self.speed = float(opts.speed)  # validated by the options
        self.until_s = opts.duration if opts.duration is not None else s.world.duration_s
        self.keys = Keys(opts.swarm)
        self.world = World(world_setup(self.loaded, self.seed))
        self.faults = FaultModel(
            node_seed(self.seed, WORLD_ID, 0xFA),
            link_faults(s.network, opts.latency, opts.jitter, opts.loss),
        )
        if opts.partition:
            self.faults.partition(parse_partition(opts.partition))
        auth = load_auth(opts, "world")  # a bad key stops the node before anything opens
        zenoh_key = transport_key(opts, auth)
        self.session = open_session(
            opts.listen,
            opts.connect,
            mode=opts.zenoh_mode,
            transport_key=zenoh_key,
            tls=tls_files(opts.tls),
        )
        self.bus = ZenohBus(
            self.session,
            WORLD_ID,
            loop,
            self.faults,
            clock=lambda: self.world.t,
            speed=self.speed,
            keys=self.keys,
        )
        self.codec = make_codec(opts.swarm, auth)
        self.frame_key = frame_key(opts.swarm, auth.key if auth is not None else None)
        self.host = WorldHost(self.world, self.bus, self.codec, self.keys)
        self.bus.subscribe(self.keys.control("netem"), self._on_netem)
        self.bus.on_peer_lost = self._on_peer_lost
        self.bus.on_peer_up = self._on_peer_up
        self.ids = tuple(a.id for a in s.auvs)
        self.supervisor = MissionSupervisor(self.loaded, self.world, self.seed, self.leader)
        self.failed = self.supervisor.failed  # the same list: AUVs failed per the scenario
        self.lost: set[int] = set()
        self.seq = 0
        self.nonces: set[int] = set()
        self.started = False
        self.behind_s = 0.0
        self.behind_max_s = 0.0
        self.late_ticks = 0
        self._warned_behind = False
        self.recorder: Viewer | None = None
        self.t_wall0 = time.monotonic()
        self.ocean: Ocean | None = None
        self.queues: dict[int, int] = {}  # frames waiting in each AUV's modem, as it reports
        self.ocean_clock = TickClock(self.speed, self.world.dt)
        self.frames = s.comms.frames
        self.surface: SurfaceNode | None = None
        self.surface_link: ModemLink | None = None
        self._surface_xy: tuple[float, float] | None = None
        self._foreign_seq = 0
        if s.comms.acoustic:
            self._open_ocean()

    # --- the ocean ---------------------------------------------------------------------
    def _open_ocean(self) -> None:
        comms = self.loaded.config.comms
        self.ocean = Ocean(
            make_medium(comms, self.seed),
            comms.profile(),
            self._modem_positions,
            self.ocean_clock.now,
            self._schedule,
            self._deliver_frame,
            hold_s=HOLD_WALL_S * self.speed,
        )
        self.bus.subscribe(self.keys.ocean_tx("*"), self._on_ocean_tx)
        if self.frames:
            self._open_surface()
            self.bus.subscribe(self.keys.frame("*"), self._on_foreign_frame)

    def _open_surface(self) -> None:
        """The surface node and its modem, when the tracker's fix crosses the water (as
        in-process: `swarm.sim.runner`); else no fix reaches the AUVs at all."""
        s = self.loaded.config
        nodes = frame_nodes(s.comms, self.ids, s.sensing.target_fix_period_s)
        if SURFACE_ID not in nodes:
            self.host.fix_sink = _no_fix  # comms.surface_fix = false
            return
        chart = self.loaded.chart
        sx, sy = surface_position(s.comms, chart.width, chart.height)
        self._surface_xy = (sx, sy)
        self.surface = SurfaceNode(
            sx,
            sy,
            self.frame_key,
            frame_schedule(s.comms, SURFACE_ID, nodes),
            frame_lead_s(self.world.dt, self.speed),
        )
        profile = s.comms.profile()
        modem = make_modem(s.comms, SURFACE_ID, nodes, self.seed, profile.airtime_s)
        ocean = self.ocean
        assert ocean is not None
        self.surface_link = ModemLink(
            SURFACE_ID,
            self.ids,
            self.keys,
            modem,
            self.ocean_clock.now,
            self._schedule,
            lambda frame, t: ocean.transmit(SURFACE_ID, frame, t),
            _hears_nothing,
            frames=True,
        )
        self.host.fix_sink = self.surface.note_fix

    def _surface_tick(self, t: float) -> None:
        """The surface node's frame, when its slot is near, goes to its modem."""
        if self.surface is None or self.surface_link is None:
            return
        frame = self.surface.frame_if_due(t)
        if frame is not None:
            self.surface_link.offer(self.keys.frame(SURFACE_ID), frame)

    def _on_foreign_frame(self, key: str, payload: bytes) -> None:
        """Raw bytes on a frame key: a foreign modem's frame, into the water from the target."""
        ocean = self.ocean
        if ocean is None:
            return
        claimed = claimed_sender(key)  # a frame's sender is 0..254
        if (
            not 0 < len(payload) <= ocean.profile.max_payload_bytes
            or claimed is None
            or not 0 <= claimed <= wire.MAX_ID
        ):
            ocean.stats["foreign_refused"] += 1  # no modem sends that
            return
        self._foreign_seq += 1
        frame = Frame(FOREIGN_ID, self._foreign_seq, 0, 1, key, self.ids, bytes(payload))
        ocean.inject(FOREIGN_ID, self.world.target_xy, frame)

    def _modem_positions(self) -> dict[int, tuple[float, float]]:
        """True positions of the vehicles whose modems are on: not failed, process alive."""
        w, off = self.world, set(self.failed) | self.lost
        up = self.faults.is_up
        where = {
            aid: (float(w.x[i]), float(w.y[i]))
            for aid, i in w.index.items()
            if aid not in off and up(aid)
        }
        if self._surface_xy is not None:
            where[SURFACE_ID] = self._surface_xy
        return where

    def _schedule(self, t: float, fn: Callable[[], None]) -> asyncio.TimerHandle:
        """Call `fn` when the world's clock reaches sim time `t` (at the launch's speed)."""
        return self.loop.call_later(max(0.0, t - self.ocean_clock.now()) / self.speed, fn)

    def _on_ocean_tx(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None or self.ocean is None:
            return
        frame = self._frame_of(key, r)
        if frame is None:
            self.host.drops["ocean_refused"] += 1
            return
        self.ocean.transmit(frame.src, frame, r.msg.t_start)

    def _frame_of(self, key: str, r: Received) -> Frame | None:
        """The frame an AUV hands over, if it is one its modem could have sent: from the
        AUV its key names, addressed to other AUVs of the swarm, a fragment the profile
        carries, on a key of the sender's own peer traffic."""
        m = r.msg
        src = r.sender
        if not isinstance(m, OceanTx) or src_of(key) != src or src not in self.world.index:
            return None
        profile = self.ocean.profile  # type: ignore[union-attr]
        dsts = set(m.dsts)
        if (
            not 0 <= m.index < m.count
            or len(m.chunk) > profile.max_payload_bytes
            or not dsts
            or src in dsts
            or not dsts <= set(self.ids)
            or len(dsts) != len(m.dsts)
            or not _peer_key_of(self.keys, src, m.key, m.dsts, self.frames)
        ):
            return None
        return Frame(src, m.msg_id, m.index, m.count, m.key, tuple(m.dsts), m.chunk)

    def _deliver_frame(self, dst: int, frame: Frame) -> None:
        """A frame the medium delivered: to that AUV's modem, now."""
        msg = OceanRx(frame.src, frame.msg_id, frame.index, frame.count, frame.key, frame.chunk)
        self._publish(self.keys.ocean_rx(dst), msg)

    def comms_status(self) -> dict[str, Any]:
        """The WorldStatus fields of the ocean (none with the ideal modem)."""
        if self.ocean is None:
            return {}
        comms = self.loaded.config.comms
        rx = tuple(
            CommsCounts(aid, counts(self.ocean.rx_stats[aid]))
            for aid in sorted(self.ocean.rx_stats)
        )
        return {
            "comms_modem": comms.modem,
            "comms_mac": comms.mac,
            "comms_protocol": "frames" if self.frames else "messages",
            "comms_busy_s": self.ocean.busy_s,
            "comms_medium": counts(self.ocean.medium.stats + self.ocean.stats),
            "comms_rx": rx,
        }

    def comms_result(self) -> dict[str, Any]:
        """The result file's `comms` object: what the ocean saw (the modems' own counters
        are in each node's status)."""
        comms = self.loaded.config.comms
        if self.ocean is None:
            return {"modem": comms.modem, "mac": None}
        span = max(self.world.t, 1e-9)
        per_auv = {}
        for aid in self.ids:
            c = self.ocean.rx_stats.get(aid, {})
            row = {"frames_delivered": c.get("frames_delivered", 0)}
            for cause in LOSS_CAUSES:
                row[f"frames_lost_{cause}"] = c.get(f"lost_{cause}", 0)
            per_auv[str(aid)] = row
        out = {
            "modem": comms.modem,
            "mac": comms.mac,
            "protocol": "frames" if self.frames else "messages",
            "duration_s": round(self.world.t, 3),
            "utilisation": round(self.ocean.busy_s / span, 4),
            "medium": dict(sorted((self.ocean.medium.stats + self.ocean.stats).items())),
            "per_auv": per_auv,
        }
        if self.frames:
            out["surface_frames"] = self.surface.frames_sent if self.surface is not None else 0
        return out

    # --- bus inputs ------------------------------------------------------------------
    def _on_netem(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None:
            return
        if not isinstance(r.msg, Netem):
            self.host.drops["mismatched"] += 1
            return
        if r.msg.nonce in self.nonces:
            return
        self.nonces.add(r.msg.nonce)
        try:
            apply_netem(self.faults, r.msg)
        except (ValueError, TypeError):
            self.host.drops["invalid_netem"] += 1
            return
        self._viz_note("fault", f"network: {describe_netem(r.msg)}")

    def _on_peer_lost(self, peer: int) -> None:
        if peer in self.world.index:
            self.lost.add(peer)
            self.world.set_command(peer, 0.0, 0.0)  # a dead computer stops its thrusters
            self._viz_note("failure", f"AUV{peer} process lost (liveliness token gone)")

    def _on_peer_up(self, peer: int) -> None:
        if peer in self.lost:
            self.lost.discard(peer)
            self._viz_note("restart", f"AUV{peer} process back")

    # --- publishing --------------------------------------------------------------------
    def _publish(self, key: str, msg: Any) -> None:
        self.seq += 1
        self.bus.publish(key, self.codec.encode(msg, WORLD_ID, self.seq))

    def leader(self) -> tuple[int, int] | None:
        """(leader, term) as the live AUVs' state messages report it."""
        best: tuple[int, int] | None = None
        for aid, st in self.host.states.items():
            if aid not in self.bus.peers or aid in self.failed:
                continue
            if st.role == "leader" and (best is None or st.term > best[1]):
                best = (aid, st.term)
        return best

    def status(self) -> WorldStatus:
        w = self.world
        err = w.encirclement_error_m() if w.alive.any() else math.inf
        lead = self.supervisor.leaders[-1] if self.supervisor.leaders else None
        poses = tuple(
            Pose(aid, float(w.x[i]), float(w.y[i]), float(w.phi[i]), float(w.v[i]))
            for i, aid in enumerate(w.ids)
        )
        return WorldStatus(
            pid=os.getpid(),
            t=w.t,
            tick=w.tick,
            speed=self.speed,
            started=self.started,
            behind_s=self.behind_s,
            target=w.target_xy,
            encirclement_error_m=float(err) if math.isfinite(err) else None,
            done=self._finished(),
            outcome=self.outcome() if self._finished() else "",
            poses=poses,
            leader=lead.leader if lead else -1,
            term=lead.term if lead else 0,
            dropped=counts(self.host.dropped),
            **self.comms_status(),
        )

    def outcome(self) -> str:
        return outcome_of(self.world)

    def _finished(self) -> bool:
        w = self.world
        return (w.done and not self.opts.keep_running) or w.t >= self.until_s - 1e-9

    # --- the mission -------------------------------------------------------------------
    async def wait_for_auvs(self, lifetime: Lifetime) -> None:
        deadline = time.monotonic() + self.opts.join_timeout
        while not lifetime.stopped.is_set():
            missing = [a for a in self.ids if a not in self.bus.peers]
            if not missing:
                return
            if time.monotonic() >= deadline:
                print(
                    f"world: starting without AUV {', '.join(map(str, missing))} "
                    f"(not up after {self.opts.join_timeout:g} s)",
                    file=sys.stderr,
                )
                return
            self._publish(world_status_key(self.keys), self.status())
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(lifetime.stopped.wait(), 0.1)

    async def run(self, lifetime: Lifetime) -> int:
        await self.wait_for_auvs(lifetime)
        if lifetime.stopped.is_set():
            return lifetime.exit_code
        self.started = True
        self._start_viewer()
        w = self.world
        wall_dt = w.dt / self.speed
        t0 = time.monotonic()
        self.t_wall0 = t0
        k = 0
        next_status = t0
        while not lifetime.stopped.is_set():
            self._apply_failures(w.t)
            self._apply_faults(w.t)
            self.ocean_clock.tick(w.t)
            self.host.publish_observations()
            self._surface_tick(w.t)
            w.step()
            self.supervisor.note_leader(w.t)
            if self.recorder is not None:
                self._viz_tick()  # the recorder throttles itself (sim period and wall rate)
            now = time.monotonic()
            if now >= next_status:
                next_status = now + STATUS_PERIOD_S
                self._publish(world_status_key(self.keys), self.status())
            if self._finished():
                break
            k += 1
            delay = t0 + k * wall_dt - time.monotonic()
            if delay > 0:
                self.behind_s = 0.0
                await asyncio.sleep(delay)
            else:
                self.behind_s = -delay
                self.behind_max_s = max(self.behind_max_s, self.behind_s)
                self.late_ticks += 1
                if self.behind_s > MAX_BEHIND_S:
                    if not self._warned_behind:
                        self._warned_behind = True
                        print(
                            f"world: {self.behind_s:.2f} s behind the wall-clock pace at speed "
                            f"{self.speed:g} (the machine is too slow); pacing from now on",
                            file=sys.stderr,
                        )
                    t0, k = time.monotonic(), 0  # give up the lost time, do not race to catch up
                await asyncio.sleep(0)  # let commands and states in
        return self._finish(lifetime)

    def _finish(self, lifetime: Lifetime) -> int:
        if self.recorder is not None:
            self._viz_tick()
            try:
                self.recorder.close()
            except Exception as e:  # noqa: BLE001 - the viewer never decides the mission
                print(f"world: viewer close failed: {e}", file=sys.stderr)
        interrupted = lifetime.stopped.is_set() and not self._finished()
        if interrupted and not self.started:
            return lifetime.exit_code  # stopped before the mission began: nothing to report
        result = self.result(interrupted)
        final = self.status()
        self._publish(world_status_key(self.keys), final)
        self._publish(result_key(self.keys), result)
        out = result.to_json()
        out["dropped"] = dict(self.host.dropped)
        out["comms"] = self.comms_result()
        out["live"] = {
            "swarm": self.keys.swarm,
            "speed": self.speed,
            "behind_max_s": round(self.behind_max_s, 3),
            "late_ticks": self.late_ticks,
            "lost_auvs": sorted(self.lost),
            # sim seconds each AUV's vehicle stood stopped for want of a fresh command
            "command_timeout_s": {
                str(aid): round(float(n) * self.world.dt, 3)
                for aid, n in zip(self.world.ids, self.world.silent_ticks, strict=True)
                if n
            },
            "bus": dict(self.bus.stats),
        }
        text = json.dumps(out)
        if self.opts.result_file:
            write_private(Path(self.opts.result_file), text.encode("utf-8"))
        else:
            print(text, flush=True)
        return lifetime.exit_code if interrupted else 0

    def result(self, interrupted: bool = False) -> MissionResult:
        """The mission's scores; outcome "interrupted" when stopped from outside early."""
        lost = tuple(sorted(self.lost - set(self.failed)))  # processes that died on their own
        return MissionResult(
            scenario=self.loaded.name,
            method=self.method,
            seed=self.seed,
            **self.supervisor.scores(interrupted),
            wall_time_s=round(time.monotonic() - self.t_wall0, 3),
            failed_auvs=tuple(self.failed) + lost,
            leaders=tuple(self.supervisor.leaders),
        )

    def _apply_failures(self, t: float) -> None:
        for f in self.supervisor.due_failures(t):
            if f.victim is None:
                print(f"world: t={t:.1f} s: {f.text}", file=sys.stderr)
                continue
            self.faults.crash(f.victim)
            self._publish(self.keys.control("fail"), FailNotice(f.victim, t))

    def _apply_faults(self, t: float) -> None:
        for ev in self.supervisor.due_faults(t):
            self.seq += 1
            msg = netem_of_event(ev, (os.getpid() << 20) + self.seq)
            self.nonces.add(msg.nonce)
            apply_netem(self.faults, msg)
            self.bus.publish(self.keys.control("netem"), self.codec.encode(msg, WORLD_ID, 0))
            self._viz_note("fault", f"scheduled: {describe_netem(msg)}")

    # --- viewer hook -------------------------------------------------------------------
    def _start_viewer(self) -> None:
        mode = self.opts.rerun
        if not mode or mode == "off":
            return
        if self._start_viewer_with is None:
            print("world: no viewer available here; going on without it", file=sys.stderr)
            return
        try:
            self.recorder = self._start_viewer_with(mode, self.world, self.host, self.loaded.name)
        except Exception as e:  # noqa: BLE001 - a missing viewer never stops the world
            print(
                f"world: cannot start the Rerun viewer ({e}); going on without it", file=sys.stderr
            )
            self.recorder = None
            return
        # A viewer that draws the water subscribes to its transmissions and receptions
        # ("tx" and "rx" info dicts, as in-process from AcousticLayer.observers).
        draw = getattr(self.recorder, "draw_acoustic", None)
        ocean = self.ocean
        if ocean is not None and callable(draw):
            try:
                observe = draw(
                    ocean.medium.sound_speed_m_s,
                    ocean.profile.max_range_m,
                    list(self.ids),
                    lambda: ocean.busy_s,
                    lambda: self.queues,
                )
            except Exception as e:  # noqa: BLE001 - the viewer never decides the mission
                print(f"world: the viewer cannot draw the water ({e})", file=sys.stderr)
            else:
                ocean.observers.append(observe)
                self.bus.subscribe(status_key(self.keys, "*"), self._on_node_status)

    def _on_node_status(self, key: str, payload: bytes) -> None:
        """An AUV node's status: the viewer draws its modem's queue from it."""
        r = self.codec.decode(payload)
        if r is None or not isinstance(r.msg, NodeStatus) or src_of(key) != r.sender:
            return
        for c in r.msg.comms:
            if c.name == "queued_frames_now":
                self.queues[r.sender] = c.n
                return
        self.queues[r.sender] = 0  # counts leave out zeros

    def _viz_note(self, kind: str, text: str) -> None:
        if self.recorder is None:
            return
        with contextlib.suppress(Exception):
            self.recorder.note(kind, text)

    def _viz_tick(self) -> None:
        try:
            self.recorder.log_tick()
        except Exception as e:  # noqa: BLE001
            print(f"world: viewer logging failed ({e}); viewer off", file=sys.stderr)
            self.recorder = None

    def close(self) -> None:
        if self.surface_link is not None:
            self.surface_link.close()
        if self.ocean is not None:
            self.ocean.close()
        self.bus.close()
        with contextlib.suppress(Exception):
            self.session.close()


def _peer_key_of(
    keys: Keys, src: int, key: str, dsts: tuple[int, ...], frames: bool = False
) -> bool:
    """Whether `key` is one `src` publishes to other AUVs, addressed as `dsts` says: with
    the frame protocol its frame key, else its state or a consensus broadcast to all, or
    a consensus message to the one AUV named."""
    if frames:
        return key == keys.frame(src)
    if key in (keys.state(src), keys.raft("all", src)):
        return True
    return len(dsts) == 1 and key == keys.raft(dsts[0], src)


def _no_fix(fix: tuple[float, float, float] | None) -> None:
    """Where the tracker's fixes go when none crosses the water (comms.surface_fix false)."""


def _hears_nothing(src: int, key: str, payload: bytes) -> None:
    """The surface node's receive side: it listens to no one."""


def run_world_node(opts: WorldOptions, start_viewer: StartViewer | None = None) -> int:
    """Run the world node until the mission ends; `start_viewer` streams it to a viewer."""
    return run_node(lambda o, loop: WorldNode(o, loop, start_viewer), opts)
