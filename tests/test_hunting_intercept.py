"""Intercept times (paper 5.2.2) against closed forms and brute-force kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from agents.hunting.intercept import (
    base_point_index,
    displacement_time,
    encounter_points,
    reach_times,
    turning_time,
)
from world.kinematics import VehicleLimits, step

LIM = VehicleLimits()


def test_displacement_time_closed_forms_and_continuity() -> None:
    a, vm = 0.5, 2.0
    # Cruise case: accelerate 0 -> 2 over 4 m in 4 s, then 96 m at 2 m/s.
    assert displacement_time(100.0, 0.0, a, vm) == pytest.approx(4.0 + 96.0 / 2.0)
    # Acceleration-only case: 0.5 t^2 / 2 = 1 -> t = 2.
    assert displacement_time(1.0, 0.0, a, vm) == pytest.approx(2.0)
    # Already cruising: pure cruise.
    assert displacement_time(10.0, 2.0, a, vm) == pytest.approx(5.0)
    # Both branches agree at the switch distance (v_m^2 - v_a^2) / 2a.
    va = 0.7
    s_acc = (vm**2 - va**2) / (2 * a)
    lo, hi = displacement_time(np.array([s_acc - 1e-9, s_acc + 1e-9]), va, a, vm)
    assert lo == pytest.approx(hi, abs=1e-6)
    assert lo == pytest.approx((vm - va) / a)


def _simulate_straight(d: np.ndarray, va: np.ndarray, dt: float) -> np.ndarray:
    z = np.zeros(d.size)
    x, v = z.copy(), va.copy()
    done = np.full(d.size, np.nan)
    for k in range(int(200 / dt)):
        x, _, _, v, _ = step(x, z, z, v, z, np.full(d.size, LIM.v_max), z, LIM, dt)
        hit = (x >= d) & np.isnan(done)
        done[hit] = (k + 1) * dt
        if not np.isnan(done).any():
            break
    return done


def test_displacement_time_matches_simulation() -> None:
    d = np.array([1.0, 5.0, 10.0, 50.0, 150.0])
    va = np.array([0.0, 0.0, 1.0, 0.5, 2.0])
    sim = _simulate_straight(d, va, 0.01)
    np.testing.assert_allclose(displacement_time(d, va, LIM.a_max, LIM.v_max), sim, atol=0.03)


def test_turning_time_closed_forms() -> None:
    al, wm = LIM.alpha_max, LIM.w_max
    # Small turn from rest: triangle profile, 2 sqrt(theta / alpha).
    assert turning_time(0.3, 0.0, al, wm) == pytest.approx(2 * np.sqrt(0.3 / al))
    # Large turn from rest: trapezoid, theta / w_m + w_m / alpha.
    assert turning_time(3.0, 0.0, al, wm) == pytest.approx(3.0 / wm + wm / al)
    # Symmetric in the sign of the turn (rate sign follows).
    assert turning_time(-1.0, -0.4, al, wm) == pytest.approx(turning_time(1.0, 0.4, al, wm))
    # Already at w_m the right way: ramp-down angle w_m^2/(2 alpha), the rest cruised.
    theta = 2.5
    assert turning_time(theta, wm, al, wm) == pytest.approx(
        (theta - wm**2 / (2 * al)) / wm + wm / al
    )
    # Turning the wrong way costs more than from rest, the right way less.
    assert turning_time(1.0, -0.5, al, wm) > turning_time(1.0, 0.0, al, wm)
    assert turning_time(1.0, 0.5, al, wm) < turning_time(1.0, 0.0, al, wm)


def test_turning_time_matches_bang_bang_simulation() -> None:
    """Vectorised simulation with `step`, bang-bang with a braking switch, over many cases."""
    dphi = np.array([0.1, 0.5, 1.0, 2.0, 3.0, -1.0, 1.0, 1.0, 0.05, -0.3, 2.5, -2.0])
    wa = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, -0.5, 0.8, 0.8, -1.0, 1.0])
    dt, n = 0.002, dphi.size
    z = np.zeros(n)
    x, y, phi, v, w = z.copy(), z.copy(), z.copy(), z.copy(), wa.copy()
    swept = z.copy()
    done = np.full(n, np.nan)
    for k in range(int(12 / dt)):
        r = dphi - swept
        brake = (w * r > 0) & (w * w / (2 * LIM.alpha_max) >= np.abs(r))
        w_cmd = np.where(brake, 0.0, np.sign(r) * LIM.w_max)
        x, y, phi, v, w = step(x, y, phi, v, w, z, w_cmd, LIM, dt)
        swept += w * dt
        hit = (np.abs(dphi - swept) < 0.01) & (np.abs(w) < 0.02) & np.isnan(done)
        done[hit] = (k + 1) * dt
    assert not np.isnan(done).any()
    analytic = turning_time(dphi, wa, LIM.alpha_max, LIM.w_max)
    np.testing.assert_allclose(analytic, done, atol=0.05)


def test_reach_time_is_close_to_a_pursuit_simulation() -> None:
    """max(t_d, t_phi) is a near lower bound of a real pursuit at full speed and turn rate."""
    rng = np.random.default_rng(3)
    n = 24
    px = rng.uniform(-150, 150, n)
    py = rng.uniform(-150, 150, n)
    keep = np.hypot(px, py) > 20.0
    px, py = px[keep], py[keep]
    n = px.size
    phi0 = rng.uniform(-np.pi, np.pi, n)
    v0 = rng.uniform(0, 2, n)
    states = np.column_stack((np.zeros(n), np.zeros(n), phi0, v0, np.zeros(n)))
    analytic = np.diag(reach_times(states, px, py, LIM))
    dt = 0.05
    x, y, phi, v, w = np.zeros(n), np.zeros(n), phi0.copy(), v0.copy(), np.zeros(n)
    done = np.full(n, np.nan)
    for k in range(int(300 / dt)):
        err = np.angle(np.exp(1j * (np.arctan2(py - y, px - x) - phi)))
        x, y, phi, v, w = step(x, y, phi, v, w, np.full(n, LIM.v_max), 3.0 * err, LIM, dt)
        hit = (np.hypot(px - x, py - y) < 1.0) & np.isnan(done)
        done[hit] = (k + 1) * dt
    assert not np.isnan(done).any()
    # Lower bound up to the 1 m capture radius (0.5 s at 2 m/s) and one step of dt.
    assert np.all(analytic <= done + 0.5 + dt)
    assert np.all(done <= 1.3 * analytic + 5.0)  # and not a loose one


def test_reach_times_shape_and_zero_for_own_position() -> None:
    states = np.array([[0.0, 0.0, 0.0, 0.0, 0.3], [10.0, 0.0, np.pi, 1.0, 0.0]])
    t = reach_times(states, np.array([0.0, 10.0, 50.0]), np.array([0.0, 0.0, 0.0]), LIM)
    assert t.shape == (2, 3)
    assert t[0, 0] == 0.0 and t[1, 1] == 0.0
    assert t[0, 2] == pytest.approx(displacement_time(50.0, 0.0, LIM.a_max, LIM.v_max))


def test_encounter_head_on_closed_form() -> None:
    """Target at 200 m coming at 1 m/s, AUV cruising at it: meet where (200 - t)/2 <= t."""
    ts = np.arange(0.0, 150.0, 1.0)
    track = np.column_stack((200.0 - ts, np.zeros_like(ts)))
    auv = np.array([[0.0, 0.0, 0.0, 2.0, 0.0]])
    idx, times = encounter_points(auv, ts, track, LIM)
    assert ts[idx[0]] == 67.0  # first sample at or after 200/3 s
    assert times[0] == 67.0


def test_encounter_is_earliest_reachable_and_base_is_slowest() -> None:
    rng = np.random.default_rng(0)
    ts = 5.0 + np.arange(0.0, 200.0, 1.0)
    track = np.column_stack((250.0 - 0.8 * (ts - 5), 250.0 + 0.6 * (ts - 5)))
    states = np.column_stack(
        (
            rng.uniform(0, 500, 5),
            rng.uniform(0, 500, 5),
            rng.uniform(-np.pi, np.pi, 5),
            np.zeros(5),
            np.zeros(5),
        )
    )
    idx, times = encounter_points(states, ts, track, LIM, now=5.0)
    reach = reach_times(states, track[:, 0], track[:, 1], LIM)
    for i in range(5):
        ok = reach[i] <= ts - 5.0
        assert ok.any()
        assert idx[i] == np.flatnonzero(ok)[0]
        assert times[i] == ts[idx[i]]
    k = base_point_index(idx, times)
    assert k == idx[int(np.argmax(times))]
    assert ts[k] == times.max()


def test_unreachable_falls_back_to_least_late_point() -> None:
    """A target running away faster than the AUV: no point is reachable in time."""
    ts = np.arange(0.0, 60.0, 1.0)
    track = np.column_stack((50.0 + 3.0 * ts, np.zeros_like(ts)))
    auv = np.array([[0.0, 0.0, 0.0, 0.0, 0.0]])
    idx, times = encounter_points(auv, ts, track, LIM)
    reach = reach_times(auv, track[:, 0], track[:, 1], LIM)[0]
    assert np.all(reach > ts)
    assert idx[0] == int(np.argmin(reach - ts))
    assert times[0] == pytest.approx(reach[idx[0]])
