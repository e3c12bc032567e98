"""The target's behaviours: within the vehicle limits, deterministic, and each doing its job."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from swarm.mission.config import ConfigError
from swarm.mission.scenario import load_scenario
from world.gridmap import GridMap
from world.kinematics import VehicleLimits, step_one
from world.obstacles import KNOT
from world.target import TargetConfig, TargetController
from world.target_behaviours import (
    BEHAVIOURS,
    EvasiveBehaviour,
    EvasiveConfig,
    RandomWalkConfig,
    WaypointsConfig,
    ZigzagConfig,
)

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
LIM = VehicleLimits(v_max=2 * KNOT)
DT = 0.1


def _rocky() -> GridMap:
    occ = np.zeros((400, 400), dtype=bool)
    occ[180:220, 180:220] = True  # one rock between start and goal
    return GridMap(occ, 1.0)


ROCKY = _rocky()
OPEN = GridMap(np.zeros((400, 400), dtype=bool), 1.0)


def config_of(kind: str, **kw) -> TargetConfig:
    tables = {
        "waypoints": {
            "waypoints": WaypointsConfig(((250.0, 100.0), (300.0, 300.0), (100.0, 300.0)))
        },
        "random-walk": {"random_walk": RandomWalkConfig(leg_s=10.0, turn_std_deg=60.0)},
    }
    return TargetConfig(kind=kind, **tables.get(kind, {}), **kw)


def drive(
    cfg, chart, start=(50.0, 200.0, 0.0), goal=(350.0, 200.0), seconds=300.0, seed=1, hunters=None
):
    """Integrate controller + kinematics; returns an (n, 5) array of x, y, phi, v, w."""
    ctrl = TargetController(cfg, LIM, seed=seed)
    x, y, phi = start
    v = w = 0.0
    out = [(x, y, phi, v, w)]
    t = 0.0
    while t < seconds and not ctrl.reached(x, y, goal):
        vc, wc = ctrl.command(x, y, phi, v, w, goal, chart, None, None, auvs_xy=hunters, t=t)
        x, y, phi, v, w = step_one(x, y, phi, v, w, vc, wc, LIM, DT)
        out.append((x, y, phi, v, w))
        t += DT
    return np.array(out)


@pytest.mark.parametrize("kind", BEHAVIOURS)
def test_each_kind_within_limits_clear_of_rock_and_deterministic(kind):
    hunters = np.array([[150.0, 215.0], [120.0, 180.0]])
    cfg = config_of(kind)
    a = drive(cfg, ROCKY, hunters=hunters)
    b = drive(cfg, ROCKY, hunters=hunters)
    assert np.array_equal(a, b)  # the same seed, the same path bit for bit
    v, w = a[:, 3], a[:, 4]
    assert (v >= 0).all() and (v <= LIM.v_max + 1e-12).all()
    assert (np.abs(w) <= LIM.w_max + 1e-12).all()
    assert (np.abs(np.diff(v)) <= LIM.a_max * DT + 1e-12).all()
    assert (np.abs(np.diff(w)) <= LIM.alpha_max * DT + 1e-12).all()
    clearance = ROCKY.clearance_at(a[:, 0], a[:, 1])
    assert clearance.min() > 2.0  # kept off the rock (and inside the map)
    assert np.hypot(*(a[-1, :2] - a[0, :2])) > 50.0  # it went somewhere


def test_random_walk_differs_between_seeds():
    cfg = config_of("random-walk")
    a = drive(cfg, OPEN, start=(200.0, 200.0, 0.0), seed=1)
    b = drive(cfg, OPEN, start=(200.0, 200.0, 0.0), seed=2)
    assert not np.array_equal(a, b)


def test_goal_kind_is_the_default_and_matches_the_old_straight_line():
    assert TargetConfig().kind == "goal"
    a = drive(TargetConfig(), OPEN)
    assert np.max(np.abs(a[:, 1] - 200.0)) < 1e-9


# --- evasive -------------------------------------------------------------------------
def _aim(hunter):
    b = EvasiveBehaviour(EvasiveConfig(), 15.0)
    return b.aim(0.0, 100.0, 200.0, 0.0, (350.0, 200.0), OPEN, np.array([hunter])).heading


def test_evasive_turns_away_from_a_hunter_in_its_sonar_cone():
    left = _aim((150.0, 210.0))  # 51 m ahead, a little to the left (north)
    right = _aim((150.0, 190.0))
    assert left < -0.1 and right > 0.1  # turns away: right (south) of a hunter to its left
    assert math.isclose(left, -right)


def test_evasive_ignores_a_hunter_behind_it_or_beyond_range():
    assert _aim((50.0, 205.0)) == 0.0  # behind: outside the 120 degree cone
    assert _aim((100.0, 260.0)) == 0.0  # abeam at 90 degrees: outside the cone
    assert _aim((205.0, 205.0)) == 0.0  # ahead but 105 m away: beyond its 100 m range
    assert _aim((195.0, 205.0)) != 0.0  # ahead within range: seen


def test_evasive_does_not_see_through_rock():
    occ = np.zeros((400, 400), dtype=bool)
    occ[190:230, 120:125] = True  # a wall between the target and the hunter
    b = EvasiveBehaviour(EvasiveConfig(), 15.0)
    wall = GridMap(occ, 1.0)
    assert b.aim(0.0, 100.0, 200.0, 0.0, (350.0, 200.0), wall, [(150.0, 210.0)]).heading == 0.0


def test_evasive_run_steers_away_from_a_hunter_ahead():
    cfg = config_of("evasive")
    free = drive(cfg, OPEN, seconds=60.0)
    dodged = drive(cfg, OPEN, seconds=60.0, hunters=np.array([[160.0, 205.0]]))
    assert np.max(np.abs(free[:, 1] - 200.0)) < 1e-9
    assert dodged[:, 1].min() < 195.0  # it swerved south, away from the hunter to its north
    assert dodged[:, 1].max() <= 200.0 + 1e-9


# --- waypoints -----------------------------------------------------------------------
def _passes(path, points, radius=15.0):
    """Indices of the points in the order the path first comes within `radius`."""
    order = []
    for p in path[:, :2]:
        for i, q in enumerate(points):
            if math.hypot(*(p - q)) <= radius and (not order or order[-1] != i):
                order.append(i)
    return order


def test_waypoints_in_order_then_stop():
    pts = ((250.0, 100.0), (300.0, 300.0), (100.0, 300.0))
    cfg = TargetConfig(kind="waypoints", waypoints=WaypointsConfig(pts))
    path = drive(cfg, OPEN, seconds=2000.0)
    assert _passes(path, np.array(pts)) == [0, 1, 2]
    fresh = TargetController(cfg, LIM)  # at the last point before visiting the others: not done
    assert not fresh.reached(*pts[-1], (0.0, 0.0))
    assert math.hypot(*(path[-1, :2] - np.array(pts[-1]))) <= cfg.goal_radius_m  # ended there
    assert len(path) < 2000.0 / DT  # and the run ended when it arrived


def test_waypoints_loop_goes_round_again():
    pts = ((250.0, 100.0), (300.0, 300.0), (100.0, 300.0))
    cfg = TargetConfig(kind="waypoints", waypoints=WaypointsConfig(pts, loop=True))
    path = drive(cfg, OPEN, seconds=1800.0)
    assert len(path) > 1800.0 / DT  # never "arrived"
    assert _passes(path, np.array(pts))[:5] == [0, 1, 2, 0, 1]


# --- zigzag --------------------------------------------------------------------------
def test_zigzag_heading_oscillates_about_the_goal_direction_with_its_period():
    cfg = TargetConfig(kind="zigzag", zigzag=ZigzagConfig(amplitude_deg=30.0, period_s=40.0))
    start, goal = (20.0, 200.0, 0.0), (5000.0, 200.0)  # far away: the goal direction stays ~0
    big = GridMap(np.zeros((400, 6000), dtype=bool), 1.0)
    path = drive(cfg, big, start=start, goal=goal, seconds=400.0)
    t = np.arange(len(path)) * DT
    phi = path[:, 2]
    late = t > 40.0  # after it has settled into the oscillation
    assert abs(float(np.mean(phi[late]))) < math.radians(3)  # centred on the goal direction
    assert math.radians(20) < float(np.max(phi[late])) < math.radians(35)
    assert -math.radians(35) < float(np.min(phi[late])) < -math.radians(20)
    up = np.flatnonzero((phi[:-1] < 0) & (phi[1:] >= 0) & late[:-1])
    periods = np.diff(t[up])
    assert np.allclose(periods, 40.0, atol=1.0)


# --- config ----------------------------------------------------------------------------
def _load(behaviour):
    return load_scenario(CONFIGS / "table1.toml", {"target": {"behaviour": behaviour}})


@pytest.mark.parametrize(
    ("behaviour", "key", "words"),
    [
        ({"kind": "sneaky"}, "target.behaviour.kind", "expected one of"),
        ({"kind": "zigzag", "zigzag": {"amplitud_deg": 5}}, "zigzag.amplitud_deg", "unknown key"),
        ({"kind": "zigzag", "zigzag": {"amplitude_deg": -5}}, "amplitude_deg", "between 0"),
        ({"kind": "evasive", "evasive": {"range_m": "far"}}, "evasive.range_m", "a number"),
        ({"zigzag": {"period_s": 30}}, "target.behaviour", "kind is 'goal'"),
        ({"kind": "waypoints"}, "target.behaviour", "at least one point"),
        (
            {"kind": "waypoints", "waypoints": {"points": [[600, 10]]}},
            "waypoints.points[0]",
            "outside",
        ),
    ],
)
def test_bad_behaviour_keys_give_one_line(behaviour, key, words):
    with pytest.raises(ConfigError) as e:
        _load(behaviour)
    msg = str(e.value)
    assert "\n" not in msg and key in msg and words in msg, msg


def test_good_behaviour_tables_load():
    c = _load({"kind": "random-walk", "random_walk": {"leg_s": 5}}).config.target.behaviour
    assert c.kind == "random-walk" and c.random_walk.leg_s == 5.0
    c = _load({"kind": "waypoints", "waypoints": {"points": [[450, 390], [150, 166]]}})
    assert c.config.target.behaviour.waypoints.points == ((450.0, 390.0), (150.0, 166.0))
    assert dataclasses.replace(TargetConfig(), kind="evasive").evasive.range_m == 100.0
