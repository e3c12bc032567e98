"""Time for an AUV to reach a point, and the hunting base point (paper 5.2.2).

The paper's estimate of the time an AUV needs to reach a predicted target
point P is max(t_d, t_phi): the time to cover the straight distance at full
acceleration up to cruise speed, and the time to turn the bow onto P with
bang-bang angular motion. Both are vectorised over AUVs x points; the
encounter point of an AUV is the earliest predicted point it can reach no
later than the target, and the base point P_h is the slowest AUV's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from world.geometry import wrap_angle
from world.kinematics import VehicleLimits

Array = NDArray[np.float64]


def displacement_time(d: ArrayLike, v_a: ArrayLike, a: float, v_m: float) -> Array:
    """t_d: time to cover distance d from speed v_a, accelerating at a up to cruise speed v_m.

    Accelerating from v_a to v_m takes (v_m - v_a)/a and covers
    s_acc = (v_m^2 - v_a^2)/(2a). If d > s_acc the rest is cruised at v_m:

        t_d = (v_m - v_a)/a + (d - s_acc)/v_m = (2 a d + (v_m - v_a)^2) / (2 a v_m),

    which is the paper's first case. Otherwise v_a t + a t^2/2 = d, whose
    positive root is t_d = (-v_a + sqrt(v_a^2 + 2 a d)) / a (the paper's "+-"
    must be "+"). The AUV does not brake at P: the target is met in passing.
    Speeds above v_m are treated as v_m.
    """
    d = np.maximum(np.asarray(d, float), 0.0)
    v_a = np.clip(np.asarray(v_a, float), 0.0, v_m)
    s_acc = (v_m**2 - v_a**2) / (2.0 * a)
    cruise = (2.0 * a * d + (v_m - v_a) ** 2) / (2.0 * a * v_m)
    accel = (np.sqrt(v_a**2 + 2.0 * a * d) - v_a) / a
    return np.where(d > s_acc, cruise, accel)


def _rest_to_rest_turn_time(theta: Array, alpha: float, w_m: float) -> Array:
    """Minimum time to turn by theta >= 0 from rest to rest (bang-bang, rate limit w_m)."""
    full = w_m**2 / alpha  # angle swept accelerating to w_m and braking back to 0
    return np.where(theta <= full, 2.0 * np.sqrt(theta / alpha), theta / w_m + w_m / alpha)


def turning_time(dphi: ArrayLike, w_a: ArrayLike, alpha: float, w_m: float) -> Array:
    """t_phi: minimum time to turn the bow by dphi, from turn rate w_a, ending at rate 0.

    Derivation (bang-bang, |dw/dt| <= alpha, |w| <= w_m). Let s = sign(dphi),
    theta = |dphi| and u = s * w_a, the current rate counted positive in the
    turn's direction (u < 0: the AUV is turning the wrong way; |u| <= w_m).
    Changing the rate linearly from w0 to w1 sweeps (w1^2 - w0^2)/(2 alpha),
    also when the rate passes through zero (the wrong-way part counts
    negative), so one formula covers both signs of u:

    1. Accelerate u -> w_m, cruise, brake w_m -> 0. The two ramps sweep
         phi_m = (w_m^2 - u^2)/(2 alpha) + w_m^2/(2 alpha) = (2 w_m^2 - u^2)/(2 alpha)
       (the paper's phi_m with the missing division by alpha and s = -1).
       If theta >= phi_m:
         t_phi = (w_m - u)/alpha + w_m/alpha + (theta - phi_m)/w_m.
    2. Otherwise the peak rate w_mid < w_m solves
         (w_mid^2 - u^2)/(2 alpha) + w_mid^2/(2 alpha) = theta
       -> w_mid = sqrt((2 alpha theta + u^2)/2), t_phi = (w_mid - u)/alpha + w_mid/alpha.
       This needs w_mid >= u, i.e. theta >= u^2/(2 alpha) when u > 0.
    3. If u > 0 and theta < u^2/(2 alpha) the AUV cannot stop in time: it
       brakes (u/alpha, overshooting by e = u^2/(2 alpha) - theta) and turns
       back by e from rest: t_phi = u/alpha + rest_to_rest(e). Braking
       straight through zero into the return turn is the same bang-bang
       trajectory, so this is the minimum time.
    """
    dphi = np.asarray(wrap_angle(dphi), float)
    theta = np.abs(dphi)
    s = np.where(dphi >= 0.0, 1.0, -1.0)
    u = np.clip(s * np.asarray(w_a, float), -w_m, w_m)
    phi_m = (2.0 * w_m**2 - u**2) / (2.0 * alpha)
    t_full = (w_m - u) / alpha + w_m / alpha + (theta - phi_m) / w_m
    w_mid = np.sqrt(np.maximum((2.0 * alpha * theta + u**2) / 2.0, 0.0))
    t_mid = (w_mid - u) / alpha + w_mid / alpha
    stop = u**2 / (2.0 * alpha)
    overshoot = (u > 0.0) & (theta < stop)
    e = np.maximum(stop - theta, 0.0)
    t_over = np.maximum(u, 0.0) / alpha + _rest_to_rest_turn_time(e, alpha, w_m)
    return np.where(overshoot, t_over, np.where(theta >= phi_m, t_full, t_mid))


def reach_times(
    auv_states: ArrayLike, px: ArrayLike, py: ArrayLike, limits: VehicleLimits
) -> Array:
    """Estimated time (s) for each AUV to reach each point: max(t_d, t_phi), shape (N, M).

    `auv_states` is (N, 5): x, y, phi, v, w per AUV; px, py are (M,).
    """
    s = np.atleast_2d(np.asarray(auv_states, float))
    x, y, phi, v, w = (s[:, k : k + 1] for k in range(5))
    dx = np.asarray(px, float)[None, :] - x
    dy = np.asarray(py, float)[None, :] - y
    dist = np.hypot(dx, dy)
    t_d = displacement_time(dist, v, limits.a_max, limits.v_max)
    dphi = np.where(dist > 1e-9, np.arctan2(dy, dx) - phi, 0.0)
    t_phi = turning_time(dphi, np.broadcast_to(w, dphi.shape), limits.alpha_max, limits.w_max)
    return np.maximum(t_d, np.where(dist > 1e-9, t_phi, 0.0))  # already there: no turn needed


def encounter_points(
    auv_states: ArrayLike,
    track_ts: ArrayLike,
    track_xy: ArrayLike,
    limits: VehicleLimits,
    now: float | None = None,
) -> tuple[NDArray[np.int_], Array]:
    """Each AUV's encounter point on the predicted track: (index per AUV, time per AUV).

    The encounter point of an AUV is the earliest track point P_i (time t_i,
    absolute) with t_reach(AUV, P_i) <= t_i - now: the AUV gets there no later
    than the target. `now` defaults to track_ts[0].

    If no point of the track (the prediction horizon) is reachable in time,
    the fallback (our choice) is the point minimising t_reach - (t_i - now),
    the least late one. The returned time is when both are there:
    max(t_i, now + t_reach) — t_i for a reachable point, the AUV's own
    arrival for a fallback — so the slowest AUV is the one with the latest
    time, whichever case it is in.
    """
    ts = np.asarray(track_ts, float).ravel()
    xy = np.asarray(track_xy, float).reshape(-1, 2)
    if ts.size == 0 or ts.size != xy.shape[0]:
        raise ValueError("track_ts and track_xy must be non-empty and of equal length")
    t0 = float(ts[0]) if now is None else float(now)
    reach = reach_times(auv_states, xy[:, 0], xy[:, 1], limits)  # (N, M)
    slack = reach - (ts[None, :] - t0)
    ok = slack <= 0.0
    first_ok = np.argmax(ok, axis=1)
    idx = np.where(ok.any(axis=1), first_ok, np.argmin(slack, axis=1))
    rows = np.arange(reach.shape[0])
    times = np.maximum(ts[idx], t0 + reach[rows, idx])
    return idx, times


def base_point_index(indices: ArrayLike, times: ArrayLike) -> int:
    """Track index of the base point P_h: the encounter point of the slowest AUV."""
    idx = np.asarray(indices)
    return int(idx[int(np.argmax(np.asarray(times, float)))])
