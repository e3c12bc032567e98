"""Property tests: whatever the situation, the planner's commands respect the vehicle."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agents.planner import (
    NeighbourTrack,
    ObstacleTrack,
    Planner,
    PlannerConfig,
    traditional_dwa_config,
)
from world.gridmap import GridMap
from world.kinematics import VehicleLimits, step

LIMITS = VehicleLimits()
EPS = 1e-9


def _chart() -> GridMap:
    rng = np.random.default_rng(7)
    occ = np.zeros((80, 80), dtype=bool)
    for _ in range(12):
        cx, cy = rng.integers(5, 75, 2)
        occ[cy - 3 : cy + 3, cx - 2 : cx + 2] = True
    return GridMap(occ, 1.0)


CHART = _chart()
FREE = np.argwhere(CHART.clearance >= 3.0)  # (iy, ix) cells where an AUV may start
BASE = PlannerConfig()
CONFIGS = (BASE, traditional_dwa_config(BASE))

states = st.fixed_dictionaries(
    {
        "cell": st.integers(0, len(FREE) - 1),
        "phi": st.floats(-math.pi, math.pi),
        "v": st.floats(0.0, LIMITS.v_max),
        "w": st.floats(-LIMITS.w_max, LIMITS.w_max),
        "goal": st.tuples(st.floats(1.0, 79.0), st.floats(1.0, 79.0)),
        "traditional": st.booleans(),
        "n_nbr": st.integers(0, 3),
        "with_obstacle": st.booleans(),
        "seed": st.integers(0, 2**16),
    }
)


def _neighbours(rng: np.random.Generator, x: float, y: float, n: int) -> list[NeighbourTrack]:
    out = []
    for i in range(n):
        r, a = rng.uniform(6.0, 30.0), rng.uniform(-math.pi, math.pi)
        out.append(
            NeighbourTrack(
                i + 1,
                x + r * math.cos(a),
                y + r * math.sin(a),
                rng.uniform(-math.pi, math.pi),
                rng.uniform(0.0, 2.0),
            )
        )
    return out


@settings(
    max_examples=80, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(states)
def test_commands_and_chosen_trajectories_respect_limits(s):
    cfg = CONFIGS[int(s["traditional"])]
    rng = np.random.default_rng(s["seed"])
    iy, ix = FREE[s["cell"]]
    x, y, phi, v, w = ix + 0.5, iy + 0.5, s["phi"], s["v"], s["w"]
    planner = Planner(cfg, LIMITS, CHART, seed=s["seed"])
    obstacles = ()
    if s["with_obstacle"]:
        obstacles = (
            ObstacleTrack(
                x + rng.uniform(-25, 25),
                y + rng.uniform(-25, 25),
                rng.uniform(-1.5, 1.5),
                rng.uniform(-1.5, 1.5),
                1.5,
            ),
        )
    nbrs = _neighbours(rng, x, y, s["n_nbr"])
    span = cfg.horizon_s if cfg.improved_window else cfg.control_period_s
    static_min = cfg.body_radius_m + cfg.static_margin_m
    executed = [(v, w)]
    for cycle in range(6):  # a short closed loop: the command sequence, not one command
        plan = planner.plan(
            cycle * cfg.control_period_s, x, y, phi, v, w, s["goal"], obstacles, nbrs
        )
        assert 0.0 <= plan.v_cmd <= LIMITS.v_max
        assert abs(plan.w_cmd) <= LIMITS.w_max
        info = plan.info
        if info.mode not in ("fallback", "arrived"):
            # the set-point lies in the dynamic window it was sampled from
            assert abs(plan.v_cmd - v) <= LIMITS.a_max * span + EPS
            assert abs(plan.w_cmd - w) <= LIMITS.alpha_max * span + EPS
            cv = np.concatenate([[v], info.chosen_v])
            cw = np.concatenate([[w], info.chosen_w])
            assert np.all((cv >= -EPS) & (cv <= LIMITS.v_max + EPS))
            assert np.all(np.abs(cw) <= LIMITS.w_max + EPS)
            assert np.all(np.abs(np.diff(cv)) <= LIMITS.a_max * cfg.dt + EPS)
            assert np.all(np.abs(np.diff(cw)) <= LIMITS.alpha_max * cfg.dt + EPS)
            # the exact (world-model) rollout of the chosen command is admissible too
            clr = CHART.clearance_at(info.chosen_xy[:, 0], info.chosen_xy[:, 1])
            assert clr.min() >= static_min - EPS
            # "evade" (movers block every sample) is statically safe, the rest admissible
            assert (info.admissible == 0) if info.mode == "evade" else (info.admissible >= 1)
        for _ in range(int(round(cfg.control_period_s / cfg.dt))):
            x, y, phi, v, w = (
                float(a) for a in step(x, y, phi, v, w, plan.v_cmd, plan.w_cmd, LIMITS, cfg.dt)
            )
            executed.append((v, w))
    ex = np.array(executed)
    assert np.all(np.abs(np.diff(ex[:, 0])) <= LIMITS.a_max * cfg.dt + EPS)
    assert np.all(np.abs(np.diff(ex[:, 1])) <= LIMITS.alpha_max * cfg.dt + EPS)
