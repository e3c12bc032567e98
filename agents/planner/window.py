"""The dynamic window (paper 3.2) and its sampling grid.

Traditional DWA only samples what is reachable within one control cycle, so a
rollout can never, e.g., turn hard after first slowing down. The improved
window spans what is reachable over the whole prediction period T:

    v in [max(0, v0 - a*T), min(v_max, v0 + a*T)]
    w in [max(-w_max, w0 - alpha*T), min(w_max, w0 + alpha*T)]

(the paper prints ``w0 + alpha`` for the upper bound; the T is missing).
Each sample is a set-point; the rollout ramps to it at the acceleration limits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from world.kinematics import VehicleLimits

Array = NDArray[np.float64]


def velocity_window(
    v0: float, w0: float, limits: VehicleLimits, span_s: float
) -> tuple[float, float, float, float]:
    """(v_lo, v_hi, w_lo, w_hi) reachable from (v0, w0) within span_s."""
    v_lo = max(0.0, v0 - limits.a_max * span_s)
    v_hi = min(limits.v_max, v0 + limits.a_max * span_s)
    w_lo = max(-limits.w_max, w0 - limits.alpha_max * span_s)
    w_hi = min(limits.w_max, w0 + limits.alpha_max * span_s)
    # A state slightly outside the bounds (e.g. from rounding) must still give a window.
    v_lo, v_hi = min(v_lo, v_hi), max(v_lo, v_hi)
    w_lo, w_hi = min(w_lo, w_hi), max(w_lo, w_hi)
    return v_lo, v_hi, w_lo, w_hi


def window_axes(
    window: tuple[float, float, float, float], n_v: int, n_w: int
) -> tuple[Array, Array]:
    """Evenly spaced speeds (n_v,) and turn rates (n_w,) across the window.

    Zero turn rate is put on the axis when the window contains it, so going
    straight is always a candidate (the regular spacing may step over it).
    """
    v_lo, v_hi, w_lo, w_hi = window
    vs = v_lo + (v_hi - v_lo) * _unit(n_v)
    ws = w_lo + (w_hi - w_lo) * _unit(n_w)
    vs[-1], ws[-1] = v_hi, w_hi
    if w_lo < 0.0 < w_hi:
        ws[np.argmin(np.abs(ws))] = 0.0
    return vs, ws


_UNITS: dict[int, Array] = {}


def _unit(n: int) -> Array:
    """linspace(0, 1, n), computed once per n (read-only)."""
    u = _UNITS.get(n)
    if u is None:
        u = np.linspace(0.0, 1.0, n)
        u.flags.writeable = False
        _UNITS[n] = u
    return u


def sample_window(
    window: tuple[float, float, float, float], n_v: int, n_w: int
) -> tuple[Array, Array]:
    """The n_v x n_w grid of set-points, flattened to (S,) each; sample k = i * n_w + j."""
    vs, ws = window_axes(window, n_v, n_w)
    return np.repeat(vs, n_w), np.tile(ws, n_v)
