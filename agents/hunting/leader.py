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
import math
from collections.abc import Iterable, Mapping
from typing import NamedTuple

import numpy as np

from agents.hunting.assignment import assign, assignment_cost, clockwise_angle
from agents.hunting.formation import HuntingConfig, potential_points, validate_formation
from agents.hunting.intercept import base_point_index, encounter_points, reach_times
from agents.hunting.prediction import PolynomialPredictor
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
    ):
        """`area` (x0, y0, x1, y1) is the mission area: the target cannot leave it, so the
        predicted track is cut where it would."""
        self.config = config
        self.limits = limits
        self.area = area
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
        if not live or not self._t:
            return None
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
        # Deadlines earlier by the arrival margin: an AUV must be there before the target.
        deadlines = track_ts - cfg.arrival_margin_s
        xy = np.column_stack((px, py))
        idx, times = encounter_points(all_states, deadlines, xy, self.limits, now)
        reach = reach_times(all_states, px, py, self.limits)
        feasible = (now + reach <= deadlines[None, :]).any(axis=1)
        # AUVs that cannot reach the predicted track in time (say, one chasing an equally fast
        # target from behind) get no slot when enough others can close the ring without them:
        # a slot they would never fill leaves a gap (our addition; the paper plans for all).
        part = feasible if feasible.sum() >= cfg.min_ring_auvs else np.ones_like(feasible)
        ring_ids = tuple(i for i, ok in zip(live, part, strict=True) if ok)
        states = all_states[part]
        m = len(ring_ids)
        kept = self._kept_base(current, reason, px, py, m) if current is not None else None
        if kept is not None:
            base, heading = kept
        else:
            k = base_point_index(idx[part], times[part])
            base = (float(px[k]), float(py[k]))
            heading = model.heading_at(float(track_ts[k]))
        points = potential_points(base, heading, cfg.r_h, m)
        cols = assign(
            cfg.assignment, states, base, heading, points, self.limits, cfg.polar_best_shift
        )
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
