"""Which ring a replan lays: its members, base point and heading (paper 5.2.2, refined).

`HuntingConfig.base_point` selects the rule:

- "paper": the slowest AUV's earliest encounter point with the predicted track
  (5.2.2), every live AUV in the ring;
- "slots" (the default): the earliest ring every member can close in time
  (`agents.hunting.ring`).

Each of our refinements is its own key, applied to either rule; each is given
with its paper value:

- `arrival_margin_s` (paper 0): deadlines earlier by this margin;
- `drop_late_auvs` (paper false): AUVs that cannot reach the track (a point, for
  "slots") in time are left out while `min_ring_auvs` others can close the ring;
- `slot_clearance_m` (paper 0): the base point moves on down the track until
  every potential point lies in open water;
- `keep_base_point` (paper true): a refining replan
  (`agents.hunting.replan.REFINING`, or any replan but the initial one for
  "slots") keeps the current base point while the new predicted track still
  passes it, so the ring is not dragged along by prediction noise or rebuilt
  from scratch on a failure;
- `hold_base_point` (off in both presets): with keep_base_point, a refining replan
  keeps the base point whatever the new track until the target reaches it, so P_h
  moves only on a failure, a change of membership or of leader, or once the target
  is past it (the strictest reading of the paper's P_h, defined once);
- `late_base_point`: "interceptors" (the paper preset's) takes P_h over the encounter
  points that exist, the AUVs that can intercept, every live AUV still in the ring;
  "least-late" lets an AUV that can reach no point in time place P_h by its
  least-late point. What a late AUV does is not printed either way.

With the first four at their paper values "paper" is the printed rule and nothing else.

One replan's inputs travel in a `RingContext`; the answer is a `RingChoice`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from agents.hunting.formation import HuntingConfig, potential_points
from agents.hunting.intercept import base_point_index, encounter_points, reach_times
from agents.hunting.prediction import TrackModel
from agents.hunting.replan import REFINING
from agents.hunting.ring import earliest_ring, track_headings
from agents.task import TaskState
from world.kinematics import VehicleLimits

Clearance = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class RingContext:
    """What one replan knows when it chooses the ring."""

    now: float
    reason: str  # why this replan (agents.hunting.replan)
    current: TaskState | None  # the plan in force, if any
    live: tuple[int, ...]  # ids of the live AUVs, sorted
    states: np.ndarray  # (n, 5) their states x, y, phi, v, w, rows in `live` order
    track_ts: np.ndarray  # (K,) times of the predicted target track
    px: np.ndarray  # (K,) its positions
    py: np.ndarray
    model: TrackModel  # the fitted prediction the track came from


@dataclass(frozen=True, eq=False)
class RingChoice:
    """The ring to lay: who takes part (ids and their state rows), base point, heading."""

    ids: tuple[int, ...]
    states: np.ndarray  # (m, 5)
    base: tuple[float, float]
    heading: float


class RingChooser:
    """The ring for each replan under one configuration (module docstring)."""

    def __init__(
        self, config: HuntingConfig, limits: VehicleLimits, clearance: Clearance | None = None
    ) -> None:
        """`clearance(x, y)` (metres to the nearest static obstacle) keeps points in open water."""
        self.config = config
        self.limits = limits
        self.clearance = clearance

    def choose(self, ctx: RingContext) -> RingChoice:
        if self.config.base_point == "slots":
            return self._slot_ring(ctx)
        return self._paper_ring(ctx)

    # -- "paper" ---------------------------------------------------------------
    def _paper_ring(self, ctx: RingContext) -> RingChoice:
        """The paper's base point: the slowest AUV's earliest encounter point (5.2.2).

        Refined by the keys of the module docstring: deadlines earlier by the arrival
        margin; with drop_late_auvs, AUVs that cannot reach the track in time get no slot
        while enough others can close the ring without them; kept across replans; moved
        into open water.
        """
        cfg = self.config
        px, py = ctx.px, ctx.py
        deadlines = ctx.track_ts - cfg.arrival_margin_s
        idx, times = encounter_points(
            ctx.states, deadlines, np.column_stack((px, py)), self.limits, ctx.now
        )
        reach = reach_times(ctx.states, px, py, self.limits)
        feasible = (ctx.now + reach <= deadlines[None, :]).any(axis=1)
        drop = cfg.drop_late_auvs and feasible.sum() >= cfg.min_ring_auvs
        part = feasible if drop else np.ones_like(feasible)
        ring_ids = tuple(i for i, ok in zip(ctx.live, part, strict=True) if ok)
        kept = self._kept_base(ctx, len(ring_ids)) if ctx.current is not None else None
        if kept is not None:
            return RingChoice(ring_ids, ctx.states[part], kept[0], kept[1])
        k = base_point_index(*self._placing(idx[part], times[part], feasible[part]))
        k = self._open_water_index(k, ctx, len(ring_ids))
        heading = ctx.model.heading_at(float(ctx.track_ts[k]))
        return RingChoice(ring_ids, ctx.states[part], (float(px[k]), float(py[k])), float(heading))

    def _placing(
        self, idx: np.ndarray, times: np.ndarray, feasible: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The encounter points (index, time) whose slowest places P_h (`late_base_point`).

        'least-late' takes every AUV's, a late one's fallback point included;
        'interceptors' only those of the AUVs that can intercept, while any can.
        """
        if self.config.late_base_point == "interceptors" and feasible.any():
            return idx[feasible], times[feasible]
        return idx, times

    def _kept_base(self, ctx: RingContext, m: int) -> tuple[tuple[float, float], float] | None:
        """The current base point and heading, if a periodic/deviation replan may keep them.

        Kept while the new predicted track still passes within deviation_m of the base
        point (with hold_base_point at any distance) at a time still ahead; else the
        ring would wait in the wrong place, or the target is past it, and a new base
        point is due.
        """
        current = ctx.current
        assert current is not None
        if (
            not self.config.keep_base_point
            or ctx.reason not in REFINING
            or len(current.points) != m
        ):
            return None
        bx, by = current.base_point
        d = np.hypot(ctx.px - bx, ctx.py - by)
        j = int(np.argmin(d))
        if j == 0:  # the target is at or past P_h: that encounter is over
            return None
        if d[j] > self.config.deviation_m and not self.config.hold_base_point:
            return None
        return current.base_point, current.target_heading

    def _open_water_index(self, k: int, ctx: RingContext, m: int) -> int:
        """The first track index from k on whose potential points all lie in open water.

        A point next to a rock cannot be held (the AUV has to keep its clearance), and
        one inside a rock cannot be reached at all, so the ring moves on down the track
        (later is still in time). Falls back to k when no later point qualifies.
        """
        need = self.config.slot_clearance_m
        if self.clearance is None or need <= 0.0:
            return k
        ts, px, py = ctx.track_ts, ctx.px, ctx.py
        for j in range(k, len(ts)):
            heading = ctx.model.heading_at(float(ts[j]))
            pts = potential_points((float(px[j]), float(py[j])), heading, self.config.r_h, m)
            if (self.clearance(pts[:, 0], pts[:, 1]) >= need).all():
                return j
        return k

    # -- "slots" ---------------------------------------------------------------
    def _slot_ring(self, ctx: RingContext) -> RingChoice:
        """The earliest ring every member can close in time (agents.hunting.ring).

        A replan keeps the current base point while the new track still passes it and
        the (possibly changed) members can still fill its points in time, so the ring
        is not dragged along by prediction noise or rebuilt from scratch on a failure.
        """
        cfg = self.config
        if ctx.current is not None and cfg.keep_base_point and ctx.reason != "initial":
            kept = self._keep_ring(ctx)
            if kept is not None:
                return kept
        px, py = ctx.px, ctx.py
        ring = earliest_ring(
            ctx.states,
            ctx.track_ts,
            px,
            py,
            ctx.now,
            cfg.r_h,
            cfg.arrival_margin_s,
            self.limits,
            self.clearance,
            cfg.slot_clearance_m,
            cfg.min_ring_auvs if cfg.drop_late_auvs else len(ctx.live),
        )
        if ring is None:  # nothing closes in time: the paper's point, all hands
            heads = track_headings(px, py)
            idx, times = encounter_points(
                ctx.states, ctx.track_ts, np.column_stack((px, py)), self.limits, ctx.now
            )
            reach = reach_times(ctx.states, px, py, self.limits)
            feasible = (ctx.now + reach <= ctx.track_ts[None, :]).any(axis=1)
            k = base_point_index(*self._placing(idx, times, feasible))
            return RingChoice(ctx.live, ctx.states, (float(px[k]), float(py[k])), float(heads[k]))
        ids = tuple(ctx.live[i] for i in ring.members)
        return RingChoice(ids, ctx.states[list(ring.members)], ring.base, ring.heading)

    def _keep_ring(self, ctx: RingContext) -> RingChoice | None:
        """The current ring's base point, if the target is still predicted to pass it.

        Whether the members are in time is not re-judged: a ring moved elsewhere would
        not make them faster, and moving it sends every AUV on a new course. The ring's
        members are the current ones still alive (after a failure the points are
        rebuilt for them round the same base point). The tolerance can be generous:
        once the target passes the base point the ring re-centres on the target
        (`agents.hunting.follower.goal_for`), so a target passing off-centre only shifts
        the AUVs sideways. That is too late for a target as fast as the AUVs: they cannot
        make up a sideways miss while keeping pace, so for such a target the kept ring
        slides sideways (never along the track) onto the new track (`slide_m`).
        """
        cfg = self.config
        current = ctx.current
        assert current is not None
        px, py, live = ctx.px, ctx.py, ctx.live
        bx, by = current.base_point
        d = np.hypot(px - bx, py - by)
        j = int(np.argmin(d))
        held = cfg.hold_base_point and ctx.reason in REFINING
        if not held and (d[j] > cfg.keep_tolerance_m or ctx.track_ts[j] <= ctx.now):
            return None
        # Members: the current ones still alive, and any AUV that joined since.
        assigned = dict(current.assignment)
        members = [k for k, aid in enumerate(live) if aid in assigned or aid not in current.live]
        if len(members) < min(cfg.min_ring_auvs, len(live)):
            return None
        ids = tuple(live[k] for k in members)
        base = current.base_point
        if cfg.slide_m > 0.0 and self._as_fast(ctx):
            # Slide the ring sideways onto the new track where it misses the base point by
            # more than slide_m: along the heading nothing moves, so no AUV changes much.
            nx, ny = -math.sin(current.target_heading), math.cos(current.target_heading)
            side = (float(px[j]) - bx) * nx + (float(py[j]) - by) * ny
            if abs(side) > cfg.slide_m:
                base = (bx + side * nx, by + side * ny)
        return RingChoice(ids, ctx.states[members], base, current.target_heading)

    def _as_fast(self, ctx: RingContext) -> bool:
        """Whether the predicted target is (nearly) as fast as the AUVs.

        Such a target cannot be caught up with sideways once it is past the base point, so
        the ring has to lie on its track before it comes; a slower one the ring, moving
        with it, closes round wherever it passes, and sliding stationary AUVs sideways on
        every replan would only cost turning.
        """
        track_ts, px, py = ctx.track_ts, ctx.px, ctx.py
        if track_ts.size < 2:
            return False
        k = min(track_ts.size - 1, 5)
        speed = math.hypot(px[k] - px[0], py[k] - py[0]) / max(track_ts[k] - track_ts[0], 1e-9)
        return speed >= self.config.slide_speed_fraction * self.limits.v_max
