"""One AUV's mind: perception of messages, consensus, hunting strategy and planning.

`AuvAgent` is sans-IO. A host (the in-process runner or a live Zenoh node)
hands it observations from the world, messages from other AUVs and timer
calls, always with `now`; it returns `Outbound` messages for the host to
send. It knows the static chart a priori (a nautical chart: Assumption 2 of
the paper gives AUVs the obstacle positions), or with `static_map = "sonar"`
plans on the grid its own sonar returns build, and learns everything else —
the target, dynamic obstacles, the other AUVs — only from messages.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from itertools import chain
from operator import itemgetter
from typing import Any, Literal

import numpy as np

from agents.comms.link import SharedObstacle, TargetFix
from agents.comms.plan_codec import canonical as canonical_plan
from agents.consensus import ConsensusConfig, HardState, Heartbeat, RaftNode
from agents.hunting.formation import HuntingConfig
from agents.hunting.leader import HuntPlanner
from agents.hunting.strategy import Goal, Situation, build_strategy
from agents.messages import AuvState, Command, Contact, Observation, PlanView
from agents.methods import Method
from agents.planner.config import PlannerConfig, traditional_dwa_config
from agents.planner.planner import Planner
from agents.planner.sensed_map import SensedMap, clearance_needed
from agents.planner.types import NeighbourTrack, ObstacleTrack
from agents.target_track import TargetEstimate, TargetTrack
from agents.task import TaskState
from world.gridmap import GridMap
from world.kinematics import VehicleLimits

Channel = Literal["cmd", "state", "raft", "plan"]  # the keys an agent publishes on


@dataclass(frozen=True)
class AgentParams:
    """Everything one agent needs, resolved from the scenario by the host."""

    auv_id: int
    members: tuple[int, ...]
    method: Method
    limits: VehicleLimits
    body_radius: float
    target_radius: float
    planner: PlannerConfig
    consensus: ConsensusConfig
    hunting: HuntingConfig
    plan_period_s: float = 0.5
    state_period_s: float = 0.5
    hunt_period_s: float = 1.0
    standoff_m: float = 30.0
    standoff_band_m: float = 10.0
    await_plan_s: float = 15.0  # CPPPEA: wait this long for a plan before tracking instead
    seed: int = 0
    publish_plan: bool = False  # send PlanView messages for a viewer
    fix_sigma_m: float = 2.0  # std of the external target fix (the sensor's spec)
    contact_sigma_m: float = 0.5  # std of a sonar contact position
    track_window_s: float = 10.0  # sliding window of the target's CV fit
    hull_memory_s: float = 10.0  # avoid a hull this long after the sonar last saw it
    # avoid a moving obstacle this long after the sonar last saw it, dead-reckoned, its
    # keep-out grown by obstacle_memory_growth_m_s per second since
    obstacle_memory_s: float = 5.0
    obstacle_memory_growth_m_s: float = 0.5
    neighbour_stale_s: float = 3.0  # ignore a neighbour's state older than this
    target_stale_s: float = 30.0  # beyond this the target estimate is too old to chase
    static_map: str = "chart"  # "chart": plan on the chart; "sonar": on the AUV's own returns
    # The acoustic frame protocol (agents.comms.link): the plan is proposed in the compact
    # form its frames carry.
    frame_protocol: bool = False
    # A neighbour gone silent (failed, or out of range over water) stays a hull to avoid,
    # drifting from its last state as the scenario says a failed AUV drifts: on this turn
    # rate, its speed decaying by this fraction per second (failures[].turn_rate and
    # speed_decay_per_s), its keep-out growing by silent_hull_growth_m_s per second of
    # silence (it may have failed later, or been stopped by a collision) up to the cap.
    area_margin_m: float = 5.0  # a goal off the chart is held this far inside its edge
    hull_turn_rate: float = 0.15
    hull_speed_decay_per_s: float = 0.02
    silent_hull_growth_m_s: float = 0.05
    silent_hull_growth_cap_m: float = 6.0
    # A refining replan (deviation, periodic) waits while a majority does not yet hold the
    # current plan, for at most this long: over the acoustic channel a plan takes cycles to
    # cross, and a newer one begun before the last arrived would never arrive (0: no wait).
    plan_hold_s: float = 0.0
    # Until the first plan of a leader arrives, head for the point of a plan of one's own
    # (`AuvAgent._provisional_task`): over an acoustic channel that first plan is cycles away.
    provisional_plan: bool = False
    # Frame protocol: the moving obstacles an AUV's sonar sees (this fast or faster) go in
    # its frame, and one heard in another's frame is avoided for `reported_obstacle_s`.
    share_obstacle_speed: float = 0.5
    reported_obstacle_s: float = 0.0
    # With a method that re-elects: an AUV acts on the replicated plan at most this long
    # after it last stood in a quorum (followed a leader it heard, or led one acknowledged
    # by a majority); then it holds where it is until it does again. An AUV cut off from
    # the majority does not hunt on a plan nobody keeps current (inf: it always does).
    plan_lease_s: float = math.inf


@dataclass(frozen=True)
class Outbound:
    """A message for the host to send on one of the agent's channels."""

    channel: Channel
    msg: Any
    to: int | None = None  # raft only: None = broadcast to all members


