"""The moving target: straight to its goal on open water, round walls and circles."""

from __future__ import annotations

import numpy as np

from world.gridmap import GridMap
from world.kinematics import VehicleLimits, step
from world.obstacles import KNOT
from world.target import TargetConfig, TargetController

LIM = VehicleLimits(v_max=2 * KNOT)
OPEN = GridMap(np.zeros((300, 300), dtype=bool), 1.0)


def _drive(ctrl, start, goal, chart, circles=None, seed=0, seconds=600.0, auvs=None):
    """Integrate the target until it reaches its goal; returns (time, path (n, 2))."""
    rng = np.random.default_rng(seed)
    x, y, phi = (np.array([v], float) for v in start)
    v = np.zeros(1)
    w = np.zeros(1)
    path = [(x[0], y[0])]
    t, dt = 0.0, 0.1
    while t < seconds and not ctrl.reached(float(x[0]), float(y[0]), goal):
        vc, wc = ctrl.command(
            float(x[0]),
            float(y[0]),
            float(phi[0]),
            float(v[0]),
            float(w[0]),
            goal,
            chart,
            circles,
            rng,
            auvs_xy=auvs,
        )
        x, y, phi, v, w = step(x, y, phi, v, w, np.array([vc]), np.array([wc]), LIM, dt)
        path.append((x[0], y[0]))
        t += dt
    return t, np.array(path)


def test_open_water_straight_at_max_speed() -> None:
    cfg = TargetConfig()
    ctrl = TargetController(cfg, LIM)
    start, goal = (50.0, 150.0, 0.0), (250.0, 150.0)
    t, path = _drive(ctrl, start, goal, OPEN)
    assert ctrl.reached(*path[-1], goal)
    assert np.max(np.abs(path[:, 1] - 150.0)) < 1e-9  # a straight line
    # distance over speed, plus v/(2a) lost while accelerating, to a tick
    expected = (200.0 - cfg.goal_radius_m) / LIM.v_max + LIM.v_max / (2 * LIM.a_max)
    assert abs(t - expected) <= 0.15


def test_turns_to_face_goal_then_goes_straight() -> None:
    ctrl = TargetController(TargetConfig(), LIM)
    t, path = _drive(ctrl, (150.0, 150.0, np.pi / 2), (150.0, 30.0), OPEN)
    assert t < 600.0
    # once turned, it heads straight down the x = 150 line (turning radius ~ v/w_max < 1 m)
    assert np.max(np.abs(path[:, 0] - 150.0)) < 3.0


def test_goes_round_a_wall_without_entering_it() -> None:
    occ = np.zeros((300, 300), dtype=bool)
    occ[100:200, 145:155] = True  # wall x in [145, 155), y in [100, 200) across the route
    chart = GridMap(occ, 1.0)
    cfg = TargetConfig()
    ctrl = TargetController(cfg, LIM)
    start, goal = (50.0, 150.0, 0.0), (250.0, 150.0)
    t, path = _drive(ctrl, start, goal, chart)
    assert ctrl.reached(*path[-1], goal)
    assert not chart.is_occupied(path[:, 0], path[:, 1]).any()
    assert chart.clearance_at(path[:, 0], path[:, 1]).min() >= cfg.clearance_m - 2.0
    assert np.abs(path[:, 1] - 150.0).max() > 50.0  # it went round an end of the wall


def test_backs_out_when_started_too_close_to_a_wall() -> None:
    occ = np.zeros((300, 300), dtype=bool)
    occ[100:200, 145:155] = True
    chart = GridMap(occ, 1.0)
    cfg = TargetConfig()
    ctrl = TargetController(cfg, LIM)
    start = (141.0, 150.0, 0.0)  # 3.5 m from the wall, facing it, goal behind it
    t, path = _drive(ctrl, start, (250.0, 150.0), chart)
    assert ctrl.reached(*path[-1], (250.0, 150.0))
    clr = chart.clearance_at(path[:, 0], path[:, 1])
    assert not chart.is_occupied(path[:, 0], path[:, 1]).any()
    assert clr.min() >= clr[0] - 1.0  # never closer than where it started


def test_avoids_dynamic_obstacle_circles() -> None:
    cfg = TargetConfig()
    ctrl = TargetController(cfg, LIM)
    circles = np.array([[150.0, 150.0, 5.0]])
    _, path = _drive(ctrl, (50.0, 150.0, 0.0), (250.0, 150.0), OPEN, circles)
    d = np.hypot(path[:, 0] - 150.0, path[:, 1] - 150.0)
    assert d.min() >= 5.0 + cfg.obstacle_margin_m - 1.0


def test_auvs_ignored_unless_avoid_auvs() -> None:
    auvs = np.array([[150.0, 150.0]])
    _, path = _drive(
        TargetController(TargetConfig(), LIM), (50.0, 150.0, 0.0), (250.0, 150.0), OPEN, auvs=auvs
    )
    assert np.hypot(path[:, 0] - 150.0, path[:, 1] - 150.0).min() < 1.0
    cfg = TargetConfig(avoid_auvs=True)
    _, path = _drive(
        TargetController(cfg, LIM), (50.0, 150.0, 0.0), (250.0, 150.0), OPEN, auvs=auvs
    )
    d = np.hypot(path[:, 0] - 150.0, path[:, 1] - 150.0)
    assert d.min() >= cfg.auv_radius_m + cfg.obstacle_margin_m - 1.0


def test_deterministic_for_a_seed_with_heading_noise() -> None:
    cfg = TargetConfig(heading_noise_std=0.3)
    runs = [
        _drive(
            TargetController(cfg, LIM),
            (50.0, 150.0, 0.0),
            (250.0, 150.0),
            OPEN,
            seed=s,
            seconds=60.0,
        )[1]
        for s in (4, 4, 5)
    ]
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_boxed_in_stops_and_at_goal_idles() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[40:60, 40:60] = True
    occ[45:55, 45:55] = False  # a 10 m pocket: nowhere keeps 8 m clearance
    chart = GridMap(occ, 1.0)
    ctrl = TargetController(TargetConfig(), LIM)
    v_cmd, _ = ctrl.command(50.0, 50.0, 0.0, 0.0, 0.0, (90.0, 90.0), chart, None)
    assert v_cmd == 0.0
    assert ctrl.command(90.0, 90.0, 0.0, 1.0, 0.0, (95.0, 90.0), chart, None) == (0.0, 0.0)
