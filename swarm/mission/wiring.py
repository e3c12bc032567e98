"""Wiring a scenario into the pure world and agents: the same for both runtimes.

The in-process runner and the live nodes build the world and each agent from
a scenario through these functions, so a simulation and a live run start from
the same vehicles, limits, seeds and perturbed initial states.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from agents.auv import AgentParams
from agents.consensus.config import on_cycle
from agents.methods import get_method
from swarm.mission.comms import frame_cycle_s, frame_nodes
from swarm.mission.scenario import FailureSpec, LoadedScenario, Scenario
from world.kinematics import VehicleLimits
from world.metrics import MetricsConfig
from world.simulation import TargetSetup, WorldSetup

# Over the acoustic protocol the leader holds a refining replan until a majority holds the
# current plan, for at most this many cycles: a plan of a few dozen bytes crosses in two to
# four leader frames (agents.comms.plan_codec), and a lost chunk costs one more.
PLAN_HOLD_CYCLES = 6
# ... and replans periodically no more often than every this many cycles.
REPLAN_CYCLES = 4


def limits_of(s: Scenario) -> VehicleLimits:
    """The vehicle limits of every AUV of the scenario."""
    v = s.vehicle
    return VehicleLimits(v_max=v.v_max, w_max=v.w_max, a_max=v.a_max, alpha_max=v.alpha_max)


def initial_states(
    s: Scenario, chart: Any, seed: int
) -> tuple[tuple[tuple[float, float, float, float], ...], tuple[float, float, float]]:
    """AUV (x, y, heading, speed) and target (x, y, heading), perturbed per `s.perturb`.

    Perturbed positions that land in an obstacle keep the table's position.
    """
    p = s.perturb
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x1D]))
    n = len(s.auvs) + 1
    dxy = (
        rng.normal(0.0, p.initial_position_m, (n, 2)) if p.initial_position_m else np.zeros((n, 2))
    )
    dh = rng.normal(0.0, p.initial_heading_rad, n) if p.initial_heading_rad else np.zeros(n)
    pts = [(a.x, a.y, a.heading) for a in s.auvs] + [(s.target.x, s.target.y, s.target.heading)]
    out = []
    for (x, y, h), (ex, ey), eh in zip(pts, dxy, dh, strict=True):
        nx, ny = x + float(ex), y + float(ey)
        if not bool(chart.inside(nx, ny)) or bool(chart.is_occupied(nx, ny)):
            nx, ny = x, y
        out.append((nx, ny, h + float(eh)))
    auvs = tuple((x, y, h, a.speed) for (x, y, h), a in zip(out[:-1], s.auvs, strict=True))
    return auvs, out[-1]


def world_setup(loaded: LoadedScenario, seed: int) -> WorldSetup:
    """The world of the scenario for this seed."""
    s = loaded.config
    t = s.target
    auvs, (tx, ty, th) = initial_states(s, loaded.chart, seed)
    return WorldSetup(
        chart=loaded.chart,
        dt=s.world.dt_s,
        auv_ids=tuple(a.id for a in s.auvs),
        auv_init=auvs,
        limits=limits_of(s),
        target=TargetSetup(tx, ty, th, t.speed, t.max_speed, t.goal, t.behaviour),
        obstacles=s.obstacles,
        sonar=s.sensing.sonar,
        criteria=s.success,
        metrics=MetricsConfig(
            auv_radius_m=s.vehicle.body_radius_m,
            auv_collision_dist_m=s.planner.r_d_m,
            target_radius_m=t.behaviour.auv_radius_m,
        ),
        target_fix_period_s=s.sensing.target_fix_period_s,
        target_fix_noise_m=s.sensing.target_fix_noise_m,
        nav_noise_m=s.sensing.nav_noise_m,
        static_returns=s.sensing.static_map == "sonar",
        sonar_sees_auvs=sonar_sees_auvs(s),
        static_scan_period_s=s.sensing.static_scan_period_s,
        command_timeout_s=s.vehicle.command_timeout_s,
        seed=seed,
    )


def sonar_sees_auvs(s: Scenario) -> bool:
    """`sensing.sonar_sees_auvs` resolved: 'auto' is on with an acoustic modem."""
    mode = s.sensing.sonar_sees_auvs
    return mode == "on" or (mode == "auto" and s.comms.acoustic)


def agent_params(
    s: Scenario, auv_id: int, method: str, seed: int, publish_plan: bool
) -> AgentParams:
    """What agent `auv_id` is built from; its seed is derived from the run's seed and its id."""
    members = tuple(a.id for a in s.auvs)
    # How a failed AUV drifts, as the scenario says (its first failure's; the default
    # failure's when none is scheduled): what an AUV dead-reckons a silent hull with.
    drift = s.failures[0] if s.failures else FailureSpec()
    consensus = s.consensus
    agent = s.agent
    hunt_period_s = agent.hunt_period_s
    neighbour_stale_s, target_stale_s = agent.neighbour_stale_s, agent.target_stale_s
    plan_hold_s = reported_obstacle_s = 0.0
    hunting = s.hunting
    if s.comms.frames:
        # Over the acoustic protocol every timing is a number of cycles (agents.comms.link).
        nodes = frame_nodes(s.comms, members, s.sensing.target_fix_period_s)
        cycle = frame_cycle_s(s.comms, len(nodes))
        consensus = on_cycle(
            consensus, cycle, s.comms.election_cycles_min, s.comms.election_cycles_max
        )
        hunt_period_s = max(hunt_period_s, cycle)  # the plan cannot travel faster
        neighbour_stale_s = max(neighbour_stale_s, 2.5 * cycle)  # two frames lost
        target_stale_s = max(target_stale_s, 3.0 * cycle)
        plan_hold_s = PLAN_HOLD_CYCLES * cycle
        reported_obstacle_s = 1.5 * cycle  # until the sender's next frame, and one lost
        # a periodic replan no sooner than a plan crosses and the AUVs act on it
        hunting = dataclasses.replace(
            hunting, period_s=max(hunting.period_s, REPLAN_CYCLES * cycle)
        )
    return AgentParams(
        auv_id=auv_id,
        members=members,
        method=get_method(method),
        limits=limits_of(s),
        body_radius=s.vehicle.body_radius_m,
        target_radius=s.target.behaviour.auv_radius_m,
        # The hull radius is a vehicle property; the planner plans with the same one.
        planner=dataclasses.replace(s.planner, body_radius_m=s.vehicle.body_radius_m),
        consensus=consensus,
        hunting=hunting,
        plan_period_s=s.agent.plan_period_s,
        state_period_s=s.agent.state_period_s,
        hunt_period_s=hunt_period_s,
        standoff_m=s.agent.standoff_m,
        standoff_band_m=s.agent.standoff_band_m,
        await_plan_s=s.agent.await_plan_s,
        hull_memory_s=s.agent.hull_memory_s,
        obstacle_memory_s=s.agent.obstacle_memory_s,
        obstacle_memory_growth_m_s=s.agent.obstacle_memory_growth_m_s,
        neighbour_stale_s=neighbour_stale_s,
        target_stale_s=target_stale_s,
        seed=int(np.random.SeedSequence([seed, auv_id]).generate_state(1)[0]),
        publish_plan=publish_plan,
        fix_sigma_m=max(s.sensing.target_fix_noise_m, 0.1),
        contact_sigma_m=max(s.sensing.sonar.position_noise_m, 0.1),
        static_map=s.sensing.static_map,
        frame_protocol=s.comms.frames,
        hull_turn_rate=drift.turn_rate,
        hull_speed_decay_per_s=drift.speed_decay_per_s,
        plan_hold_s=plan_hold_s,
        provisional_plan=s.comms.frames,
        reported_obstacle_s=reported_obstacle_s,
        plan_lease_s=agent.plan_lease_elections * consensus.election_timeout_max_s
        if agent.plan_lease_elections > 0
        else math.inf,
    )
