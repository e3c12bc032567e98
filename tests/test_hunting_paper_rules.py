"""The hunting layer as printed (paper 5.2), each departure of ours one key away.

Every test sets the keys of issue 15 to their paper values and checks the
printed rule against numbers worked out by hand here, not by the code under test.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.hunting.formation import HuntingConfig
from agents.hunting.leader import HuntPlanner
from agents.hunting.prediction import (
    DEGREE_GUARD,
    ConstantVelocityPredictor,
    PolynomialPredictor,
    PredictionConfig,
    holdout_errors,
    select_fit,
)
from agents.hunting.ring_choice import RingChooser, RingContext
from world.kinematics import VehicleLimits

# The hunting keys at the paper's values (issue 15): the printed base point and
# polar matching, none of our refinements.
PAPER_HUNTING = {
    "base_point": "paper",
    "arrival_margin_s": 0.0,
    "drop_late_auvs": False,
    "slot_clearance_m": 0.0,
    "keep_base_point": False,
    "assignment": "polar",
    "bottleneck_if_late": False,
    "polar_best_shift": False,
}

# Accelerations so large that reaching a point takes distance / v_max (to within
# microseconds): t_d = d / v + v / (2 a), and turning takes milliseconds.
QUICK = VehicleLimits(v_max=2.0, w_max=1e3, a_max=1e6, alpha_max=1e6)


def _straight_track(now: float, n: int = 80) -> RingContext:
    """Target at (0, 0) at t = now, going +x at 1 m/s; AUVs at rest (module test case)."""
    ts = now + np.arange(float(n))
    px, py = ts - now, np.zeros(n)
    model = ConstantVelocityPredictor().fit(ts[:10], px[:10], py[:10])
    states = np.array(
        [
            [60.0, 40.0, 0.0, 0.0, 0.0],  # A
            [100.0, -30.0, 0.0, 0.0, 0.0],  # B
            [-20.0, 30.0, 0.0, 0.0, 0.0],  # C, behind the target
        ]
    )
    return RingContext(now, "initial", None, (1, 2, 3), states, ts, px, py, model)


def _encounter_time_by_hand(x0: float, y0: float, margin: float = 0.0, v: float = 2.0) -> float:
    """Earliest t with |(t, 0) - (x0, y0)| = v (t - margin) (target at 1 m/s along +x).

    (t - x0)^2 + y0^2 = v^2 (t - margin)^2, a quadratic in t; its larger root.
    """
    a = v**2 - 1.0
    b = 2.0 * x0 - 2.0 * v**2 * margin
    c = v**2 * margin**2 - x0**2 - y0**2
    return (-b + math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)


def test_paper_base_point_is_the_slowest_auvs_earliest_encounter_point() -> None:
    ctx = _straight_track(now=5.0)
    # By hand: A meets the target after 26.19 s, B after 35.55 s, C after 28.52 s;
    # on the 1 s track their encounter points are the next whole seconds 27, 36, 29.
    t_hand = [_encounter_time_by_hand(x, y) for x, y in ctx.states[:, :2]]
    assert t_hand == pytest.approx([26.19, 35.55, 28.52], abs=0.01)
    slowest = math.ceil(max(t_hand))  # B's: 36 s after now, at x = 36 m
    cfg = dataclasses.replace(HuntingConfig(), **PAPER_HUNTING)
    ring = RingChooser(cfg, QUICK).choose(ctx)
    assert ring.base == pytest.approx((float(slowest), 0.0))
    assert ring.heading == pytest.approx(0.0)
    assert ring.ids == (1, 2, 3)  # every live AUV is in the ring

    # Our arrival margin (10 s early) alone moves P_h down the track, and C, who has
    # to come round from behind, becomes the slowest: 46.46 s -> x = 47 m.
    t_late = [_encounter_time_by_hand(x, y, margin=10.0) for x, y in ctx.states[:, :2]]
    assert t_late == pytest.approx([33.89, 42.45, 46.46], abs=0.01)
    late = dataclasses.replace(cfg, arrival_margin_s=10.0)
    assert RingChooser(late, QUICK).choose(ctx).base == pytest.approx((47.0, 0.0))


def test_paper_ring_keeps_an_auv_that_cannot_make_it() -> None:
    ctx = _straight_track(now=0.0, n=30)  # 29 s of track: B (35.55 s) never meets it in time
    cfg = dataclasses.replace(HuntingConfig(), **PAPER_HUNTING, min_ring_auvs=2)
    assert RingChooser(cfg, QUICK).choose(ctx).ids == (1, 2, 3)
    dropping = dataclasses.replace(cfg, drop_late_auvs=True)
    assert RingChooser(dropping, QUICK).choose(ctx).ids == (1, 3)


# --- polar matching -------------------------------------------------------------
LIM = VehicleLimits()
IDS = (1, 2, 3, 4, 5)
STATES = {  # Table 1/3 initial states: x, y, phi, v, w
    1: (50.0, 250.0, -0.1, 0.0, 0.0),
    2: (110.0, 90.0, 0.7, 0.0, 0.0),
    3: (250.0, 50.0, 1.5, 0.0, 0.0),
    4: (410.0, 110.0, 2.4, 0.0, 0.0),
    5: (450.0, 290.0, -2.8, 0.0, 0.0),
}
HEADING, SPEED = -2.5, 2.058  # Table 3: the target as fast as the AUVs


def _planner(**changes) -> HuntPlanner:
    hp = HuntPlanner(dataclasses.replace(HuntingConfig(), **changes), LIM, IDS)
    for t in range(31):
        hp.observe_target(
            float(t), 450.0 + SPEED * t * math.cos(HEADING), 390.0 + SPEED * t * math.sin(HEADING)
        )
    return hp


def _polar_by_hand(task) -> dict[int, int]:
    """The paper's matching: AUVs and points each sorted clockwise from the heading.

    Points T_i sit at heading + (i - 1) 2 pi / m counter-clockwise, so clockwise
    from the heading they come T_1, T_m, ..., T_2; the k-th AUV gets the k-th.
    """
    bx, by = task.base_point
    ids = [i for i, _ in task.assignment]
    m = len(task.points)

    def cw(x: float, y: float) -> float:
        return (task.target_heading - math.atan2(y - by, x - bx)) % (2.0 * math.pi)

    auvs = sorted(ids, key=lambda i: cw(*STATES[i][:2]))
    points = [0, *range(m - 1, 0, -1)]
    for k, j in enumerate(points):  # T_1 at 0 (or a hair below 2 pi), then 2 pi k / m
        d = (cw(*task.points[j]) - 2.0 * math.pi * k / m + math.pi) % (2.0 * math.pi) - math.pi
        assert abs(d) < 1e-6
    return dict(zip(auvs, points, strict=True))


def test_polar_matching_only_when_the_fallback_is_off() -> None:
    # The slots ring at equal speed: the polar matching leaves an AUV late, so our
    # fallback swaps two AUVs for the bottleneck assignment; off, the polar one stands.
    kw = {"polar_best_shift": False}
    fallback = _planner(**kw).plan(30.0, STATES, IDS, None)
    polar = _planner(**kw, bottleneck_if_late=False).plan(30.0, STATES, IDS, None)
    assert polar.base_point == fallback.base_point
    assert dict(polar.assignment) == _polar_by_hand(polar)
    assert dict(fallback.assignment) != dict(polar.assignment)


def test_paper_settings_match_every_live_auv_in_polar_order() -> None:
    task = _planner(**PAPER_HUNTING).plan(30.0, STATES, IDS, None)
    assert task.live == IDS and sorted(i for i, _ in task.assignment) == list(IDS)
    assert dict(task.assignment) == _polar_by_hand(task)


# --- prediction degree search -------------------------------------------------------
# The prediction keys at the paper's values: no cap but the guard, any fall of the
# error raises the degree, one window, the polynomial trusted over the whole horizon.
PAPER_PREDICTION = {
    "max_degree": DEGREE_GUARD,
    "degree_search": "raise_while_falling",
    "degree_tolerance": 0.0,
    "window_fractions": (1.0,),
    "guard_extrapolation": False,
}


def _curving_track() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """90 s at 1 Hz of a smoothly curving target, with 0.3 m of fix noise."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 91.0)
    u = t / 90.0
    x = 100.0 + 1.5 * t + 40.0 * np.sin(2.5 * u) + rng.normal(0.0, 0.3, t.size)
    y = 50.0 + 0.5 * t + 20.0 * u**2 - 30.0 * u**3 + rng.normal(0.0, 0.3, t.size)
    return t, x, y


