"""What an AUV agent keeps of its sonar contacts between observations."""

from __future__ import annotations

import dataclasses

import pytest

from agents.auv import AuvAgent
from agents.messages import Contact, Observation
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import agent_params


def _agent(memory_s: float) -> AuvAgent:
    loaded = load_scenario(CONFIGS / "table5.toml")
    params = agent_params(loaded.config, 2, "proposed", 1, publish_plan=False)
    return AuvAgent(dataclasses.replace(params, hull_memory_s=memory_s), loaded.chart)


def _obs(t: float, *contacts: Contact) -> Observation:
    return Observation(int(round(t * 10)), t, 100.0, 100.0, 0.0, 0.0, 0.0, contacts)


def test_a_hull_out_of_sight_is_avoided_for_hull_memory_s_then_forgotten() -> None:
    # A failed AUV's hull drifts out of the sonar's window while it comes closer: the
    # agent keeps it, dead-reckoned at the velocity seen, for hull_memory_s.
    agent = _agent(memory_s=10.0)
    agent.on_observation(_obs(1.0, Contact("hull", 3, 110.0, 100.0, -0.5, 0.0, 1.0)), 1.0)
    agent.on_observation(_obs(5.0), 5.0)
    (hull,) = agent._remembered_hulls(5.0)
    assert (hull.x, hull.y) == pytest.approx((108.0, 100.0))
    assert hull.radius >= agent.p.planner.r_d_m - agent.p.planner.body_radius_m
    assert not hull.guide_round  # a slow drifting hull: no DAGRRT detour
    assert agent._remembered_hulls(11.5) == []
    # With no memory only what the sonar sees now counts.
    forgetful = _agent(memory_s=0.0)
    forgetful.on_observation(_obs(1.0, Contact("hull", 3, 110.0, 100.0, -0.5, 0.0, 1.0)), 1.0)
    assert len(forgetful._remembered_hulls(1.0)) == 1
    assert forgetful._remembered_hulls(1.1) == []
