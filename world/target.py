"""The moving target ("enemy AUV"): heads where its behaviour wants and avoids obstacles.

The paper only says the target is driven towards a goal point; how it
avoids obstacles is ours. Where it wants to head comes from its behaviour
(`kind`: goal, waypoints, zigzag, evasive, random-walk; world.target_behaviours),
the desired heading of this tick. It gets there with a heading fan, cheap and
predictable, the same for every behaviour:

1. Candidate headings spread over the full circle, measured from the desired
   direction (optionally jittered by `heading_noise_std`).
2. Each candidate is a straight look-ahead segment of `lookahead_m` (cut at
   the point it heads for). It is free when it keeps `clearance_m` from the
   static map and `obstacle_margin_m` beyond every dynamic obstacle's circle
   (and, with `avoid_auvs`, beyond the AUVs it is handed).
3. The free candidate nearest the desired direction wins; a small hysteresis
   term towards the previous choice breaks near-ties so the target does not
   flip between the two sides of an obstacle. Because the weight is < 1 the
   desired direction itself always wins when free.
4. It commands its maximum speed whenever something is free, and stops and
   turns towards the most open heading when nothing is.

When the target is already closer to something than the margin (squeezed
past a corner), a candidate is still free if it moves away: the required
clearance ramps from just under the current clearance up to the full margin
along the segment, so it can always back out, and parallel sliding closer
and closer to a wall is refused.

The turn-rate command respects the angular acceleration limit so the target
does not overshoot its chosen heading: w = sign(e) * min(w_max, k*|e|,
sqrt(2*alpha*|e|)). Integrate with world.kinematics.step and the target's own
VehicleLimits (v_max = its maximum speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from world.geometry import TWO_PI
from world.gridmap import GridMap
from world.kinematics import VehicleLimits
from world.params import param
from world.target_behaviours import (
    BEHAVIOURS,
    TABLE_OF,
    EvasiveConfig,
    RandomWalkConfig,
    WaypointsConfig,
    ZigzagConfig,
    make_behaviour,
)

Array = NDArray[np.float64]
_NO_CIRCLES = np.zeros((0, 3))


@dataclass(frozen=True)
class TargetConfig:
    """Behaviour of the moving target (all our choices: the paper gives none)."""

    lookahead_m: float = param(
        30.0, min=1.0, unit="m", help="length of each straight look-ahead segment (our choice)"
    )
    n_headings: int = param(
        72, min=4, help="candidate headings over the full circle (our choice; 72 = every 5 deg)"
    )
    heading_noise_std: float = param(
        0.0, min=0.0, unit="rad", help="std of Gaussian jitter on the goal direction per command"
    )
    clearance_m: float = param(
        8.0, min=0.0, unit="m", help="clearance kept from static map cells (our choice)"
    )
    obstacle_margin_m: float = param(
        5.0,
        min=0.0,
        unit="m",
        help="gap kept beyond a dynamic obstacle's (or avoided AUV's) circle (our choice)",
    )
    goal_radius_m: float = param(
        15.0, min=0.0, unit="m", help="target has reached its goal within this distance"
    )
    avoid_auvs: bool = param(
        False, help="also steer clear of the hunting AUVs it is handed (default: ignores them)"
    )
    auv_radius_m: float = param(
        1.0, min=0.0, unit="m", help="radius given to each AUV when avoid_auvs is on"
    )
    turn_gain: float = param(
        2.0, min=0.0, unit="1/s", help="proportional gain from heading error to turn rate"
    )
    hysteresis: float = param(
        0.5,
        min=0.0,
        max=0.99,
        help="weight on deviation from the previous chosen heading; < 1 keeps goal priority",
    )
    kind: str = param(
        "goal",
        choices=BEHAVIOURS,
        help="where it wants to head (world.target_behaviours): 'goal' straight for its goal;"
        " 'waypoints' the points of [target.behaviour.waypoints] in order; 'zigzag' about the"
        " goal direction; 'evasive' for its goal, turning away from hunters its own sonar"
        " detects; 'random-walk' seeded random headings ([target.behaviour.random_walk])",
    )
    waypoints: WaypointsConfig = field(default_factory=WaypointsConfig)
    zigzag: ZigzagConfig = field(default_factory=ZigzagConfig)
    evasive: EvasiveConfig = field(default_factory=EvasiveConfig)
    random_walk: RandomWalkConfig = field(default_factory=RandomWalkConfig)

    def validate(self) -> None:
        """A kind's table set for another kind is a mistake worth a message, not a no-op."""
        if self.kind == "waypoints" and not self.waypoints.points:
            raise ValueError("kind 'waypoints' needs at least one point in waypoints.points")
        for kind, table in TABLE_OF.items():
            if kind != self.kind and getattr(self, table) != type(getattr(self, table))():
                raise ValueError(f"[{table}] keys are set but kind is {self.kind!r}, not {kind!r}")


