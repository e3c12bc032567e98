"""Pieces of the improvements: sampling window, key points, SAGRRT, DAGRRT, avoid-right rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.planner import ObstacleTrack, Planner, PlannerConfig, rrt
from agents.planner import avoid_rule as ar
from agents.planner import dagrrt as dag
from agents.planner.sagrrt import sagrrt
from agents.planner.sampling_window import trap_flag
from world.gridmap import GridMap
from world.kinematics import VehicleLimits

LIMITS = VehicleLimits()
CFG = PlannerConfig()


def u_chart() -> GridMap:
    occ = np.zeros((60, 80), dtype=bool)
    occ[15:46, 45:48] = True
    occ[15:18, 25:48] = True
    occ[43:46, 25:48] = True
    return GridMap(occ, 1.0)


# --- obstacle sampling window (3.3) ----------------------------------------------------------
def test_trap_flag_inside_u_but_not_in_open_water_or_facing_the_exit():
    chart = u_chart()
    inside, _, ranges = trap_flag(chart, 35.0, 30.0, 0.0, CFG.theta_r, CFG.rho_m, CFG.n_rays)
    assert inside and np.all(ranges < CFG.rho_m)
    facing_exit, _, _ = trap_flag(chart, 35.0, 30.0, math.pi, CFG.theta_r, CFG.rho_m, CFG.n_rays)
    assert not facing_exit
    # outside the U, looking into it: the bottom is still further away than rho
    outside, _, _ = trap_flag(chart, 10.0, 30.0, 0.0, CFG.theta_r, CFG.rho_m, CFG.n_rays)
    assert not outside
    # the map border is a wall too
    cornered, _, _ = trap_flag(chart, 5.0, 30.0, math.pi, CFG.theta_r, CFG.rho_m, CFG.n_rays)
    assert cornered


# --- key points (Figure 4) ------------------------------------------------------------------
def test_key_points_keep_only_points_whose_skipping_collides():
    # An L-shaped detour round a block: 0 -> ... -> corner -> ... -> end.
    occ = np.zeros((40, 40), dtype=bool)
    occ[0:25, 15:20] = True  # block south of the line y = 30 between x = 15 and 20
    chart = GridMap(occ, 1.0)
    path = np.array(
        [[5, 5], [7, 12], [9, 20], [12, 30], [18, 31], [24, 30], [28, 20], [30, 10], [32, 5]],
        dtype=float,
    )

    def free_from(ax, ay, anchor, qx, qy):
        return chart.segments_free(ax, ay, qx, qy, 1.0)

    keep = rrt.key_points(path, free_from)
    assert keep[-1] == len(path) - 1
    # every consecutive pair of kept points (from the start) is connected...
    pts = np.vstack([path[:1], path[keep]])
    assert chart.segments_free(pts[:-1, 0], pts[:-1, 1], pts[1:, 0], pts[1:, 1], 1.0).all()
    # ...and dropping any kept key point (but the last) would collide
    for i in range(1, len(pts) - 1):
        assert not chart.line_of_sight(*pts[i - 1], *pts[i + 1], 1.0)
    assert len(keep) < len(path) - 1


# --- SAGRRT (3.4) -----------------------------------------------------------------------------
def test_sagrrt_guidance_leads_out_of_the_u_and_is_deterministic():
    chart = u_chart()
    start, goal = (38.0, 30.0), (70.0, 30.0)
    a = sagrrt(chart, start, goal, CFG, np.random.default_rng(5))
    b = sagrrt(chart, start, goal, CFG, np.random.default_rng(5))
    assert a.found and a.guidance == b.guidance
    pts = np.vstack([[start], np.asarray(a.guidance)])
    root_margin = CFG.body_radius_m + CFG.static_margin_m
    assert chart.segments_free(pts[0, 0], pts[0, 1], pts[1, 0], pts[1, 1], root_margin)
    assert chart.segments_free(
        pts[1:-1, 0], pts[1:-1, 1], pts[2:, 0], pts[2:, 1], CFG.rrt_margin_m
    ).all()
    assert chart.line_of_sight(*pts[-1], *goal, CFG.rrt_margin_m)  # local goal sees the goal
    assert a.edges.shape[1] == 4 and a.edges.shape[0] == a.nodes - 1
    assert a.iterations <= CFG.rrt_max_iterations


def test_sagrrt_failure_is_bounded_counted_and_graceful():
    occ = np.zeros((60, 60), dtype=bool)
    occ[35:50, 35:50] = True
    occ[39:46, 39:46] = False  # a sealed box round the goal
    chart = GridMap(occ, 1.0)
    cfg = PlannerConfig(rrt_max_iterations=300)
    res = sagrrt(chart, (10.0, 10.0), (42.0, 42.0), cfg, np.random.default_rng(0))
    assert not res.found and res.iterations == 300
    planner = Planner(cfg, LIMITS, chart, seed=0)
    plan = None
    for k in range(60):  # facing the sealed box until the stall detector asks for help
        plan = planner.plan(k * 0.5, 30.0, 42.0, 0.0, 0.0, 0.0, (42.0, 42.0))
    assert planner.counters["sagrrt_runs"] >= 1
    assert planner.counters["sagrrt_failures"] == planner.counters["sagrrt_runs"]
    assert plan is not None and plan.info.mode in ("goal", "stalled")


def test_paper_trigger_searches_on_the_trap_flag_alone():
    # Inside the U facing its bottom, every sampling ray hits a wall (F_a = 1), but the
    # goal behind the AUV, out through the opening, is in plain sight.
    chart = u_chart()
    state, goal = (35.0, 30.0, 0.0, 0.5, 0.0), (10.0, 30.0)
    ours = Planner(PlannerConfig(), LIMITS, chart, seed=1)
    plan = ours.plan(0.0, *state, goal)
    assert plan.info.trap
    assert ours.counters["sagrrt_runs"] == 0  # today's default: the goal in sight gates it
    paper = Planner(PlannerConfig(sagrrt_trigger="trap"), LIMITS, chart, seed=1)
    plan = paper.plan(0.0, *state, goal)
    assert plan.info.trap and paper.counters["sagrrt_runs"] == 1
    assert paper.counters["trap_flags"] == 1
    assert plan.info.mode == "sagrrt" and plan.info.guidance


def test_paper_trigger_does_not_search_on_a_stall_without_the_trap_flag():
    # Facing the sealed box of the failure test from open water: no F_a, only a stall.
    occ = np.zeros((60, 60), dtype=bool)
    occ[35:50, 35:50] = True
    occ[39:46, 39:46] = False
    chart = GridMap(occ, 1.0)
    runs = {}
    for trigger in ("trap_or_stall_goal_hidden", "trap"):
        cfg = PlannerConfig(rrt_max_iterations=300, sagrrt_trigger=trigger)
        planner = Planner(cfg, LIMITS, chart, seed=0)
        traps = 0
        for k in range(60):
            traps += planner.plan(k * 0.5, 0.5, 42.0, 0.0, 0.0, 0.0, (42.0, 42.0)).info.trap
        assert traps == 0 and planner.counters["stalls"] >= 1
        runs[trigger] = planner.counters["sagrrt_runs"]
    assert runs["trap_or_stall_goal_hidden"] >= 1 and runs["trap"] == 0


def test_unknown_sagrrt_trigger_is_refused():
    with pytest.raises(ValueError, match="sagrrt_trigger"):
        PlannerConfig(sagrrt_trigger="always")


# --- DAGRRT (3.5) ----------------------------------------------------------------------------
def test_turn_time_bang_bang_cases():
    w, a = LIMITS.w_max, LIMITS.alpha_max
    # pi >= w^2/alpha = 2 pi / 3: trapezoid
    assert dag.turn_time(math.pi, w, a) == pytest.approx(math.pi / w + w / a)
    # pi/2 < 2 pi / 3: triangle
    assert dag.turn_time(math.pi / 2, w, a) == pytest.approx(2 * math.sqrt(math.pi / 2 / a))
    # both branches meet at the switch angle
    th = w * w / a
    assert dag.turn_time(th, w, a) == pytest.approx(2 * math.sqrt(th / a))
    assert dag.steering_time(LIMITS, (math.pi, math.pi / 2)) == pytest.approx(5 + 2 * math.sqrt(3))


def test_safe_distance_formula_and_monotone_in_obstacle_speed():
    t_w = dag.steering_time(LIMITS, CFG.maneuver_angles)
    v_o, d_o = 0.5144, 4.0  # 1 kn, 4 m body
    expect = v_o * ((2.0 + v_o) / 0.5 + t_w + math.sqrt(2 * d_o / 0.5)) + (4.0 + v_o**2) / 1.0 + 2.0
    assert dag.safe_distance(v_o, d_o, LIMITS, t_w, 2.0) == pytest.approx(expect)
    ds = [dag.safe_distance(v, d_o, LIMITS, t_w, 2.0) for v in (0.0, 0.5, 1.0, 2.0)]
    assert all(b > a for a, b in zip(ds, ds[1:], strict=False))


def test_danger_region_lies_ahead_of_the_obstacle_and_moves_with_it():
    zone = dag.danger_zone(ObstacleTrack(50.0, 50.0, 1.0, 0.0, 2.0), LIMITS, CFG)
    assert zone.in_danger(50.0 + zone.d_s * 0.5, 50.0)  # ahead
    assert not zone.in_danger(50.0 - zone.core - 1.0, 50.0)  # just behind its circle
    assert zone.in_danger(50.0 - zone.core + 0.5, 50.0)  # its own circle
    later = 10.0
    assert not zone.in_danger(50.0 + 1.0, 50.0, later)  # it has moved on by then
    assert zone.gap(50.0 + 1.0, 50.0, later) > 0.0


def test_dagrrt_guidance_stays_out_of_the_danger_region_over_time():
    chart = GridMap(np.zeros((120, 200), dtype=bool), 1.0)
    ob = ObstacleTrack(66.0, 22.5, 0.0, 1.5, 2.0)
    zone = dag.danger_zone(ob, LIMITS, CFG)
    start, goal = (30.0, 60.0), (180.0, 60.0)
    res = dag.dagrrt(chart, start, goal, [zone], LIMITS, CFG, np.random.default_rng(1))
    assert res.found and res.guidance
    v_ref = LIMITS.v_max * CFG.dagrrt_speed_factor
    # walk the guidance at v_ref, sampling every metre: never inside the danger region
    pts = np.vstack([[start], np.asarray(res.guidance)])
    t0 = 0.0
    for a, b in zip(pts[:-1], pts[1:], strict=False):
        length = float(np.hypot(*(b - a)))
        s = np.linspace(0.0, 1.0, max(2, int(length) + 1))
        px, py = a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s
        assert not zone.in_danger(px, py, t0 + s * length / v_ref)[1:].any()
        t0 += length / v_ref


# --- avoid-right rule (4.2) -------------------------------------------------------------------
def test_base_direction_is_bearing_rotated_clockwise_and_wrapped():
    d = ar.base_directions(0.0, 0.0, np.array([10.0, -10.0]), np.array([0.0, -0.001]), math.pi / 4)
    assert d[0] == pytest.approx(-math.pi / 4)
    assert d[1] == pytest.approx(math.pi - math.pi / 4, abs=1e-3)  # wrapped past -pi


def test_several_neighbours_pick_the_most_clockwise_candidate():
    # heading north; one AUV dead ahead, one ahead-right: turn further right
    cands = np.array([math.pi / 2 - math.pi / 4, math.pi / 4 - math.pi / 4])
    assert ar.pick_direction(cands, math.pi / 2) == pytest.approx(0.0)
    # heading west (phi = pi): the candidate nearer the stern (east) side wins
    cands = np.array([math.pi - 0.3, math.pi - 0.9])
    assert ar.pick_direction(cands, math.pi) == pytest.approx(math.pi - 0.9)


def test_rule_only_applies_inside_r_a_and_when_closing():
    kw = dict(r_a=20.0, delta=math.pi / 4, only_closing=True)
    ahead = (np.array([15.0]), np.array([0.0]))
    closing = ar.avoidance_direction(
        0.0, 0.0, 0.0, 1.0, *ahead, np.array([-1.0]), np.array([0.0]), **kw
    )
    assert closing == pytest.approx(-math.pi / 4)
    leaving = ar.avoidance_direction(
        0.0, 0.0, 0.0, 1.0, *ahead, np.array([2.0]), np.array([0.0]), **kw
    )
    assert leaving is None
    far = ar.avoidance_direction(
        0.0,
        0.0,
        0.0,
        1.0,
        np.array([25.0]),
        np.array([0.0]),
        np.array([-1.0]),
        np.array([0.0]),
        **kw,
    )
    assert far is None
