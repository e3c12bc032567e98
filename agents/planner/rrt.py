"""A bounded, seeded, batch-vectorised RRT and the key-point rule of Figure 4.

The tree grows from the AUV. Each search step draws a batch of points (the
goal with probability goal_bias), finds every point's nearest node with one
vectorised distance computation over the node array, steers one step towards
it, and checks all the new edges with one vectorised line-of-sight call. New
nodes do not connect to each other within a batch, so this is plain RRT with
the collision checks batched; it stays deterministic for a given generator.
The search stops at the first new node the caller's `accept` test passes, or
after `max_iterations` sampled points: no clocks, a bound the caller chooses.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Point = tuple[float, float]

# edge_ok(x0, y0, x1, y1, parent_index, parent_cost, new_cost) -> bool per new node
EdgeTest = Callable[[Array, Array, Array, Array, NDArray[np.intp], Array, Array], NDArray[np.bool_]]
# accept(x, y, cost) -> bool per node
NodeTest = Callable[[Array, Array, Array], NDArray[np.bool_]]
# free_from(ax, ay, anchor_index, qx, qy) -> bool per target
SightTest = Callable[[float, float, int, Array, Array], NDArray[np.bool_]]


@dataclass(frozen=True, eq=False)
class Tree:
    """Nodes (n, 2), parent indices (root: -1) and path lengths from the root."""

    nodes: Array
    parents: NDArray[np.intp]
    costs: Array

    def path_to(self, i: int) -> Array:
        """Node coordinates from the root to node i, (k, 2)."""
        idx = []
        while i >= 0:
            idx.append(i)
            i = int(self.parents[i])
        return self.nodes[idx[::-1]]

    def path_indices(self, i: int) -> list[int]:
        idx = []
        while i >= 0:
            idx.append(i)
            i = int(self.parents[i])
        return idx[::-1]

    def edges(self) -> Array:
        """(n - 1, 4) segments x0, y0, x1, y1 for drawing."""
        child = np.arange(1, self.nodes.shape[0])
        par = self.parents[1:]
        return np.concatenate([self.nodes[par], self.nodes[child]], axis=1)


@dataclass(frozen=True)
class GrowResult:
    tree: Tree
    found: int  # node index accepted, -1 if none
    iterations: int  # points sampled


def grow(
    start: Point,
    box: tuple[float, float, float, float],
    goal: Point,
    rng: np.random.Generator,
    *,
    step: float,
    goal_bias: float,
    max_iterations: int,
    batch: int,
    edge_ok: EdgeTest,
    accept: NodeTest,
) -> GrowResult:
    """Grow until a node passes `accept` or the iteration bound is spent.

    box = (x_lo, y_lo, x_hi, y_hi) is where random points are drawn.
    """
    cap = max_iterations + 1
    nodes = np.empty((cap, 2))
    parents = np.empty(cap, dtype=np.intp)
    costs = np.empty(cap)
    nodes[0] = start
    parents[0] = -1
    costs[0] = 0.0
    n = 1
    lo = np.array(box[:2], dtype=float)
    span = np.array(box[2:], dtype=float) - lo
    g = np.asarray(goal, dtype=float)
    it = 0
    found = -1
    while it < max_iterations and found < 0:
        k = min(batch, max_iterations - it)
        it += k
        samples = lo + rng.random((k, 2)) * span
        to_goal = rng.random(k) < goal_bias
        if to_goal.any():
            samples[int(np.argmax(to_goal))] = g  # one goal sample per batch is enough
        dx = samples[:, 0, None] - nodes[None, :n, 0]
        dy = samples[:, 1, None] - nodes[None, :n, 1]
        d2 = dx * dx + dy * dy
        near = np.argmin(d2, axis=1)
        dist = np.sqrt(d2[np.arange(k), near])
        moving = dist > 1e-9
        if not moving.any():
            continue
        near = near[moving]
        dist = dist[moving]
        base = nodes[near]
        frac = np.minimum(1.0, step / dist)
        new = base + (samples[moving] - base) * frac[:, None]
        new_cost = costs[near] + dist * frac
        ok = edge_ok(base[:, 0], base[:, 1], new[:, 0], new[:, 1], near, costs[near], new_cost)
        if not ok.any():
            continue
        new, near, new_cost = new[ok], near[ok], new_cost[ok]
        m = new.shape[0]
        nodes[n : n + m] = new
        parents[n : n + m] = near
        costs[n : n + m] = new_cost
        hit = accept(new[:, 0], new[:, 1], new_cost)
        if hit.any():
            found = n + int(np.argmax(hit))
        n += m
    tree = Tree(nodes[:n].copy(), parents[:n].copy(), costs[:n].copy())
    return GrowResult(tree, found, it)


def key_points(path: Array, free_from: SightTest) -> list[int]:
    """Figure 4: indices (excluding the start) of the guide points worth keeping.

    From an anchor (first the start), the segments to the following points
    are checked in turn; while anchor -> P(i+1) is free, P(i) is redundant.
    The first P(i) whose successor cannot be reached straight from the anchor
    is a key point and becomes the new anchor. The last point is always kept.
    All segments from one anchor are checked in one vectorised call.
    """
    n = path.shape[0]
    if n <= 1:
        return []
    keep: list[int] = []
    anchor = 0
    while anchor < n - 1:
        targets = np.arange(anchor + 2, n)
        if targets.size == 0:
            break
        free = free_from(
            float(path[anchor, 0]),
            float(path[anchor, 1]),
            anchor,
            path[targets, 0],
            path[targets, 1],
        )
        blocked = np.nonzero(~free)[0]
        if blocked.size == 0:
            break
        key = int(targets[blocked[0]]) - 1
        keep.append(key)
        anchor = key
    keep.append(n - 1)
    return keep
