"""Issue 28's readings of the paper: what the hunters know, P_h kept, Table 7's obstacle.

- the target's track is known from the start under `paper` (a tracker's fix every 1 s),
  and sonar-only target knowledge is a stricter assumption a key away;
- under `paper` a periodic replan keeps P_h, a failure or a new leader places it anew,
  and periodic re-placement is the project's rule (`keep_base_point = false`);
- the least-late fallback and its alternative (`hunting.late_base_point`);
- Table 7's dynamic obstacle at 11 kn, and the 1.1 kn reading beside it;
- Table 6 by failure draw: the second failing AUV fixed by its id.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from agents.hunting.leader import HuntPlanner
from agents.hunting.prediction import ConstantVelocityPredictor
from agents.hunting.ring_choice import RingChooser, RingContext
from swarm.lab import draw_study
from swarm.lab.jobs import plan_entries
from swarm.mission.paths import CONFIGS
from swarm.mission.presets import PAPER
from swarm.mission.scenario import KNOT, load_scenario
from swarm.sim.runner import InProcessRun
from world.kinematics import VehicleLimits

LIM = VehicleLimits()
IDS = (1, 2, 3, 4, 5)
STATES = {  # Table 1 initial states: x, y, phi, v, w
    1: (50.0, 250.0, -0.1, 0.0, 0.0),
    2: (110.0, 90.0, 0.7, 0.0, 0.0),
    3: (250.0, 50.0, 1.5, 0.0, 0.0),
    4: (410.0, 110.0, 2.4, 0.0, 0.0),
    5: (450.0, 290.0, -2.8, 0.0, 0.0),
}
HEADING, SPEED = -2.5, 1.029


def _target(t: float) -> tuple[float, float]:
    return 450.0 + SPEED * t * math.cos(HEADING), 390.0 + SPEED * t * math.sin(HEADING)


def _paper_hunting(**changes):
    cfg = load_scenario(CONFIGS / "table1.toml", {"preset": "paper"}).config.hunting
    return dataclasses.replace(cfg, **changes)


def _planner(cfg) -> HuntPlanner:
    hp = HuntPlanner(cfg, LIM, IDS)
    for t in range(31):
        hp.observe_target(float(t), *_target(t))
    return hp


# --- what the hunters know of the target ---------------------------------------------
@pytest.mark.parametrize("scenario", ["table3", "table7"])
def test_paper_preset_knows_the_target_at_t0(scenario: str) -> None:
    loaded = load_scenario(CONFIGS / f"{scenario}.toml", {"preset": "paper"})
    assert loaded.config.sensing.target_fix_period_s == 1.0
    run = InProcessRun(loaded, "proposed", 1, 1.0)
    run.step()
    for host in run.hosts.values():
        ts, xs, ys = host.agent.hunt.observations
        assert ts.size >= 1 and ts[0] == pytest.approx(0.0)
        # the fix is the target's start, within its noise (2 m std), from hundreds of metres
        t = loaded.config.target
        assert math.hypot(xs[0] - t.x, ys[0] - t.y) < 10.0


def test_sonar_only_target_is_a_stricter_assumption_a_key_away() -> None:
    (sonar,) = PAPER.stricter
    assert sonar.name == "sonar-only-target"
    assert PAPER.values["sensing.target_fix_period_s"] == 1.0
    strict = PAPER.with_stricter("sonar-only-target")
    assert strict["sensing.target_fix_period_s"] == 0.0
    loaded = load_scenario(CONFIGS / "table3.toml", {"preset": "paper", **_nest(strict)})
    run = InProcessRun(loaded, "proposed", 1, 1.0)
    run.step()
    # Table 3's target starts beyond every AUV's 100 m sonar: nobody knows it at t = 0
    assert all(host.agent.hunt.observations[0].size == 0 for host in run.hosts.values())


def _nest(values: dict) -> dict:
    from swarm.mission.presets import nest

    return nest(values)


# --- P_h kept once placed ------------------------------------------------------------
def test_paper_periodic_replan_keeps_the_base_point() -> None:
    hp = _planner(_paper_hunting())
    first = hp.plan(30.0, STATES, IDS, None)
    assert first is not None and first.reason == "initial"
    for t in range(31, 41):
        hp.observe_target(float(t), *_target(t))
    again = hp.plan(40.0, STATES, IDS, first)
    assert again is not None and again.reason == "periodic"
    assert again.base_point == first.base_point
    assert again.target_heading == first.target_heading
    # the project's rule, periodic re-placement (what the preset had before): a new P_h
    old = _planner(_paper_hunting(keep_base_point=False))
    first_old = old.plan(30.0, STATES, IDS, None)
    for t in range(31, 41):
        old.observe_target(float(t), *_target(t))
    moved = old.plan(40.0, STATES, IDS, first_old)
    assert moved is not None and moved.reason == "periodic"
    assert moved.base_point != first_old.base_point


def test_paper_failure_places_the_base_point_anew() -> None:
    moved = 0
    for dead in IDS:
        hp = _planner(_paper_hunting())
        first = hp.plan(30.0, STATES, IDS, None)
        assert first is not None
        live = tuple(i for i in IDS if i != dead)
        after = hp.plan(31.0, STATES, live, first)
        assert after is not None and after.reason == "failure" and after.live == live
        assert sorted(i for i, _ in after.assignment) == list(live)
        # placed anew: the P_h a fresh plan for the survivors gives, not the old one kept
        fresh = _planner(_paper_hunting()).plan(31.0, STATES, live, None)
        assert fresh is not None and after.base_point == fresh.base_point
        moved += after.base_point != first.base_point
    assert moved >= 1  # losing the slowest AUV moves P_h


def test_paper_new_leader_places_the_base_point_anew() -> None:
    made_by_old = _planner(_paper_hunting()).plan(30.0, STATES, IDS, None)
    assert made_by_old is not None
    successor = _planner(_paper_hunting())
    task = successor.plan(30.5, STATES, IDS, made_by_old)
    assert task is not None and task.reason == "leader"
    # its own plan in force is refined, not rebuilt
    assert successor.plan(31.0, STATES, IDS, task) is None
    # the project's default ring ('slots') has no such rule: nothing is due
    from agents.hunting.formation import HuntingConfig

    project_old = _planner(HuntingConfig()).plan(30.0, STATES, IDS, None)
    assert _planner(HuntingConfig()).plan(30.5, STATES, IDS, project_old) is None


def _turned(hp: HuntPlanner, until: int) -> None:
    """The target turns 1 rad at t = 30 and holds the new course."""
    x0, y0 = _target(30.0)
    for k, t in enumerate(range(31, until + 1), start=1):
        turn = HEADING + 1.0
        hp.observe_target(
            float(t), x0 + SPEED * k * math.cos(turn), y0 + SPEED * k * math.sin(turn)
        )


def test_held_base_point_survives_a_track_that_moved() -> None:
    held_planner = _planner(_paper_hunting(hold_base_point=True))
    loose_planner = _planner(_paper_hunting())
    for hp in (held_planner, loose_planner):
        first = hp.plan(30.0, STATES, IDS, None)
        assert first is not None
        _turned(hp, 50)
        again = hp.plan(50.0, STATES, IDS, first)
        assert again is not None and again.reason in ("deviation", "periodic")
        if hp is held_planner:  # the strictest reading: P_h stays whatever the track
            assert again.base_point == first.base_point
        else:  # the paper preset: the new track misses P_h by far more than deviation_m
            assert math.dist(again.base_point, first.base_point) > 20.0


# --- an AUV that can reach no point in time -----------------------------------------
def _late_context() -> RingContext:
    """Target from (0, 0) along +x at 1 m/s for 60 s; AUV 3 starts 500 m behind it."""
    ts = np.arange(61.0)
    px, py = ts.copy(), np.zeros_like(ts)
    model = ConstantVelocityPredictor().fit(ts[:10], px[:10], py[:10])
    states = np.array(
        [
            [30.0, 30.0, -1.5, 0.0, 0.0],
            [40.0, -30.0, 1.5, 0.0, 0.0],
            [-500.0, 0.0, 0.0, 0.0, 0.0],  # 2 m/s from 500 m behind a 1 m/s target: never
        ]
    )
    return RingContext(0.0, "initial", None, (1, 2, 3), states, ts, px, py, model)


def test_least_late_lets_the_late_auv_place_the_base_point_interceptors_do_not() -> None:
    ctx = _late_context()
    quick = VehicleLimits(v_max=2.0, w_max=1e3, a_max=1e6, alpha_max=1e6)
    assert _paper_hunting().late_base_point == "interceptors"  # the paper preset's reading
    least = RingChooser(_paper_hunting(late_base_point="least-late"), quick).choose(ctx)
    inter = RingChooser(_paper_hunting(), quick).choose(ctx)
    # least-late: AUV3's fallback is the last track point (the least late one)
    assert least.base == pytest.approx((60.0, 0.0))
    # interceptors: reaching (x, 0) takes hypot(x - x_a, y_a) / 2 s and the target is
    # there at x s, so AUV1 first makes it at x = 17 (32.7 m in 16.4 s; at 16, 16.6 s)
    # and AUV2 at x = 19 (36.6 m in 18.3 s; at 18, 18.6 s): P_h is AUV2's point
    assert inter.base == pytest.approx((19.0, 0.0))
    # every live AUV still takes a point either way
    assert least.ids == inter.ids == (1, 2, 3)


# --- Table 7's obstacle ---------------------------------------------------------------
def test_table7_obstacle_is_11_knots_and_the_other_reading_1_1() -> None:
    raw = tomllib.loads((CONFIGS / "table7.toml").read_text())
    (ob,) = raw["obstacles"]
    assert ob["speed"] == ob["max_speed"] == pytest.approx(11 * KNOT, abs=1e-3)
    assert "NOTES.md" in (CONFIGS / "table7.toml").read_text()
    (o,) = load_scenario(CONFIGS / "table7.toml").config.obstacles
    assert o.speed == pytest.approx(5.659) and o.max_speed == pytest.approx(5.659)
    (slow,) = load_scenario(CONFIGS / "table7_1.1kn.toml").config.obstacles
    assert slow.speed == slow.max_speed == pytest.approx(1.1 * KNOT, abs=1e-3)
    # the two files differ in nothing else the run sees
    fast = load_scenario(CONFIGS / "table7.toml").config
    other = load_scenario(CONFIGS / "table7_1.1kn.toml").config
    assert (
        dataclasses.replace(
            other, name=fast.name, description=fast.description, obstacles=fast.obstacles
        )
        == fast
    )


# --- Table 6 by failure draw ---------------------------------------------------------
def test_a_fixed_second_auv_fails_after_the_leader() -> None:
    over = draw_study.overrides("table5", 5)
    loaded = load_scenario(CONFIGS / "table5.toml", over)
    assert [(f.at_s, f.who) for f in loaded.config.failures] == [(20.0, "leader"), (25.0, "5")]
    res = InProcessRun(loaded, "proposed", 1, 26.0).run().to_json()
    assert len(res["failed_auvs"]) == 2 and res["failed_auvs"][1] == 5
    assert draw_study.drew(res, 5) and not draw_study.drew(res, res["failed_auvs"][0])


def test_draw_plan_is_auvs_times_methods_times_seeds_at_both_speeds() -> None:
    entries = plan_entries(2, experiments=["table6-draw"])
    got = {(e.job.scenario, e.job.method, e.job.seed, dict(e.param)["second_auv"]) for e in entries}
    want = {
        (s, m, seed, j)
        for s in ("table5", "table5_2kn")
        for m in ("no-consensus", "proposed")
        for seed in (1, 2)
        for j in IDS
    }
    assert len(entries) == len(want) and got == want


def test_the_draw_is_also_reported_by_the_pair_that_failed() -> None:
    """Which two AUVs are gone decides the hunt; runs with one or three failed are out."""

    def run(failed: list[int], success: bool) -> dict:
        return {"failed_auvs": failed, "success": success}

    rows = draw_study.pair_rows(
        {
            "no-consensus": [run([1, 5], False), run([5, 1], False), run([2, 3], False)],
            "proposed": [run([1, 5], True), run([5, 1], True), run([3, 2], False), run([4], True)],
        }
    )
    assert rows == [["AUV1 + AUV5", "0/2", "2/2"], ["AUV2 + AUV3", "0/1", "0/1"]]
