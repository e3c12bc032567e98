"""Vehicle kinematics of paper section 2.1, vectorised over vehicles and samples.

The model (with the paper's typo fixed: the heading increment is w*dt):

    phi' = phi + w' * dt
    x'   = x + v' * cos(phi') * dt
    y'   = y + v' * sin(phi') * dt

where v' and w' are the commanded speed and turn rate after the acceleration
limits (a, alpha) and the bounds 0 <= v <= v_max, |w| <= w_max. The world and
the planner use the same functions, so what the planner predicts is exactly
what the world will integrate.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from world.geometry import TWO_PI, wrap_angle

Array = NDArray[np.float64]


@dataclass(frozen=True)
class VehicleLimits:
    """Kinematic bounds of one class of vehicle (SI units)."""

    v_max: float = 2.0  # m/s (paper 2.1; 4 kn ~ 2.058 m/s)
    w_max: float = float(np.pi / 3)  # rad/s (paper 2.1)
    a_max: float = 0.5  # m/s^2 (not in the paper; NOTES.md default)
    alpha_max: float = float(np.pi / 6)  # rad/s^2 (not in the paper; NOTES.md default)

    def braking_distance(self, v: Array | float) -> Array | float:
        """Distance needed to stop from speed v at full deceleration."""
        return np.asarray(v) ** 2 / (2.0 * self.a_max)


def limit_commands(
    v: Array, w: Array, v_cmd: Array, w_cmd: Array, limits: VehicleLimits, dt: float
) -> tuple[Array, Array]:
    """Speeds actually reached after one step of dt towards the commanded ones."""
    v_cmd = np.clip(v_cmd, 0.0, limits.v_max)
    w_cmd = np.clip(w_cmd, -limits.w_max, limits.w_max)
    dv = np.clip(v_cmd - v, -limits.a_max * dt, limits.a_max * dt)
    dw = np.clip(w_cmd - w, -limits.alpha_max * dt, limits.alpha_max * dt)
    return np.clip(v + dv, 0.0, limits.v_max), np.clip(w + dw, -limits.w_max, limits.w_max)


def step(
    x: Array,
    y: Array,
    phi: Array,
    v: Array,
    w: Array,
    v_cmd: Array,
    w_cmd: Array,
    limits: VehicleLimits,
    dt: float,
) -> tuple[Array, Array, Array, Array, Array]:
    """Advance every vehicle by one step of dt; returns new (x, y, phi, v, w)."""
    v1, w1 = limit_commands(
        np.asarray(v, float),
        np.asarray(w, float),
        np.asarray(v_cmd, float),
        np.asarray(w_cmd, float),
        limits,
        dt,
    )
    phi1 = wrap_angle(np.asarray(phi, float) + w1 * dt)
    x1 = np.asarray(x, float) + v1 * np.cos(phi1) * dt
    y1 = np.asarray(y, float) + v1 * np.sin(phi1) * dt
    return x1, y1, np.asarray(phi1, float), v1, w1


def ramp(start: float, target: Array, max_change: Array) -> Array:
    """Speed (or turn rate) after each step when ramping from `start` to each target.

    `target` (S,) holds already bounded set-points, `max_change` (1, H) the largest
    change reachable after each step (rate limit * dt * step number): (S, H).
    `command_profiles` (and so `rollout`) is built on it.

    The change is the difference clipped to +-max_change: the same bits as
    sign(d) * min(|d|, max_change) (negation is exact), in half the numpy calls.
    """
    d = target[:, None] - start
    return start + d.clip(-max_change, max_change)


def step_one(
    x: float,
    y: float,
    phi: float,
    v: float,
    w: float,
    v_cmd: float,
    w_cmd: float,
    limits: VehicleLimits,
    dt: float,
) -> tuple[float, float, float, float, float]:
    """`step` for a single vehicle in plain floats (the target): same operations, same bits.

    A one-element `step` is a dozen numpy calls (about 25 us against 2 us here, a few
    per cent of a Table 1 run); here min(max()) is np.clip's comparison (NaN and signed
    zeros included), % is np.mod's floor modulo, and math.cos/math.sin are the C
    library's, which numpy's float64 cos/sin call too. tests/test_kinematics.py
    checks it against `step` on a one-vehicle array, bit for bit.
    """
    v_cmd = min(max(v_cmd, 0.0), limits.v_max)
    w_cmd = min(max(w_cmd, -limits.w_max), limits.w_max)
    dv_max = limits.a_max * dt
    dw_max = limits.alpha_max * dt
    v1 = min(max(v + min(max(v_cmd - v, -dv_max), dv_max), 0.0), limits.v_max)
    w1 = min(max(w + min(max(w_cmd - w, -dw_max), dw_max), -limits.w_max), limits.w_max)
    phi1 = math.pi - (math.pi - (phi + w1 * dt)) % TWO_PI
    return x + v1 * math.cos(phi1) * dt, y + v1 * math.sin(phi1) * dt, phi1, v1, w1


def command_profiles(
    phi: float,
    v: float,
    w: float,
    v_cmd: Array,
    w_cmd: Array,
    limits: VehicleLimits,
    dt: float,
    steps: int,
) -> tuple[Array, Array, Array]:
    """Speed (S_v, steps), turn rate and unwrapped heading (S_w, steps) after each step of
    each constant command: `rollout` without the positions, for callers that get those
    otherwise. Speed and turn rate ramp independently, so v_cmd and w_cmd may differ in
    length (rollout pairs them).
    """
    dv_max, dw_max = _step_changes(limits, dt, steps)
    vs = ramp(v, np.asarray(v_cmd, float).clip(0.0, limits.v_max), dv_max)
    ws = ramp(w, np.asarray(w_cmd, float).clip(-limits.w_max, limits.w_max), dw_max)
    return vs, ws, phi + (ws * dt).cumsum(axis=1)


@functools.lru_cache(maxsize=64)
def _step_changes(limits: VehicleLimits, dt: float, steps: int) -> tuple[Array, Array]:
    """Largest speed and turn-rate change after each of `steps` steps, (1, steps) each.

    The same few (limits, dt, horizon) recur every planning cycle of every AUV, so they
    are computed once (read-only: shared between callers).
    """
    k = np.arange(1, steps + 1, dtype=float)[None, :]
    dv, dw = limits.a_max * dt * k, limits.alpha_max * dt * k
    dv.flags.writeable = dw.flags.writeable = False
    return dv, dw


def rollout(
    x: float,
    y: float,
    phi: float,
    v: float,
    w: float,
    v_cmd: Array,
    w_cmd: Array,
    limits: VehicleLimits,
    dt: float,
    steps: int,
) -> tuple[Array, Array, Array, Array, Array]:
    """Roll out S constant commands over `steps` steps at once, no Python loop.

    Each sample k holds (v_cmd[k], w_cmd[k]) for the whole horizon; speed and
    turn rate ramp towards it at the acceleration limits, exactly as `step`
    would do step after step. Returns arrays of shape (S, steps) with the
    state after each step (x, y, phi, v, w).
    """
    vs, ws, phis_raw = command_profiles(phi, v, w, v_cmd, w_cmd, limits, dt, steps)
    xs = x + np.cumsum(vs * np.cos(phis_raw) * dt, axis=1)
    ys = y + np.cumsum(vs * np.sin(phis_raw) * dt, axis=1)
    return xs, ys, np.asarray(wrap_angle(phis_raw)), vs, ws
