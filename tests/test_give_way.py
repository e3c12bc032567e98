"""Giving way at a held point, and the silent hull a failed neighbour leaves behind."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.auv import AuvAgent, hull_drift
from agents.messages import AuvState, Contact, Observation
from agents.planner import PlannerConfig
from agents.planner.dwa import MovingSet
from agents.planner.give_way import step_aside, threat
from agents.planner.planner import Planner
from agents.planner.types import ObstacleTrack
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import agent_params
from world.gridmap import GridMap
from world.kinematics import VehicleLimits, step_one

LIMITS = VehicleLimits()


def mover(x: float, y: float, vx: float, vy: float, keep_out: float) -> MovingSet:
    return MovingSet(np.array([[x], [y], [vx], [vy], [keep_out]], dtype=float))


def test_a_mover_on_course_for_the_point_is_a_threat_and_one_passing_wide_is_not():
    found = threat(50.0, 50.0, mover(30.0, 50.0, 1.0, 0.0, 4.0), watch_s=30.0)
    assert found is not None
    k, enter, closest = found
    assert k == 0 and math.isclose(enter, 16.0) and closest < 1e-9
    assert threat(50.0, 50.0, mover(30.0, 50.0, 1.0, 0.0, 4.0), watch_s=10.0) is None  # later
    assert threat(50.0, 50.0, mover(30.0, 60.0, 1.0, 0.0, 4.0), watch_s=30.0) is None  # wide
    assert threat(50.0, 50.0, mover(60.0, 50.0, 1.0, 0.0, 4.0), watch_s=30.0) is None  # past
    inside = threat(50.0, 50.0, mover(52.0, 50.0, 0.0, 0.0, 4.0), watch_s=5.0)
    assert inside is not None and inside[1] == 0.0


def test_the_soonest_of_several_threats_is_the_one_named():
    two = MovingSet(
        np.array([[20.0, 44.0], [50.0, 50.0], [1.0, 1.0], [0.0, 0.0], [4.0, 4.0]], dtype=float)
    )
    found = threat(50.0, 50.0, two, watch_s=60.0)
    assert found is not None and found[0] == 1


def test_stepping_aside_clears_the_track_on_the_side_the_point_lies():
    m = mover(30.0, 50.0, 1.0, 0.0, 4.0)  # heading east along y = 50
    x, y = step_aside(50.0, 52.0, m, 0, margin=3.0)  # north of the track: further north
    assert math.isclose(x, 50.0) and math.isclose(y, 57.0)
    x, y = step_aside(50.0, 50.0, m, 0, margin=3.0)  # on it: to the mover's right (south)
    assert math.isclose(x, 50.0) and math.isclose(y, 43.0)
    still = mover(51.0, 50.0, 0.0, 0.0, 4.0)  # at rest: straight away from it
    x, y = step_aside(50.0, 50.0, still, 0, margin=3.0)
    assert math.isclose(math.hypot(x - 51.0, y - 50.0), 7.0)


def _hold(give_way: bool) -> tuple[float, list[str]]:
    """An AUV holding its final point while a slow obstacle drives over it: the closest
    the two centres come, and the planner's modes."""
    cfg = dataclasses.replace(PlannerConfig(), give_way=give_way)
    chart = GridMap(np.zeros((120, 120), dtype=bool), 1.0)
    planner = Planner(cfg, LIMITS, chart, seed=1)
    x, y, phi, v, w = 60.0, 60.0, 0.5, 0.0, 0.0
    ox, oy, ovx, ovy, radius = 60.0, 40.0, 0.0, 0.6, 3.0  # north at 0.6 m/s, over the point
    closest, modes = math.inf, []
    v_cmd = w_cmd = 0.0
    for tick in range(600):
        t = tick * 0.1
        if tick % 5 == 0:
            plan = planner.plan(
                t,
                x,
                y,
                phi,
                v,
                w,
                (60.0, 60.0),
                [ObstacleTrack(ox, oy, ovx, ovy, radius)],
                final_goal=True,
            )
            v_cmd, w_cmd = plan.v_cmd, plan.w_cmd
            modes.append(plan.info.mode)
        x, y, phi, v, w = step_one(x, y, phi, v, w, v_cmd, w_cmd, LIMITS, 0.1)
        ox, oy = ox + ovx * 0.1, oy + ovy * 0.1
        closest = min(closest, math.hypot(x - ox, y - oy))
    return closest, modes


