"""Core DWA behaviour: model fidelity, windows, reaching and stopping at a goal, fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.planner import Planner, PlannerConfig, traditional_dwa_config
from agents.planner.dwa import DwaCore
from agents.planner.field import ClearanceLookup
from agents.planner.window import sample_window, velocity_window, window_axes
from world.gridmap import GridMap
from world.kinematics import VehicleLimits, rollout, step

LIMITS = VehicleLimits()


def open_chart(n: int = 60) -> GridMap:
    return GridMap(np.zeros((n, n), dtype=bool), 1.0)


def drive(planner: Planner, state, goal, seconds: float, final_goal: bool = True, dt=0.1):
    """Closed loop: plan every control period, integrate with the world's step."""
    x, y, phi, v, w = state
    per = int(round(planner.config.control_period_s / dt))
    plans = []
    track = []
    for k in range(int(round(seconds / dt))):
        if k % per == 0:
            plan = planner.plan(k * dt, x, y, phi, v, w, goal, final_goal=final_goal)
            plans.append(plan)
        x, y, phi, v, w = (
            float(a) for a in step(x, y, phi, v, w, plan.v_cmd, plan.w_cmd, LIMITS, dt)
        )
        track.append((x, y, phi, v, w))
    return np.array(track), plans


def test_grid_rollout_matches_world_model():
    cfg = PlannerConfig()
    chart = open_chart()
    core = DwaCore(cfg, LIMITS, ClearanceLookup(chart), chart.resolution)
    state = (20.0, 30.0, 0.7, 1.2, -0.3)
    window = velocity_window(state[3], state[4], LIMITS, cfg.horizon_s)
    v_axis, w_axis = window_axes(window, cfg.v_samples, cfg.w_samples)
    ev = core.evaluate(*state, v_axis, w_axis, (50.0, 50.0), 2.0, *_no_movers(), None)
    v_s, w_s = sample_window(window, cfg.v_samples, cfg.w_samples)
    xs, ys, phis, vs, _ = rollout(*state, v_s, w_s, LIMITS, cfg.dt, core.steps)
    np.testing.assert_allclose(ev.rel_x.T + state[0], xs, atol=1e-5)  # float32 offsets
    np.testing.assert_allclose(ev.rel_y.T + state[1], ys, atol=1e-5)
    np.testing.assert_allclose(ev.end_phi, phis[:, -1], atol=1e-12)
    np.testing.assert_allclose(ev.end_v, vs[:, -1], atol=1e-12)
    assert ev.v_cmd.shape[0] >= 400


def _no_movers():
    from agents.planner.dwa import MovingSet

    return MovingSet.empty(), MovingSet.empty()


def test_improved_window_spans_prediction_period():
    cfg = PlannerConfig()
    improved = velocity_window(1.0, 0.0, LIMITS, cfg.horizon_s)
    one_cycle = velocity_window(1.0, 0.0, LIMITS, cfg.control_period_s)
    assert improved[0] == 0.0 and improved[1] == LIMITS.v_max
    assert math.isclose(one_cycle[1] - one_cycle[0], 2 * LIMITS.a_max * cfg.control_period_s)
    assert improved[3] - improved[2] > one_cycle[3] - one_cycle[2]


def test_reaches_final_goal_and_stops():
    planner = Planner(PlannerConfig(), LIMITS, open_chart(), seed=1)
    goal = (50.0, 45.0)
    track, plans = drive(planner, (8.0, 10.0, 0.0, 0.0, 0.0), goal, 60.0)
    d = np.hypot(track[:, 0] - goal[0], track[:, 1] - goal[1])
    assert d[-1] < 3.0
    assert track[-1, 3] < 0.05  # stopped
    assert plans[-1].info.mode == "arrived"
    assert planner.counters["fallbacks"] == 0


