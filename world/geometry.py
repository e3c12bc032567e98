"""Small angle and vector helpers shared by the world and the agents.

Conventions used everywhere in the project: x points east, y north, headings
are measured counter-clockwise from the x axis in radians, wrapped to (-pi, pi].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * np.pi


def wrap_angle(a: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles to (-pi, pi]; works on scalars and arrays."""
    w = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), TWO_PI)
    return float(w) if np.ndim(w) == 0 else w


def angle_diff(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64] | float:
    """Signed smallest difference a - b, wrapped to (-pi, pi]."""
    return wrap_angle(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))


def bearing(x0: ArrayLike, y0: ArrayLike, x1: ArrayLike, y1: ArrayLike) -> NDArray[np.float64]:
    """Bearing of (x1, y1) seen from (x0, y0)."""
    return np.arctan2(np.asarray(y1) - np.asarray(y0), np.asarray(x1) - np.asarray(x0))
