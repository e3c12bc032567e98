"""The DWA's dynamic-obstacle admissibility and its mover pre-filter, each on its own.

In the captured cycles of the reference comparison no sample is excluded by the
dynamic-obstacle constraint alone, and the reference reuses the core's pre-filter, so
neither could fail there (tests/mutation/REPORT.md). These cases are built so that each
rule is the only thing deciding the outcome: open water, so that the static checks pass
every sample, and one mover.
"""

from __future__ import annotations

import numpy as np

from agents.planner import PlannerConfig
from agents.planner.dwa import DwaCore, Evaluation, MovingSet
from agents.planner.field import ClearanceLookup
from agents.planner.window import velocity_window, window_axes
from world.gridmap import GridMap
from world.kinematics import VehicleLimits

LIMITS = VehicleLimits()
# The horizon's rules alone; the straight stop after it (mover_stop_check) has its own tests.
CFG = PlannerConfig(mover_stop_check="none")
STATE = (30.0, 30.0, 0.0, 1.0, 0.0)  # x, y, heading east, 1 m/s, no turn
GOAL = (55.0, 30.0)


def core(cfg: PlannerConfig = CFG) -> DwaCore:
    chart = GridMap(np.zeros((60, 60), dtype=bool), 1.0)
    return DwaCore(cfg, LIMITS, ClearanceLookup(chart), chart.resolution)


def evaluate(c: DwaCore, obstacles: MovingSet) -> Evaluation:
    window = velocity_window(STATE[3], STATE[4], LIMITS, CFG.horizon_s)
    v_axis, w_axis = window_axes(window, CFG.v_samples, CFG.w_samples)
    empty = MovingSet.empty()
    return c.evaluate(*STATE, v_axis, w_axis, GOAL, 2.0, obstacles, empty, None)


def mover(x: float, y: float, vx: float, vy: float, keep_out: float) -> MovingSet:
    return MovingSet(np.array([[x], [y], [vx], [vy], [keep_out]], dtype=float))


def gaps(c: DwaCore, ev: Evaluation, m: MovingSet) -> np.ndarray:
    """Each sample's smallest centre distance to the mover's prediction, less its keep-out,
    computed here from the rollout's positions: (S,)."""
    t = c.t[:, None]  # (H, 1)
    mx = m.x[0] + m.vx[0] * t
    my = m.y[0] + m.vy[0] * t
    x = ev.rel_x.astype(float) + STATE[0]
    y = ev.rel_y.astype(float) + STATE[1]
    return np.hypot(x - mx, y - my).min(axis=0) - m.keep_out[0]


def test_only_the_dynamic_obstacle_constraint_excludes_samples() -> None:
    c = core()
    assert evaluate(c, MovingSet.empty()).admissible.all()  # open water: statically all fine
    rock = mover(34.0, 30.0, 0.0, 0.0, 1.5)  # a drifting obstacle at rest, 4 m ahead
    ev = evaluate(c, rock)
    expected = gaps(c, ev, rock) >= CFG.dynamic_margin_m
    clear_cut = np.abs(gaps(c, ev, rock) - CFG.dynamic_margin_m) > 1e-3  # away from float32 ties
    assert 0 < expected.sum() < expected.size  # some samples hit it, some turn away
    np.testing.assert_array_equal(ev.admissible[clear_cut], expected[clear_cut])
    assert ev.best >= 0 and ev.admissible[ev.best]


def test_a_fast_mover_from_beyond_the_caps_is_kept_by_its_own_speed() -> None:
    # 30 m off, closing at 10 m/s: within the horizon it sweeps through our position, so the
    # pre-filter must count its travel (speed x horizon), not only the distance now.
    reach = max(STATE[3], LIMITS.v_max) * CFG.horizon_s
    cap = CFG.dynamic_margin_m + CFG.dynamic_cap_m
    fast = mover(60.0, 30.0, -10.0, 0.0, 2.0)
    still = mover(60.0, 30.0, 0.0, 0.0, 2.0)
    dist_less_keep_out = 30.0 - 2.0
    assert cap + reach < dist_less_keep_out <= cap + reach + 10.0 * CFG.horizon_s
    assert fast.near_mask(*STATE[:2], reach, CFG.horizon_s, cap) is None  # kept: all of one
    assert not still.near_mask(*STATE[:2], reach, CFG.horizon_s, cap).any()  # dropped
    c = core()
    ev = evaluate(c, fast)
    hit = gaps(c, ev, fast) < CFG.dynamic_margin_m - 1e-3
    assert hit.any() and not ev.admissible[hit].any()
    assert evaluate(c, still).admissible.all()  # at rest out there it is rightly left out


