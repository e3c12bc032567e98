"""The earliest-ring search evaluated in blocks of track points equals one array over all."""

from __future__ import annotations

import numpy as np
import pytest

import agents.hunting.ring as ring_mod
from agents.hunting.formation import potential_points
from agents.hunting.intercept import reach_times
from agents.hunting.ring import Ring, _earliest_for, _matching_exists, track_headings
from world.kinematics import VehicleLimits

LIMITS = VehicleLimits(v_max=2.0, w_max=1.047, a_max=0.5, alpha_max=0.52)


def plain_earliest_for(states, track_ts, px, py, heads, now, r_h, margin_s, clearance, need):
    """The search as one array over every track point (the plain form of `_earliest_for`)."""
    m = states.shape[0]
    slack = track_ts - now - margin_s
    ang = heads[:, None] + 2.0 * np.pi * np.arange(m)[None, :] / m
    qx = px[:, None] + r_h * np.cos(ang)
    qy = py[:, None] + r_h * np.sin(ang)
    reach = reach_times(states, qx.ravel(), qy.ravel(), LIMITS).reshape(m, -1, m)
    allowed = reach <= slack[None, :, None]
    usable = slack >= 0.0
    if clearance is not None and need > 0.0:
        usable &= (clearance(qx, qy) >= need).all(axis=1)
    candidates = usable & allowed.any(axis=2).all(axis=0) & allowed.any(axis=0).all(axis=1)
    for k in np.flatnonzero(candidates):
        if _matching_exists(allowed[:, k, :]):
            pts = potential_points((float(px[k]), float(py[k])), float(heads[k]), r_h, m)
            base = (float(px[k]), float(py[k]))
            ring = Ring(int(k), base, float(heads[k]), pts, tuple(range(m)), reach[:, k, :], 0.0)
            return ring, float(slack[k]), None
    if not usable.any():
        return None, None, None
    lateness = (reach - slack[None, :, None]).min(axis=2)[:, usable].min(axis=1)
    return None, None, int(np.argmax(lateness))


@pytest.mark.parametrize("seed", range(12))
def test_blocked_search_finds_the_same_ring_or_the_same_hopeless_auv(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 13))
    spread = rng.choice([40.0, 150.0, 600.0])  # near (a ring), far (none), in between
    states = np.column_stack(
        [
            rng.uniform(-spread, spread, (n, 2)),
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(0.0, 2.0, n),
            rng.uniform(-0.3, 0.3, n),
        ]
    )
    track_ts = 10.0 + np.arange(40) * 2.0
    px, py = 50.0 + 0.8 * (track_ts - 10.0), -20.0 + 0.3 * (track_ts - 10.0)
    heads = track_headings(px, py)
    clearance = None if seed % 2 else (lambda x, y: 10.0 + 5.0 * np.sin(x / 7.0) * np.cos(y / 5.0))
    monkeypatch.setattr(ring_mod, "REACH_BLOCK", 3 * n * n)  # blocks of 3 track points
    args = (states, track_ts, px, py, heads, 14.0, 30.0, 2.0)
    got, worst = _earliest_for(*args, LIMITS, clearance, 8.0)
    want, slack, want_worst = plain_earliest_for(*args, clearance, 8.0)
    assert worst == want_worst
    assert (got is None) == (want is None)
    if got is not None:
        assert (got.index, got.base, got.heading, got.members, got.slack) == (
            want.index,
            want.base,
            want.heading,
            want.members,
            slack,
        )
        assert np.array_equal(got.points, want.points) and np.array_equal(got.reach, want.reach)
