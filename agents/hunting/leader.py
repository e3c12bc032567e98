"""The leader's hunt planning (paper 5.2; replanning and the ring refinements our design).

`HuntPlanner` is sans-IO: the leader feeds it fused target observations and
asks it, each tick, whether a new plan is due; a plan is an
`agents.task.TaskState` that consensus replicates, and each follower turns it
into a goal with `agents.hunting.follower.goal_for`.

A replan composes the pieces of the other modules: the replan policy says why
one is due (`agents.hunting.replan`), the target's track is predicted
(`agents.hunting.prediction`) and cut at the mission area, the ring choice
picks members, base point and heading (`agents.hunting.ring_choice`), the
potential points are laid round it (`agents.hunting.formation`) and assigned
(`agents.hunting.assignment`); with `bottleneck_if_late` (our addition, "slots"
only) an assignment that leaves an AUV late is swapped for the bottleneck one
when that is earlier, with it off the configured matching (the paper's polar
one) stands as it is. On refining replans (deviation, periodic) the
previous assignment is kept unless the new one is better by the `hysteresis`
margin, so AUVs do not swap points back and forth on noise.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping

import numpy as np

from agents.hunting.assignment import (
    assign,
    assignment_cost,
    bottleneck_assignment,
    clockwise_angle,
)
from agents.hunting.formation import HuntingConfig, potential_points, validate_formation
from agents.hunting.intercept import reach_times
from agents.hunting.prediction import make_predictor
from agents.hunting.replan import REFINING, ReplanPolicy
from agents.hunting.ring_choice import RingChoice, RingChooser, RingContext
from agents.task import TaskState
from world.kinematics import VehicleLimits

AuvState = tuple[float, float, float, float, float]  # x, y, phi, v, w

_SAME_T = 1e-9
# Plans remembered as this planner's own; a plan is made at most once per hunt tick, and
# consensus commits one within a few ticks, so the last 64 are plenty.
_MADE_KEPT = 64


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
        self._predictor = make_predictor(config.prediction)
        self._replan = ReplanPolicy(config)
        self._rings = RingChooser(config, limits, clearance)
        self._t: list[float] = []
        self._x: list[float] = []
        self._y: list[float] = []
        # Times of the plans this planner made, newest last: a plan in force whose time is
        # not among them was made by another leader (agents.hunting.replan, "leader").
        self._made: deque[float] = deque(maxlen=_MADE_KEPT)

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
        """Why a new plan is due now, or None (`agents.hunting.replan`)."""
        newest = (self._t[-1], self._x[-1], self._y[-1]) if self._t else None
        own = current is None or current.t in self._made
        return self._replan.reason(now, live, current, newest, own)

    def plan(
        self,
        now: float,
        auv_states: Mapping[int, AuvState],
        live_ids: Iterable[int],
        current: TaskState | None,
        hold_refining: bool = False,
    ) -> TaskState | None:
        """A new TaskState if a replan is due (see module doc), else None.

        Only live AUVs whose state is known take part. Returns None also when
        there is nothing to plan with (no target observation, no live AUV), and for a
        refining replan while `hold_refining` (the current plan has not reached the
        others yet: a newer one would overtake it on a slow channel).
        """
        live = tuple(sorted(i for i in set(live_ids) if i in auv_states))
        if not live or not self._t or self._t[-1] - self._t[0] < self.config.min_track_s:
            return None  # too short a track to tell where the target is going
        reason = self.replan_reason(now, live, current)
        if reason is None or (hold_refining and reason in REFINING):
            return None
        cfg = self.config
        validate_formation(cfg, len(live))
        ts, xs, ys = self.observations
        model = self._predictor.fit(ts, xs, ys, max_speed=cfg.target_max_speed or None)
        track_ts = now + np.arange(0.0, cfg.horizon_s + 0.5 * cfg.track_dt, cfg.track_dt)
        px, py = model.predict(track_ts)
        track_ts, px, py = self._clip_to_area(track_ts, px, py)
        all_states = np.array([auv_states[i] for i in live], dtype=float).reshape(-1, 5)
        ctx = RingContext(now, reason, current, live, all_states, track_ts, px, py, model)
        ring = self._rings.choose(ctx)
        points = potential_points(ring.base, ring.heading, cfg.r_h, len(ring.ids))
        cols = assign(
            cfg.assignment,
            ring.states,
            ring.base,
            ring.heading,
            points,
            self.limits,
            cfg.polar_best_shift,
        )
        if cfg.bottleneck_if_late and cfg.base_point == "slots":
            cols = self._in_time(cols, ring, points, ctx)
        if current is not None and reason in REFINING:
            cols = self._with_hysteresis(current, ring, points, cols)
        keep = np.unique(np.round(np.linspace(0, track_ts.size - 1, cfg.track_points)).astype(int))
        x_now, y_now = model.predict(np.array([now]))
        self._made.append(float(now))
        return TaskState(
            t=float(now),
            target_xy=(float(x_now[0]), float(y_now[0])),
            target_heading=float(ring.heading),
            base_point=ring.base,
            radius=float(cfg.r_h),
            points=tuple((float(a), float(b)) for a, b in points),
            assignment=tuple((int(a), int(c)) for a, c in zip(ring.ids, cols, strict=True)),
            track=tuple((float(track_ts[j]), float(px[j]), float(py[j])) for j in keep),
            live=live,
            reason=reason,
        )

    def _in_time(
        self, cols: np.ndarray, ring: RingChoice, points: np.ndarray, ctx: RingContext
    ) -> np.ndarray:
        """The configured assignment if it gets everyone there in time, else the bottleneck one."""
        reach = reach_times(ring.states, points[:, 0], points[:, 1], self._planning_limits)
        base = ring.base
        j = int(np.argmin(np.hypot(ctx.px - base[0], ctx.py - base[1])))
        slack = ctx.track_ts[j] - ctx.now - self.config.arrival_margin_s
        if (reach[np.arange(len(cols)), cols] <= slack).all():
            return cols
        best = bottleneck_assignment(reach)
        late_now = reach[np.arange(len(cols)), cols].max()
        return best if reach[np.arange(len(best)), best].max() < late_now else cols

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

    def _score(self, ring: RingChoice, points: np.ndarray, cols: np.ndarray) -> float:
        """What the configured method minimises, lower is better.

        'optimal': the latest arrival time; 'polar': the total angular travel
        round the circle between each AUV's polar angle and its point's.
        """
        if self.config.assignment == "optimal":
            cost = reach_times(ring.states, points[:, 0], points[:, 1], self.limits)
            return assignment_cost(cost, cols)[0]
        th_a = clockwise_angle(ring.states[:, :2], ring.base, ring.heading)
        th_p = clockwise_angle(points[cols], ring.base, ring.heading)
        return float(np.abs(np.angle(np.exp(1j * (th_a - th_p)))).sum())

    def _with_hysteresis(
        self, current: TaskState, ring: RingChoice, points: np.ndarray, cols: np.ndarray
    ) -> np.ndarray:
        """The previous assignment unless `cols` beats it by the hysteresis margin."""
        prev = dict(current.assignment)
        if len(current.points) != len(points) or any(i not in prev for i in ring.ids):
            return cols
        old = np.array([prev[i] for i in ring.ids], dtype=int)
        if np.unique(old).size != old.size or old.min() < 0 or old.max() >= len(points):
            return cols
        new_score = self._score(ring, points, cols)
        old_score = self._score(ring, points, old)
        return cols if new_score < old_score * (1.0 - self.config.hysteresis) else old