def test_paper_degree_search_raises_the_degree_while_the_error_falls() -> None:
    t, x, y = _curving_track()
    cfg = PredictionConfig(**PAPER_PREDICTION)
    errors = holdout_errors(t, x, y, cfg)  # one window: one error per degree
    err = {deg: e for (_, deg), e in errors.items()}
    assert sorted(err) == list(range(1, DEGREE_GUARD + 1))
    _, deg = select_fit(t, x, y, cfg)
    assert deg > 2  # past our cap
    assert all(err[d] < err[d - 1] for d in range(2, deg + 1))  # it fell all the way up
    assert err[deg + 1] >= err[deg]  # and stopped where it did not
    assert PolynomialPredictor(cfg).fit(t, x, y).degree == (deg, deg)
    # Our defaults cap the degree at 2 (and want a 50 % gain for each step).
    assert select_fit(t, x, y, PredictionConfig())[1] <= 2


def test_paper_prediction_trusts_the_polynomial_over_the_whole_horizon() -> None:
    t = np.arange(0.0, 91.0)
    x, y = 2.0 * t + 0.01 * t**2, 0.5 * t  # exactly a parabola: the fit is exact
    cfg = PredictionConfig(**{**PAPER_PREDICTION, "min_degree": 2, "max_degree": 2})
    ahead = np.array([150.0, 300.0])
    px, py = PolynomialPredictor(cfg).fit(t, x, y).predict(ahead)
    assert px == pytest.approx(2.0 * ahead + 0.01 * ahead**2, rel=1e-6)
    assert py == pytest.approx(0.5 * ahead, rel=1e-6)
    # Ours: the last 60 s fitted, trusted 0.25 * 60 = 15 s past t = 90, so up to 105 s,
    # then on at the velocity there: x(105) = 320.25 m, dx/dt(105) = 4.1 m/s.
    ours = dataclasses.replace(cfg, guard_extrapolation=True)
    gx, _ = PolynomialPredictor(ours).fit(t, x, y).predict(ahead)
    assert gx == pytest.approx(320.25 + 4.1 * (ahead - 105.0), rel=1e-6)


