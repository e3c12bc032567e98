"""The leader's hunt planning and the follower's goal (paper 5.2, replanning our design).

`HuntPlanner` is sans-IO: the leader feeds it fused target observations and
asks it, each tick, whether a new plan is due; a plan is an
`agents.task.TaskState` that consensus replicates. `goal_for` is what each
follower does with the replicated plan: head for its potential point, and
once the hunt closes in, keep its slot round the moving target.

Replanning happens when there is no plan yet ("initial"), when the set of
live AUVs changed ("failure" if one was lost, "membership" if one joined:
m changes, so points and assignment are rebuilt among the live AUVs), when
the target is more than `deviation_m` off its predicted track
("deviation", rate-limited by `min_replan_interval_s`), and every
`period_s` ("periodic"). On deviation and periodic replans the previous
assignment is kept unless the new one is better by the `hysteresis`
margin, so AUVs do not swap points back and forth on noise.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from typing import NamedTuple

import numpy as np

from agents.hunting.assignment import (
    assign,
    assignment_cost,
    bottleneck_assignment,
    clockwise_angle,
)
from agents.hunting.formation import HuntingConfig, potential_points, validate_formation
from agents.hunting.intercept import base_point_index, encounter_points, reach_times
from agents.hunting.prediction import PolynomialPredictor
from agents.hunting.ring import earliest_ring, track_headings
from agents.task import TaskState
from world.kinematics import VehicleLimits

AuvState = tuple[float, float, float, float, float]  # x, y, phi, v, w

_SAME_T = 1e-9


class HuntPlanner:
    """Leader-side planner: target history -> prediction -> base point -> points -> assignment."""

    def __init__(
        self,
        config: HuntingConfig,
        limits: VehicleLimits,
        auv_ids: Iterable[int],
        area: tuple[float, float, float, float] | None = None,
        clearance: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ):
        """`area` (x0, y0, x1, y1) is the mission area: the target cannot leave it, so the
        predicted track is cut where it would. `clearance(x, y)` (metres to the nearest
        static obstacle, the chart's distance field) lets the planner keep potential
        points in open water."""
        self.config = config
        self.limits = limits
        self.area = area
        self.clearance = clearance
        # Straight-line reach times are optimistic (obstacles, slowing at the slot): plan
        # with a derated cruise speed.
        self._planning_limits = dataclasses.replace(
            limits, v_max=limits.v_max * config.planning_speed_factor
        )
        self.auv_ids = tuple(sorted(set(auv_ids)))
        validate_formation(config, len(self.auv_ids))
        self._predictor = PolynomialPredictor(config.prediction)
        self._t: list[float] = []
        self._x: list[float] = []
        self._y: list[float] = []

    # -- target observations ------------------------------------------------
    def observe_target(self, t: float, x: float, y: float) -> None:
        """Record one fused target observation; a repeat of an already seen time is ignored."""
        if not (math.isfinite(t) and math.isfinite(x) and math.isfinite(y)):
            return
        i = bisect.bisect_left(self._t, t)
        for j in (i - 1, i):
            if 0 <= j < len(self._t) and abs(self._t[j] - t) <= _SAME_T:
                return
        self._t.insert(i, float(t))
        self._x.insert(i, float(x))
        self._y.insert(i, float(y))
        keep_from = self._t[-1] - self.config.prediction.history_s - self.config.track_dt
        cut = bisect.bisect_left(self._t, keep_from)
        if cut:
            del self._t[:cut], self._x[:cut], self._y[:cut]

    @property
    def observations(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The retained observations (t, x, y), sorted by time."""
        return np.array(self._t), np.array(self._x), np.array(self._y)

    # -- replanning -----------------------------------------------------------
    def replan_reason(
        self, now: float, live: tuple[int, ...], current: TaskState | None
    ) -> str | None:
        """Why a new plan is due now, or None."""
        if current is None:
            return "initial"
        if live != tuple(current.live):
            return "failure" if set(current.live) - set(live) else "membership"
        since = now - current.t
        if self._t and current.track and since >= self.config.min_replan_interval_s:
            t_obs, x_obs, y_obs = self._t[-1], self._x[-1], self._y[-1]
            if t_obs > current.t and self._off_track(current, t_obs, x_obs, y_obs):
                return "deviation"
        if since >= self.config.period_s:
            return "periodic"
        return None

    def _off_track(self, task: TaskState, t: float, x: float, y: float) -> bool:
        tr = np.asarray(task.track, float)
        px = np.interp(t, tr[:, 0], tr[:, 1])
        py = np.interp(t, tr[:, 0], tr[:, 2])
        return bool(math.hypot(x - px, y - py) > self.config.deviation_m)

    def plan(
        self,
        now: float,
        auv_states: Mapping[int, AuvState],
        live_ids: Iterable[int],
        current: TaskState | None,
    ) -> TaskState | None:
        """A new TaskState if a replan is due (see module doc), else None.

        Only live AUVs whose state is known take part. Returns None also when
        there is nothing to plan with (no target observation, no live AUV).
        """
        live = tuple(sorted(i for i in set(live_ids) if i in auv_states))
        if not live or not self._t or self._t[-1] - self._t[0] < self.config.min_track_s:
            return None  # too short a track to tell where the target is going
        reason = self.replan_reason(now, live, current)
        if reason is None:
            return None
        cfg = self.config
        validate_formation(cfg, len(live))
        ts, xs, ys = self.observations
        model = self._predictor.fit(ts, xs, ys, max_speed=cfg.target_max_speed or None)
        track_ts = now + np.arange(0.0, cfg.horizon_s + 0.5 * cfg.track_dt, cfg.track_dt)
        px, py = model.predict(track_ts)
        track_ts, px, py = self._clip_to_area(track_ts, px, py)
        all_states = np.array([auv_states[i] for i in live], dtype=float).reshape(-1, 5)
        if cfg.base_point == "slots":
            ring_ids, states, base, heading = self._slot_ring(
                now, reason, current, live, all_states, track_ts, px, py
            )
        else:
            ring_ids, states, base, heading = self._paper_ring(
                now, reason, current, live, all_states, track_ts, px, py, model
            )
        m = len(ring_ids)
        points = potential_points(base, heading, cfg.r_h, m)
        cols = assign(
            cfg.assignment, states, base, heading, points, self.limits, cfg.polar_best_shift
        )
        if cfg.base_point == "slots":
            cols = self._in_time(cols, states, points, base, track_ts, px, py, now)
        if current is not None and reason in ("deviation", "periodic"):
            cols = self._with_hysteresis(current, ring_ids, states, base, heading, points, cols)
        keep = np.unique(np.round(np.linspace(0, track_ts.size - 1, cfg.track_points)).astype(int))
        x_now, y_now = model.predict(np.array([now]))
        return TaskState(
            t=float(now),
            target_xy=(float(x_now[0]), float(y_now[0])),
            target_heading=float(heading),
            base_point=base,
            radius=float(cfg.r_h),
            points=tuple((float(a), float(b)) for a, b in points),
            assignment=tuple((int(a), int(c)) for a, c in zip(ring_ids, cols, strict=True)),
            track=tuple((float(track_ts[j]), float(px[j]), float(py[j])) for j in keep),
            live=live,
            reason=reason,
        )

    def _paper_ring(
        self,
        now: float,
        reason: str,
        current: TaskState | None,
        live: tuple[int, ...],
        all_states: np.ndarray,
        track_ts: np.ndarray,
        px: np.ndarray,
        py: np.ndarray,
        model: object,
    ) -> tuple[tuple[int, ...], np.ndarray, tuple[float, float], float]:
        """The paper's base point: the slowest AUV's earliest encounter point (5.2.2).

        Deadlines are earlier by the arrival margin. AUVs that cannot reach the track in
        time get no slot while enough others can close the ring without them.
        """
        cfg = self.config
        deadlines = track_ts - cfg.arrival_margin_s
        idx, times = encounter_points(
            all_states, deadlines, np.column_stack((px, py)), self.limits, now
        )
        reach = reach_times(all_states, px, py, self.limits)
        feasible = (now + reach <= deadlines[None, :]).any(axis=1)
        part = feasible if feasible.sum() >= cfg.min_ring_auvs else np.ones_like(feasible)
        ring_ids = tuple(i for i, ok in zip(live, part, strict=True) if ok)
        kept = (
            self._kept_base(current, reason, px, py, len(ring_ids)) if current is not None else None
        )
        if kept is not None:
            return ring_ids, all_states[part], kept[0], kept[1]
        k = base_point_index(idx[part], times[part])
        k = self._open_water_index(k, track_ts, px, py, model, len(ring_ids))
        heading = model.heading_at(float(track_ts[k]))  # type: ignore[attr-defined]
        return ring_ids, all_states[part], (float(px[k]), float(py[k])), float(heading)

    def _slot_ring(
        self,
        now: float,
        reason: str,
        current: TaskState | None,
        live: tuple[int, ...],
        all_states: np.ndarray,
        track_ts: np.ndarray,
        px: np.ndarray,
        py: np.ndarray,
    ) -> tuple[tuple[int, ...], np.ndarray, tuple[float, float], float]:
        """The earliest ring every member can close in time (agents.hunting.ring).

        A replan keeps the current base point while the new track still passes it and
        the (possibly changed) members can still fill its points in time, so the ring
        is not dragged along by prediction noise or rebuilt from scratch on a failure.
        """
        cfg = self.config
        if current is not None and cfg.keep_base_point and reason != "initial":
            kept = self._keep_ring(now, current, live, all_states, track_ts, px, py)
            if kept is not None:
                return kept
        ring = earliest_ring(
            all_states,
            track_ts,
            px,
            py,
            now,
            cfg.r_h,
            cfg.arrival_margin_s,
            self.limits,
            self.clearance,
            cfg.slot_clearance_m,
            cfg.min_ring_auvs,
        )
        if ring is None:  # nothing closes in time: the paper's point, all hands
            heads = track_headings(px, py)
            idx, times = encounter_points(
                all_states, track_ts, np.column_stack((px, py)), self.limits, now
            )
            k = base_point_index(idx, times)
            return live, all_states, (float(px[k]), float(py[k])), float(heads[k])
        ids = tuple(live[i] for i in ring.members)
        return ids, all_states[list(ring.members)], ring.base, ring.heading

    def _keep_ring(
        self,
        now: float,
        current: TaskState,
        live: tuple[int, ...],
        all_states: np.ndarray,
        track_ts: np.ndarray,
        px: np.ndarray,
        py: np.ndarray,
    ) -> tuple[tuple[int, ...], np.ndarray, tuple[float, float], float] | None:
        """The current ring's base point, if the target is still predicted to pass it.

        Whether the members are in time is not re-judged: a ring moved elsewhere would
        not make them faster, and moving it sends every AUV on a new course. The ring's
        members are the current ones still alive (after a failure the points are
        rebuilt for them round the same base point). The tolerance can be generous:
        once the target passes the base point the ring re-centres on the target
        (`goal_for`), so a target passing off-centre only shifts the AUVs sideways.
        That is too late for a target as fast as the AUVs: they cannot make up a
        sideways miss while keeping pace, so for such a target the kept ring slides
        sideways (never along the track) onto the new track (`slide_m`).
        """
        cfg = self.config
        bx, by = current.base_point
        d = np.hypot(px - bx, py - by)
        j = int(np.argmin(d))
        if d[j] > cfg.keep_tolerance_m or track_ts[j] <= now:
            return None
        # Members: the current ones still alive, and any AUV that joined since.
        assigned = dict(current.assignment)
        members = [k for k, aid in enumerate(live) if aid in assigned or aid not in current.live]
        if len(members) < min(cfg.min_ring_auvs, len(live)):
            return None
        ids = tuple(live[k] for k in members)
        base = current.base_point
        if cfg.slide_m > 0.0 and self._as_fast(track_ts, px, py):
            # Slide the ring sideways onto the new track where it misses the base point by
            # more than slide_m: along the heading nothing moves, so no AUV changes much.
            nx, ny = -math.sin(current.target_heading), math.cos(current.target_heading)
            side = (float(px[j]) - bx) * nx + (float(py[j]) - by) * ny
            if abs(side) > cfg.slide_m:
                base = (bx + side * nx, by + side * ny)
        return ids, all_states[members], base, current.target_heading

    def _as_fast(self, track_ts: np.ndarray, px: np.ndarray, py: np.ndarray) -> bool:
        """Whether the predicted target is (nearly) as fast as the AUVs.

        Such a target cannot be caught up with sideways once it is past the base point, so
        the ring has to lie on its track before it comes; a slower one the ring, moving
        with it, closes round wherever it passes, and sliding stationary AUVs sideways on
        every replan would only cost turning.
        """
        if track_ts.size < 2:
            return False
        k = min(track_ts.size - 1, 5)
        speed = math.hypot(px[k] - px[0], py[k] - py[0]) / max(track_ts[k] - track_ts[0], 1e-9)
        return speed >= self.config.slide_speed_fraction * self.limits.v_max

    def _in_time(
        self,
        cols: np.ndarray,
        states: np.ndarray,
        points: np.ndarray,
        base: tuple[float, float],
        track_ts: np.ndarray,
        px: np.ndarray,
        py: np.ndarray,
        now: float,
    ) -> np.ndarray:
        """The configured assignment if it gets everyone there in time, else the bottleneck one."""
        reach = reach_times(states, points[:, 0], points[:, 1], self._planning_limits)
        j = int(np.argmin(np.hypot(px - base[0], py - base[1])))
        slack = track_ts[j] - now - self.config.arrival_margin_s
        if (reach[np.arange(len(cols)), cols] <= slack).all():
            return cols
        best = bottleneck_assignment(reach)
        late_now = reach[np.arange(len(cols)), cols].max()
        return best if reach[np.arange(len(best)), best].max() < late_now else cols

    def _open_water_index(
        self, k: int, ts: np.ndarray, px: np.ndarray, py: np.ndarray, model: object, m: int
    ) -> int:
        """The first track index from k on whose potential points all lie in open water.

        A point next to a rock cannot be held (the AUV has to keep its clearance), and
        one inside a rock cannot be reached at all, so the ring moves on down the track
        (later is still in time). Falls back to k when no later point qualifies.
        """
        need = self.config.slot_clearance_m
        if self.clearance is None or need <= 0.0:
            return k
        for j in range(k, len(ts)):
            heading = model.heading_at(float(ts[j]))  # type: ignore[attr-defined]
            pts = potential_points((float(px[j]), float(py[j])), heading, self.config.r_h, m)
            if (self.clearance(pts[:, 0], pts[:, 1]) >= need).all():
                return j
        return k

    def _clip_to_area(
        self, ts: np.ndarray, px: np.ndarray, py: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cut the predicted track where it would leave the mission area (keep >= 1 point)."""
        if self.area is None:
            return ts, px, py
        x0, y0, x1, y1 = self.area
        out = (px < x0) | (px > x1) | (py < y0) | (py > y1)
        if not out.any():
            return ts, px, py
        j = max(int(np.argmax(out)), 1)
        return ts[:j], px[:j], py[:j]

    def _kept_base(
        self,
        current: TaskState,
        reason: str,
        px: np.ndarray,
        py: np.ndarray,
        m: int,
    ) -> tuple[tuple[float, float], float] | None:
        """The current base point and heading, if a periodic/deviation replan may keep them.

        Kept while the new predicted track still passes within deviation_m of the
        base point at a time still ahead; otherwise the ring would wait in the wrong
        place and a new base point is due.
        """
        if (
            not self.config.keep_base_point
            or reason not in ("periodic", "deviation")
            or len(current.points) != m
        ):
            return None
        bx, by = current.base_point
        d = np.hypot(px - bx, py - by)
        j = int(np.argmin(d))
        if d[j] > self.config.deviation_m or j == 0:
            return None
        return current.base_point, current.target_heading

    def _score(
        self,
        states: np.ndarray,
        base: tuple[float, float],
        heading: float,
        points: np.ndarray,
        cols: np.ndarray,
    ) -> float:
        """What the configured method minimises, lower is better.

        'optimal': the latest arrival time; 'polar': the total angular travel
        round the circle between each AUV's polar angle and its point's.
        """
        if self.config.assignment == "optimal":
            cost = reach_times(states, points[:, 0], points[:, 1], self.limits)
            return assignment_cost(cost, cols)[0]
        th_a = clockwise_angle(states[:, :2], base, heading)
        th_p = clockwise_angle(points[cols], base, heading)
        return float(np.abs(np.angle(np.exp(1j * (th_a - th_p)))).sum())

    def _with_hysteresis(
        self,
        current: TaskState,
        live: tuple[int, ...],
        states: np.ndarray,
        base: tuple[float, float],
        heading: float,
        points: np.ndarray,
        cols: np.ndarray,
    ) -> np.ndarray:
        """The previous assignment unless `cols` beats it by the hysteresis margin."""
        prev = dict(current.assignment)
        if len(current.points) != len(points) or any(i not in prev for i in live):
            return cols
        old = np.array([prev[i] for i in live], dtype=int)
        if np.unique(old).size != old.size or old.min() < 0 or old.max() >= len(points):
            return cols
        new_score = self._score(states, base, heading, points, cols)
        old_score = self._score(states, base, heading, points, old)
        return cols if new_score < old_score * (1.0 - self.config.hysteresis) else old


class SlotGoal(NamedTuple):
    """Where an AUV should be now, and how that place is moving (m, m/s)."""

    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)

    @property
    def moving(self) -> bool:
        return self.vx != 0.0 or self.vy != 0.0


def goal_for(
    task: TaskState,
    auv_id: int,
    target_estimate: tuple[float, float, float, float, float] | None,
    my_xy: tuple[float, float],
    now: float,
    config: HuntingConfig,
) -> SlotGoal:
    """Where this AUV should head now under the replicated plan.

    Before the target arrives the AUV goes to its assigned potential point
    and waits there: the ring is laid round the base point on the target's
    predicted path. Once the target is within `close_in_m` of the base point,
    or already past it along the planned heading (stateless, so it latches as
    the target moves on), the ring moves with the target: the slot keeps its
    offset from the ring's centre, which is now the target's estimated
    position, and the goal leads it by `goal_lead_s` along the target's
    velocity. `target_estimate` is (t, x, y, vx, vy), extrapolated to `now`
    at constant velocity. An AUV the plan does not include (it was not live
    when planned) heads for the target itself, or the base point if the target
    is unknown (our choice).
    """
    slot = next(
        (j for aid, j in task.assignment if aid == auv_id and 0 <= j < len(task.points)), None
    )
    target: tuple[float, float] | None = None
    vx = vy = 0.0
    if target_estimate is not None:
        t_e, x, y, vx, vy = target_estimate
        dt = max(now - t_e, 0.0)
        target = (x + vx * dt, y + vy * dt)
    if slot is None:
        if target is None:
            return SlotGoal(*task.base_point)
        return SlotGoal(target[0], target[1], vx, vy)
    px, py = task.points[slot]
    if target is not None:
        bx, by = task.base_point
        ux, uy = math.cos(task.target_heading), math.sin(task.target_heading)
        along = (target[0] - bx) * ux + (target[1] - by) * uy
        engaged = math.dist(target, task.base_point) <= config.close_in_m or along >= 0.0
        if config.close_in_auv_m > 0.0 and math.dist(target, my_xy) <= config.close_in_auv_m:
            engaged = True
        if engaged:
            lead = config.goal_lead_s
            gx = target[0] + (px - bx) + vx * lead
            gy = target[1] + (py - by) + vy * lead
            return SlotGoal(gx, gy, vx, vy)
    return SlotGoal(px, py)