def test_keeps_static_clearance_past_a_wall():
    occ = np.zeros((60, 60), dtype=bool)
    occ[20:40, 30:32] = True  # a wall right across the direct line
    chart = GridMap(occ, 1.0)
    cfg = PlannerConfig()
    planner = Planner(cfg, LIMITS, chart, seed=2)
    track, _ = drive(planner, (10.0, 30.0, 0.0, 0.0, 0.0), (52.0, 30.0), 80.0)
    clr = chart.clearance_at(track[:, 0], track[:, 1])
    assert clr.min() >= cfg.body_radius_m + cfg.static_margin_m - 1e-9
    assert math.hypot(track[-1, 0] - 52.0, track[-1, 1] - 30.0) < 3.0


def test_traditional_preset_switches_everything_off():
    base = PlannerConfig(w_rule=0.3)
    trad = traditional_dwa_config(base)
    assert not (
        trad.improved_window
        or trad.sampling_window
        or trad.sagrrt
        or trad.dagrrt
        or trad.avoid_rule
    )
    assert trad.w_rule == 0.3 and trad.v_samples == base.v_samples


def test_fallback_when_nothing_is_admissible():
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 22:] = True  # a wall 1.5 m ahead at full speed: no way to stop in time
    chart = GridMap(occ, 1.0)
    planner = Planner(PlannerConfig(), LIMITS, chart, seed=3)
    plan = planner.plan(0.0, 19.5, 10.0, 0.0, 2.0, 0.0, (35.0, 10.0))
    assert plan.info.mode == "fallback"
    assert plan.v_cmd == 0.0 and abs(plan.w_cmd) == LIMITS.w_max
    assert plan.w_cmd > 0  # more free water to the north (left) than the south edge
    assert planner.counters["fallbacks"] == 1


@pytest.mark.parametrize(
    ("other_xy", "phi", "v", "at_least"),
    [((30.0, 34.5), 0.0, 1.0, 7.5), ((31.0, 25.5), 0.3, 1.5, 8.5)],
)
def test_evading_a_neighbour_already_inside_its_margin_moves_away_from_it(
    other_xy, phi, v, at_least
):
    """Inside the margin the closest approach is now, the same for most samples: the
    tie goes to the sample that ends farthest off (fuzz-1-0081), not the first found."""
    from agents.planner import NeighbourTrack

    planner = Planner(PlannerConfig(), LIMITS, open_chart(), seed=4)
    other = NeighbourTrack(2, *other_xy, 0.0, 0.0)  # at rest, 4.5 m off: inside R_d + margin
    plan = planner.plan(0.0, 30.0, 30.0, phi, v, 0.0, (60.0, 30.0), neighbours=[other])
    assert plan.info.mode == "evade"
    end = plan.info.chosen_xy[-1]
    # (the first of the tied samples ends 6.5 and 7.3 m off)
    assert math.hypot(end[0] - other_xy[0], end[1] - other_xy[1]) >= at_least


@pytest.mark.parametrize(("still_x", "at_least"), [(20.0, 6.0), (22.0, 5.0)])
def test_evading_a_stale_neighbour_s_disc_does_not_run_onto_a_neighbour_it_is_clear_of(
    still_x, at_least
):
    """fuzz-1-0918: an AUV inside the disc a neighbour's 8 s old frame has grown to
    fled it at full speed onto a neighbour at rest ahead. The one it is clear of now
    is kept clear (R_d + margin = 6 m), or entered least when it cannot be (at 8 m
    ahead and 2 m/s, no sample keeps 6 m: it brakes and turns). On the old rule both
    ran on at 2 m/s, ending 4.0 and 2.1 m from it."""
    from agents.planner import NeighbourTrack

    planner = Planner(PlannerConfig(), LIMITS, open_chart(), seed=4)
    behind = NeighbourTrack(2, 47.0, 30.0, math.pi, 2.0, age_s=8.0)  # gaining on us
    still = NeighbourTrack(3, still_x, 30.5, 0.0, 0.0)
    nbrs = [behind, still]
    plan = planner.plan(0.0, 30.0, 30.0, math.pi, 2.0, 0.0, (60.0, 30.0), neighbours=nbrs)
    assert plan.info.mode == "evade"
    xy = plan.info.chosen_xy
    assert np.hypot(xy[:, 0] - still_x, xy[:, 1] - 30.5).min() >= at_least


