"""sensing.static_map = "sonar": each AUV plans on the grid its own sonar returns built."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from agents.auv import AuvAgent
from agents.messages import Observation
from agents.planner import Planner, PlannerConfig
from agents.planner.field import ClearanceLookup
from agents.planner.sensed_map import SensedMap
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import agent_params
from world.gridmap import GridMap
from world.kinematics import VehicleLimits
from world.sonar import SonarConfig, static_returns

LIMITS = VehicleLimits()
# Heading north and turning hard right for a goal to the south-east: the rollout the
# DWA picks in open water ends 63-68 degrees right of the bow, outside the sonar's
# +-60 degrees, where a small rock lies.
STATE = (50.0, 40.0, math.pi / 2, 1.5, -1.0)
GOAL = (90.0, 10.0)


def rock_chart() -> GridMap:
    occ = np.zeros((100, 100), dtype=bool)
    occ[40:42, 54:56] = True  # cells x 54..55, y 40..41
    return GridMap(occ, 1.0)


def plan(chart: GridMap):
    return Planner(PlannerConfig(), LIMITS, chart, seed=1).plan(0.0, *STATE, GOAL)


def test_a_rock_never_seen_is_not_avoided_and_is_once_sensed():
    chart = rock_chart()
    hits = np.asarray(static_returns(*STATE[:3], SonarConfig(), chart)[0])
    assert not chart.is_occupied(hits[:, 0], hits[:, 1])[chart.inside(hits[:, 0], hits[:, 1])].any()
    own = SensedMap.unknown(chart)
    assert own.mark(hits[:, 0], hits[:, 1]) == 0  # only the border, a wall already
    blind = plan(own).info.chosen_xy
    assert chart.is_occupied(blind[:, 0], blind[:, 1]).any()  # straight through the rock
    charted = plan(chart)
    assert not chart.is_occupied(charted.info.chosen_xy[:, 0], charted.info.chosen_xy[:, 1]).any()
    # Once its cells are sensed (seen from elsewhere), the AUV's grid is the chart's and
    # its plan the chart's, bit for bit.
    assert own.mark([54.5, 55.5, 54.5, 55.5], [40.5, 40.5, 41.5, 41.5]) == 4
    assert np.array_equal(own.clearance, chart.clearance)
    sensed = plan(own)
    assert (sensed.v_cmd, sensed.w_cmd) == (charted.v_cmd, charted.w_cmd)


def test_marking_keeps_the_field_exact_and_in_place_for_the_lookup():
    chart = rock_chart()
    own = SensedMap.unknown(chart)
    lookup = ClearanceLookup(own)
    assert lookup.point(55.0, 45.0) > 30.0
    assert own.mark(np.array([54.2, 54.9, -3.0]), np.array([40.1, 40.7, 5.0])) == 1
    assert own.mark(np.array([54.5]), np.array([40.5])) == 0  # known already
    one = np.zeros((100, 100), dtype=bool)
    one[40, 54] = True
    assert np.array_equal(own.clearance, GridMap(one, 1.0).clearance)
    assert lookup.point(55.0, 45.0) == own.clearance_at(55.0, 45.0)  # the lookup sees it


def test_the_agent_plans_on_its_own_grid_fed_by_its_observations():
    loaded = load_scenario(CONFIGS / "table7.toml")
    params = agent_params(loaded.config, 2, "proposed", 1, publish_plan=False)
    chart_agent = AuvAgent(params, loaded.chart)
    assert chart_agent.sensed_map is None and chart_agent.planner.chart is loaded.chart
    agent = AuvAgent(dataclasses.replace(params, static_map="sonar"), loaded.chart)
    assert agent.planner.chart is agent.sensed_map and agent.sensed_map.known_cells == 0
    x, y, phi = 70.0, 70.0, 0.7
    hits = static_returns(x, y, phi, loaded.config.sensing.sonar, loaded.chart)[0]
    rock = [h for h in hits if loaded.chart.inside(*h) and loaded.chart.is_occupied(*h)]
    assert rock  # table 7 has obstacles in view from there
    agent.on_observation(Observation(1, 0.1, x, y, phi, 0.0, 0.0, static_hits=hits), 0.1)
    xy = np.asarray(rock)
    assert agent.sensed_map.is_occupied(xy[:, 0], xy[:, 1]).all()
    assert 0 < agent.sensed_map.known_cells < int(loaded.chart.occupied.sum())
    assert not (agent.sensed_map.occupied & ~loaded.chart.occupied).any()  # only true rock


def test_capped_local_update_equals_the_whole_recompute_capped() -> None:
    rng = np.random.default_rng(5)
    base = GridMap(np.zeros((120, 160), dtype=bool), 1.0)
    capped = SensedMap.unknown(base, cap_m=17.5)
    whole = SensedMap.unknown(base)
    for _ in range(25):  # bursts of returns, as an AUV's sonar sweeps give them
        cx, cy = rng.uniform(0, 160), rng.uniform(0, 120)
        n = int(rng.integers(1, 40))
        x, y = cx + rng.normal(0, 6, n), cy + rng.normal(0, 6, n)
        assert capped.mark(x, y) == whole.mark(x, y)
        assert np.array_equal(capped.clearance, np.minimum(whole.clearance, 17.5))
        assert np.array_equal(capped.padded_clearance, np.minimum(whole.padded_clearance, 17.5))


def test_a_sonar_run_plans_the_same_with_and_without_the_cap(monkeypatch) -> None:
    """The cap sits above every clearance the planner compares against: same run, bit for bit."""
    import agents.auv as auv_module
    from swarm.mission.paths import CONFIGS
    from swarm.mission.scenario import load_scenario
    from swarm.sim.runner import InProcessRun

    def run() -> dict:
        loaded = load_scenario(CONFIGS / "table7.toml", {"sensing": {"static_map": "sonar"}})
        out = InProcessRun(loaded, None, 2, 45.0).run().to_json()
        out.pop("wall_time_s", None)
        return out

    capped = run()
    monkeypatch.setattr(auv_module, "clearance_needed", lambda *a: float("inf"))
    assert run() == capped