def test_an_auv_holding_its_point_gives_way_to_an_obstacle_crossing_it():
    closest, modes = _hold(give_way=True)
    assert "give-way" in modes
    assert closest > 3.0 + 1.0  # the obstacle's radius and the AUV's hull
    assert modes[-1] == "arrived"  # back at its point once the obstacle has passed
    closest_off, modes_off = _hold(give_way=False)
    assert set(modes_off) == {"arrived"}
    assert closest_off < 1.0  # without it, the obstacle runs it down


def test_an_auv_that_stopped_off_its_point_gives_way_where_it_is():
    # fuzz-1-0168: an AUV arrives within goal_tolerance_m of its point, and the target's
    # track misses the point by more than the keep-out but runs over the AUV.
    cfg = PlannerConfig()
    keep_out = 1.0 + cfg.body_radius_m  # the target's body and the AUV's hull
    reach = keep_out + cfg.dynamic_margin_m
    goal = (60.0, 60.0)
    here = (60.0, 60.0 - 0.8 * cfg.goal_tolerance_m)  # stopped short, to the south
    track_y = goal[1] - reach - 0.2  # the mover runs east south of the point: it misses it
    assert here[1] - track_y < reach  # and runs over the AUV
    planner = Planner(cfg, LIMITS, GridMap(np.zeros((120, 120), dtype=bool), 1.0), seed=1)
    mover_track = [ObstacleTrack(55.0, track_y, 1.0, 0.0, 1.0, guide_round=False)]  # the target
    plan = planner.plan(0.0, *here, 0.0, 0.0, 0.0, goal, mover_track, final_goal=True)
    assert plan.info.mode == "give-way"
    aside = plan.info.local_goal
    assert aside[1] - track_y == pytest.approx(reach + cfg.give_way_margin_m)  # north of it
    clear = [ObstacleTrack(55.0, track_y - 10.0, 1.0, 0.0, 1.0)]  # control: a track far off
    plan = Planner(cfg, LIMITS, GridMap(np.zeros((120, 120), dtype=bool), 1.0), seed=1).plan(
        0.0, *here, 0.0, 0.0, 0.0, goal, clear, final_goal=True
    )
    assert plan.info.mode == "arrived"


def test_hull_drift_follows_the_worlds_drift_of_a_failed_auv():
    x, y, phi, v = 10.0, 20.0, 0.3, 1.5
    turn, decay, dt = 0.15, 0.02, 0.01
    for _ in range(6000):  # 60 s of v' = v (1 - k dt), heading + w dt
        v *= 1.0 - decay * dt
        phi += turn * dt
        x += v * math.cos(phi) * dt
        y += v * math.sin(phi) * dt
    hx, hy, hvx, hvy = hull_drift(10.0, 20.0, 0.3, 1.5, 60.0, turn, decay)
    assert math.hypot(hx - x, hy - y) < 0.05
    assert math.isclose(math.hypot(hvx, hvy), v, rel_tol=1e-2)
    assert math.isclose(math.atan2(hvy, hvx), math.atan2(math.sin(phi), math.cos(phi)))
    sx, sy, _, _ = hull_drift(0.0, 0.0, 0.0, 2.0, 5.0, 0.0, 0.0)  # no turn, no decay
    assert math.isclose(sx, 10.0) and abs(sy) < 1e-12


def _agent() -> AuvAgent:
    loaded = load_scenario(CONFIGS / "table5.toml")
    return AuvAgent(agent_params(loaded.config, 2, "proposed", 1, publish_plan=False), loaded.chart)


def _state(t: float, x: float, y: float, phi: float, v: float) -> AuvState:
    return AuvState(t, x, y, phi, v, "follower", 1, 1)


def test_a_neighbour_gone_silent_stays_a_drifting_hull_until_it_is_heard_again():
    agent = _agent()
    p = agent.p
    agent.on_message(3, _state(10.0, 200.0, 200.0, 0.0, 1.5), 10.0)
    assert agent._silent_neighbours(10.0 + p.neighbour_stale_s - 0.1) == []  # still alive
    late = 10.0 + 40.0
    (hull,) = agent._silent_neighbours(late)
    x, y, vx, vy = hull_drift(
        200.0, 200.0, 0.0, 1.5, 40.0, p.hull_turn_rate, p.hull_speed_decay_per_s
    )
    assert (hull.x, hull.y, hull.vx, hull.vy) == pytest.approx((x, y, vx, vy))
    pc = p.planner  # kept as far from as a live neighbour, once the planner adds its body
    keep = pc.r_d_m + pc.neighbour_margin_m - pc.body_radius_m - pc.dynamic_margin_m
    assert hull.radius == pytest.approx(
        keep + min(p.silent_hull_growth_cap_m, 40.0 * p.silent_hull_growth_m_s)
    )
    assert not hull.guide_round
    agent.on_message(3, _state(late, 230.0, 200.0, 0.0, 1.0), late)  # heard again: alive
    assert agent._silent_neighbours(late + 0.5) == []


