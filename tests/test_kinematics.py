"""Vehicle kinematics (paper 2.1) against closed forms, and its limits."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from world.kinematics import VehicleLimits, ramp, rollout, step, step_one

LIM = VehicleLimits()


def run(x, y, phi, v, w, v_cmd, w_cmd, n, dt=0.1, lim=LIM):
    x, y, phi, v, w = (np.atleast_1d(np.asarray(a, float)) for a in (x, y, phi, v, w))
    for _ in range(n):
        x, y, phi, v, w = step(x, y, phi, v, w, np.atleast_1d(v_cmd), np.atleast_1d(w_cmd), lim, dt)
    return x, y, phi, v, w


def test_straight_run_at_cruise_speed_matches_closed_form():
    x, y, phi, v, _ = run(10.0, 20.0, 0.5, 2.0, 0.0, 2.0, 0.0, 100)
    assert v[0] == 2.0
    assert math.isclose(x[0], 10.0 + 20.0 * math.cos(0.5), abs_tol=1e-9)
    assert math.isclose(y[0], 20.0 + 20.0 * math.sin(0.5), abs_tol=1e-9)
    assert math.isclose(phi[0], 0.5, abs_tol=1e-12)


def test_acceleration_from_rest_is_limited():
    # 0 -> 2 m/s at 0.5 m/s^2 takes 4 s; distance of the discrete ramp: sum of v_k*dt.
    _, _, _, v, _ = run(0, 0, 0, 0, 0, 2.0, 0, 20)
    assert math.isclose(v[0], 1.0, abs_tol=1e-12)  # 2 s of ramp
    x, _, _, v, _ = run(0, 0, 0, 0, 0, 2.0, 0, 40)
    assert math.isclose(v[0], 2.0, abs_tol=1e-12)
    assert math.isclose(x[0], sum(0.05 * k * 0.1 for k in range(1, 41)), abs_tol=1e-9)


def test_constant_rate_turn_traces_a_circle():
    v, w, dt = 2.0, 0.2, 0.01
    n = int(round(2 * math.pi / w / dt))  # one full revolution
    x, y, phi, _, _ = run(0, 0, 0, v, w, v, w, n, dt=dt)
    r = v / w
    # The discrete model rotates first then moves: centre of the circle at (0, r) up to O(dt).
    assert math.isclose(math.hypot(x[0], y[0] - r), r, rel_tol=2e-3)
    assert abs(x[0]) < 0.5 and abs(y[0]) < 0.5  # back where it started
    assert math.isclose(phi[0], math.remainder(n * w * dt, 2 * math.pi), abs_tol=1e-9)


def test_bounds_are_enforced():
    _, _, _, v, w = run(0, 0, 0, 0, 0, 50.0, 10.0, 200)
    assert v[0] == LIM.v_max
    assert w[0] == LIM.w_max
    _, _, _, v, w = run(0, 0, 0, 2.0, 0, -5.0, -10.0, 200)
    assert v[0] == 0.0
    assert w[0] == -LIM.w_max


def test_vectorised_over_vehicles_equals_one_by_one():
    rng = np.random.default_rng(3)
    n = 7
    s0 = [
        rng.uniform(0, 100, n),
        rng.uniform(0, 100, n),
        rng.uniform(-3, 3, n),
        rng.uniform(0, 2, n),
        rng.uniform(-1, 1, n),
    ]
    vc, wc = rng.uniform(0, 2, n), rng.uniform(-1, 1, n)
    together = step(*s0, vc, wc, LIM, 0.1)
    for i in range(n):
        alone = step(*(a[i : i + 1] for a in s0), vc[i : i + 1], wc[i : i + 1], LIM, 0.1)
        for a, b in zip(together, alone, strict=True):
            assert a[i] == b[0]


@settings(max_examples=60, deadline=None)
@given(
    v0=st.floats(0, 2),
    w0=st.floats(-1.0, 1.0),
    vc=st.floats(-1, 4),
    wc=st.floats(-3, 3),
)
def test_rollout_matches_repeated_steps_and_respects_limits(v0, w0, vc, wc):
    xs, ys, phis, vs, ws = rollout(
        1.0, 2.0, 0.3, v0, w0, np.array([vc]), np.array([wc]), LIM, 0.1, 30
    )
    x, y, phi, v, w = (np.array([a]) for a in (1.0, 2.0, 0.3, v0, w0))
    prev_v, prev_w = v0, w0
    for k in range(30):
        x, y, phi, v, w = step(x, y, phi, v, w, np.array([vc]), np.array([wc]), LIM, 0.1)
        assert math.isclose(xs[0, k], x[0], abs_tol=1e-6)
        assert math.isclose(ys[0, k], y[0], abs_tol=1e-6)
        assert math.isclose(vs[0, k], v[0], abs_tol=1e-9)
        assert 0.0 <= vs[0, k] <= LIM.v_max + 1e-12
        assert abs(ws[0, k]) <= LIM.w_max + 1e-12
        assert abs(vs[0, k] - prev_v) <= LIM.a_max * 0.1 + 1e-9
        assert abs(ws[0, k] - prev_w) <= LIM.alpha_max * 0.1 + 1e-9
        prev_v, prev_w = vs[0, k], ws[0, k]


@settings(max_examples=500, deadline=None)
@given(
    xy=st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)),
    phi_v_w=st.tuples(st.floats(-10, 10), st.floats(0, 3), st.floats(-2, 2)),
    cmd=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    limits=st.builds(
        VehicleLimits, st.floats(0.1, 5), st.floats(0.1, 3), st.floats(0.01, 2), st.floats(0.01, 2)
    ),
    dt=st.floats(0.01, 1.0),
)
def test_step_one_equals_step_on_a_one_vehicle_array(xy, phi_v_w, cmd, limits, dt):
    """The world steps its target with `step_one`: the same bits as `step` on an array."""
    args = (*xy, *phi_v_w, *cmd)
    one = step_one(*args, limits, dt)
    array = step(*(np.array([a]) for a in args), limits, dt)
    for a, b in zip(one, array, strict=True):
        assert type(a) is float and a == b[0]
        assert math.copysign(1.0, a) == math.copysign(1.0, b[0])  # signed zeros too


def test_ramp_is_the_clipped_change_of_sign_times_min() -> None:
    """ramp clips the change to +-max_change: bit for bit sign(d) * min(|d|, max_change)."""
    special = [0.0, -0.0, 1e-300, -1e-300, 0.05, -0.05, 2.0, -2.0, math.inf, -math.inf]
    rng = np.random.default_rng(5)
    starts = [*special[:4], 0.3, -1.2, *rng.uniform(-3.0, 3.0, 20)]
    target = np.array([*special, math.nan, *rng.uniform(-3.0, 3.0, 40)])
    max_change = 0.05 * np.arange(1, 31, dtype=float)[None, :]
    for start in starts:
        d = target[:, None] - start
        plain = start + np.sign(d) * np.minimum(np.abs(d), max_change)
        got = ramp(start, target, max_change)
        assert np.array_equal(np.isnan(got), np.isnan(plain))
        same = ~np.isnan(plain)
        assert np.array_equal(got[same].view(np.int64), plain[same].view(np.int64))  # zeros' signs