# --- constants that became keys ------------------------------------------------------
def _agent(method: str = "proposed", **agent_changes):
    from agents.auv import AuvAgent
    from swarm.mission.paths import CONFIGS
    from swarm.mission.scenario import load_scenario
    from swarm.mission.wiring import agent_params

    loaded = load_scenario(CONFIGS / "table1.toml")
    s = loaded.config
    s = dataclasses.replace(s, agent=dataclasses.replace(s.agent, **agent_changes))
    return AuvAgent(agent_params(s, 2, method, 1, publish_plan=False), loaded.chart)


def _obs(t: float, fix: tuple[float, float, float] | None = None):
    from agents.messages import Observation

    return Observation(int(round(t * 10)), t, 100.0, 100.0, 0.0, 0.0, 0.0, (), fix)


def test_neighbour_stale_s_decides_who_the_leader_plans_with() -> None:
    from agents.messages import AuvState

    def live_at(agent, now: float) -> tuple[int, ...]:
        seen: list[tuple[int, ...]] = []
        agent.hunt.plan = lambda now, states, live, task, hold=False: seen.append(live)
        agent.on_observation(_obs(now), now)
        agent._lead(now)
        return seen[0]

    for stale_s, expected in ((3.0, (2,)), (10.0, (2, 3))):
        agent = _agent(neighbour_stale_s=stale_s)
        assert agent.p.neighbour_stale_s == stale_s
        agent.on_message(3, AuvState(0.0, 150.0, 100.0, 0.0, 0.0), 0.0)
        assert live_at(agent, 5.0) == expected  # heard 5 s ago


def test_target_stale_s_decides_whether_the_target_is_chased() -> None:
    assert _agent().p.target_stale_s == 30.0  # the default, from the scenario's agent section
    for stale_s, chased in ((30.0, False), (60.0, True)):
        agent = _agent("tracking", target_stale_s=stale_s)
        agent.on_observation(_obs(0.0, (0.0, 300.0, 300.0)), 0.0)
        goal = agent._choose_goal(_obs(40.0), 40.0)  # the fix is 40 s old
        assert (goal is not None) == chased
        if chased:
            assert goal.xy == pytest.approx((300.0, 300.0))


def test_a_failed_auvs_speed_decays_at_the_scenarios_rate(tmp_path) -> None:
    from swarm.mission.scenario import load_scenario
    from swarm.mission.supervisor import MissionSupervisor
    from swarm.mission.wiring import world_setup
    from tests.test_scenario_config import write_variant
    from world.simulation import World

    for k, (text, rate) in enumerate((("", 0.02), ("\nspeed_decay_per_s = 0.3", 0.3))):
        d = tmp_path / str(k)
        d.mkdir()
        p = write_variant(d, 'who = "leader"', 'who = "leader"' + text, base="table5")
        loaded = load_scenario(p)
        world = World(world_setup(loaded, seed=1))
        sup = MissionSupervisor(loaded, world, 1, leader=lambda: (3, 1))
        assert [f.victim for f in sup.due_failures(20.0)] == [3]
        i = world.index[3]
        world.v[i] = 1.0
        world.step()
        assert world.v[i] == pytest.approx(1.0 * (1.0 - rate * world.dt))