def test_evades_when_a_neighbour_leaves_no_admissible_sample():
    """An AUV crossing close ahead: nothing stays clear of its prediction, so keep most gap."""
    from agents.planner import NeighbourTrack

    cfg = PlannerConfig()
    planner = Planner(cfg, LIMITS, open_chart(), seed=4)
    state = (30.0, 30.0, 0.0, 1.5, 0.0)
    other = NeighbourTrack(2, 36.0, 36.0, -math.pi / 2, 2.0)  # crossing our bow from port
    plan = planner.plan(0.0, *state, (55.0, 30.0), neighbours=[other])
    assert plan.info.mode == "evade" and plan.info.admissible == 0
    assert planner.counters["evasions"] == 1 and planner.counters["fallbacks"] == 1

    t = cfg.dt * np.arange(1, planner.steps + 1)
    ox, oy = other.x + 0.0 * t, other.y - other.speed * t

    def closest(xy):
        return float(np.min(np.hypot(xy[:, 0] - ox, xy[:, 1] - oy)))

    # it keeps more distance than a plain stop would
    xs, ys, *_ = rollout(*state, np.array([0.0]), np.array([0.0]), LIMITS, cfg.dt, planner.steps)
    assert closest(plan.info.chosen_xy) > closest(np.stack([xs[0], ys[0]], axis=1)) + 0.5


def test_same_seed_same_run():
    occ = np.zeros((60, 80), dtype=bool)
    occ[15:46, 45:48] = True
    occ[15:18, 25:48] = True
    occ[43:46, 25:48] = True
    chart = GridMap(occ, 1.0)
    runs = []
    for _ in range(2):
        planner = Planner(PlannerConfig(), LIMITS, chart, seed=11)
        track, plans = drive(planner, (8.0, 30.0, 0.0, 0.0, 0.0), (70.0, 30.0), 40.0)
        runs.append((track, [p.info.guidance for p in plans], planner.counters))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1] and runs[0][2] == runs[1][2]
    assert runs[0][2]["sagrrt_runs"] >= 1  # the search (seeded) was part of it


def test_grid_profiles_are_the_shared_model_to_the_bit():
    """DwaCore.profiles ramps speeds and turn rates as one array: the same bits as
    world.kinematics.command_profiles with the heading wrapped, over random states."""
    from world.geometry import wrap_angle
    from world.kinematics import command_profiles

    cfg = PlannerConfig()
    chart = open_chart()
    core = DwaCore(cfg, LIMITS, ClearanceLookup(chart), chart.resolution)
    rng = np.random.default_rng(4)
    for _ in range(200):
        v = float(rng.uniform(-0.1, LIMITS.v_max + 0.1))  # a little outside, as rounding gives
        w = float(rng.uniform(-LIMITS.w_max - 0.1, LIMITS.w_max + 0.1))
        phi = float(rng.uniform(-10.0, 10.0))
        window = velocity_window(v, w, LIMITS, cfg.horizon_s)
        v_axis, w_axis = window_axes(window, cfg.v_samples, cfg.w_samples)
        v_axis = v_axis + rng.choice([0.0, 0.3, -0.3]) * rng.random(v_axis.size)  # some clipped
        vs, phis, ws = core.profiles(0.0, 0.0, phi, v, w, v_axis, w_axis)
        want = command_profiles(phi, v, w, v_axis, w_axis, LIMITS, cfg.dt, core.steps)
        want_v, want_w, raw = want
        assert vs.tobytes() == want_v.tobytes() and ws.tobytes() == want_w.tobytes()
        assert phis.tobytes() == np.asarray(wrap_angle(raw)).tobytes()
