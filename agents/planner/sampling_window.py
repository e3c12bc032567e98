"""The obstacle sampling window (paper 3.3): is the way ahead a trap?

Rays at bearings within +-theta_r of the heading, each of length rho, are cast
on the chart. l_oi = 1 when ray i meets an obstacle; F_a = 1 when every ray
does (the printed sum over |l_oi - 1| is zero): whichever way the AUV turns
within the window it meets a wall within rho, the situation where plain DWA
stagnates, so SAGRRT is asked for guidance points.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agents.planner.field import ClearanceLookup
from world.gridmap import GridMap

Array = NDArray[np.float64]


def ray_angles(phi: float, theta_r: float, n_rays: int) -> Array:
    """Bearings of the sampling lines, evenly spread over [phi - theta_r, phi + theta_r]."""
    return phi + np.linspace(-theta_r, theta_r, n_rays)


def trap_flag(
    chart: GridMap, x: float, y: float, phi: float, theta_r: float, rho: float, n_rays: int
) -> tuple[bool, Array, Array]:
    """(F_a, ray bearings, free length of each ray)."""
    angles = ray_angles(phi, theta_r, n_rays)
    ranges = chart.raycast(x, y, angles, rho)
    return bool(np.all(ranges < rho)), angles, ranges


class SamplingWindow:
    """`trap_flag` for one chart and config, on the planner's clearance lookup.

    Same rays and half-cell sampling as `GridMap.raycast` (a ray hits where the
    clearance is 0: obstacle cells and outside the map), with the point offsets
    precomputed; when the AUV's own clearance exceeds rho no ray can hit.
    """

    def __init__(
        self, lookup: ClearanceLookup, resolution: float, theta_r: float, rho: float, n_rays: int
    ) -> None:
        self._lookup = lookup
        self._offsets = np.linspace(-theta_r, theta_r, n_rays)
        step = 0.5 * resolution
        self._s = np.minimum(np.arange(1, int(np.ceil(rho / step)) + 1, dtype=float) * step, rho)
        self._rho = rho
        self._far = rho + np.sqrt(2.0) * resolution

    def __call__(self, x: float, y: float, phi: float) -> tuple[bool, Array, Array]:
        angles = phi + self._offsets
        if self._lookup.point(x, y) > self._far:
            return False, angles, np.full(angles.shape, self._rho)
        # Same points as x + cos * s (addition commutes), without fresh lookup buffers.
        hit = (
            self._lookup.at_offset(
                x, y, np.cos(angles)[:, None] * self._s, np.sin(angles)[:, None] * self._s
            )
            <= 0.0
        )
        any_hit = hit.any(axis=1)
        ranges = np.where(any_hit, self._s[np.argmax(hit, axis=1)], self._rho)
        return bool(any_hit.all()), angles, ranges
