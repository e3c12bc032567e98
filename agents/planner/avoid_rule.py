"""The avoid-to-the-right rule between AUVs (paper 4.1, 4.2).

Space division round the AUV: beyond R_s another AUV is ignored; inside R_s its
predicted path enters the clearance term; inside R_a the rule applies; inside
R_d is a collision (inadmissible in the DWA).

Base avoidance direction for neighbour i: the bearing to it rotated clockwise
by delta_theta_av, wrapped to (-pi, pi]:  phi_n_i = wrap(theta_ao_i - delta).

Several neighbours (Figure 8): the paper picks the candidate "largest in the
clockwise direction", written as the candidate closest (in wrapped angular
distance) to phi_rb, the reversed bow direction. Its printed phi_rb has
``-phi_a`` for phi_a < 0, which is a reflection, not a reversal; we read both
branches as the stern direction phi_a + pi. Measured clockwise from the bow, the
candidate nearest the stern is the most clockwise one on the right-hand side.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from world.geometry import wrap_angle

Array = NDArray[np.float64]


def base_directions(x: float, y: float, nx: Array, ny: Array, delta: float) -> Array:
    """phi_n_i: bearing to each neighbour rotated clockwise by delta, wrapped."""
    return np.asarray(wrap_angle(np.arctan2(ny - y, nx - x) - delta))


def stern_direction(phi: float) -> float:
    """phi_rb: the reversed bow direction."""
    return float(wrap_angle(phi + np.pi))


def pick_direction(candidates: Array, phi: float) -> float:
    """Figure 8: the candidate nearest the stern direction (the most clockwise one)."""
    gap = np.abs(np.asarray(wrap_angle(candidates - stern_direction(phi))))
    return float(candidates[int(np.argmin(gap))])


def avoidance_direction(
    x: float,
    y: float,
    phi: float,
    v: float,
    nx: Array,
    ny: Array,
    nvx: Array,
    nvy: Array,
    r_a: float,
    delta: float,
    only_closing: bool,
) -> float | None:
    """phi_ob for the neighbours inside R_a (None when the rule does not apply).

    A handful of neighbours at most, once per cycle: plain floats are cheaper
    than numpy calls on arrays of length 1-4 here.
    """
    vx, vy = v * math.cos(phi), v * math.sin(phi)
    stern = stern_direction(phi)
    best: float | None = None
    best_gap = math.inf
    r_a2 = r_a * r_a
    for px, py, pvx, pvy in zip(nx.tolist(), ny.tolist(), nvx.tolist(), nvy.tolist(), strict=True):
        rx, ry = px - x, py - y
        if rx * rx + ry * ry > r_a2:
            continue
        if only_closing and rx * (pvx - vx) + ry * (pvy - vy) >= 0.0:
            continue
        cand = float(wrap_angle(math.atan2(ry, rx) - delta))
        gap = abs(float(wrap_angle(cand - stern)))
        if gap < best_gap:
            best, best_gap = cand, gap
    return best
