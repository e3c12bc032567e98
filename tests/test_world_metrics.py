"""Mission scores on hand-made trajectories, and the encirclement test."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, QhullError

from world.gridmap import GridMap
from world.metrics import (
    EncirclementCriteria,
    EncirclementTracker,
    MetricsAccumulator,
    MetricsConfig,
    angular_gaps,
    distance_to_encirclement,
    encircled,
)

OPEN = GridMap(np.zeros((100, 100), dtype=bool), 1.0)


def _feed(acc: MetricsAccumulator, xs, ys, phis, dt=0.1) -> None:
    """Feed a whole trajectory, all AUVs alive; xs, ys, phis: arrays (steps, n_auvs)."""
    for k in range(len(xs)):
        acc.update(k * dt, xs[k], ys[k], phis[k], np.ones(len(xs[k]), bool))


def test_straight_line_distance_and_no_turning() -> None:
    s = np.linspace(0.0, 50.0, 101)
    xs = np.stack([10 + s, 10 + 0.6 * s], axis=1)
    ys = np.stack([20 + 0 * s, 20 + 0.8 * s], axis=1)
    ph = np.stack([0 * s, 0 * s + np.arctan2(0.8, 0.6)], axis=1)
    acc = MetricsAccumulator(2)
    _feed(acc, xs, ys, ph)
    assert np.isclose(acc.travel_distance, 100.0)
    assert np.allclose(acc.distance_per_auv, [50.0, 50.0])
    assert acc.turning_cost == 0.0


def test_square_path_turning_cost_is_two_pi() -> None:
    # Walk a 40 m square anticlockwise; heading jumps by pi/2 at each corner (across +-pi too).
    pts, hdg = [], []
    for side, h in enumerate([0.0, np.pi / 2, np.pi, -np.pi / 2]):
        for k in range(40):
            c = [(0, 0), (40, 0), (40, 40), (0, 40)][side]
            d = (np.cos(h), np.sin(h))
            pts.append((c[0] + k * d[0], c[1] + k * d[1]))
            hdg.append(h)
    pts.append((0.0, 0.0))
    hdg.append(2 * np.pi)  # back to the start heading, unwrapped
    p = np.array(pts)
    acc = MetricsAccumulator(1)
    _feed(acc, p[:, :1], p[:, 1:], np.array(hdg)[:, None])
    assert np.isclose(acc.travel_distance, 160.0)
    assert np.isclose(acc.turning_cost, 2 * np.pi)
    # a wiggle back and forth costs both ways
    acc2 = MetricsAccumulator(1)
    _feed(acc2, np.zeros((3, 1)), np.zeros((3, 1)), np.array([[3.1], [-3.1], [3.1]]))
    assert np.isclose(acc2.turning_cost, 2 * (2 * np.pi - 6.2))


def test_min_separation_among_live_only() -> None:
    xs = np.array([[0.0, 10.0, 11.0], [0.0, 8.0, 9.0], [0.0, 6.0, 20.0]])
    ys = np.zeros_like(xs)
    acc = MetricsAccumulator(3, MetricsConfig(auv_collision_dist_m=0.5))
    for k in range(3):
        alive = np.array([True, True, k != 1])  # AUV 2 is dead at k = 1
        acc.update(k * 1.0, xs[k], ys[k], np.zeros(3), alive)
    # k=0: 1.0 (1-2); k=1: 2 dead, so 8.0 (0-1); k=2: 6.0 (0-1) and 14 (1-2)
    assert np.isclose(acc.min_separation, 1.0) and acc.min_separation_t == 0.0
    acc2 = MetricsAccumulator(2)
    acc2.update(0.0, [0.0, 5.0], [0.0, 0.0], [0.0, 0.0], [True, False])
    assert acc2.min_separation == float("inf")


def test_collisions_counted_once_per_contact() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[:, 60:] = True  # map wall from x = 60
    chart = GridMap(occ, 1.0)
    cfg = MetricsConfig(auv_radius_m=1.0, auv_collision_dist_m=3.0)
    acc = MetricsAccumulator(3, cfg)
    obstacle = np.array([[15.0, 80.0, 5.0]])
    # AUV 0 enters the wall twice; AUVs 1 and 2 touch, part, touch again; AUV 2 brushes
    # the obstacle once over several ticks.
    x0 = [50, 60.5, 61, 50, 62, 62]
    x1 = [10, 10, 10, 10, 10, 10]
    x2 = [12, 12, 20, 12, 12, 12]
    y2 = [20, 20, 20, 20, 20, 20]
    obs_y = [[80.0], [80.0], [80.0], [24.5], [24.5], [24.5]]  # 5.4 m from AUV 2
    events = []
    for k in range(6):
        ob = obstacle.copy()
        ob[0, 1] = obs_y[k][0]
        events += acc.update(
            k * 0.1,
            [x0[k], x1[k], x2[k]],
            [50.0, 20.0, y2[k]],
            [0.0] * 3,
            [True] * 3,
            chart=chart,
            obstacles_xy_r=ob,
        )
    kinds = [(e.kind, e.ids) for e in events]
    assert kinds.count(("map", (0,))) == 2
    assert kinds.count(("auv", (1, 2))) == 2
    assert kinds.count(("obstacle", (2, 0))) == 1
    assert len(acc.collisions) == len(events) == acc.summary().n_collisions == 5
    assert np.allclose([e.t for e in events if e.kind == "map"], [0.1, 0.4])
    assert np.allclose([e.t for e in events if e.kind == "auv"], [0.0, 0.3])
    assert acc.collided.tolist() == [True, True, True]


def test_target_contact_and_nan_absent_auvs() -> None:
    acc = MetricsAccumulator(2)
    acc.update(
        0.0,
        [0.0, np.nan],
        [0.0, np.nan],
        [0.0, np.nan],
        [True, False],
        chart=OPEN,
        target_xy=(1.5, 0.0),
    )
    acc.update(
        0.1,
        [1.0, np.nan],
        [0.0, np.nan],
        [0.0, np.nan],
        [True, False],
        chart=OPEN,
        target_xy=(1.5, 0.0),
    )
    assert [(e.kind, e.ids) for e in acc.collisions] == [("target", (0,))]
    assert np.isclose(acc.travel_distance, 1.0)
    s = acc.summary()
    assert s.distance_per_auv == (1.0, 0.0)


def test_closest_approaches_count_live_auvs_only() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[:, 60:] = True  # wall from x = 60: a cell centre at x = 55.5 is 5 m from it
    chart = GridMap(occ, 1.0)
    acc = MetricsAccumulator(3)
    assert acc.summary().min_rock_clearance_m == float("inf")  # nothing measured yet
    obstacle = np.array([[20.0, 50.0, 5.0]])
    # AUV 2 is failed and sits nearest everything; AUV 1 is absent.
    for k, x0 in enumerate([40.0, 55.5]):
        acc.update(
            k * 0.1,
            [x0, np.nan, 58.5],
            [50.0, np.nan, 50.0],
            [0.0, np.nan, 0.0],
            [True, True, False],
            chart=chart,
            obstacles_xy_r=obstacle,
            target_xy=(30.0, 50.0),
        )
    s = acc.summary()
    assert s.min_rock_clearance_m == 5.0  # AUV 0 at x = 55.5; the failed one was at 2 m
    assert s.min_obstacle_distance_m == 15.0  # 20 m centre to centre, less its 5 m radius
    assert s.min_target_distance_m == 10.0


# --- encirclement ------------------------------------------------------------------

CRIT = EncirclementCriteria()
TGT = (200.0, 150.0)


def _ring(angles_deg, radii=None, center=TGT):
    a = np.deg2rad(np.asarray(angles_deg, float))
    r = np.full(a.shape, 30.0) if radii is None else np.asarray(radii, float)
    return np.stack([center[0] + r * np.cos(a), center[1] + r * np.sin(a)], axis=1)


def test_encircled_positive() -> None:
    c = encircled(TGT, _ring([0, 72, 144, 216, 288], [30, 25, 38, 30, 41]), CRIT)
    assert c.ok and c.inside_hull and c.n_auvs == 5
    assert np.isclose(c.max_gap_rad, np.deg2rad(72))
    assert np.allclose(c.radial_errors, [0, -5, 8, 0, 11])
    assert encircled(TGT, _ring([0, 120, 240]), CRIT).ok  # three is enough


def test_encircled_negative_cases() -> None:
    # One AUV 12.5 m off a regular five-ring: it is not on the ring, and its absence leaves a
    # 144 deg gap; four AUVs spread evenly close the ring without it, unless every live AUV
    # must be on the ring.
    five = _ring([0, 72, 144, 216, 288], [30, 30, 30, 30, 42.5])
    far = encircled(TGT, five, CRIT)
    assert not far.ok and far.n_auvs == 4 and np.isclose(far.max_gap_rad, np.deg2rad(144))
    spread = _ring([0, 90, 180, 270, 300], [30, 30, 30, 30, 42.5])
    assert encircled(TGT, spread, CRIT).ok and encircled(TGT, spread, CRIT).n_auvs == 4
    strict = encircled(TGT, spread, EncirclementCriteria(require_all_live=True))
    assert not strict.ok and strict.n_auvs == 0
    # Off the ring AUVs leave a gap: two of five off -> 144 deg gap > 140.
    two_off = encircled(TGT, _ring([0, 72, 144, 216, 288], [30, 30, 50, 30, 5]), CRIT)
    assert (
        not two_off.ok and two_off.n_auvs == 3 and np.isclose(two_off.max_gap_rad, np.deg2rad(144))
    )
    gap = encircled(TGT, _ring([0, 40, 80, 120, 200]), CRIT)  # 160 deg gap
    assert not gap.ok and np.isclose(gap.max_gap_rad, np.deg2rad(160)) and gap.inside_hull
    # target outside the hull: all on one side, with a gap bound that lets it through
    loose = EncirclementCriteria(max_gap_deg=360.0)
    side = encircled(TGT, _ring([0, 60, 120, 170]), loose)
    assert not side.ok and not side.inside_hull
    few = encircled(TGT, _ring([0, 120]), CRIT)
    assert not few.ok and few.n_auvs == 2
    none = encircled(TGT, np.zeros((0, 2)), CRIT)
    assert not none.ok and none.max_gap_rad == 2 * np.pi


def test_gap_exactly_at_bound_passes() -> None:
    assert encircled(TGT, _ring([0, 140, 250]), CRIT).ok  # gaps 140, 110, 110
    assert not encircled(TGT, _ring([0, 140.5, 250]), CRIT).ok


def test_angular_gaps_sum_to_two_pi() -> None:
    g = angular_gaps(TGT, _ring([10, 350, 100]))
    assert np.isclose(g.sum(), 2 * np.pi) and np.isclose(g.max(), np.deg2rad(250))
    assert angular_gaps(TGT, _ring([10])).tolist() == [2 * np.pi]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=3, max_size=8))
def test_hull_test_matches_scipy(pts: list[tuple[float, float]]) -> None:
    p = np.array(pts) + np.array(TGT)
    try:
        hull = ConvexHull(p)
    except QhullError:
        inside_ref = False  # degenerate (collinear) set: no interior
    else:
        d = hull.equations[:, :2] @ np.array(TGT) + hull.equations[:, 2]
        inside_ref = bool(np.all(d < -1e-7))
        if np.any(np.abs(d) <= 1e-7):
            return  # on the boundary up to rounding: either answer is fine
    loose = EncirclementCriteria(radius_tol_m=1e9, max_gap_deg=360.0)
    assert encircled(TGT, p, loose).inside_hull == inside_ref


def test_distance_to_encirclement() -> None:
    assert distance_to_encirclement(TGT, _ring([0, 120, 240], [30, 20, 45]), CRIT) == 15.0
    assert distance_to_encirclement(TGT, _ring([0, 120]), CRIT) == float("inf")


def test_tracker_hold_time_and_latch() -> None:
    good = _ring([0, 90, 180, 270])
    bad = _ring([0, 90, 180, 270], [30, 30, 30, 60])
    tr = EncirclementTracker(EncirclementCriteria(hold_s=3.0))
    t = 0.0
    # ok for 2 s, broken, then ok from t = 5.0 on
    seq = [good] * 20 + [bad] * 30 + [good] * 40
    formed_at = None
    for snap in seq:
        tr.update(t, TGT, snap)
        if tr.formed and formed_at is None:
            formed_at = t
        t = round(t + 0.1, 10)
    assert tr.capture_time is not None and np.isclose(tr.capture_time, 8.0)
    assert np.isclose(formed_at, 8.0)
    tr.update(t, TGT, bad)
    assert tr.formed and np.isclose(tr.capture_time, 8.0) and tr.ok_since is None
    assert tr.last is not None and not tr.last.ok
    zero = EncirclementTracker(EncirclementCriteria(hold_s=0.0))
    zero.update(1.5, TGT, good)
    assert zero.formed and zero.capture_time == 1.5