class AuvAgent:
    """The composed agent; one instance per AUV, in-process or in its own process."""

    def __init__(
        self,
        params: AgentParams,
        chart: GridMap,
        *,
        hard_state: HardState | None = None,
        lost_state: bool = False,
    ) -> None:
        """A new agent; a restarted process passes the consensus state it had persisted
        (`hard_state`), or `lost_state` if it should have had one but it is gone."""
        self.p = params
        self.id = params.auv_id
        planner_cfg = (
            params.planner
            if params.method.planner == "improved"
            else traditional_dwa_config(params.planner)
        )
        # With static_map "sonar" the planner reads the AUV's own grid, not the chart.
        self.sensed_map: SensedMap | None = None
        if params.static_map == "sonar":
            cap = clearance_needed(planner_cfg, params.limits, chart.resolution)
            self.sensed_map = SensedMap.unknown(chart, cap)
        self._returns: list[tuple[float, float]] = []  # sonar returns not yet in the grid
        self.planner = Planner(
            planner_cfg,
            params.limits,
            chart if self.sensed_map is None else self.sensed_map,
            seed=params.seed,
        )
        self.strategy = build_strategy(
            params.method.strategy,
            auv_id=params.auv_id,
            hunting=params.hunting,
            standoff_m=params.standoff_m,
            standoff_band_m=params.standoff_band_m,
            await_plan_s=params.await_plan_s,
        )
        # Keep-out radius of a failed AUV's hull: kept as far from as a live neighbour,
        # R_d plus neighbour_margin_m, once the planner adds its body radius and the
        # dynamic margin (a hull's track is dead-reckoned from a sonar fix or its last
        # state, as uncertain as a neighbour's).
        pc = params.planner
        self._hull_radius = max(
            0.0, pc.r_d_m + pc.neighbour_margin_m - pc.body_radius_m - pc.dynamic_margin_m
        )
        self.raft = RaftNode(
            params.auv_id,
            params.members,
            params.consensus,
            seed=params.seed,
            hard_state=hard_state,
            lost_state=lost_state,
        )
        self.hunt = HuntPlanner(
            params.hunting,
            params.limits,
            params.members,
            area=(0.0, 0.0, chart.width, chart.height),
            clearance=chart.clearance_at,
        )
        self.obs: Observation | None = None
        self._members = frozenset(params.members)  # a set: checked on every state heard
        # id -> (its newest state, when it was heard): a plain pair, stored once per
        # state heard (N - 1 times per state period in a swarm of N).
        self.neighbours: dict[int, tuple[AuvState, float]] = {}
        # id -> its last state and when: kept when the neighbour goes silent or its process
        # is gone, for its hull (`_silent_neighbours`)
        self._last_heard: dict[int, tuple[AuvState, float]] = {}
        self.track = TargetTrack(params.track_window_s)
        self._contact: tuple[float, float, float, float, float] | None = None
        self._hulls: dict[int, tuple[float, Contact]] = {}  # failed AUV id -> (t seen, contact)
        self._movers_seen: dict[int, tuple[float, Contact]] = {}  # obstacle id -> (t seen, contact)
        # live AUV id -> (t seen, contact): the sonar's view of a neighbour, fresher than
        # its last frame over an acoustic channel (sensing.sonar_sees_auvs)
        self._sonar_auvs: dict[int, tuple[float, Contact]] = {}
        # sender -> the moving obstacles its last frame reported (frame protocol)
        self._heard_obstacles: dict[int, list[SharedObstacle]] = {}
        self._last_plan_t = -math.inf
        self._last_state_t = -math.inf
        self._last_hunt_t = -math.inf
        self._provisional: TaskState | None = None
        self._provisional_t = -math.inf
        self._seen_leader = False
        self._quorum_t = -math.inf  # when this node last stood in a quorum (plan_lease_s)
        self.goal: tuple[float, float] | None = None
        self.mode = "idle"
        self.counters: dict[str, int] = {"plans": 0, "tasks_proposed": 0}

    # --- inputs ---------------------------------------------------------------
    def on_observation(self, obs: Observation, now: float) -> list[Outbound]:
        """The world's tick for this AUV: update perception, maybe plan."""
        self.obs = obs
        self._perceive(obs)
        out: list[Outbound] = []
        if now - self._last_plan_t >= self.p.plan_period_s - 1e-9:
            self._last_plan_t = now
            out.extend(self._plan(obs, now))
        return out

    def on_message(self, sender: int, msg: Any, now: float) -> list[Outbound]:
        """A message from another AUV (state or consensus)."""
        if sender == self.id:
            return []
        if isinstance(msg, TargetFix):  # the surface node's fix, heard over the water
            self._measure(msg.t, msg.x, msg.y, self.p.fix_sigma_m)
            return []
        if isinstance(msg, SharedObstacle):  # a mover another AUV's sonar sees
            if sender in self._members:
                self._heard_obstacles.setdefault(sender, []).append(msg)
            return []
        if isinstance(msg, AuvState):
            if sender in self._members:
                self.neighbours[sender] = self._last_heard[sender] = (msg, now)
                self._heard_obstacles[sender] = []  # its frame's obstacles follow its state
                if msg.target is not None:  # a neighbour's own sonar contact of the target
                    t, x, y, _, _ = msg.target
                    self._measure(t, x, y, self.p.contact_sigma_m)
            return []
        if self.raft_active:
            out = self.raft.receive(msg, now)
        else:
            out = self.raft.receive(msg, now) if isinstance(msg, Heartbeat) else []
        self._note_leader()
        return [Outbound("raft", e.msg, e.to) for e in out]

    def on_timer(self, now: float) -> list[Outbound]:
        """Called often (every world tick in-process): consensus, state, leader duties."""
        out: list[Outbound] = []
        if self.raft_active:
            out.extend(Outbound("raft", e.msg, e.to) for e in self.raft.tick(now))
        self._note_leader()
        if self.obs is not None and now - self._last_state_t >= self.p.state_period_s - 1e-9:
            self._last_state_t = now
            out.append(Outbound("state", self._state_msg(now)))
        if (
            self.raft.role == "leader"
            and self.strategy.plans_ring
            and now - self._last_hunt_t >= self.p.hunt_period_s - 1e-9
        ):
            self._last_hunt_t = now
            out.extend(self._lead(now))
        return out

    @property
    def next_timer_at(self) -> float:
        """When `on_timer` next has something to do, for a host that calls it only then.

        The nearest of the consensus node's deadline (while it runs elections),
        the next state message (once the AUV has been observed) and the
        leader's next hunting round; inf for none.
        """
        due = self.raft.next_deadline if self.raft_active else math.inf
        if self.obs is not None:
            due = min(due, self._last_state_t + self.p.state_period_s)
        if self.raft.role == "leader" and self.strategy.plans_ring:
            due = min(due, self._last_hunt_t + self.p.hunt_period_s)
        return due

    def on_peer_joined(self, peer: int, now: float) -> None:
        """The transport saw a peer's liveliness token appear (its process started)."""
        self.raft.peer_joined(peer, now)

    def on_peer_lost(self, peer: int, now: float) -> list[Outbound]:
        """The transport saw a peer's liveliness token vanish: its hull stays
        (`_silent_neighbours`), its state no longer counts."""
        self.neighbours.pop(peer, None)
        if not self.raft_active:
            return []
        return [Outbound("raft", e.msg, e.to) for e in self.raft.peer_lost(peer, now)]

    @property
    def target(self) -> TargetEstimate | None:
        """The current target estimate (fitted lazily: only when something asks for it)."""
        return self.track.estimate()

    # --- consensus --------------------------------------------------------------
    @property
    def raft_active(self) -> bool:
        """Whether this node still runs elections.

        Without the consistency algorithm (method no-consensus) the first
        leader is elected normally, but once a leader has been seen followers
        never start another election: after the leader fails they keep the
        assignment they last received, the paper's Table 6 failure mode.
        """
        return self.p.method.reelect or not self._seen_leader or self.raft.role == "leader"

    def _note_leader(self) -> None:
        if self.raft.leader_id is not None:
            self._seen_leader = True

    def _hunt_states(self, now: float) -> dict[int, tuple[float, float, float, float, float]]:
        """This AUV's and its fresh neighbours' states, dead-reckoned to `now`, to plan with."""
        states = {self.id: self._own_state_tuple()}
        for nid, (s, heard) in self.neighbours.items():
            if now - heard <= self.p.neighbour_stale_s:
                dt = max(0.0, now - s.t)
                states[nid] = (
                    s.x + s.v * math.cos(s.phi) * dt,
                    s.y + s.v * math.sin(s.phi) * dt,
                    s.phi,
                    s.v,
                    0.0,
                )
        return states

    def _lead(self, now: float) -> list[Outbound]:
        states = self._hunt_states(now)
        live = tuple(sorted(states))
        task = self.hunt.plan(now, states, live, self.raft.task, self._plan_in_flight(now))
        if task is None:
            return []
        if self.p.frame_protocol:  # what the followers will hold, bit for bit
            task = canonical_plan(task)
        self.counters["tasks_proposed"] += 1
        return [Outbound("raft", e.msg, e.to) for e in self.raft.propose(task, now)]

    def _provisional_task(self, now: float) -> TaskState | None:
        """Before any leader's plan has reached it, the plan this AUV would make itself.

        Over an acoustic channel the leader's first plan takes cycles to cross; an AUV
        that tracked the target meanwhile would end up behind it, far from any point
        of the intercept. Its own plan puts it on its way to the same base point (its
        slot may differ; the leader's plan replaces it as soon as it arrives). Made
        every `hunt_period_s`, never proposed.
        """
        if self.obs is None or now - self._provisional_t < self.p.hunt_period_s - 1e-9:
            return self._provisional
        states = self._hunt_states(now)
        plan = self.hunt.plan(now, states, tuple(sorted(states)), None)
        if plan is not None:  # else: too short a track yet, ask again next time
            self._provisional, self._provisional_t = plan, now
        return self._provisional

    def _plan_in_flight(self, now: float) -> bool:
        """Whether the current plan is still on its way: a majority has not acknowledged it,
        and it is younger than `plan_hold_s`."""
        task = self.raft.task
        if self.p.plan_hold_s <= 0 or task is None:
            return False
        held = self.raft.acked_version >= self.raft.task_version
        return not held and now - task.t < self.p.plan_hold_s

    # --- perception ---------------------------------------------------------------
    def _perceive(self, obs: Observation) -> None:
        for c in obs.contacts:
            if c.kind == "target":
                self._contact = (obs.t, c.x, c.y, c.vx, c.vy)
                self._measure(obs.t, c.x, c.y, self.p.contact_sigma_m)
            elif c.kind == "obstacle":
                self._movers_seen[c.id] = (obs.t, c)
            elif c.kind == "hull":
                self._hulls[c.id] = (obs.t, c)
                self._sonar_auvs.pop(c.id, None)
            elif c.kind == "auv":
                self._sonar_auvs[c.id] = (obs.t, c)
        if obs.target_fix is not None:
            self._measure(*obs.target_fix, self.p.fix_sigma_m)
        if self.sensed_map is not None and obs.static_hits:
            self._returns.extend(obs.static_hits)

    def _update_map(self) -> None:
        """Put the sonar returns heard since the last plan into the AUV's own grid."""
        if self.sensed_map is not None and self._returns:
            xy = np.asarray(self._returns, dtype=float)
            self._returns.clear()
            self.sensed_map.mark(xy[:, 0], xy[:, 1])

    def _measure(self, t: float, x: float, y: float, sigma: float) -> None:
        self.track.add(t, x, y, sigma)
        self.hunt.observe_target(t, x, y)

    # --- planning -------------------------------------------------------------
    def _plan(self, obs: Observation, now: float) -> list[Outbound]:
        self._update_map()
        g = self._choose_goal(obs, now)
        self.goal = None if g is None else g.xy
        obstacles = [
            ObstacleTrack(c.x, c.y, c.vx, c.vy, c.radius)
            for c in obs.contacts
            if c.kind == "obstacle"
        ]
        obstacles += self._remembered_obstacles(obs.t)
        obstacles += self._remembered_hulls(obs.t)
        obstacles += self._silent_neighbours(now)
        if self.p.frame_protocol:
            obstacles += self._reported_obstacles(now, obstacles)
        target = self._target_obstacle(now)
        if target is not None:
            obstacles.append(target)
        if g is None:  # hold still where it is (and give way there, as at any final point)
            g = Goal((obs.x, obs.y), final=True)
        plan = self.planner.plan(
            now,
            obs.x,
            obs.y,
            obs.phi,
            obs.v,
            obs.w,
            g.xy,
            obstacles,
            self._neighbour_tracks(obs.x, obs.y, now),
            final_goal=g.final,
            goal_velocity=g.velocity,
        )
        self.mode = "idle" if self.goal is None and plan.info.mode == "arrived" else plan.info.mode
        self.counters["plans"] += 1
        out = [Outbound("cmd", Command(obs.tick, float(plan.v_cmd), float(plan.w_cmd)))]
        if self.p.publish_plan:
            chosen = plan.info.chosen_xy
            step = max(1, len(chosen) // 10)
            out.append(
                Outbound(
                    "plan",
                    PlanView(
                        now,
                        tuple((float(px), float(py)) for px, py in chosen[::step]),
                        tuple((float(gx), float(gy)) for gx, gy in plan.info.guidance),
                        plan.info.mode,
                        bool(plan.info.trap),
                        g.xy,
                    ),
                )
            )
        return out

    def _target_obstacle(self, now: float) -> ObstacleTrack | None:
        """The target as a mover to keep clear of, or None when no estimate is fresh.

        From the sonar's contact when this cycle saw it: it is the target's velocity
        now, where the track's fit over track_window_s lags a turn by seconds (the
        fuzzer's fuzz-1-0463: a target that turned back at an AUV was 5 m off its
        fit). Otherwise from the fit. The keep-out adds target_margin_m and grows
        with the fix's age. It is what the AUV hunts: no DAGRRT detours round it.
        """
        grow = self.planner.stale_margin
        radius = self.p.target_radius + self.planner.config.target_margin_m
        c = self._contact
        if c is not None and now - c[0] <= self.p.plan_period_s + 1e-9:
            t, cx, cy, vx, vy = c
            age = now - t
            x, y = cx + vx * age, cy + vy * age
            return ObstacleTrack(x, y, vx, vy, radius + grow(age), guide_round=False)
        est = self.target
        if est is None or now - est.t > self.p.target_stale_s:
            return None
        tx, ty = est.at(now)
        return ObstacleTrack(tx, ty, est.vx, est.vy, radius + grow(now - est.t), guide_round=False)

    def _neighbour_tracks(self, x: float, y: float, now: float) -> list[NeighbourTrack]:
        """Fresh neighbours near enough to (x, y) for the planner, dead-reckoned to `now`.

        Each neighbour comes from its newest source: its last report, or the sonar's
        contact of it when that is newer (over water a report is seconds old, the sonar
        sees it now). The planner ignores AUVs beyond its `neighbour_range_m` of (x, y);
        a neighbour whose last fix is farther than that plus its dead-reckoned run (and a
        metre to spare for rounding) cannot come inside it, so it is not built at all.
        The planner sees the same AUVs as with every neighbour passed, in id order.
        """
        reach = self.planner.neighbour_range_m + 1.0
        stale = self.p.neighbour_stale_s
        fixes: dict[int, tuple[float, float, float, float, float]] = {}  # id -> t, x, y, phi, v
        for nid, (s, heard) in self.neighbours.items():
            if now - heard <= stale:
                fixes[nid] = (s.t, s.x, s.y, s.phi, s.v)
        for nid, (seen, c) in list(self._sonar_auvs.items()):
            if now - seen > stale:
                del self._sonar_auvs[nid]
            elif nid in self._members and seen > fixes.get(nid, (-math.inf,))[0]:
                fixes[nid] = (seen, c.x, c.y, math.atan2(c.vy, c.vx), math.hypot(c.vx, c.vy))
        out = []
        for nid in sorted(fixes):
            t, fx, fy, phi, v = fixes[nid]
            dt = max(0.0, now - t)
            bound = reach + abs(v) * dt
            if abs(fx - x) > bound or abs(fy - y) > bound:
                continue
            out.append(
                NeighbourTrack(
                    nid,
                    fx + v * math.cos(phi) * dt,
                    fy + v * math.sin(phi) * dt,
                    phi,
                    v,
                    dt,
                )
            )
        return out

    def shared_obstacles(self, now: float) -> list[SharedObstacle]:
        """The moving obstacles this AUV's sonar sees now, fastest first: what its frame
        tells the others, whose sonars may not see them coming (frame protocol)."""
        o = self.obs
        if o is None or now - o.t > self.p.plan_period_s + 1e-9:
            return []
        floor = self.p.share_obstacle_speed
        moving = [c for c in o.contacts if c.kind == "obstacle" and math.hypot(c.vx, c.vy) >= floor]
        moving.sort(key=lambda c: -math.hypot(c.vx, c.vy))
        return [SharedObstacle(o.t, c.x, c.y, c.vx, c.vy, c.radius) for c in moving]

    def _reported_obstacles(self, now: float, seen: list[ObstacleTrack]) -> list[ObstacleTrack]:
        """Moving obstacles the others' frames reported, dead-reckoned to `now`, that this
        AUV's own sonar does not see (its own contact is fresher); the keep-out grows with
        the report's age like a neighbour's."""
        out: list[ObstacleTrack] = []
        horizon = self.p.reported_obstacle_s
        for sender, reports in self._heard_obstacles.items():
            if sender == self.id:
                continue
            for r in reports:
                age = now - r.t
                if not 0.0 <= age <= horizon:
                    continue
                x, y = r.x + r.vx * age, r.y + r.vy * age
                radius = r.radius + self.planner.stale_margin(age)
                near = any(
                    math.hypot(o.x - x, o.y - y) <= o.radius + radius for o in chain(seen, out)
                )
                if not near:
                    out.append(ObstacleTrack(x, y, r.vx, r.vy, radius))
        return out

    def _remembered_obstacles(self, t: float) -> list[ObstacleTrack]:
        """Moving obstacles the sonar saw within obstacle_memory_s but not now, dead-reckoned
        to `t`, their keep-out grown with the time since (their velocity wanders).

        The sonar's window is 120 degrees: an AUV turning on the spot near its point, or
        circling it, loses sight of an obstacle beside it and turned back onto it with
        no memory of it (fuzz-1-0126: seen at 12.6 m, out of the window for 5 s, seen
        again 3.2 m off, too late to keep clear).
        """
        growth = self.p.obstacle_memory_growth_m_s
        return [
            ObstacleTrack(x, y, c.vx, c.vy, c.radius + growth * age)
            for c, age, x, y in _recall(self._movers_seen, t, self.p.obstacle_memory_s)
            if age > 0.0  # else it is in this observation's contacts
        ]

    def _remembered_hulls(self, t: float) -> list[ObstacleTrack]:
        """Failed AUVs' hulls seen within hull_memory_s, dead-reckoned to `t`.

        A hull is still an AUV to miss by R_d. It drifts slowly, so no DAGRRT detour
        round it; and it may drift out of the sonar's window while it comes closer (an
        AUV holding its slot does not turn to look), so it is remembered for a while.
        """
        return [
            ObstacleTrack(x, y, c.vx, c.vy, max(c.radius, self._hull_radius), guide_round=False)
            for c, _, x, y in _recall(self._hulls, t, self.p.hull_memory_s)
        ]

    def _silent_neighbours(self, now: float) -> list[ObstacleTrack]:
        """Neighbours whose states stopped: each is still a hull, drifting from its last state.

        An AUV that falls silent has failed (or, over water, drifted out of range); its
        hull is in the water all the same, and a silent hull is one the others may not
        see coming (the sonar's window is 120 degrees). It counts as alive for
        neighbour_stale_s (dead-reckoned straight by `_neighbour_tracks`); after that it
        is a hull that failed at its last state and drifts as the scenario says a failed
        AUV drifts (`hull_drift`), kept clear by R_d plus a margin that grows with the
        silence, until it is heard again or the sonar sees it (`_remembered_hulls`). This
        goes beyond the paper, whose AUVs learn of a failure only by losing the leader.
        """
        p, out = self.p, []
        for nid, (s, heard) in sorted(self._last_heard.items(), key=itemgetter(0)):
            silent = now - heard
            if (silent <= p.neighbour_stale_s and nid in self.neighbours) or nid in self._hulls:
                continue
            x, y, vx, vy = hull_drift(
                s.x, s.y, s.phi, s.v, now - s.t, p.hull_turn_rate, p.hull_speed_decay_per_s
            )
            grow = min(p.silent_hull_growth_cap_m, p.silent_hull_growth_m_s * silent)
            out.append(ObstacleTrack(x, y, vx, vy, self._hull_radius + grow, guide_round=False))
        return out

    def _choose_goal(self, obs: Observation, now: float) -> Goal | None:
        """Where this AUV wants to be, by its method's strategy (None: hold still)."""
        est = self.target
        fresh = est if est and now - est.t <= self.p.target_stale_s else None
        task = self.raft.task
        if self.raft.has_quorum:
            self._quorum_t = now
        elif task is not None and self._plan_lapsed(now):
            return None
        if task is None and self.p.provisional_plan and self.strategy.plans_ring:
            task = self._provisional_task(now)
        goal = self.strategy.goal(Situation(now, obs.x, obs.y, fresh, task))
        return None if goal is None else self._inside_area(goal)

    def _plan_lapsed(self, now: float) -> bool:
        """Whether the replicated plan is past its lease (`plan_lease_s`). Without
        re-election (method no-consensus) followers keep the assignment they had, the
        paper's Table 6 failure mode."""
        return self.p.method.reelect and now - self._quorum_t > self.p.plan_lease_s

    def _inside_area(self, goal: Goal) -> Goal:
        """The goal, moved inside the mission area by area_margin_m where it lies outside.

        A ring round a target near the edge puts slots off the chart; an AUV sent
        there runs along the edge, squeezed between it and anyone in its way (the
        fuzzer found two such AUVs colliding). It holds the nearest point inside instead.
        """
        m = self.p.area_margin_m
        x0, y0, x1, y1 = self.hunt.area or (-math.inf, -math.inf, math.inf, math.inf)
        gx = min(max(goal.xy[0], x0 + m), x1 - m)
        gy = min(max(goal.xy[1], y0 + m), y1 - m)
        if (gx, gy) == goal.xy:
            return goal
        return goal._replace(xy=(gx, gy))

    # --- outputs -------------------------------------------------------------------
    def _own_state_tuple(self) -> tuple[float, float, float, float, float]:
        o = self.obs
        assert o is not None
        return (o.x, o.y, o.phi, o.v, o.w)

    def state_msg(self, now: float) -> AuvState:
        """What this AUV tells the others now: pose, role, its own contact of the target."""
        return self._state_msg(now)

    def _state_msg(self, now: float) -> AuvState:
        o = self.obs
        assert o is not None
        tgt = self._contact if self._contact and now - self._contact[0] <= 2.0 else None
        return AuvState(
            t=now,
            x=o.x,
            y=o.y,
            phi=o.phi,
            v=o.v,
            role=self.raft.role,
            term=self.raft.term,
            leader=self.raft.leader_id if self.raft.leader_id is not None else -1,
            target=tgt,
            goal=self.goal,
        )


def _recall(
    seen: dict[int, tuple[float, Contact]], t: float, memory_s: float
) -> list[tuple[Contact, float, float, float]]:
    """What the sonar saw within memory_s of `t`, each as (contact, age, x, y) with its
    position dead-reckoned to `t`; older sightings are forgotten (removed from `seen`)."""
    out = []
    for key, (when, c) in list(seen.items()):
        age = t - when
        if age > memory_s:
            del seen[key]
            continue
        out.append((c, age, c.x + c.vx * age, c.y + c.vy * age))
    return out


def hull_drift(
    x: float, y: float, phi: float, v: float, age: float, turn_rate: float, decay: float
) -> tuple[float, float, float, float]:
    """Where a hull that failed `age` seconds after the state (x, y, phi, v) is, and its
    velocity: it turns at `turn_rate` while its speed decays at `decay` per second.

    The world steps v' = v (1 - k dt); in continuous time v(t) = v e^(-k t) and the
    heading phi + w t, so the position is x + v integral_0^t e^((-k + i w) s) ds in
    complex form: v e^(i phi) (1 - e^((-k + i w) t)) / (k - i w), a straight line when
    k = w = 0.
    """
    age = max(0.0, age)
    a = complex(-decay, turn_rate)
    head = v * cmath.exp(1j * phi)
    turned = cmath.exp(a * age)
    run = head * age if abs(a) < 1e-12 else head * (turned - 1.0) / a
    vel = head * turned
    return x + run.real, y + run.imag, vel.real, vel.imag


__all__ = ["AgentParams", "AuvAgent", "Outbound", "TargetEstimate", "TaskState"]
