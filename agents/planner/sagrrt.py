"""SAGRRT (paper 3.4): guidance points out of static traps.

When the sampling window flags a trap, an RRT grows from the AUV until a node
has a free straight line to the global goal; that node is the local goal and
the tree path to it, pruned by the key-point rule of Figure 4, gives the
guidance points the DWA steers to in turn.

Edges and sight lines keep `rrt_margin_m` of clearance, except those leaving
the AUV itself: the DWA may have brought it closer than that to a wall (it only
keeps body radius + static margin), and a search must still be able to start.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from agents.planner import rrt
from agents.planner.config import PlannerConfig
from world.gridmap import GridMap

Array = NDArray[np.float64]
Point = tuple[float, float]


@dataclass(frozen=True, eq=False)
class SearchResult:
    """Outcome of one RRT search: guidance points (key points, ending at the local goal)."""

    found: bool
    guidance: tuple[Point, ...] = ()
    path: Array = field(default_factory=lambda: np.zeros((0, 2)))
    edges: Array = field(default_factory=lambda: np.zeros((0, 4)))
    iterations: int = 0
    nodes: int = 0


def sample_box(chart: GridMap, a: Point, b: Point, margin: float) -> tuple[float, ...]:
    """Box round two points grown by margin, clipped to the map."""
    x_lo = max(0.0, min(a[0], b[0]) - margin)
    y_lo = max(0.0, min(a[1], b[1]) - margin)
    x_hi = min(chart.width, max(a[0], b[0]) + margin)
    y_hi = min(chart.height, max(a[1], b[1]) + margin)
    return x_lo, y_lo, x_hi, y_hi


def static_edge_test(chart: GridMap, margin: float, root_margin: float) -> rrt.EdgeTest:
    """Line of sight with `margin`, or `root_margin` for edges leaving the root."""

    def edge_ok(
        x0: Array,
        y0: Array,
        x1: Array,
        y1: Array,
        parent: NDArray[np.intp],
        parent_cost: Array,
        new_cost: Array,
    ) -> NDArray[np.bool_]:
        out = np.empty(x0.shape[0], dtype=bool)
        root = parent == 0
        if root.any():
            out[root] = chart.segments_free(x0[root], y0[root], x1[root], y1[root], root_margin)
        rest = ~root
        if rest.any():
            out[rest] = chart.segments_free(x0[rest], y0[rest], x1[rest], y1[rest], margin)
        return out

    return edge_ok


def static_sight_test(chart: GridMap, margin: float, root_margin: float) -> rrt.SightTest:
    def free_from(ax: float, ay: float, anchor: int, qx: Array, qy: Array) -> NDArray[np.bool_]:
        return chart.segments_free(ax, ay, qx, qy, root_margin if anchor == 0 else margin)

    return free_from


def sagrrt(
    chart: GridMap, start: Point, goal: Point, cfg: PlannerConfig, rng: np.random.Generator
) -> SearchResult:
    """Search guidance points from `start` to a node that sees `goal`."""
    margin = cfg.rrt_margin_m
    root_margin = min(margin, cfg.body_radius_m + cfg.static_margin_m)
    gx, gy = goal

    def accept(x: Array, y: Array, cost: Array) -> NDArray[np.bool_]:
        return chart.segments_free(x, y, gx, gy, margin)

    grown = rrt.grow(
        start,
        sample_box(chart, start, goal, cfg.rrt_sample_margin_m),
        goal,
        rng,
        step=cfg.rrt_step_m,
        goal_bias=cfg.rrt_goal_bias,
        max_iterations=cfg.rrt_max_iterations,
        batch=cfg.rrt_batch,
        edge_ok=static_edge_test(chart, margin, root_margin),
        accept=accept,
    )
    edges = grown.tree.edges()
    if grown.found < 0:
        return SearchResult(
            False, edges=edges, iterations=grown.iterations, nodes=grown.tree.nodes.shape[0]
        )
    path = grown.tree.path_to(grown.found)
    keep = rrt.key_points(path, static_sight_test(chart, margin, root_margin))
    guidance = tuple((float(path[i, 0]), float(path[i, 1])) for i in keep)
    return SearchResult(True, guidance, path, edges, grown.iterations, grown.tree.nodes.shape[0])
