"""DAGRRT (paper 3.5): guidance points round a moving obstacle.

The obstacle is inflated to a circle whose diameter is its body length
(ObstacleTrack.radius is half of it). The space ahead of it along its velocity
is divided into regions, all moving with it (constant velocity):

- danger region: points ahead of it (along-track >= 0) within d_s of the
  segment it covers in the next `dagrrt_ahead_s` seconds, plus its own circle
  grown by the AUV's body radius and margin;
- risk region: the danger region grown by `dagrrt_risk_band_m`;
- safe region: everything else.

When the AUV reaches the danger boundary, an RRT grows from it; a node is
timed by its path length at `dagrrt_speed_factor * v_max` and discarded when it
(or its edge's midpoint) lies in the danger region at that time. If the AUV is
already inside (an obstacle detected late), nodes that lead out of the region
are kept too, so the tree can escape instead of failing. The first node that is acceptable
(outside danger, and its straight onward line towards the goal stays outside
the danger region over time for `dagrrt_check_m` and is free of static
obstacles) is the local goal; the backtracked path, pruned by the key-point
rule, gives the guidance points.

Minimum distance (paper):
    d_s = v_o * ((v_max + v_o)/a + t_omega + sqrt(2 d_o / a)) + (v_max^2 + v_o^2)/(2a) + |d_p|
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from agents.planner import rrt
from agents.planner.config import PlannerConfig
from agents.planner.sagrrt import SearchResult, static_edge_test
from agents.planner.types import ObstacleTrack
from world.gridmap import GridMap
from world.kinematics import VehicleLimits

Array = NDArray[np.float64]
Point = tuple[float, float]


def turn_time(theta: float, w_max: float, alpha: float) -> float:
    """Time to turn by theta from rest to rest with bang-bang angular acceleration.

    Accelerating at alpha up to w_max and braking at alpha sweeps w_max^2/alpha.
    If theta >= w_max^2/alpha the rate saturates (trapezoid):
        t = theta / w_max + w_max / alpha
    otherwise the rate peaks at sqrt(theta*alpha) (triangle):
        t = 2 * sqrt(theta / alpha).
    The paper's t_omega is the sum over a pi turn and a pi/2 turn: its first case
    3*pi/(2w) + 2w/alpha is two trapezoids, its second sqrt(2 pi/alpha) +
    sqrt(4 pi/alpha) two triangles. Its case condition "alpha > pi^2/w" mixes
    units; the consistent condition is per turn, theta >= w^2/alpha, used here.
    """
    theta = abs(theta)
    if theta <= 0.0:
        return 0.0
    if theta >= w_max * w_max / alpha:
        return theta / w_max + w_max / alpha
    return 2.0 * math.sqrt(theta / alpha)


def steering_time(limits: VehicleLimits, angles: Sequence[float]) -> float:
    """t_omega: total time of the steering manoeuvres (see `turn_time`)."""
    return sum(turn_time(a, limits.w_max, limits.alpha_max) for a in angles)


def safe_distance(
    v_o: float, d_o: float, limits: VehicleLimits, t_omega: float, d_p: float
) -> float:
    """d_s of paper 3.5 (m)."""
    a = limits.a_max
    return (
        v_o * ((limits.v_max + v_o) / a + t_omega + math.sqrt(2.0 * d_o / a))
        + (limits.v_max**2 + v_o**2) / (2.0 * a)
        + abs(d_p)
    )


@dataclass(frozen=True)
class DangerZone:
    """The regions ahead of one moving obstacle, moving with it."""

    x: float
    y: float
    vx: float
    vy: float
    core: float  # its circle grown by the AUV's body radius and margin
    d_s: float
    ahead: float  # length of the forward segment (m)
    risk_band: float

    def gap(self, px: Array | float, py: Array | float, t: Array | float = 0.0) -> Array:
        """Signed distance to the danger region at time t (<= 0 inside)."""
        speed = math.hypot(self.vx, self.vy)
        rx = np.asarray(px) - (self.x + self.vx * np.asarray(t))
        ry = np.asarray(py) - (self.y + self.vy * np.asarray(t))
        if speed <= 1e-9:  # not moving: no forward space, only its circle
            return np.hypot(rx, ry) - self.core
        ux, uy = self.vx / speed, self.vy / speed
        s = rx * ux + ry * uy
        lat = ry * ux - rx * uy
        spine = np.hypot(s - np.clip(s, 0.0, self.ahead), lat)
        forward = np.where(s >= 0.0, spine - self.d_s, np.inf)
        return np.minimum(forward, np.hypot(rx, ry) - self.core)

    def boundary_gap(self, px: float, py: float) -> float:
        """`gap` for one point now, in plain floats (called every cycle)."""
        speed = math.hypot(self.vx, self.vy)
        rx, ry = px - self.x, py - self.y
        core = math.hypot(rx, ry) - self.core
        if speed <= 1e-9:
            return core
        ux, uy = self.vx / speed, self.vy / speed
        s = rx * ux + ry * uy
        if s < 0.0:
            return core
        lat = ry * ux - rx * uy
        spine = math.hypot(s - min(s, self.ahead), lat)
        return min(spine - self.d_s, core)

    def in_danger(
        self, px: Array | float, py: Array | float, t: Array | float = 0.0
    ) -> NDArray[np.bool_]:
        return self.gap(px, py, t) < 0.0

    def in_risk(self, px: float, py: float) -> bool:
        """Inside the risk region now."""
        return self.boundary_gap(px, py) < self.risk_band


def danger_zone(
    obstacle: ObstacleTrack, limits: VehicleLimits, cfg: PlannerConfig, t_omega: float | None = None
) -> DangerZone:
    """Regions of one obstacle; d_s from the paper's formula, capped by d_s_max_m."""
    v_o = math.hypot(obstacle.vx, obstacle.vy)
    d_o = 2.0 * obstacle.radius
    t_w = steering_time(limits, cfg.maneuver_angles) if t_omega is None else t_omega
    d_s = min(safe_distance(v_o, d_o, limits, t_w, cfg.d_p_m), cfg.d_s_max_m)
    core = obstacle.radius + cfg.body_radius_m + cfg.dynamic_margin_m
    return DangerZone(
        obstacle.x,
        obstacle.y,
        obstacle.vx,
        obstacle.vy,
        core,
        max(d_s, core),
        v_o * cfg.dagrrt_ahead_s,
        cfg.dagrrt_risk_band_m,
    )


