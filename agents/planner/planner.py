"""The improved DWA planner of paper sections 3 and 4, as a sans-IO state machine.

`Planner.plan` is handed `now`, the AUV's own state, the global goal the
strategy wants this cycle and what the AUV perceives (dynamic obstacles,
other AUVs); it returns a (v, w) set-point and what it considered. Between
calls it keeps its own state: guidance points from SAGRRT/DAGRRT, the stall
detector and counters. It never reads a clock; the RRT searches are bounded
by iteration counts and seeded from the planner's seed.

One cycle:
0. near a final goal whose point a mover's track crosses, hold beside it instead
   (`agents.planner.give_way`);
1. final goal reached -> stop;
2. stall detector and obstacle sampling window (trap flag F_a);
3. static guidance: keep/advance/drop SAGRRT guidance points, or search for
   new ones on F_a = 1 (or a stall) while the goal is out of sight
   (`sagrrt_trigger` 'trap': on F_a = 1 alone, the paper's trigger);
4. dynamic guidance: on reaching a moving obstacle's danger boundary, DAGRRT
   guidance points lead round it;
5. avoid-right direction from the other AUVs inside R_a;
6. the vectorised DWA towards the local goal. If nothing is admissible only
   because of movers, "evade": the statically safe sample keeping the most
   distance from them; if nothing is statically safe either, the fallback: full
   deceleration and a turn to the freer side. Both count as fallbacks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from agents.planner import dagrrt as dag
from agents.planner import sagrrt as sag
from agents.planner.avoid_rule import avoidance_direction
from agents.planner.config import PlannerConfig
from agents.planner.dwa import DwaCore, Evaluation, MovingSet
from agents.planner.field import ClearanceLookup
from agents.planner.give_way import step_aside, threat
from agents.planner.sampling_window import SamplingWindow
from agents.planner.stall import StallDetector
from agents.planner.types import NeighbourTrack, ObstacleTrack, Plan, PlanInfo
from agents.planner.window import velocity_window, window_axes
from world.gridmap import GridMap
from world.kinematics import VehicleLimits

Array = NDArray[np.float64]
Point = tuple[float, float]

COUNTERS = (
    "cycles",
    "fallbacks",
    "evasions",
    "stalls",
    "trap_flags",
    "sagrrt_runs",
    "sagrrt_failures",
    "dagrrt_runs",
    "dagrrt_failures",
    "guidance_reached",
    "arrivals",
    "give_ways",
)


class Planner:
    """One AUV's local planner; keep one instance per AUV for the whole run."""

    def __init__(
        self, config: PlannerConfig, limits: VehicleLimits, chart: GridMap, seed: int
    ) -> None:
        self.config = config
        self.limits = limits
        self.chart = chart
        self.seed = int(seed)
        self._lookup = ClearanceLookup(chart)
        self._core = DwaCore(config, limits, self._lookup, chart.resolution)
        self._window = SamplingWindow(
            self._lookup, chart.resolution, config.theta_r, config.rho_m, config.n_rays
        )
        self._t_omega = dag.steering_time(limits, config.maneuver_angles)
        self._stall = StallDetector(
            config.stall_window_s, config.stall_progress_m, config.stall_goal_jump_m
        )
        self._counters: dict[str, int] = dict.fromkeys(COUNTERS, 0)
        # "Can go straight there" keeps the RRT's margin; "still in sight at all" (a
        # guidance point the AUV already steers to) only the DWA's own minimum.
        self._sight_margin = config.rrt_margin_m
        self._tight_margin = config.body_radius_m + config.static_margin_m
        # static guidance (SAGRRT) and the goal it was planned for
        self._static_guide: list[Point] = []
        self._static_goal: Point | None = None
        # dynamic guidance (DAGRRT)
        self._dyn_guide: list[Point] = []
        self._last_dagrrt: float = -math.inf
        self._last_sagrrt_fail: float = -math.inf
        self._edges: Array = np.zeros((0, 4))
        self._searches = 0  # RRT stream index, for seeding
        self._was_stalled = False
        self._arrived = False
        self._giving_way = False
        self._paper_trigger = config.sagrrt_trigger == "trap"

    @property
    def counters(self) -> dict[str, int]:
        """Event counts since construction (copy)."""
        return dict(self._counters)

    @property
    def neighbour_range_m(self) -> float:
        """R_s: the planner ignores other AUVs farther than this from its own position."""
        return self.config.r_s_m

    @property
    def steps(self) -> int:
        """Rollout steps per sample (horizon / dt)."""
        return self._core.steps

    # --- helpers ---------------------------------------------------------------------------
    def _rng(self) -> np.random.Generator:
        self._searches += 1
        return np.random.default_rng([self.seed, self.config.rrt_seed_offset, self._searches])

    def _visible(self, x: float, y: float, p: Point, margin: float) -> bool:
        return bool(self.chart.segments_free(x, y, p[0], p[1], margin))

    def _obstacle_set(self, obstacles: Sequence[ObstacleTrack]) -> MovingSet:
        if not obstacles:
            return MovingSet.empty()
        state = np.array([(o.x, o.y, o.vx, o.vy, o.radius) for o in obstacles], dtype=float).T
        state[4] += self.config.body_radius_m  # keep-out: obstacle radius + body radius
        return MovingSet(state)

    def _neighbour_set(self, x: float, y: float, neighbours: Sequence[NeighbourTrack]) -> MovingSet:
        r_s2 = self.config.r_s_m**2
        rows = [
            (
                n.x,
                n.y,
                n.speed * math.cos(n.heading),
                n.speed * math.sin(n.heading),
                self._keep_out(n.age_s),
            )
            for n in neighbours
            if (n.x - x) ** 2 + (n.y - y) ** 2 <= r_s2
        ]
        if not rows:
            return MovingSet.empty()
        return MovingSet(np.array(rows, dtype=float).T)

    def _give_way(self, goal: Point, here: Point, obstacles: MovingSet) -> Point | None:
        """Where to hold instead of `goal` while a mover's track crosses it (give_way).

        The AUV's own position is watched first: an AUV that has arrived holds
        where it stopped, up to goal_tolerance_m off its point, and a mover whose
        track misses the point can still run into it there (the fuzzer's fuzz-1-0168:
        the target passed 2.4 m from the point and 1.3 m from the AUV on it).
        """
        cfg = self.config
        if not obstacles.size:
            return None
        movers = MovingSet(obstacles.state.copy())
        movers.state[4] += cfg.dynamic_margin_m
        for point in (here, goal):
            found = threat(point[0], point[1], movers, cfg.give_way_watch_s)
            if found is not None:
                break
        was, self._giving_way = self._giving_way, found is not None
        if found is None:
            return None
        self._counters["give_ways"] += not was  # each time it starts giving way
        return step_aside(point[0], point[1], movers, found[0], cfg.give_way_margin_m)

    def _keep_out(self, age_s: float) -> float:
        """R_d around a neighbour reported `age_s` ago (see `stale_margin`)."""
        return self.config.r_d_m + self.stale_margin(age_s)

    def stale_margin(self, age_s: float) -> float:
        """What a keep-out grows by round a body last fixed `age_s` ago: dead reckoning
        misses more the older the fix, so the margin grows with the age (0 on a LAN)."""
        c = self.config
        grown = c.neighbour_drift_m_s * max(0.0, age_s - c.neighbour_drift_grace_s)
        return min(c.neighbour_drift_cap_m, grown)

    def _desired_speed(
        self, dist: float, final_goal: bool, goal_speed: float | None = None
    ) -> float:
        """Cruise at v_max; towards a final goal, no faster than a stop at it allows.

        A moving goal (a slot of a ring that moves with the target) is caught up
        with like a final goal, but relative to its own speed: at the goal the
        AUV matches the goal's speed instead of stopping.
        """
        brake = math.sqrt(2.0 * self.limits.a_max * max(dist, 0.0))
        if goal_speed is not None:
            return min(self.limits.v_max, goal_speed + brake)
        if not final_goal:
            return self.limits.v_max
        return min(self.limits.v_max, brake)

    def _fallback(self, x: float, y: float, phi: float) -> tuple[float, float]:
        """Full deceleration and a turn towards the side with more free water."""
        side = self.chart.raycast(
            x, y, np.array([phi + math.pi / 2, phi - math.pi / 2]), self.config.rho_m
        )
        return 0.0, (self.limits.w_max if side[0] >= side[1] else -self.limits.w_max)

    # --- guidance management --------------------------------------------------------------
    def _advance(self, guide: list[Point], x: float, y: float, by_sight: bool) -> None:
        """Drop reached guidance points; with by_sight, jump to the furthest one in sight.

        DAGRRT points are not skipped by sight: static sight says nothing about
        where the obstacle will be.
        """
        reach2 = self.config.guide_reach_m**2
        while guide and (guide[0][0] - x) ** 2 + (guide[0][1] - y) ** 2 <= reach2:
            guide.pop(0)
            self._counters["guidance_reached"] += 1
        if by_sight and len(guide) > 1:
            pts = np.asarray(guide[1:], dtype=float)
            seen = self.chart.segments_free(x, y, pts[:, 0], pts[:, 1], self._sight_margin)
            if seen.any():
                last = int(np.nonzero(seen)[0][-1]) + 1
                self._counters["guidance_reached"] += last
                del guide[:last]

    def _update_static_guidance(
        self, now: float, x: float, y: float, goal: Point, goal_visible: bool, want_search: bool
    ) -> None:
        """Keep, advance or drop SAGRRT guidance, and search when `want_search`.

        `goal_visible` gates both: guidance is dropped and no search made while the
        goal is in sight (sagrrt_trigger 'trap_or_stall_goal_hidden'; the paper's
        'trap' passes False, so only F_a = 1 decides).
        """
        cfg = self.config
        if self._static_guide:
            moved = (
                self._static_goal is not None
                and math.dist(goal, self._static_goal) > cfg.guidance_goal_shift_m
            )
            if goal_visible or moved:
                self._static_guide.clear()
            else:
                self._advance(self._static_guide, x, y, by_sight=True)
                if self._static_guide and not self._visible(
                    x, y, self._static_guide[0], self._tight_margin
                ):
                    # Lost sight of it (squeezed past a corner, say): plan again now; the
                    # goal is still out of sight, and waiting for a stall costs a circle.
                    # (The paper's trigger searches again only on F_a = 1.)
                    self._static_guide.clear()
                    want_search = want_search or not self._paper_trigger
        if self._static_guide or goal_visible or not (cfg.sagrrt and want_search):
            return
        if now - self._last_sagrrt_fail < cfg.sagrrt_retry_s:
            return
        self._counters["sagrrt_runs"] += 1
        result = sag.sagrrt(self.chart, (x, y), goal, cfg, self._rng())
        self._edges = result.edges
        if result.found:
            self._static_guide = list(result.guidance)
            self._static_goal = goal
            self._stall.reset()
        else:
            self._counters["sagrrt_failures"] += 1
            self._last_sagrrt_fail = now

    def _update_dynamic_guidance(
        self, now: float, x: float, y: float, goal: Point, obstacles: Sequence[ObstacleTrack]
    ) -> float | None:
        """Keep or (re)plan DAGRRT guidance; returns d_s of the most urgent mover."""
        cfg = self.config
        zones = [
            dag.danger_zone(o, self.limits, cfg, self._t_omega)
            for o in obstacles
            if o.guide_round and math.hypot(o.vx, o.vy) >= cfg.dagrrt_min_speed
        ]
        if not zones:
            self._dyn_guide.clear()
            return None
        gaps = [z.boundary_gap(x, y) for z in zones]
        k = int(np.argmin(gaps))
        zone = zones[k]
        if self._dyn_guide:
            if not any(z.in_risk(x, y) for z in zones):
                self._dyn_guide.clear()
            else:
                self._advance(self._dyn_guide, x, y, by_sight=False)
        if (
            not self._dyn_guide
            and gaps[k] <= cfg.dagrrt_trigger_band_m
            and now - self._last_dagrrt >= cfg.dagrrt_replan_s
        ):
            self._last_dagrrt = now
            self._counters["dagrrt_runs"] += 1
            result = dag.dagrrt(self.chart, (x, y), goal, zones, self.limits, cfg, self._rng())
            self._edges = result.edges
            if result.found:
                self._dyn_guide = list(result.guidance)
            else:
                self._counters["dagrrt_failures"] += 1
        return zone.d_s

    # --- the cycle -----------------------------------------------------------------------
    def plan(
        self,
        now: float,
        x: float,
        y: float,
        phi: float,
        v: float,
        w: float,
        goal: tuple[float, float],
        obstacles: Sequence[ObstacleTrack] = (),
        neighbours: Sequence[NeighbourTrack] = (),
        final_goal: bool = False,
        goal_velocity: tuple[float, float] | None = None,
    ) -> Plan:
        """One control cycle: the (v, w) set-point to hold until the next call, and why.

        `goal` is the global goal this cycle (potential point or target); with
        `final_goal` the AUV slows to stop within goal_tolerance_m of it. A
        `goal_velocity` marks a moving goal: the AUV closes on it and then
        matches its speed (never "arrives").
        """
        cfg = self.config
        self._counters["cycles"] += 1
        goal = (float(goal[0]), float(goal[1]))
        dist = math.hypot(goal[0] - x, goal[1] - y)
        goal_speed = None if goal_velocity is None else math.hypot(*goal_velocity)
        if goal_speed is not None:
            final_goal = False
        obstacle_set = self._obstacle_set(obstacles)
        aside = None
        if final_goal and cfg.give_way and dist <= cfg.give_way_range_m:
            aside = self._give_way(goal, (x, y), obstacle_set)
            if aside is not None:
                goal = aside
                dist = math.hypot(goal[0] - x, goal[1] - y)
        if final_goal and dist <= cfg.goal_tolerance_m:
            if not self._arrived:
                self._counters["arrivals"] += 1
            self._arrived = True
            self._static_guide.clear()
            self._dyn_guide.clear()
            return Plan(0.0, 0.0, PlanInfo(mode="arrived", local_goal=goal, counters=self.counters))

        self._arrived = False
        stalled = self._stall.update(now, dist, goal)
        if stalled and not self._was_stalled:
            self._counters["stalls"] += 1
        self._was_stalled = stalled

        trap = False
        rays = np.zeros((0, 2))
        if cfg.sampling_window:
            trap, angles, ranges = self._window(x, y, phi)
            rays = np.empty((len(angles), 2))
            np.multiply(ranges, np.cos(angles), out=rays[:, 0])
            np.multiply(ranges, np.sin(angles), out=rays[:, 1])
            rays += (x, y)  # x + r cos(a), as written out (addition commutes exactly)
        if self._paper_trigger:
            # Paper 3.4: F_a = 1 alone asks for guidance; the goal's visibility is no gate.
            want_search, goal_visible = trap, False
            if trap:
                self._counters["trap_flags"] += 1
        else:
            want_search = trap or (stalled and cfg.sagrrt_on_stall)
            goal_visible = True
            if self._static_guide or (cfg.sagrrt and want_search):
                goal_visible = self._visible(x, y, goal, self._sight_margin)
            if trap and not goal_visible:
                self._counters["trap_flags"] += 1
        self._update_static_guidance(now, x, y, goal, goal_visible, want_search)

        d_s = None
        if cfg.dagrrt:
            d_s = self._update_dynamic_guidance(now, x, y, goal, obstacles)

        if self._dyn_guide:
            local, mode = self._dyn_guide[0], "dagrrt"
        elif self._static_guide:
            local, mode = self._static_guide[0], "sagrrt"
        else:
            local, mode = goal, ("stalled" if stalled else "give-way" if aside else "goal")

        nbrs = self._neighbour_set(x, y, neighbours)
        avoid = None
        if cfg.avoid_rule and nbrs.size:
            avoid = avoidance_direction(
                x,
                y,
                phi,
                v,
                nbrs.x,
                nbrs.y,
                nbrs.vx,
                nbrs.vy,
                cfg.r_a_m,
                cfg.delta_theta_av,
                cfg.rule_only_closing,
            )

        span = cfg.horizon_s if cfg.improved_window else cfg.control_period_s
        window = velocity_window(v, w, self.limits, span)
        v_axis, w_axis = window_axes(window, cfg.v_samples, cfg.w_samples)
        v_des = self._desired_speed(
            dist, final_goal, goal_speed
        )  # slowing is for the final goal only
        ev = self._core.evaluate(
            x,
            y,
            phi,
            v,
            w,
            v_axis,
            w_axis,
            local,
            v_des,
            obstacle_set,
            nbrs,
            avoid,
        )
        return self._finish(
            ev,
            x,
            y,
            phi,
            mode,
            window=window,
            trap=trap,
            rays_xy=rays,
            stalled=stalled,
            local_goal=local,
            avoid_direction=avoid,
            d_s=d_s,
        )

    def _finish(
        self, ev: Evaluation, x: float, y: float, phi: float, mode: str, **fields: object
    ) -> Plan:
        """The command from an evaluation, with PlanInfo (`fields` are PlanInfo's as-is)."""
        guidance = tuple(self._dyn_guide) + tuple(self._static_guide)
        edges = self._edges
        if not guidance:  # a tree is shown while its guidance is followed (or once, if failed)
            self._edges = np.zeros((0, 4))
        fields.update(
            candidates_xy=ev.end_xy.T,  # (S, 2), a view: read by viewers, seldom
            admissible_mask=ev.admissible,
            guidance=guidance,
            rrt_edges=edges,
            admissible=int(ev.admissible.sum()),
        )
        b = ev.best
        if b < 0:
            self._counters["fallbacks"] += 1
            if ev.evade < 0:
                v_cmd, w_cmd = self._fallback(x, y, phi)
                return Plan(
                    v_cmd, w_cmd, PlanInfo(mode="fallback", counters=self.counters, **fields)
                )  # type: ignore[arg-type]
            self._counters["evasions"] += 1
            b, mode = ev.evade, "evade"
        chosen_xy, chosen_v, chosen_w = self._core.chosen(ev, b, x, y)
        info = PlanInfo(
            chosen_xy=chosen_xy,
            chosen_v=chosen_v,
            chosen_w=chosen_w,
            mode=mode,
            counters=self.counters,
            **fields,  # type: ignore[arg-type]
        )
        return Plan(float(ev.v_cmd[b]), float(ev.w_cmd[b]), info)
