"""Which AUV goes to which potential point (paper 5.2.3, plus an optimal option).

Polar order (the paper): polar angles about P_h with the target's heading
as 0 and clockwise positive; AUVs sorted ascending are matched in order with
the points. The points T_i, though, are placed counter-clockwise
(phi_d + (i-1) 2pi/m), so matching A_1..A_m with T_1..T_m literally pairs a
clockwise sequence with a counter-clockwise one: neighbouring AUVs are sent
to opposite sides and their paths cross. We therefore sort the points by the
same clockwise polar angle (T_1, T_m, T_{m-1}, ..., T_2) and match the two
clockwise sequences, which keeps every AUV's neighbours its neighbours. Any
cyclic shift of that matching also preserves the order; the paper's fixed
phase (first AUV -> T_1) is shift 0, and by default we take the shift with
the least total angular travel round the circle (config `polar_best_shift`).

Optimal: the bottleneck assignment minimising the latest arrival time
(threshold search over the cost matrix, feasibility by linear_sum_assignment),
then the least total arrival time among the bottleneck-optimal ones.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from agents.hunting.intercept import reach_times
from world.kinematics import VehicleLimits

Array = NDArray[np.float64]
IntArray = NDArray[np.int_]

TWO_PI = 2.0 * np.pi


def clockwise_angle(xy: ArrayLike, base_xy: tuple[float, float], heading: float) -> Array:
    """Polar angle in [0, 2 pi) about base_xy, 0 along `heading`, clockwise positive."""
    p = np.asarray(xy, float).reshape(-1, 2)
    ccw = np.arctan2(p[:, 1] - base_xy[1], p[:, 0] - base_xy[0])
    return np.mod(heading - ccw, TWO_PI)


def polar_assignment(
    auv_xy: ArrayLike,
    base_xy: tuple[float, float],
    heading: float,
    m: int,
    best_shift: bool = True,
) -> IntArray:
    """Point index (into T_1..T_m, i.e. 0..m-1) for each AUV by clockwise polar order.

    Order-preserving: the k-th AUV clockwise from the heading gets the
    (k + shift)-th point clockwise. Ties in angle keep the input order.
    """
    theta_a = clockwise_angle(auv_xy, base_xy, heading)
    n = theta_a.size
    if n > m:
        raise ValueError(f"{n} AUVs for only {m} potential points")
    order = np.argsort(theta_a, kind="stable")  # AUV indices, clockwise
    cw_points = np.concatenate(([0], np.arange(m - 1, 0, -1)))  # T_1, T_m, ..., T_2
    theta_p = np.mod(-TWO_PI * cw_points / m, TWO_PI)  # their clockwise angles (ascending)
    shifts = np.arange(m) if best_shift else np.array([0])
    slots = (np.arange(n)[None, :] + shifts[:, None]) % m  # (S, n) clockwise slot per AUV
    travel = np.abs(np.angle(np.exp(1j * (theta_a[order][None, :] - theta_p[slots]))))
    best = int(np.argmin(travel.sum(axis=1)))  # argmin takes the first: shift 0 on ties
    out = np.empty(n, dtype=int)
    out[order] = cw_points[slots[best]]
    return out


def _perfect_matching_exists(allowed: NDArray[np.bool_]) -> bool:
    rows, cols = linear_sum_assignment((~allowed).astype(float))
    return bool(allowed[rows, cols].all())


def bottleneck_assignment(cost: ArrayLike) -> IntArray:
    """Column per row minimising the largest cost, then the total cost (rows <= columns)."""
    c = np.asarray(cost, float)
    n, m = c.shape
    if n > m:
        raise ValueError(f"{n} rows for only {m} columns")
    if n == 0:
        return np.zeros(0, dtype=int)
    levels = np.unique(c)
    lo, hi = 0, levels.size - 1  # the largest level is always feasible
    while lo < hi:
        mid = (lo + hi) // 2
        if _perfect_matching_exists(c <= levels[mid]):
            hi = mid
        else:
            lo = mid + 1
    threshold = levels[lo]
    span = float(np.max(np.abs(c))) if np.isfinite(c).all() else 1.0
    big = (span + 1.0) * (n + 1)  # dearer than any assignment within the threshold
    rows, cols = linear_sum_assignment(np.where(c <= threshold, c, big))
    out = np.empty(n, dtype=int)
    out[rows] = cols
    return out


def assignment_cost(cost: ArrayLike, cols: ArrayLike) -> tuple[float, float]:
    """(latest arrival, total arrival) of an assignment: row r goes to column cols[r]."""
    c = np.asarray(cost, float)
    picked = c[np.arange(c.shape[0]), np.asarray(cols, int)]
    return float(picked.max(initial=0.0)), float(picked.sum())


def assign(
    method: str,
    auv_states: ArrayLike,
    base_xy: tuple[float, float],
    heading: float,
    points: ArrayLike,
    limits: VehicleLimits,
    best_shift: bool = True,
) -> IntArray:
    """Point index per AUV by `method` ('polar' or 'optimal').

    `auv_states` rows are (x, y, phi, v, w); 'optimal' costs are `reach_times`.
    """
    s = np.atleast_2d(np.asarray(auv_states, float))
    pts = np.asarray(points, float).reshape(-1, 2)
    if method == "polar":
        return polar_assignment(s[:, :2], base_xy, heading, pts.shape[0], best_shift)
    if method == "optimal":
        return bottleneck_assignment(reach_times(s, pts[:, 0], pts[:, 1], limits))
    raise ValueError(f"unknown assignment method {method!r}; expected 'polar' or 'optimal'")