def test_near_keeps_a_mover_by_its_speed_and_drops_it_without() -> None:
    movers = MovingSet(
        np.array(
            [
                [0.0, 0.0, 0.0],  # x
                [20.0, 20.0, 5.0],  # y: two far off, one near
                [0.0, 0.0, 0.0],  # vx
                [-4.0, 0.0, 0.0],  # vy: the first closes at 4 m/s
                [1.0, 1.0, 1.0],  # keep-out
            ]
        )
    )
    # reach 2 + cap 5 = 7 < 19 (the far ones) <= 7 + 4 m/s x 3 s = 19 (the fast one)
    kept = movers.near(0.0, 0.0, 2.0, 3.0, 5.0)
    np.testing.assert_array_equal(kept.y, [20.0, 5.0])
    np.testing.assert_array_equal(kept.vy, [-4.0, 0.0])


# --- the reach of the pre-filter, the open-water shortcut, the squeeze floor ----------
def test_the_pre_filter_reaches_as_far_as_the_fastest_sample_goes() -> None:
    # A mover at rest just inside cap + reach, with reach = top speed x horizon (6 m here):
    # it is kept, and though it cannot be hit it changes the dynamic critic's scores.
    c = core()
    window = velocity_window(STATE[3], STATE[4], LIMITS, CFG.horizon_s)
    v_axis, _ = window_axes(window, CFG.v_samples, CFG.w_samples)
    reach = max(STATE[3], float(v_axis[-1])) * CFG.horizon_s
    assert reach == 6.0 and float(v_axis[-2]) * CFG.horizon_s < reach - 0.2
    cap = CFG.dynamic_margin_m + CFG.dynamic_cap_m
    edge = mover(30.0 + cap + reach - 0.1 + 1.0, 30.0, 0.0, 0.0, 1.0)  # 0.1 m inside
    assert edge.near_mask(*STATE[:2], reach, CFG.horizon_s, cap) is None
    with_it = evaluate(c, edge).total.copy()
    without = evaluate(c, MovingSet.empty()).total.copy()
    assert not np.allclose(with_it, without)


def test_open_water_saturates_the_static_clearance_of_every_sample() -> None:
    c = core()
    window = velocity_window(STATE[3], STATE[4], LIMITS, CFG.horizon_s)
    v_axis, w_axis = window_axes(window, CFG.v_samples, CFG.w_samples)
    roll = c._rollout(*STATE, v_axis, w_axis)
    empty = MovingSet.empty()
    adm = c._admissibility(STATE[0], STATE[1], STATE[3], v_axis, roll, empty, empty)
    assert adm.ok.all()
    np.testing.assert_array_equal(adm.static_clear, c.static_min + CFG.clearance_cap_m)


def test_the_papers_clearance_term_runs_in_open_water() -> None:
    cfg = PlannerConfig(clearance_term="distance_to_collision")
    chart = GridMap(np.zeros((60, 60), dtype=bool), 1.0)
    c = DwaCore(cfg, LIMITS, ClearanceLookup(chart), chart.resolution)
    window = velocity_window(STATE[3], STATE[4], LIMITS, cfg.horizon_s)
    v_axis, w_axis = window_axes(window, cfg.v_samples, cfg.w_samples)
    empty = MovingSet.empty()
    ev = c.evaluate(*STATE, v_axis, w_axis, GOAL, 2.0, empty, empty, None)
    assert ev.admissible.all() and ev.best >= 0


def test_an_auv_squeezed_against_a_rock_may_stay_as_tight_as_it_is() -> None:
    # Less than static_min + a cell diagonal from a rock: the floor drops to what it has
    # now less a diagonal (never below the hull), so it is not left turning on the spot.
    occ = np.zeros((60, 60), dtype=bool)
    occ[28:33, 33:36] = True  # a rock to the east
    chart = GridMap(occ, 1.0)
    c = DwaCore(CFG, LIMITS, ClearanceLookup(chart), chart.resolution)
    x, y = 31.0, 30.5
    here = c.lookup.point(x, y)
    assert CFG.body_radius_m < here < c.static_min + c._cell_diag
    window = velocity_window(0.3, 0.0, LIMITS, CFG.horizon_s)
    v_axis, w_axis = window_axes(window, CFG.v_samples, CFG.w_samples)
    roll = c._rollout(x, y, 0.0, 0.3, 0.0, v_axis, w_axis)
    empty = MovingSet.empty()
    adm = c._admissibility(x, y, 0.3, v_axis, roll, empty, empty)
    floor = max(min(c.static_min, here - c._cell_diag), CFG.body_radius_m)
    assert floor < c.static_min
    tight = (adm.static_clear >= floor) & (adm.static_clear < c.static_min)
    assert tight.any()  # samples the full minimum would refuse ...
    _, can_brake = c._static_lookup(roll, 0.3)
    expected = (adm.static_clear >= floor) & can_brake  # the same clearances: exact
    assert (expected & tight).any()
    np.testing.assert_array_equal(adm.ok, expected)  # ... are kept