def _safe_along(zones: Sequence[DangerZone], px: Array, py: Array, t: Array) -> NDArray[np.bool_]:
    return _min_gap(zones, px, py, t) >= 0.0


def _min_gap(zones: Sequence[DangerZone], px: Array, py: Array, t: Array) -> Array:
    """Signed distance to the nearest danger region, each point at its own time."""
    g = zones[0].gap(px, py, t)
    for z in zones[1:]:  # a handful of obstacles; all points of each at once
        g = np.minimum(g, z.gap(px, py, t))
    return g


def dagrrt(
    chart: GridMap,
    start: Point,
    goal: Point,
    zones: Sequence[DangerZone],
    limits: VehicleLimits,
    cfg: PlannerConfig,
    rng: np.random.Generator,
) -> SearchResult:
    """Search guidance points leading from `start` round the danger regions of `zones`."""
    v_ref = limits.v_max * cfg.dagrrt_speed_factor
    margin = cfg.rrt_margin_m
    root_margin = min(margin, cfg.body_radius_m + cfg.static_margin_m)
    static_ok = static_edge_test(chart, margin, root_margin)
    gx, gy = goal
    n_check = max(2, int(math.ceil(cfg.dagrrt_check_m / max(0.5 * cfg.rrt_step_m, 0.5))) + 1)
    frac = np.linspace(0.0, 1.0, n_check)[None, :]

    escape = 0.25 * cfg.rrt_step_m

    def edge_ok(
        x0: Array, y0: Array, x1: Array, y1: Array, parent: NDArray[np.intp], pc: Array, nc: Array
    ) -> NDArray[np.bool_]:
        # The new node and the edge's midpoint, each at the time it is reached, must be
        # outside danger; or, for a parent already inside (the AUV may start there when
        # an obstacle shows up close), the node must lead out: a clearly larger gap.
        n = x0.shape[0]
        g = _min_gap(
            zones,
            np.concatenate([x1, 0.5 * (x0 + x1), x0]),
            np.concatenate([y1, 0.5 * (y0 + y1), y0]),
            np.concatenate([nc, 0.5 * (pc + nc), pc]) / v_ref,
        )
        g_new, g_mid, g_par = g[:n], g[n : 2 * n], g[2 * n :]
        ok = ((g_new >= 0.0) & (g_mid >= 0.0)) | ((g_par < 0.0) & (g_new > g_par + escape))
        if ok.any():
            idx = np.nonzero(ok)[0]
            ok[idx] = static_ok(x0[idx], y0[idx], x1[idx], y1[idx], parent[idx], pc[idx], nc[idx])
        return ok

    def accept(x: Array, y: Array, cost: Array) -> NDArray[np.bool_]:
        dx = gx - x
        dy = gy - y
        dist = np.hypot(dx, dy)
        length = np.minimum(dist, cfg.dagrrt_check_m)
        scale = np.where(dist > 1e-9, length / np.maximum(dist, 1e-9), 0.0)
        ex, ey = x + dx * scale, y + dy * scale
        px = x[:, None] + (ex - x)[:, None] * frac
        py = y[:, None] + (ey - y)[:, None] * frac
        pt = (cost[:, None] + length[:, None] * frac) / v_ref
        ok = _safe_along(zones, px, py, pt).all(axis=1)
        if ok.any():
            idx = np.nonzero(ok)[0]
            ok[idx] = chart.segments_free(x[idx], y[idx], ex[idx], ey[idx], margin)
        return ok

    # The AUV itself may already be acceptable: nothing to avoid on its way.
    sx, sy = np.array([start[0]]), np.array([start[1]])
    if accept(sx, sy, np.zeros(1))[0]:
        return SearchResult(True, (), np.array([start], dtype=float))

    reach = max(z.d_s + z.ahead for z in zones) + 2.0 * cfg.rrt_step_m
    box = (
        max(0.0, start[0] - reach),
        max(0.0, start[1] - reach),
        min(chart.width, start[0] + reach),
        min(chart.height, start[1] + reach),
    )
    grown = rrt.grow(
        start,
        box,
        goal,
        rng,
        step=cfg.rrt_step_m,
        goal_bias=cfg.rrt_goal_bias,
        max_iterations=cfg.dagrrt_max_iterations,
        batch=cfg.rrt_batch,
        edge_ok=edge_ok,
        accept=accept,
    )
    edges = grown.tree.edges()
    n_nodes = grown.tree.nodes.shape[0]
    if grown.found < 0:
        return SearchResult(False, edges=edges, iterations=grown.iterations, nodes=n_nodes)
    idx = grown.tree.path_indices(grown.found)
    path = grown.tree.nodes[idx]
    times = grown.tree.costs[idx] / v_ref
    n_seg = 9
    seg = np.linspace(0.0, 1.0, n_seg)[None, :]

    def free_from(ax: float, ay: float, anchor: int, qx: Array, qy: Array) -> NDArray[np.bool_]:
        # static sight, and the straight shortcut stays out of danger when flown at v_ref
        m = root_margin if anchor == 0 else margin
        ok = chart.segments_free(ax, ay, qx, qy, m)
        length = np.hypot(qx - ax, qy - ay)
        px = ax + (qx - ax)[:, None] * seg
        py = ay + (qy - ay)[:, None] * seg
        pt = times[anchor] + length[:, None] * seg / v_ref
        return ok & _safe_along(zones, px, py, pt).all(axis=1)

    keep = rrt.key_points(path, free_from)
    guidance = tuple((float(path[i, 0]), float(path[i, 1])) for i in keep)
    return SearchResult(True, guidance, path, edges, grown.iterations, n_nodes)
