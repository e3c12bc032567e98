"""Closed-loop situations with a clear right answer (issue 3's list).

Every run integrates with world.kinematics.step at 0.1 s and calls each AUV's
Planner every control period, exactly as the runner does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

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
DT = 0.1


def simulate(
    chart: GridMap,
    cfg: PlannerConfig,
    starts: Sequence[tuple[float, float, float]],
    goals: Sequence[tuple[float, float]],
    seconds: float,
    obstacle: tuple[float, float, float, float, float] | None = None,
    guide_round: bool = True,
):
    """Run n AUVs (and optionally one constant-velocity obstacle); returns per-step arrays."""
    n = len(starts)
    planners = [Planner(cfg, LIMITS, chart, seed=i) for i in range(n)]
    st = np.array([[*s, 0.0, 0.0] for s in starts], dtype=float)  # x, y, phi, v, w
    cmd = np.zeros((n, 2))
    per = int(round(cfg.control_period_s / DT))
    ob = None if obstacle is None else np.array(obstacle, dtype=float)
    states, obs_xy, modes = [], [], [[] for _ in range(n)]
    for k in range(int(round(seconds / DT))):
        if k % per == 0:
            tracks = () if ob is None else (ObstacleTrack(*ob, guide_round=guide_round),)
            for i in range(n):
                others = [NeighbourTrack(j, *st[j, :4]) for j in range(n) if j != i]
                plan = planners[i].plan(k * DT, *st[i], goals[i], tracks, others, final_goal=True)
                cmd[i] = (plan.v_cmd, plan.w_cmd)
                modes[i].append(plan.info.mode)
        st = np.stack(step(*st.T, cmd[:, 0], cmd[:, 1], LIMITS, DT), axis=1)
        if ob is not None:
            ob[0] += ob[2] * DT
            ob[1] += ob[3] * DT
            obs_xy.append(ob[:2].copy())
        states.append(st.copy())
    return np.array(states), np.array(obs_xy), planners, modes


def u_trap_chart() -> GridMap:
    """A U opening west, its bottom across the straight line from start to goal."""
    occ = np.zeros((60, 80), dtype=bool)
    occ[15:46, 45:48] = True  # bottom of the U
    occ[15:18, 25:48] = True  # southern arm
    occ[43:46, 25:48] = True  # northern arm
    return GridMap(occ, 1.0)


def test_u_trap_improved_escapes_traditional_stagnates():
    chart = u_trap_chart()
    start, goal = [(8.0, 30.0, 0.0)], [(70.0, 30.0)]
    base = PlannerConfig()
    states, _, planners, modes = simulate(chart, base, start, goal, 90.0)
    d_improved = np.hypot(states[:, 0, 0] - goal[0][0], states[:, 0, 1] - goal[0][1])
    assert d_improved.min() <= base.goal_tolerance_m + 0.5
    assert planners[0].counters["sagrrt_runs"] >= 1
    assert "sagrrt" in modes[0]
    clr = chart.clearance_at(states[:, 0, 0], states[:, 0, 1])
    assert clr.min() >= base.body_radius_m + base.static_margin_m - 1e-9

    states_t, _, planners_t, modes_t = simulate(
        chart, traditional_dwa_config(base), start, goal, 90.0
    )
    d_trad = np.hypot(states_t[:, 0, 0] - goal[0][0], states_t[:, 0, 1] - goal[0][1])
    assert d_trad.min() > 20.0  # never got out: the goal is behind the U
    assert "stalled" in modes_t[0] and planners_t[0].counters["stalls"] >= 1
    assert planners_t[0].counters["sagrrt_runs"] == 0


def test_fast_dynamic_obstacle_crossing_keeps_clearance():
    chart = GridMap(np.zeros((120, 200), dtype=bool), 1.0)
    cfg = PlannerConfig()
    v_o, t_meet = 1.5, 25.0  # 3 kn, three times the paper's obstacle; aimed at the AUV
    x_meet = 16.0 + 2.0 * t_meet  # where the AUV would be at t_meet going straight
    obstacle = (x_meet, 60.0 - v_o * t_meet, 0.0, v_o, 2.0)
    states, obs_xy, planners, modes = simulate(
        chart, cfg, [(20.0, 60.0, 0.0)], [(180.0, 60.0)], 110.0, obstacle
    )
    gap = np.hypot(states[:, 0, 0] - obs_xy[:, 0], states[:, 0, 1] - obs_xy[:, 1])
    keep_out = obstacle[4] + cfg.body_radius_m + cfg.dynamic_margin_m
    assert gap.min() > keep_out
    assert planners[0].counters["dagrrt_runs"] >= 1 and "dagrrt" in modes[0]
    assert math.hypot(states[-1, 0, 0] - 180.0, states[-1, 0, 1] - 60.0) < 3.0

    # Going straight would have hit it: the situation really needed avoiding.
    t = np.arange(1, states.shape[0] + 1) * DT
    straight_x = np.clip(
        20.0 + np.minimum(t, 4.0) ** 2 / 4.0 + 2.0 * np.maximum(t - 4.0, 0.0), None, 180.0
    )
    assert np.hypot(straight_x - obs_xy[:, 0], 60.0 - obs_xy[:, 1]).min() < keep_out


def test_obstacle_not_guided_round_is_still_kept_clear_by_the_dwa():
    """guide_round=False (e.g. the hunted target): no DAGRRT, yet no collision."""
    chart = GridMap(np.zeros((120, 200), dtype=bool), 1.0)
    cfg = PlannerConfig()
    obstacle = (66.0, 60.0 - 1.5 * 25.0, 0.0, 1.5, 2.0)
    states, obs_xy, planners, _ = simulate(
        chart, cfg, [(20.0, 60.0, 0.0)], [(180.0, 60.0)], 110.0, obstacle, guide_round=False
    )
    gap = np.hypot(states[:, 0, 0] - obs_xy[:, 0], states[:, 0, 1] - obs_xy[:, 1])
    assert gap.min() > obstacle[4] + cfg.body_radius_m + cfg.dynamic_margin_m
    assert planners[0].counters["dagrrt_runs"] == 0


def _lateral(a: np.ndarray, b: np.ndarray) -> float:
    """Signed offset of b from a's heading line: > 0 when b is on a's left (port) side."""
    return math.cos(a[2]) * (b[1] - a[1]) - math.sin(a[2]) * (b[0] - a[0])


def test_head_on_both_pass_on_the_right():
    chart = GridMap(np.zeros((120, 120), dtype=bool), 1.0)
    cfg = PlannerConfig()
    starts = [(10.0, 60.0, 0.0), (110.0, 60.0, math.pi)]
    goals = [(110.0, 60.0), (10.0, 60.0)]
    states, _, planners, _ = simulate(chart, cfg, starts, goals, 90.0)
    sep = np.hypot(states[:, 0, 0] - states[:, 1, 0], states[:, 0, 1] - states[:, 1, 1])
    assert sep.min() > cfg.r_d_m
    k = int(np.argmin(sep))
    # Both turned to starboard: each sees the other on its port side when they pass.
    assert _lateral(states[k, 0], states[k, 1]) > 1.0
    assert _lateral(states[k, 1], states[k, 0]) > 1.0
    # ...and the AUV heading east passed south of the one heading west.
    assert states[k, 0, 1] < states[k, 1, 1]
    for i, g in enumerate(goals):
        assert math.hypot(states[-1, i, 0] - g[0], states[-1, i, 1] - g[1]) < 3.0


def test_head_on_without_rule_is_not_forced_right():
    """Control: the right-side pass comes from the rule term, not from chance.

    The stop check against other AUVs (mover_stop_check) is off here: it breaks the
    head-on symmetry by itself, and both AUVs then pass right without the rule, so the
    control would no longer tell the rule's effect from it.
    """
    chart = GridMap(np.zeros((120, 120), dtype=bool), 1.0)
    cfg = PlannerConfig(avoid_rule=False, mover_stop_check="none")
    starts = [(10.0, 60.0, 0.0), (110.0, 60.0, math.pi)]
    states, _, _, _ = simulate(chart, cfg, starts, [(110.0, 60.0), (10.0, 60.0)], 90.0)
    sep = np.hypot(states[:, 0, 0] - states[:, 1, 0], states[:, 0, 1] - states[:, 1, 1])
    k = int(np.argmin(sep))
    assert sep.min() > cfg.r_d_m
    assert not (
        _lateral(states[k, 0], states[k, 1]) > 1.0 and _lateral(states[k, 1], states[k, 0]) > 1.0
    )


def test_four_auvs_swap_corners_without_collision():
    chart = GridMap(np.zeros((120, 120), dtype=bool), 1.0)
    cfg = PlannerConfig()
    starts = [
        (10.0, 10.0, math.pi / 4),
        (110.0, 10.0, 3 * math.pi / 4),
        (110.0, 110.0, -3 * math.pi / 4),
        (10.0, 110.0, -math.pi / 4),
    ]
    goals = [(110.0, 110.0), (10.0, 110.0), (10.0, 10.0), (110.0, 10.0)]
    states, _, planners, _ = simulate(chart, cfg, starts, goals, 140.0)
    xy = states[:, :, :2]
    d = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)
    d += np.eye(4)[None] * 1e9
    assert d.min() > cfg.r_d_m
    for i, g in enumerate(goals):
        assert math.hypot(xy[-1, i, 0] - g[0], xy[-1, i, 1] - g[1]) < 3.0
    assert all(p.counters["fallbacks"] == 0 for p in planners)
