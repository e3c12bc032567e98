"""The deterministic in-process runner: a whole hunt in one process on a virtual clock.

The world and one agent per AUV talk only through an in-memory bus with the
same msgpack messages the live Zenoh runtime carries. Each world tick:

1. scheduled failures and network faults that are due are applied;
2. every live agent gets its timer call (consensus, state broadcast, leader duties);
3. the world publishes what each AUV senses;
4. the hub delivers everything due (observations, commands, states, votes),
   each handler seeing the exact virtual time of its delivery;
5. the world integrates one step with the latest commands and scores it.

A seed fixes every random stream (world, agents, faults), so the same seed
gives the same result bit for bit; only `wall_time_s` differs between runs.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.auv import AuvAgent
from agents.comms.link import SURFACE_ID
from agents.methods import get_method
from swarm.mission.comms import (
    frame_cycle_s,
    frame_key,
    frame_nodes,
    frame_schedule,
    make_acoustic_layer,
    make_frame_link,
    surface_position,
)
from swarm.mission.comms_meter import AUV_CHANNELS, AgeMeter, comms_summary
from swarm.mission.frame_host import FramedAuvHost
from swarm.mission.hosts import AuvHost, WorldHost
from swarm.mission.scenario import LoadedScenario
from swarm.mission.supervisor import MissionSupervisor, collision_ids
from swarm.mission.surface import SurfaceNode
from swarm.mission.trace import Trace
from swarm.mission.wiring import agent_params, world_setup
from swarm.net.auth import SwarmAuth
from swarm.net.authcodec import AuthenticatedCodec, make_codec
from swarm.net.bus import WORLD_ID, Keys
from swarm.net.codec import Codec, DecodeCache
from swarm.net.faults import FaultModel
from swarm.net.membus import MemoryHub
from swarm.sim.contact_report import cause_dict
from swarm.sim.probe import PredictionProbe
from world.simulation import World


@dataclass
class RunEvent:
    t: float
    kind: str  # "failure" | "leader" | "fault" | "collision" | "end"
    text: str
    data: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunResult:
    """What `swarm sim` prints; `to_json()` is the documented JSON object."""

    scenario: str
    method: str
    seed: int
    success: bool
    outcome: str  # "encircled" | "target_escaped" | "timeout"
    capture_time_s: float | None
    travel_distance_m: float
    turning_cost_rad: float
    min_separation_m: float | None
    collisions: int
    collision_events: list[dict[str, Any]]  # each with its "cause" (swarm.sim.contact_report)
    sim_time_s: float
    wall_time_s: float
    failed_auvs: list[int]
    leaders: list[dict[str, Any]]
    final_encirclement_error_m: float | None
    messages: dict[str, int]
    dropped: dict[str, int]
    planner: dict[str, int]
    comms: dict[str, Any]
    # Closest live approaches (MissionSupervisor.closest_approaches); None if never measured.
    min_rock_clearance_m: float | None = None
    min_obstacle_distance_m: float | None = None
    min_target_distance_m: float | None = None
    events: list[RunEvent] = field(default_factory=list, repr=False)

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d.pop("events")
        return d


AGE_SAMPLE_S = 0.7  # how often ages are sampled: off the 0.5 s state period, so every phase is seen


class InProcessRun:
    """One mission, stepped by `step()` or run to the end by `run()`."""

    def __init__(
        self,
        loaded: LoadedScenario,
        method: str | None = None,
        seed: int | None = None,
        until_s: float | None = None,
        swarm_id: str = "sim",
        publish_plans: bool = False,
        trace_every: int | None = None,
        authenticate: bool = False,
        probe_prediction: bool = False,
    ) -> None:
        """`authenticate` tags and checks every message as a live swarm does (one key for
        the run, one sealer per node); results are the same, only slower.
        `probe_prediction` measures the leader's prediction on the live track
        (`swarm.sim.probe`; read with `prediction_summary()`); results are the same."""
        s = loaded.config
        self.loaded = loaded
        self.method = method or s.method
        get_method(self.method)  # validate early
        self.seed = s.seed if seed is None else seed
        self.until_s = until_s if until_s is not None else s.world.duration_s
        self.keys = Keys(swarm_id)
        self.faults = FaultModel(
            int(np.random.SeedSequence([self.seed, 0xFA]).generate_state(1)[0]), s.network
        )
        self.fault_schedule = loaded.faults
        self.hub = MemoryHub(self.faults)
        # A state reaches every other AUV: decoded and checked once, not once per receiver.
        self.hub.add_fan_out(AuvHost._on_peer_msg, AuvHost.peer_msg_to_many)
        self.world = World(world_setup(loaded, self.seed))
        auv_ids = [a.id for a in s.auvs]
        # The frame protocol's cycle: one slot per AUV, and the surface node's.
        self.frame_nodes = (
            frame_nodes(s.comms, auv_ids, s.sensing.target_fix_period_s)
            if s.comms.frames
            else auv_ids
        )
        self.surface: SurfaceNode | None = None
        self._surface_xy: tuple[float, float] | None = None
        if s.comms.acoustic:
            self.hub.acoustic = make_acoustic_layer(
                s.comms, self.frame_nodes, self.seed, self._positions, self.faults.is_up
            )
        self.ages = AgeMeter()
        self._age_every = max(1, round(AGE_SAMPLE_S / self.world.dt))
        # One decode per publication, shared by its receivers (each still counts its drops).
        self.decode_cache = DecodeCache()
        key = hashlib.sha256(f"sim key {self.seed}".encode()).digest() if authenticate else None

        def codec() -> Codec | AuthenticatedCodec:
            auth = SwarmAuth(key, boot=1) if key is not None else None
            return make_codec(swarm_id, auth, cache=self.decode_cache)

        self.world_host = WorldHost(self.world, self.hub.bus(WORLD_ID), codec(), self.keys)
        fkey = frame_key(swarm_id, key)
        if SURFACE_ID in self.frame_nodes:
            sx, sy = surface_position(s.comms, loaded.chart.width, loaded.chart.height)
            self._surface_xy = (sx, sy)
            self.surface = SurfaceNode(
                sx,
                sy,
                fkey,
                frame_schedule(s.comms, SURFACE_ID, self.frame_nodes),
                self.world.dt,
            )
            self.surface_bus = self.hub.bus(SURFACE_ID)
            self.world_host.fix_sink = self.surface.note_fix
        elif s.comms.frames:
            self.world_host.fix_sink = _no_fix  # no fix crosses the water (comms.surface_fix)
        self.hosts: dict[int, AuvHost] = {}
        # The virtual clock: the hub's time, read without a Python call (hosts ask for it
        # on every delivery).
        clock = functools.partial(getattr, self.hub, "now")
        for a in s.auvs:
            agent = AuvAgent(
                agent_params(s, a.id, self.method, self.seed, publish_plans), loaded.chart
            )
            if s.comms.frames:
                self.hosts[a.id] = FramedAuvHost(
                    agent,
                    self.hub.bus(a.id),
                    codec(),
                    self.keys,
                    clock,
                    make_frame_link(s.comms, a.id, auv_ids, fkey, len(self.frame_nodes)),
                    frame_schedule(s.comms, a.id, self.frame_nodes),
                    lead_s=self.world.dt,
                )
            else:
                self.hosts[a.id] = AuvHost(agent, self.hub.bus(a.id), codec(), self.keys, clock)
        self.supervisor = MissionSupervisor(loaded, self.world, self.seed, self.leader)
        self.failed = self.supervisor.failed  # the same list: AUVs failed so far
        self.events: list[RunEvent] = []
        # One cause per collision the world scored, in its order, with what the AUV knew
        # when the collision was first seen (None where the world has no cause for it).
        self.causes: list[dict[str, Any] | None] = []
        self.finished = False
        self.trace = Trace(self.world.ids, trace_every) if trace_every else None
        if self.trace is not None:
            self.trace.sample(self.world, force=True)
        self.probe = PredictionProbe(self.world.dt) if probe_prediction else None
        if self.probe is not None:
            self.probe.note_truth(0, self.world.target_xy)

    def _positions(self) -> dict[int, tuple[float, float]]:
        """Where each AUV whose modem is on is now (the world's truth): the medium's input."""
        w, up = self.world, self.faults.is_up
        where = {aid: (float(w.x[i]), float(w.y[i])) for aid, i in w.index.items() if up(aid)}
        if self._surface_xy is not None:
            where[SURFACE_ID] = self._surface_xy
        return where

    # --- introspection for the harness (never used by agents) -----------------
    def leader(self) -> tuple[int, int] | None:
        """(leader id, term) as the live agents agree, or None."""
        best: tuple[int, int] | None = None
        for aid, h in self.hosts.items():
            if aid in self.failed:
                continue
            r = h.agent.raft
            if r.role == "leader" and (best is None or r.term > best[1]):
                best = (aid, r.term)
        return best

    def live_ids(self) -> list[int]:
        return [a for a in self.hosts if a not in self.failed]

    # --- stepping ----------------------------------------------------------------
    def step(self) -> bool:
        """Advance one world tick; returns False when the mission is over."""
        w = self.world
        if self.finished:
            return False
        t = w.t
        self._apply_failures(t)
        self._apply_faults(t)
        self.hub.run_until(t)
        for aid, host in self.hosts.items():
            # Before its next deadline an agent's timer has nothing to do (tests/test_agent_timer)
            if aid not in self.failed and host.next_due <= t + 1e-9:
                host.on_timer()
        self.world_host.publish_observations()
        if self.surface is not None:
            frame = self.surface.frame_if_due(t)
            if frame is not None:
                self.surface_bus.publish(self.keys.frame(SURFACE_ID), frame)
        self.hub.run_until(t)
        w.step()
        if self.trace is not None:
            self.trace.sample(w, force=w.done)
        self._note_leader(w.t)
        self._note_collisions()
        if w.tick % self._age_every == 0:
            self.ages.sample((h.agent for a, h in self.hosts.items() if a not in self.failed), w.t)
        if self.probe is not None and self.probe.due(w.tick):
            self._probe(w)
        if w.done or w.t >= self.until_s - 1e-9:
            self.finished = True
            return False
        return True

    def run(self, progress: Callable[[float], None] | None = None) -> RunResult:
        t0 = time.perf_counter()
        last_report = t0
        while self.step():
            if progress is not None and time.perf_counter() - last_report > 0.5:
                last_report = time.perf_counter()
                progress(self.world.t)
        return self.result(time.perf_counter() - t0)

    def _probe(self, w: World) -> None:
        assert self.probe is not None
        self.probe.note_truth(w.tick, w.target_xy)
        lead = self.leader()
        if lead is not None:
            self.probe.note_leader(w.tick, w.t, self.hosts[lead[0]].agent)

    def prediction_summary(self) -> dict[str, Any] | None:
        """The probe's errors of the leader's prediction (None when not probed)."""
        return self.probe.summary() if self.probe is not None else None

    def _apply_failures(self, t: float) -> None:
        for f in self.supervisor.due_failures(t):
            if f.victim is None:
                self.events.append(RunEvent(t, "failure", f.text))
                continue
            self.faults.crash(f.victim)
            self.events.append(RunEvent(t, "failure", f.text, {"auv": f.victim, "who": f.who}))

    def _apply_faults(self, t: float) -> None:
        for ev in self.supervisor.due_faults(t):
            self.fault_schedule.apply(self.faults, ev)
            self.events.append(RunEvent(t, "fault", f"{ev.action} {ev.args}"))

    def _note_leader(self, t: float) -> None:
        change = self.supervisor.note_leader(t)
        if change is not None:
            self.events.append(
                RunEvent(
                    t,
                    "leader",
                    f"AUV{change.leader} leads (term {change.term})",
                    {"auv": change.leader, "term": change.term},
                )
            )

    def _note_collisions(self) -> None:
        w = self.world
        for c in self.supervisor.new_collisions():
            ids = collision_ids(w, c)
            self.events.append(RunEvent(c.t, "collision", f"{c.kind} collision {ids}"))
            k = len(self.causes)  # this collision's index in w.metrics.collisions
            cause = w.contact_causes[k] if k < len(w.contact_causes) else None
            agents = {aid: h.agent for aid, h in self.hosts.items()}
            self.causes.append(None if cause is None else cause_dict(w, cause, agents))

    def result(self, wall: float) -> RunResult:
        sent: dict[str, int] = {}
        planner: dict[str, int] = {}
        dropped: dict[str, int] = dict(self.world_host.dropped)
        for h in self.hosts.values():
            for k, v in h.sent.items():
                sent[k] = sent.get(k, 0) + v
            for k, v in h.agent.planner.counters.items():
                planner[k] = planner.get(k, 0) + int(v)
            for k, v in h.dropped.items():
                dropped[k] = dropped.get(k, 0) + v
        sent.update({f"hub_{k}": v for k, v in self.hub.stats.items()})
        scores = self.supervisor.scores()
        self._note_collisions()  # any the last step scored (result() may come before a step)
        scores["collision_events"] = [
            {"t": c.t, "kind": c.kind, "ids": list(c.ids), "cause": cause}
            for c, cause in zip(scores["collision_events"], self.causes, strict=True)
        ]
        return RunResult(
            scenario=self.loaded.name,
            method=self.method,
            seed=self.seed,
            **scores,
            wall_time_s=round(wall, 3),
            failed_auvs=list(self.failed),
            leaders=[dataclasses.asdict(x) for x in self.supervisor.leaders],
            messages=sent,
            dropped=dropped,
            planner=planner,
            comms=self.comms_summary(),
            **self.supervisor.closest_approaches(),
            events=self.events,
        )

    def comms_summary(self) -> dict[str, Any]:
        """The run's `comms` object: traffic, losses by cause, utilisation, ages."""
        c = self.loaded.config.comms
        channels = ("frame",) if c.frames else AUV_CHANNELS  # what crosses the water
        offered = {aid: sum(h.sent_bytes[ch] for ch in channels) for aid, h in self.hosts.items()}
        links = {aid: h.link for aid, h in self.hosts.items() if isinstance(h, FramedAuvHost)}
        return comms_summary(
            c.modem,
            c.mac,
            self.world.t,
            offered,
            self.ages,
            self.hub.acoustic,
            protocol="frames" if c.frames else "messages",
            links=links,
            extra=(
                {
                    "cycle_nodes": len(self.frame_nodes),
                    "cycle_s": round(frame_cycle_s(c, len(self.frame_nodes)), 4),
                    "election_cycles_max": c.election_cycles_max,
                    "surface_frames": self.surface.frames_sent if self.surface else 0,
                }
                if c.frames
                else None
            ),
        )


def _no_fix(fix: tuple[float, float, float] | None) -> None:
    """Where the tracker's fixes go when none crosses the water."""


def run_scenario(
    loaded: LoadedScenario,
    method: str | None = None,
    seed: int | None = None,
    until_s: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Run one mission to its end; the library entry point behind `swarm sim`."""
    return InProcessRun(loaded, method, seed, until_s).run(progress)
