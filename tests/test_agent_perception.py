"""What an AUV agent keeps of its sonar contacts and its neighbours' states between observations."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.auv import AuvAgent
from agents.messages import AuvState, Contact, Observation
from agents.planner.types import NeighbourTrack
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


def test_only_neighbours_that_can_be_in_range_are_dead_reckoned_and_the_planner_sees_the_same():
    # The agent skips neighbours too far to come inside the planner's R_s; the planner
    # must keep exactly the AUVs (in the same order) it keeps from every neighbour.
    agent = _agent(memory_s=10.0)
    rng = np.random.default_rng(7)
    r_s = agent.planner.neighbour_range_m
    x, y, now = 100.0, 100.0, 20.0
    for nid in range(10, 200):
        d, a = rng.uniform(0.0, 3.0 * r_s), rng.uniform(-math.pi, math.pi)
        state = AuvState(
            now - rng.uniform(0.0, 4.0),  # some stale (neighbour_stale_s = 3)
            x + d * math.cos(a),
            y + d * math.sin(a),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(0.0, 2.0),
        )
        agent.neighbours[nid] = (state, state.t)
    every = []
    for nid, (s, heard) in sorted(agent.neighbours.items()):
        if now - heard > agent.p.neighbour_stale_s:
            continue
        dt = max(0.0, now - s.t)
        px, py = s.x + s.v * math.cos(s.phi) * dt, s.y + s.v * math.sin(s.phi) * dt
        every.append(NeighbourTrack(nid, px, py, s.phi, s.v, dt))
    near = agent._neighbour_tracks(x, y, now)
    assert len(near) < len(every)
    plain = agent.planner._neighbour_set(x, y, every)
    fast = agent.planner._neighbour_set(x, y, near)
    assert 0 < plain.size == fast.size
    for col in ("x", "y", "vx", "vy", "keep_out"):
        assert np.array_equal(getattr(plain, col), getattr(fast, col))