def test_the_neighbours_critic_takes_part_from_one_neighbour() -> None:
    from agents.planner.critics import CycleInputs, NeighboursCritic

    critic = NeighboursCritic(CFG, LIMITS)
    assert critic.prepare(CycleInputs(GOAL, 2.0, None, 0, 1))
    assert not critic.prepare(CycleInputs(GOAL, 2.0, None, 3, 0))


# --- the straight stop after the horizon (mover_stop_check) -----------------------------
STOP_CFG = PlannerConfig(mover_stop_check="obstacles")


def stop_gaps(ev: Evaluation, m: MovingSet, fractions: np.ndarray) -> np.ndarray:
    """Each sample's smallest centre distance to the mover over its straight stop from the
    end pose, less the keep-out, computed here from the evaluation's end states: (S,)."""
    a = LIMITS.a_max
    tau = fractions[:, None] * ev.end_v[None, :] / a
    run = ev.end_v[None, :] * tau - 0.5 * a * tau**2
    x = ev.end_xy[0] + run * np.cos(ev.end_phi)
    y = ev.end_xy[1] + run * np.sin(ev.end_phi)
    when = CFG.horizon_s + tau
    d = np.hypot(x - (m.x[0] + m.vx[0] * when), y - (m.y[0] + m.vy[0] * when))
    return d.min(axis=0) - m.keep_out[0]


def test_the_stop_after_the_horizon_must_keep_clear_of_a_mover_too() -> None:
    # At rest 9 m ahead: the fast samples end short of it within the horizon, but cannot
    # stop before they reach it. The horizon alone admits them; the stop check does not.
    ahead = mover(39.0, 30.0, 0.0, 0.0, 1.5)
    ev_horizon = evaluate(core(), ahead)
    ev_stop = evaluate(core(STOP_CFG), ahead)
    fractions = np.linspace(0.0, 1.0, 401)[1:]
    margin = STOP_CFG.dynamic_margin_m
    both = np.minimum(gaps(core(STOP_CFG), ev_stop, ahead), stop_gaps(ev_stop, ahead, fractions))
    clear_cut = np.abs(both - margin) > 0.05  # the check samples 4 points of each stop
    np.testing.assert_array_equal(ev_stop.admissible[clear_cut], (both >= margin)[clear_cut])
    dropped = ev_horizon.admissible & ~ev_stop.admissible
    assert dropped.any()  # the straight, fast samples
    assert (ev_stop.end_v[dropped] > ev_stop.end_v[ev_stop.admissible].min()).all()
    assert not (ev_stop.admissible & ~ev_horizon.admissible).any()  # it only ever drops


def test_the_pre_filter_keeps_a_mover_the_stop_can_reach() -> None:
    # Closing at v_max from just beyond what the horizon's pre-filter reaches: within the
    # stops it comes near the samples, so with the stop check it is kept (and scored);
    # without, it is dropped and changes nothing.
    reach = max(STATE[3], LIMITS.v_max) * CFG.horizon_s
    cap = CFG.dynamic_margin_m + CFG.dynamic_cap_m
    v = LIMITS.v_max
    far = mover(30.0 + reach + cap + v * CFG.horizon_s + 1.5 + 1.0, 30.0, -v, 0.0, 1.5)
    assert not far.near_mask(*STATE[:2], reach, CFG.horizon_s, cap).any()
    empty = evaluate(core(STOP_CFG), MovingSet.empty()).total.copy()
    assert not np.allclose(evaluate(core(STOP_CFG), far).total, empty)
    assert np.array_equal(evaluate(core(), far).total, evaluate(core(), MovingSet.empty()).total)


def test_the_stop_check_leaves_out_movers_faster_than_the_auv() -> None:
    # Crossing the fast samples' stop region 2 s after the horizon: one as fast as the
    # AUV makes them inadmissible, one faster than it (which no stop can keep clear of)
    # is left to the horizon's check, as with the check off.
    def crossing(speed: float) -> MovingSet:
        return mover(38.0, 30.0 - speed * (CFG.horizon_s + 2.0), 0.0, speed, 1.5)

    for speed, changes in ((LIMITS.v_max, True), (2.5 * LIMITS.v_max, False)):
        m = crossing(speed)
        with_check = evaluate(core(STOP_CFG), m).admissible
        without = evaluate(core(), m).admissible
        assert (not np.array_equal(with_check, without)) is changes, speed
