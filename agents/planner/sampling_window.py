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
