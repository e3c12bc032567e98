"""The earliest ring the swarm can close: base point, potential points and who fills them.

The paper's base point is the slowest AUV's earliest encounter point with the
predicted target track (5.2.2). It ignores that each AUV has to reach its own
potential point, r_h away from the base point and on a given side, before the
target arrives there: an AUV behind an equally fast target can never reach
the base point in time, yet it can hold the rear slot, and an AUV ahead may
reach the base point but not the far-side slot. This module picks the earliest
track point P_k for which every AUV can be matched to its own potential point
no later than `arrival_margin_s` before the target reaches P_k, with every
point in open water. Feasibility is a perfect matching in the bipartite graph
"AUV i can reach point j in time", checked with scipy's linear_sum_assignment.
If no such ring exists for all AUVs, the most hopeless AUV is left out (while
at least `min_ring_auvs` remain): a slot it would never fill leaves a gap.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from agents.hunting.formation import potential_points
from agents.hunting.intercept import reach_times
from world.kinematics import VehicleLimits

Array = NDArray[np.float64]
Clearance = Callable[[Array, Array], Array]

# Reach times evaluated per block of track points (AUVs x points x slots): ~8 MB.
REACH_BLOCK = 1 << 20


@dataclass(frozen=True)
class Ring:
    """A ring the AUVs `members` (indices into the states given) can close in time."""

    index: int  # track index of the base point
    base: tuple[float, float]
    heading: float
    points: Array  # (m, 2)
    members: tuple[int, ...]  # row indices of the AUVs that take part
    reach: Array  # (m_members, m) reach times of the members to the points (s)
    slack: float  # time until the target is at the base point, less the margin (s)


def track_headings(px: Array, py: Array) -> Array:
    """Heading of the predicted track at each point (forward differences, last repeated)."""
    if px.size < 2:
        return np.zeros(px.size)
    h = np.arctan2(np.diff(py), np.diff(px))
    return np.append(h, h[-1])


def _matching_exists(allowed: NDArray[np.bool_]) -> bool:
    rows, cols = linear_sum_assignment(~allowed)
    return bool(allowed[rows, cols].all()) and rows.size == allowed.shape[0]


def earliest_ring(
    states: Array,
    track_ts: Array,
    px: Array,
    py: Array,
    now: float,
    r_h: float,
    margin_s: float,
    limits: VehicleLimits,
    clearance: Clearance | None = None,
    slot_clearance_m: float = 0.0,
    min_members: int = 3,
    headings: Array | None = None,
) -> Ring | None:
    """The earliest feasible ring (see module docstring), or None if there is none."""
    states = np.atleast_2d(np.asarray(states, float))
    n = states.shape[0]
    heads = track_headings(px, py) if headings is None else np.asarray(headings, float)
    members = list(range(n))
    while members:
        ring, worst = _earliest_for(
            states[members],
            track_ts,
            px,
            py,
            heads,
            now,
            r_h,
            margin_s,
            limits,
            clearance,
            slot_clearance_m,
        )
        if ring is not None:
            return Ring(
                ring.index,
                ring.base,
                ring.heading,
                ring.points,
                tuple(members[i] for i in ring.members),
                ring.reach,
                ring.slack,
            )
        if len(members) <= min_members or worst is None:
            return None
        members.pop(worst)
    return None


def _earliest_for(
    states: Array,
    track_ts: Array,
    px: Array,
    py: Array,
    heads: Array,
    now: float,
    r_h: float,
    margin_s: float,
    limits: VehicleLimits,
    clearance: Clearance | None,
    slot_clearance_m: float,
) -> tuple[Ring | None, int | None]:
    """Earliest ring with exactly these AUVs; else (None, index of the most hopeless AUV).

    Reach times are computed only for usable track points, a block of them at a time
    in track order, and the search stops at the first block with a ring: with N AUVs
    a block is N x points x N times, and a ring found early needs no later block.
    Every value is what one array over all points gives (each is elementwise).
    """
    m = states.shape[0]
    slack = track_ts - now - margin_s  # (K,)
    ang = heads[:, None] + 2.0 * np.pi * np.arange(m)[None, :] / m  # (K, m)
    qx = px[:, None] + r_h * np.cos(ang)
    qy = py[:, None] + r_h * np.sin(ang)
    usable = slack >= 0.0
    if clearance is not None and slot_clearance_m > 0.0:
        usable &= (clearance(qx, qy) >= slot_clearance_m).all(axis=1)
    ks = np.flatnonzero(usable)
    if not ks.size:
        return None, None
    block = max(1, REACH_BLOCK // (m * m))
    lateness = np.full(m, np.inf)  # per AUV, its best lateness over usable points so far
    for start in range(0, ks.size, block):
        kb = ks[start : start + block]
        reach = reach_times(states, qx[kb].ravel(), qy[kb].ravel(), limits).reshape(m, -1, m)
        allowed = reach <= slack[kb][None, :, None]
        # Hall's condition for single vertices: a cheap filter before the matching.
        candidates = allowed.any(axis=2).all(axis=0) & allowed.any(axis=0).all(axis=1)
        for j in np.flatnonzero(candidates):
            if _matching_exists(allowed[:, j, :]):
                k = int(kb[j])
                pts = potential_points((float(px[k]), float(py[k])), float(heads[k]), r_h, m)
                return (
                    Ring(
                        k,
                        (float(px[k]), float(py[k])),
                        float(heads[k]),
                        pts,
                        tuple(range(m)),
                        reach[:, j, :],
                        float(slack[k]),
                    ),
                    None,
                )
        late = (reach - slack[kb][None, :, None]).min(axis=2).min(axis=1)
        lateness = np.minimum(lateness, late)
    # The most hopeless AUV: the one whose best lateness over usable points is worst.
    return None, int(np.argmax(lateness))