def test_a_peer_lost_to_the_transport_leaves_its_hull_at_once():
    agent = _agent()
    agent.on_message(4, _state(10.0, 150.0, 120.0, 1.0, 1.0), 10.0)
    agent.on_peer_lost(4, 10.5)
    assert 4 not in agent.neighbours  # no longer counted for the hunt
    (hull,) = agent._silent_neighbours(10.5)
    x, y, _, _ = hull_drift(
        150.0, 120.0, 1.0, 1.0, 0.5, agent.p.hull_turn_rate, agent.p.hull_speed_decay_per_s
    )
    assert (hull.x, hull.y) == pytest.approx((x, y))


def test_a_hull_the_sonar_sees_is_not_also_kept_as_a_silent_one():
    agent = _agent()
    agent.on_message(3, _state(1.0, 110.0, 100.0, 0.0, 0.5), 1.0)
    obs = Observation(
        100, 10.0, 100.0, 100.0, 0.0, 0.0, 0.0, (Contact("hull", 3, 112.0, 100.0, 0.4, 0.0, 1.0),)
    )
    agent.on_observation(obs, 10.0)
    assert agent._silent_neighbours(10.0) == []
    assert len(agent._remembered_hulls(10.0)) == 1


def test_the_target_is_kept_clear_of_where_the_sonar_sees_it_going_not_where_the_fit_lags():
    # fuzz-1-0463: the target turned back at an AUV, and the track's fit over its
    # window still had it going the old way, 5 m off.
    agent = _agent()
    margin = agent.p.target_radius + agent.planner.config.target_margin_m
    for k in range(20):  # 10 s of fixes heading east at 1.9 m/s
        t = 0.5 * k
        agent.on_observation(
            Observation(k, t, 100.0, 100.0, 0.0, 0.0, 0.0, target_fix=(t, 150.0 + 1.9 * t, 120.0)),
            t,
        )
    now = 10.0  # the sonar sees it now, turned back west
    seen = Contact("target", 0, 168.0, 120.0, -1.9, 0.0, 1.0)
    agent.on_observation(Observation(20, now, 100.0, 100.0, 0.0, 0.0, 0.0, (seen,)), now)
    kept = agent._target_obstacle(now)
    assert (kept.x, kept.y, kept.vx, kept.vy) == pytest.approx((168.0, 120.0, -1.9, 0.0))
    assert kept.radius == pytest.approx(margin) and not kept.guide_round
    later = now + 5.0  # the contact is old, the fix is not: the fit again
    agent.on_observation(
        Observation(30, later, 100.0, 100.0, 0.0, 0.0, 0.0, target_fix=(later, 159.0, 120.0)),
        later,
    )
    fit = agent._target_obstacle(later)
    est = agent.target
    assert (fit.x, fit.y) == pytest.approx(est.at(later))
    assert (fit.vx, fit.vy) == pytest.approx((est.vx, est.vy))


def test_a_moving_obstacle_out_of_the_sonar_s_window_is_remembered_dead_reckoned():
    # fuzz-1-0126: turning near its point, an AUV lost an obstacle out of the 120-degree
    # window and turned back onto it 5 s later.
    agent = _agent()
    p = agent.p
    seen = Contact("obstacle", 7, 120.0, 100.0, -1.0, 0.5, 5.7)
    agent.on_observation(Observation(100, 10.0, 100.0, 100.0, 0.0, 0.0, 0.0, (seen,)), 10.0)
    assert agent._remembered_obstacles(10.0) == []  # seen now: it is in the contacts
    later = 10.0 + 3.0
    agent.on_observation(Observation(130, later, 100.0, 100.0, 3.0, 0.0, 0.0), later)
    (kept,) = agent._remembered_obstacles(later)
    assert (kept.x, kept.y, kept.vx, kept.vy) == pytest.approx((117.0, 101.5, -1.0, 0.5))
    assert kept.radius == pytest.approx(5.7 + 3.0 * p.obstacle_memory_growth_m_s)
    assert kept.guide_round  # a mover DAGRRT may plan round, as when seen
    assert agent._remembered_obstacles(10.0 + p.obstacle_memory_s + 0.1) == []  # forgotten