class TargetController:
    """Steering of the target; keeps only its previous chosen heading (for hysteresis)."""

    def __init__(self, config: TargetConfig, limits: VehicleLimits, seed: int = 0) -> None:
        """`seed` feeds the behaviour's own random stream (random-walk only)."""
        self.config = config
        self.limits = limits
        self.seed = seed
        self.behaviour = make_behaviour(
            config.kind,
            config.goal_radius_m,
            config.waypoints,
            config.zigzag,
            config.evasive,
            config.random_walk,
            seed,
        )
        n = config.n_headings
        k = np.arange(n)
        # Offsets 0, +d, -d, +2d, -2d, ...: the order is the tie-break.
        signed = np.where(k % 2 == 1, (k + 1) // 2, -(k // 2)).astype(float)
        self._offsets = np.mod(signed * (TWO_PI / n) + np.pi, TWO_PI) - np.pi
        self._prev: float | None = None
        self._stations_key: tuple[float, float] | None = None
        self._stations_s: Array = np.zeros(0)

    def reset(self) -> None:
        """Forget the previous heading and start the behaviour again."""
        self._prev = None
        self.behaviour = make_behaviour(
            self.config.kind,
            self.config.goal_radius_m,
            self.config.waypoints,
            self.config.zigzag,
            self.config.evasive,
            self.config.random_walk,
            self.seed,
        )

    @property
    def needs_bodies(self) -> bool:
        """Whether `command` uses the hunters' positions (the world skips them otherwise)."""
        return self.config.avoid_auvs or self.config.kind == "evasive"

    def reached(self, x: float, y: float, goal_xy: tuple[float, float]) -> bool:
        """Whether the target is where its behaviour ends (its goal, its last waypoint)."""
        return self.behaviour.reached(x, y, goal_xy)

    def command(
        self,
        x: float,
        y: float,
        phi: float,
        v: float,
        w: float,
        goal_xy: tuple[float, float],
        chart: GridMap | None,
        obstacles_xy_r: ArrayLike | None,
        rng: np.random.Generator | None = None,
        auvs_xy: ArrayLike | None = None,
        t: float = 0.0,
    ) -> tuple[float, float]:
        """(v_cmd, w_cmd) for this tick; (0, 0) when the behaviour stops (at the goal).

        `obstacles_xy_r` is an (n, 3) array of dynamic obstacle (x, y, radius);
        `auvs_xy` (n, 2) are the hunters' positions: kept clear of when
        `config.avoid_auvs`, and what the `evasive` behaviour filters through
        its own sonar. `rng` is needed only with heading noise; `t` (s) is the
        time, for the behaviours that change with it. `v` and `w` are accepted
        for the common controller signature; the choice does not depend on them.
        """
        cfg = self.config
        aim = self.behaviour.aim(t, x, y, phi, goal_xy, chart, auvs_xy)
        if aim is None:
            return 0.0, 0.0
        desired, d_goal = aim
        if cfg.heading_noise_std > 0.0:
            if rng is None:
                raise ValueError("heading_noise_std > 0 needs an rng")
            desired += float(rng.normal(0.0, cfg.heading_noise_std))
        cand = desired + self._offsets
        length = max(min(cfg.lookahead_m, d_goal), 1.0)
        circles = self._circles(obstacles_xy_r, auvs_xy, x, y, length)
        c0 = _clearance_here(chart, x, y)
        # Far from every map cell no look-ahead segment can come near one: skip the map.
        near_map = chart is not None and c0 <= length + cfg.clearance_m + 1.5 * chart.resolution
        # The goal direction wins whenever it is free (see module doc), so try it alone first:
        # in open water that is the whole cost of a command.
        if not circles.shape[0]:
            goal_way_free = not near_map or self._way_clear(x, y, float(cand[0]), length, chart, c0)
        else:
            goal_way_free = (
                self._free_len(x, y, cand[:1], length, chart if near_map else None, c0, circles)[0]
                >= length
            )
        if goal_way_free:
            best, v_cmd = 0, self.limits.v_max
        else:
            free_len = self._free_len(x, y, cand, length, chart if near_map else None, c0, circles)
            free = free_len >= length
            if free.any():
                cost = np.abs(self._offsets)
                if self._prev is not None:
                    cost = cost + cfg.hysteresis * np.abs(
                        np.mod(cand - self._prev + np.pi, TWO_PI) - np.pi
                    )
                best = int(np.argmin(np.where(free, cost, np.inf)))
                v_cmd = self.limits.v_max
            else:
                # Nothing is free: stop and face the most open direction (ties: nearest goal).
                best = int(np.argmax(free_len))
                v_cmd = 0.0
        chosen = float(cand[best])
        self._prev = chosen
        err = (chosen - phi + math.pi) % TWO_PI - math.pi
        mag = min(
            self.limits.w_max,
            cfg.turn_gain * abs(err),
            math.sqrt(2.0 * self.limits.alpha_max * abs(err)),
        )
        return float(v_cmd), math.copysign(mag, err)

    # --- free length of each candidate segment ----------------------------------
    def _free_len(
        self,
        x: float,
        y: float,
        cand: Array,
        length: float,
        chart: GridMap | None,
        c0: float,
        circles: Array,
    ) -> Array:
        """How far each candidate heading stays free (inf: the whole segment).

        `chart` None skips the map; `c0` is the map clearance where the target is.
        """
        out = np.full(cand.shape, np.inf)
        if chart is None and not circles.shape[0]:
            return out
        cu, su = np.cos(cand), np.sin(cand)
        if chart is not None:
            out = np.minimum(out, self._static_free_len(x, y, cu, su, length, chart, c0))
        if circles.shape[0]:
            out = np.minimum(out, _circle_free_len(x, y, cu, su, length, circles))
        return out

    def _static_free_len(
        self, x: float, y: float, cu: Array, su: Array, length: float, chart: GridMap, c0: float
    ) -> Array:
        """Distance along each candidate until the map clearance falls short (inf if never)."""
        step = chart.resolution
        s = self._stations(length, step)
        clr = chart.clearance_at(x + cu[:, None] * s, y + su[:, None] * s)
        bad = clr <= self._needed_clearance(s, step, c0)
        first = np.argmax(bad, axis=1)
        return np.where(bad[np.arange(bad.shape[0]), first], s[first] - step, np.inf)

    def _way_clear(
        self, x: float, y: float, heading: float, length: float, chart: GridMap, c0: float
    ) -> bool:
        """Whether one heading's segment keeps the map clearance: `_static_free_len` is inf
        (no station falls short), without the bookkeeping for many headings."""
        step = chart.resolution
        s = self._stations(length, step)
        clr = chart.clearance_at(x + np.cos(heading) * s, y + np.sin(heading) * s)
        return not (clr <= self._needed_clearance(s, step, c0)).any()

    def _needed_clearance(self, s: Array, step: float, c0: float) -> Array:
        """Map clearance required at the stations `s`: the full margin when already clear;
        otherwise a ramp up to it from just under the current clearance `c0` (lets the
        target back out within +-60 deg of straight away, never closer)."""
        return np.minimum(self.config.clearance_m, c0 - 0.5 * step + 0.5 * s)

    def _stations(self, length: float, step: float) -> Array:
        """Distances along a segment at which the map is sampled (the last one is kept:
        the look-ahead length only changes within lookahead_m of the goal)."""
        key = (length, step)
        if self._stations_key != key:
            self._stations_key = key
            n = int(np.ceil(length / step))
            self._stations_s = np.minimum(np.arange(1, n + 1, dtype=float) * step, length)
        return self._stations_s

    def _circles(
        self,
        obstacles_xy_r: ArrayLike | None,
        auvs_xy: ArrayLike | None,
        x: float,
        y: float,
        length: float,
    ) -> Array:
        """(n, 3) circles to keep clear of, radius including the margin; only those in reach."""
        cfg = self.config
        ob = None
        if obstacles_xy_r is not None and not len(obstacles_xy_r) and not cfg.avoid_auvs:
            return _NO_CIRCLES  # the common case: nothing to copy and inflate
        if obstacles_xy_r is not None:
            ob = np.array(obstacles_xy_r, dtype=float).reshape(-1, 3)
            ob[:, 2] += cfg.obstacle_margin_m
        if cfg.avoid_auvs and auvs_xy is not None:
            au = np.asarray(auvs_xy, float).reshape(-1, 2)
            r = np.full((au.shape[0], 1), cfg.auv_radius_m + cfg.obstacle_margin_m)
            au = np.hstack([au, r])
            ob = au if ob is None else np.vstack([ob, au])
        if ob is None or not ob.shape[0]:
            return _NO_CIRCLES
        reach = np.hypot(ob[:, 0] - x, ob[:, 1] - y) - ob[:, 2] < length + 1.0
        return ob[reach] if not reach.all() else ob


def _clearance_here(chart: GridMap | None, x: float, y: float) -> float:
    """Map clearance at one point (0 outside the map), without array overhead."""
    if chart is None:
        return float("inf")
    ix = math.floor(x / chart.resolution)
    iy = math.floor(y / chart.resolution)
    ny, nx = chart.occupied.shape
    return float(chart.clearance[iy, ix]) if 0 <= ix < nx and 0 <= iy < ny else 0.0


def _circle_free_len(
    x: float, y: float, cu: Array, su: Array, length: float, circles: Array
) -> Array:
    """Distance along each candidate until it enters a circle it is not already inside.

    A segment is blocked by a circle when it comes closer to the centre than
    both the circle's radius and the current distance (so moving away from a
    circle the target is already inside is allowed).
    """
    rx = circles[:, 0] - x
    ry = circles[:, 1] - y
    rad = circles[:, 2]
    d0 = np.hypot(rx, ry)
    along = cu[:, None] * rx[None, :] + su[:, None] * ry[None, :]  # (H, K)
    t = np.clip(along, 0.0, length)
    dist = np.hypot(rx[None, :] - t * cu[:, None], ry[None, :] - t * su[:, None])
    limit = np.minimum(rad, d0 - 0.5)[None, :]
    blocked = dist < limit
    # Where blocked, the entry point along the segment (closest approach minus half-chord).
    half_chord = np.sqrt(
        np.maximum(limit**2 - (rx[None, :] * su[:, None] - ry[None, :] * cu[:, None]) ** 2, 0.0)
    )
    entry = np.clip(along - half_chord, 0.0, np.nextafter(length, 0.0))
    return np.where(blocked, entry, np.inf).min(axis=1)
