"""The DWA's scoring terms, one small function each (the critics of
`agents.planner.critics` score with them).

Every term maps a raw per-sample quantity to [0, 1] (1 = best) with a fixed,
physically meaningful scale; `normalise` then divides by the sum over the
admissible samples, as classic DWA implementations do, so that a term whose
values barely differ across the window cannot dominate the others.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
_PI = np.pi
_TWO_PI = 2.0 * np.pi


def _closeness(a: Array) -> Array:
    """1 - |a| / pi with a wrapped to (-pi, pi]: 1 for a = 0, 0 for a = pi.

    In place on `a`, a fresh array of the caller's: the values of
    1.0 - abs(pi - mod(pi - a, 2 pi)) / pi, without a temporary per step.
    """
    np.subtract(_PI, a, out=a)
    np.mod(a, _TWO_PI, out=a)
    np.subtract(_PI, a, out=a)
    np.abs(a, out=a)
    a /= _PI
    return np.subtract(1.0, a, out=a)


def heading_score(end_x: Array, end_y: Array, end_phi: Array, gx: float, gy: float) -> Array:
    """1 when the trajectory ends pointing at the goal, 0 when pointing away."""
    off = np.arctan2(gy - end_y, gx - end_x)
    off -= end_phi
    return _closeness(off)


def clearance_score(min_clearance: Array, cap: float) -> Array:
    """Closest approach to anything (m beyond the allowed minimum), saturating at cap."""
    return (min_clearance / cap).clip(0.0, 1.0)


def distance_to_collision_score(free_dist: Array, brake_dist: Array, d_max: float) -> Array:
    """Paper Algorithm 1, line 12: (dist - breakDist) / (d_max - breakDist), clipped to [0, 1].

    dist is the free distance along the trajectory (`free_distance`), breakDist
    the distance a stop from the trajectory's speed needs; a trajectory that
    cannot stop within its free distance scores 0.
    """
    span = np.maximum(d_max - brake_dist, 1e-9)
    return ((free_dist - brake_dist) / span).clip(0.0, 1.0)


def speed_score(v_end: Array, v_desired: float, v_max: float) -> Array:
    """1 at the desired speed (v_max cruising, less when stopping at a final goal)."""
    return 1.0 - np.minimum(np.abs(v_end - v_desired) / v_max, 1.0)


def rule_score(end_phi: Array, direction: float) -> Array:
    """Paper 4.2: closeness of the final heading to the avoidance direction phi_ob.

    The paper scores 2*pi - |delta| (delta wrapped); this is the same order,
    mapped to [0, 1].
    """
    return _closeness(end_phi - direction)


def normalise(score: Array, admissible: NDArray[np.bool_] | Array, weight: float = 1.0) -> Array:
    """weight x score divided by its sum over the admissible set (a bool mask, or the
    same as 0/1 floats), in place: `score` must be the caller's own fresh array.

    The values are weight * (score * (1 / sum)), as written out. Values at
    inadmissible samples are left scaled, not zeroed: the caller discards them,
    and skipping the masking keeps this cheap.
    """
    total = float(np.dot(score, admissible))
    if total <= 0.0:
        score.fill(0.0)
        return score
    score *= 1.0 / total
    score *= weight
    return score
