"""Collision causes: who closed on whom, seen coming or not, a way out or not.

Small worlds built by hand drive one body into another; each test checks the
classification a wrong sign, a swapped side or a wrong snapshot would break.
The last tests run the in-process runner and read the `cause` of its JSON.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.auv import AuvAgent
from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import agent_params
from swarm.sim.contact_report import cause_dict
from swarm.sim.runner import InProcessRun
from world.contact_causes import ContactCause, time_to_contact
from world.gridmap import GridMap
from world.kinematics import VehicleLimits
from world.obstacles import DynamicObstacleSpec
from world.simulation import TargetSetup, World, WorldSetup
from world.target import TargetConfig

TABLE1 = Path(__file__).resolve().parents[1] / "configs" / "table1.toml"
OPEN = GridMap(np.zeros((200, 200), dtype=bool), 1.0)
STILL_TARGET = TargetSetup(190.0, 190.0, 0.0, 0.0, 0.0, (190.0, 190.0))


def _world(
    auvs: list[tuple[float, float, float, float]],
    chart: GridMap = OPEN,
    target: TargetSetup = STILL_TARGET,
    obstacles: tuple[DynamicObstacleSpec, ...] = (),
) -> World:
    """A world with AUVs (x, y, heading, speed) holding their speed and heading."""
    w = World(
        WorldSetup(
            chart=chart,
            dt=0.1,
            auv_ids=tuple(range(1, len(auvs) + 1)),
            auv_init=tuple(auvs),
            limits=VehicleLimits(),
            target=target,
            obstacles=obstacles,
            target_fix_period_s=0.0,
        )
    )
    for aid, (_x, _y, _h, v) in zip(w.ids, auvs, strict=True):
        w.set_command(aid, v, 0.0)
    return w


def _first_cause(w: World, seconds: float = 60.0) -> ContactCause:
    """Step until the first collision; its cause, checked to be in step with metrics."""
    while not w.contact_causes and w.t < seconds:
        w.step()
    assert len(w.contact_causes) == len(w.metrics.collisions) >= 1
    return w.contact_causes[0]


def _obstacle(x: float, y: float, heading: float, speed: float) -> DynamicObstacleSpec:
    return DynamicObstacleSpec(
        x=x, y=y, heading=heading, speed=speed, max_speed=speed, noise_accel_std=0.0
    )


# --- AUV against AUV -------------------------------------------------------------------
def test_an_auv_driven_into_a_still_auv_is_the_closer() -> None:
    c = _first_cause(_world([(100.0, 100.0, 0.0, 2.0), (110.0, 100.0, 0.0, 0.0)]))
    assert (c.what, c.auv, c.other, c.closer) == ("auv-auv", 0, 1, "auv")
    assert c.auv_closing_mps == pytest.approx(2.0) and c.other_closing_mps == pytest.approx(0.0)
    assert c.rel_speed_mps == pytest.approx(2.0) and c.auv_moving
    # Contact within a tick of 3.5 s; 1 s before it was about 2 m outside R_d = 3 m at 2 m/s.
    assert c.ttc_1s_before_s == pytest.approx(1.0, abs=0.11) and c.before_s == pytest.approx(1.0)
    assert c.in_sonar_before and c.in_sonar_now  # dead ahead
    # The still one's side: the other AUV closed on it, from behind its sonar.
    m = c.mirror
    assert m is not None
    assert (m.auv, m.other, m.closer, m.auv_moving) == (1, 0, "other", False)
    assert not m.in_sonar_before


def test_the_faster_closer_is_the_auv_whatever_its_index() -> None:
    c = _first_cause(_world([(110.0, 100.0, 0.0, 0.0), (100.0, 100.0, 0.0, 2.0)]))
    assert (c.what, c.auv, c.other, c.closer) == ("auv-auv", 1, 0, "auv")
    assert c.mirror is not None and c.mirror.closer == "other"


def test_an_auv_hitting_a_failed_drifting_auv_meets_a_hull() -> None:
    # The failed AUV has the lower index; the event is still about the live one.
    w = _world([(100.0, 100.0, math.pi / 2, 0.2), (80.0, 100.0, 0.0, 2.0)])
    w.fail(1, turn_rate=0.0, speed_decay_per_s=0.0)  # drifts north at 0.2 m/s
    c = _first_cause(w)
    assert (c.what, c.auv, c.other, c.closer) == ("auv-hull", 1, 0, "auv")
    assert c.auv_alive and c.mirror is None
    assert c.other_closing_mps < 0.05  # the hull drifts across, not at it


# --- rock ------------------------------------------------------------------------------
def _wall() -> GridMap:
    occ = np.zeros((200, 200), dtype=bool)
    occ[:, 60:] = True  # rock from x = 60
    return GridMap(occ, 1.0)


def test_an_auv_driven_into_rock_closes_on_it_and_knows_it_from_the_chart() -> None:
    w = _world([(50.0, 100.0, 0.0, 2.0)], chart=_wall())
    c = _first_cause(w)
    assert (c.what, c.auv, c.other, c.closer) == ("auv-rock", 0, None, "auv")
    assert c.auv_closing_mps == pytest.approx(2.0) and c.rel_speed_mps == pytest.approx(2.0)
    assert c.ttc_1s_before_s is not None and 0.0 < c.ttc_1s_before_s <= 1.5
    assert c.in_sonar_before and c.in_sonar_now  # the wall is dead ahead
    loaded = load_scenario(TABLE1)
    agent = AuvAgent(agent_params(loaded.config, 1, "proposed", 1, False), w.chart)
    d = cause_dict(w, c, {1: agent})
    assert "chart" in d["known_by"] and d["known"] and d["auv_caused"]
    sonar_only = load_scenario(TABLE1, {"sensing": {"static_map": "sonar"}})
    blind = AuvAgent(agent_params(sonar_only.config, 1, "proposed", 1, False), w.chart)
    assert "chart" not in cause_dict(w, c, {1: blind})["known_by"]


def test_rock_met_at_an_angle_closes_at_the_normal_component() -> None:
    c = _first_cause(_world([(50.0, 100.0, math.pi / 4, 2.0)], chart=_wall()))
    assert c.what == "auv-rock"
    assert c.auv_closing_mps == pytest.approx(2.0 * math.cos(math.pi / 4), abs=1e-6)


# --- dynamic obstacles -------------------------------------------------------------------
def test_an_obstacle_crossing_into_a_still_auv_is_the_closer() -> None:
    ob = _obstacle(100.0, 120.0, -math.pi / 2, 2.0)  # from the AUV's port beam, southwards
    c = _first_cause(_world([(100.0, 100.0, 0.0, 0.0)], obstacles=(ob,)))
    assert (c.what, c.auv, c.other, c.closer) == ("auv-obstacle", 0, 0, "other")
    assert c.other_closing_mps == pytest.approx(2.0) and not c.auv_moving
    assert c.ttc_1s_before_s == pytest.approx(1.0, abs=0.15)  # 1.8 m to go at 2 m/s: 0.9 s
    assert not c.in_sonar_before  # 90 deg off the bow, outside the 120 deg opening


def test_a_body_from_behind_was_not_in_the_sonar() -> None:
    ob = _obstacle(60.0, 100.0, 0.0, 4.0)
    c = _first_cause(_world([(100.0, 100.0, 0.0, 1.0)], obstacles=(ob,)))
    assert (c.what, c.closer) == ("auv-obstacle", "other")
    assert c.auv_closing_mps == pytest.approx(-1.0)  # moving away from it
    assert c.rel_speed_mps == pytest.approx(3.0)
    assert not c.in_sonar_before and not c.in_sonar_now


# --- the target --------------------------------------------------------------------------
def test_a_target_driving_into_a_still_auv_is_the_closer_and_open_water_is_a_way_out() -> None:
    target = TargetSetup(100.0, 140.0, -math.pi / 2, 1.0, 1.0, (100.0, 10.0))
    c = _first_cause(_world([(100.0, 100.0, 0.0, 0.0)], target=target))
    assert (c.what, c.auv, c.other, c.closer) == ("target-auv", 0, None, "other")
    assert c.other_closing_mps == pytest.approx(1.0, abs=0.01)
    assert c.free_direction is True


def _pocket() -> GridMap:
    """A 4 m wide dead end open to the north: rock 2 m east, west and south of (50, 50.5)."""
    occ = np.zeros((100, 100), dtype=bool)
    occ[40:60, 40:60] = True
    occ[48:60, 48:52] = False
    return GridMap(occ, 1.0)


def test_no_way_out_when_boxed_by_rock_behind() -> None:
    # The target already touches the AUV at the start, from the pocket's open side.
    target = TargetSetup(50.0, 51.8, -math.pi / 2, 0.0, 1.0, (50.0, 49.0), TargetConfig())
    w = _world([(50.0, 50.5, math.pi / 2, 0.0)], chart=_pocket(), target=target)
    assert len(w.contact_causes) == len(w.metrics.collisions) == 1  # scored at t = 0
    c = w.contact_causes[0]
    assert c.what == "target-auv" and c.free_direction is False
    assert c.before_s == 0.0  # a contact in the first second: the oldest snapshot is now
    open_water = _world([(50.0, 50.5, math.pi / 2, 0.0)], target=target)
    assert open_water.contact_causes[0].free_direction is True


# --- pieces -------------------------------------------------------------------------------
def test_time_to_contact() -> None:
    assert time_to_contact((0, 0), (1, 0), (10, 0), (0, 0), 3.0) == pytest.approx(7.0)
    assert time_to_contact((0, 0), (0, 0), (10, 0), (-2, 0), 3.0) == pytest.approx(3.5)
    assert time_to_contact((0, 0), (0, 0), (2, 0), (5, 0), 3.0) == 0.0  # already within
    assert time_to_contact((0, 0), (-1, 0), (10, 0), (0, 0), 3.0) is None  # opening
    assert time_to_contact((0, 0), (1, 0), (10, 5), (0, 0), 3.0) is None  # passes 5 m off


def test_two_live_auvs_are_caused_if_either_side_drove_at_one_it_knew() -> None:
    w = _world([(100.0, 100.0, 0.0, 0.0), (150.0, 100.0, 0.0, 0.0)])  # ids 1, 2
    base: dict[str, Any] = dict(
        t=1.0,
        what="auv-auv",
        auv_alive=True,
        rel_speed_mps=1.0,
        other_closing_mps=0.5,
        closer="both",
        auv_moving=True,
        ttc_1s_before_s=1.0,
        in_sonar_before=False,
        before_s=1.0,
    )
    # The faster closer did not see the other; the slower one had it dead ahead.
    seen = ContactCause(auv=1, other=0, auv_closing_mps=0.5, in_sonar_now=True, **base)
    blind = ContactCause(auv=0, other=1, auv_closing_mps=0.7, in_sonar_now=False, **base)
    d = cause_dict(w, replace(blind, mirror=seen), {})
    assert (d["auv"], d["other"], d["auv_caused"], d["known_by"]) == (2, 1, True, ["sonar"])
    unseen = ContactCause(auv=1, other=0, auv_closing_mps=0.5, in_sonar_now=False, **base)
    d = cause_dict(w, replace(blind, mirror=unseen), {})
    assert (d["auv"], d["auv_caused"], d["known"]) == (1, False, False)


# --- through the runner ---------------------------------------------------------------------
CAUSE_KEYS = {
    "what",
    "auv",
    "other",
    "auv_alive",
    "rel_speed_mps",
    "auv_closing_mps",
    "other_closing_mps",
    "closer",
    "auv_moving",
    "ttc_1s_before_s",
    "in_sonar_before",
    "in_sonar_now",
    "before_s",
    "free_direction",
    "known_by",
    "known",
    "auv_caused",
    "avoidable",
}


def test_the_runner_reports_an_obstacle_from_behind_as_unseen_and_not_caused() -> None:
    """Table 1 with an 11 kn obstacle 30 m astern of AUV 1, on its course: it is run over."""
    ob = {"x": 20.0, "y": 253.0, "heading": -0.1, "speed": 5.659, "max_speed": 5.659}
    loaded = load_scenario(TABLE1, {"obstacles": [ob]})
    r = InProcessRun(loaded, "proposed", 1, until_s=15.0).run().to_json()
    assert r["collisions"] == len(r["collision_events"]) >= 1
    first = r["collision_events"][0]
    assert first["kind"] == "obstacle" and first["ids"] == [1, 0]
    cause = first["cause"]
    assert set(cause) == CAUSE_KEYS
    assert (cause["what"], cause["auv"], cause["other"], cause["closer"]) == (
        "auv-obstacle",
        1,
        0,
        "other",
    )
    assert not cause["in_sonar_before"] and cause["known_by"] == []
    assert cause["auv_caused"] is False and cause["avoidable"] is None
    assert r["min_obstacle_distance_m"] < 1.0  # surface to centre, inside the AUV's radius
    assert r["min_rock_clearance_m"] > 0.0 and r["min_target_distance_m"] > 0.0


def test_the_runner_explains_a_collision_at_the_start_with_ids() -> None:
    auvs = [
        {"id": 1, "x": 50.0, "y": 250.0, "heading": -0.1},
        {"id": 2, "x": 52.0, "y": 250.0, "heading": -0.1},  # inside R_d of AUV 1 at t = 0
        {"id": 3, "x": 250.0, "y": 50.0, "heading": 1.5},
        {"id": 4, "x": 410.0, "y": 110.0, "heading": 2.4},
        {"id": 5, "x": 450.0, "y": 290.0, "heading": -2.8},
    ]
    run = InProcessRun(load_scenario(TABLE1, {"auvs": auvs}), "proposed", 1, until_s=1.0)
    r = run.run().to_json()
    first = r["collision_events"][0]
    assert (first["t"], first["kind"]) == (0.0, "auv")
    cause = first["cause"]
    assert cause["what"] == "auv-auv" and {cause["auv"], cause["other"]} == {1, 2}
    assert cause["before_s"] == 0.0 and cause["ttc_1s_before_s"] == 0.0
    assert len(run.causes) == len(run.world.contact_causes) == r["collisions"]
