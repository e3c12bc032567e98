"""The DWA's critics one by one, on small hand-made batches whose best order is known.

Each batch is a few straight trajectories (H points each) built here; their end
states and clearances are what `DwaCore` hands the critics in a cycle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.planner import PlannerConfig
from agents.planner import scoring as sc
from agents.planner.critics import (
    CRITIC_NAMES,
    CRITICS,
    ClearanceCritic,
    CycleInputs,
    DynamicCritic,
    HeadingCritic,
    NeighboursCritic,
    RuleCritic,
    SpeedCritic,
    Trajectories,
    make_critics,
)
from agents.planner.dwa import DwaCore, MovingSet
from agents.planner.field import ClearanceLookup
from agents.planner.free_distance import free_distance
from swarm.mission.config import ConfigError, build
from world.gridmap import GridMap
from world.kinematics import VehicleLimits

LIMITS = VehicleLimits()
CFG = PlannerConfig()
STEPS = 30
DT = 0.1


def line(x: float, y: float, phi: float, speed: float) -> np.ndarray:
    """A straight trajectory (H, 2) from (x, y) along phi at a constant speed."""
    s = speed * DT * np.arange(1, STEPS + 1)
    return np.stack([x + s * math.cos(phi), y + s * math.sin(phi)], axis=1)


def batch(
    paths: list[np.ndarray],
    end_phi: list[float],
    end_v: list[float],
    static_clear: np.ndarray | None = None,
    dynamic_gap: np.ndarray | None = None,
    neighbour_gap: np.ndarray | None = None,
) -> Trajectories:
    ends = np.array([p[-1] for p in paths])
    n = len(paths)
    return Trajectories(
        ends[:, 0],
        ends[:, 1],
        np.array(end_phi, float),
        np.array(end_v, float),
        np.full(n, 100.0) if static_clear is None else static_clear,
        dynamic_gap,
        neighbour_gap,
    )


def cycle(**changes) -> CycleInputs:
    base = {
        "goal": (50.0, 0.0),
        "v_desired": LIMITS.v_max,
        "avoid_direction": None,
        "obstacles": 0,
        "neighbours": 0,
    }
    return CycleInputs(**(base | changes))


def order(scores: np.ndarray) -> list[int]:
    """Sample indices from best to worst (strictly: ties fail the test)."""
    assert np.unique(scores).size == scores.size, scores
    return [int(i) for i in np.argsort(-scores)]


def gap_to_mover(paths: list[np.ndarray], mx, my, mvx, mvy, keep_out: float) -> np.ndarray:
    """Smallest centre distance minus keep-out over the horizon to a constant-velocity mover."""
    t = DT * np.arange(1, STEPS + 1)
    ox, oy = mx + mvx * t, my + mvy * t
    return np.array([np.min(np.hypot(p[:, 0] - ox, p[:, 1] - oy)) - keep_out for p in paths])


# --- the critics ------------------------------------------------------------------------
def test_heading_prefers_the_trajectory_ending_towards_the_goal() -> None:
    critic = HeadingCritic(CFG, LIMITS)
    assert critic.weight == CFG.w_heading
    paths = [line(0.0, 0.0, a, 1.0) for a in (math.pi / 2, 0.1, -math.pi)]
    b = batch(paths, [math.pi / 2, 0.1, -math.pi], [1.0] * 3)
    assert critic.prepare(cycle(goal=(50.0, 0.0)))
    s = critic.score(b)
    assert order(s) == [1, 0, 2]
    assert s[2] == pytest.approx(0.0, abs=1e-3) and s.max() <= 1.0
    # The goal is read afresh each cycle: behind the AUV, the reversed one wins.
    assert critic.prepare(cycle(goal=(-50.0, 0.0)))
    assert order(critic.score(b)) == [2, 0, 1]


def test_clearance_prefers_the_trajectory_farther_from_the_rock() -> None:
    occ = np.zeros((60, 60), dtype=bool)
    occ[28:32, 20:40] = True  # a rock north of the three tracks, y = 28..32
    chart = GridMap(occ, 1.0)
    paths = [line(22.0, y, 0.0, 1.5) for y in (21.0, 25.0, 14.0)]  # 7, 3, 14 m off it
    clear = np.array([chart.clearance_at(p[:, 0], p[:, 1]).min() for p in paths])
    critic = ClearanceCritic(CFG, LIMITS)
    assert critic.weight == CFG.w_clearance and critic.prepare(cycle())
    s = critic.score(batch(paths, [0.0] * 3, [1.5] * 3, static_clear=clear))
    assert order(s) == [2, 0, 1]
    assert s.min() > 0.0 and s.max() < 1.0
    # Beyond the cap (15 m past the minimum) clearance no longer counts; at the minimum, 0.
    far = np.array(
        [CFG.body_radius_m + CFG.static_margin_m + CFG.clearance_cap_m + d for d in (0, 9)]
    )
    tight = np.array([CFG.body_radius_m + CFG.static_margin_m])
    assert np.all(critic.score(batch(paths[:2], [0.0] * 2, [1.5] * 2, static_clear=far)) == 1.0)
    assert critic.score(batch(paths[:1], [0.0], [1.5], static_clear=tight))[0] == 0.0


def arc(x: float, y: float, phi: float, speed: float, w: float) -> np.ndarray:
    """A constant-speed, constant-turn trajectory (H, 2): the exact circle (or line)."""
    t = DT * np.arange(1, STEPS + 1)
    if w == 0.0:
        return line(x, y, phi, speed)
    r = speed / w
    return np.stack(
        [x + r * (np.sin(phi + w * t) - np.sin(phi)), y - r * (np.cos(phi + w * t) - np.cos(phi))],
        axis=1,
    )


def wall_east() -> GridMap:
    occ = np.zeros((60, 60), dtype=bool)
    occ[:, 20:22] = True  # a wall over the whole height, cells x = 20..21
    return GridMap(occ, 1.0)


def test_free_distance_is_the_distance_driven_to_collision_on_hand_made_paths() -> None:
    # Cell ix's clearance to the wall is 20 - ix, below body radius + margin (1.5 m)
    # from x = 19 on; points are checked every half cell along the path.
    chart = wall_east()
    lookup = ClearanceLookup(chart)
    smin = CFG.body_radius_m + CFG.static_margin_m
    # east at 1 m/s from x = 2: the rollout ends at x = 5, x = 19 is 17 m along;
    # north along the wall: the map's top border (y >= 59) is 34 m along, beyond d_max;
    # north curving right on a 10 m radius towards the wall centred on (20, 25): x reaches
    # 19 after acos(0.1) * 10 = 14.71 m, so the first half-metre point past it is 15 m;
    # east but into a rock already within the rollout: collision at the step that meets it.
    starts = [
        (2.0, 25.0, 0.0, 0.0),
        (10.0, 25.0, math.pi / 2, 0.0),
        (10.0, 25.0, math.pi / 2, -0.1),
    ]
    paths = [arc(x, yy, phi, 1.0, w) for x, yy, phi, w in starts]
    paths.append(line(16.5, 40.0, 0.0, 1.0))  # reaches x = 19 at step 25 (2.5 m)
    ends = np.array([p[-1] for p in paths])
    end_phi = np.array([0.0, math.pi / 2, math.pi / 2 - 0.1 * STEPS * DT, 0.0])
    end_w = np.array([0.0, 0.0, -0.1, 0.0])
    clear = np.stack([chart.clearance_at(p[:, 0], p[:, 1]) for p in paths], axis=1)  # (H, S)
    path_len = np.repeat((DT * np.arange(1, STEPS + 1))[:, None], len(paths), axis=1)
    args = (ends[:, 0], ends[:, 1], end_phi, np.ones(len(paths)), end_w, smin, 30.0, 0.5)
    got = free_distance(lookup, clear, path_len, *args)
    assert got == pytest.approx([17.0, 30.0, 15.0, 2.5], abs=1e-9)
    # A sample that ends at rest drives no further: nothing beyond its rollout is hit.
    at_rest = free_distance(lookup, clear[:, :1], path_len[:, :1], *(a[:1] for a in args[:5]),
                            smin, 30.0, 0.5)  # fmt: skip
    assert at_rest[0] == 17.0
    stopped = free_distance(
        lookup, clear[:, :1], path_len[:, :1], ends[:1, 0], ends[:1, 1], end_phi[:1],
        np.zeros(1), end_w[:1], smin, 30.0, 0.5,
    )  # fmt: skip
    assert stopped[0] == 30.0
    # Known open water (no clearances looked up): every sample is free for d_max.
    assert np.all(free_distance(lookup, None, path_len, *args) == 30.0)

    # The paper's term: (dist - breakDist) / (d_max - breakDist), breakDist = 1^2 / (2 * 0.5).
    cfg = PlannerConfig(clearance_term="distance_to_collision", clearance_cap_m=30.0)
    critic = ClearanceCritic(cfg, LIMITS)
    b = batch(paths, list(end_phi), [1.0] * 4)._replace(free_distance=got)
    s = critic.score(b)
    assert s == pytest.approx([16.0 / 29.0, 1.0, 14.0 / 29.0, 1.5 / 29.0])
    assert order(s[:3]) == [1, 0, 2]
    # One that cannot stop within its free distance (2 m/s: breakDist 4 m) scores 0.
    assert sc.distance_to_collision_score(np.array([2.5]), np.array([4.0]), 30.0)[0] == 0.0
    # The default term never looks at it.
    assert ClearanceCritic(CFG, LIMITS).score(b) == pytest.approx(
        sc.clearance_score(b.static_clear - smin, CFG.clearance_cap_m)
    )


def test_dwa_core_feeds_the_paper_clearance_term_only_when_asked() -> None:
    chart = wall_east()
    lookup = ClearanceLookup(chart)
    axes = (np.linspace(0.0, 2.0, 5), np.linspace(-0.5, 0.5, 5))
    paper = PlannerConfig(clearance_term="distance_to_collision", v_samples=5, w_samples=5)
    core = DwaCore(paper, LIMITS, lookup, chart.resolution)
    roll = core._rollout(8.0, 30.0, 0.0, 1.0, 0.0, *axes)
    adm = core._admissibility(8.0, 30.0, 1.0, axes[0], roll, *(MovingSet.empty(),) * 2)
    assert adm.free_dist is not None and adm.free_dist.shape == (25,)
    assert np.all((adm.free_dist >= 0.0) & (adm.free_dist <= paper.clearance_cap_m))
    # Straight at the wall 11 m ahead (x = 19 is the first point too close): every
    # straight sample that ends moving is free for 11 m, to the half-cell step past it.
    straight = np.abs(roll.w_cmd) < 1e-12
    moving = adm.free_dist[straight & (roll.end_v > 0)]
    assert moving.size == 4 and np.all((moving >= 11.0) & (moving <= 11.5 + 1e-6))
    default = DwaCore(PlannerConfig(v_samples=5, w_samples=5), LIMITS, lookup, chart.resolution)
    roll = default._rollout(8.0, 30.0, 0.0, 1.0, 0.0, *axes)
    assert (
        default._admissibility(8.0, 30.0, 1.0, axes[0], roll, *(MovingSet.empty(),) * 2).free_dist
        is None
    )


def test_speed_prefers_the_desired_end_speed() -> None:
    critic = SpeedCritic(CFG, LIMITS)
    assert critic.weight == CFG.w_speed
    paths = [line(0.0, 0.0, 0.0, v) for v in (0.5, 1.2, 2.0)]
    b = batch(paths, [0.0] * 3, [0.5, 1.2, 2.0])
    assert critic.prepare(cycle(v_desired=1.0))
    assert order(critic.score(b)) == [1, 0, 2]  # 0.2, 0.5 and 1.0 m/s off
    assert critic.prepare(cycle(v_desired=LIMITS.v_max))  # cruising: the fastest
    assert order(critic.score(b)) == [2, 1, 0]


def test_dynamic_prefers_the_trajectory_farther_from_the_obstacle() -> None:
    critic = DynamicCritic(CFG, LIMITS)
    assert critic.weight == CFG.w_dynamic
    assert not critic.prepare(cycle(obstacles=0))  # nothing near: it adds nothing
    paths = [line(0.0, 0.0, a, 1.5) for a in (0.0, 0.5, -0.6)]
    # an obstacle (radius 2 m + 1 m hull) south-east of the AUV, heading north across its bow
    gap = gap_to_mover(paths, 10.0, -8.0, 0.0, 1.0, 3.0)
    assert critic.prepare(cycle(obstacles=1))
    s = critic.score(batch(paths, [0.0, 0.5, -0.6], [1.5] * 3, dynamic_gap=gap))
    assert order(s) == [1, 0, 2]


def test_neighbours_prefers_the_trajectory_farther_from_the_other_auv() -> None:
    critic = NeighboursCritic(CFG, LIMITS)
    assert critic.weight == CFG.w_neighbours
    assert not critic.prepare(cycle(neighbours=0))
    paths = [line(0.0, 0.0, a, 1.5) for a in (0.0, -0.5, 0.6)]
    # another AUV ahead and to the north, closing on a reciprocal course
    gap = gap_to_mover(paths, 14.0, 5.0, -1.5, 0.0, CFG.r_d_m) - CFG.neighbour_margin_m
    assert critic.prepare(cycle(neighbours=2))
    s = critic.score(batch(paths, [0.0, -0.5, 0.6], [1.5] * 3, neighbour_gap=gap))
    assert order(s) == [1, 0, 2]


def test_rule_prefers_the_final_heading_closest_to_the_avoidance_direction() -> None:
    critic = RuleCritic(CFG, LIMITS)
    assert critic.weight == CFG.w_rule
    assert not critic.prepare(cycle(avoid_direction=None))  # the rule does not apply
    heads = [0.3, -0.7, 2.0, -3.0]
    paths = [line(0.0, 0.0, a, 1.5) for a in heads]
    b = batch(paths, heads, [1.5] * 4)
    assert critic.prepare(cycle(avoid_direction=-math.pi / 4))  # turn right
    assert order(critic.score(b)) == [1, 0, 3, 2]
    # Angles are wrapped: -3.0 rad is the closest to pi.
    assert critic.prepare(cycle(avoid_direction=math.pi))
    assert order(critic.score(b)) == [3, 2, 1, 0]


# --- composition ---------------------------------------------------------------------------
def test_default_critics_are_every_term_in_the_historical_order() -> None:
    assert CFG.critics == CRITIC_NAMES == tuple(CRITICS)
    assert CRITIC_NAMES == ("heading", "clearance", "speed", "dynamic", "neighbours", "rule")
    for name, cls in CRITICS.items():
        assert cls.name == name and cls.weight_key == f"w_{name}"
        assert hasattr(CFG, cls.weight_key)


def test_configured_order_and_weights_are_used() -> None:
    cfg = PlannerConfig(critics=("speed", "heading"), w_speed=0.25, w_heading=2.0)
    critics = make_critics(cfg, LIMITS)
    assert [type(c) for c in critics] == [SpeedCritic, HeadingCritic]
    assert [c.weight for c in critics] == [0.25, 2.0]
    chart = GridMap(np.zeros((40, 40), dtype=bool), 1.0)
    core = DwaCore(cfg, LIMITS, ClearanceLookup(chart), chart.resolution)
    assert [c.name for c in core.critics] == ["speed", "heading"]


@pytest.mark.parametrize(
    ("critics", "message"),
    [
        (("heading", "bogus"), "unknown critic 'bogus'; choose from heading, clearance"),
        (("heading", "heading"), "'heading' is listed more than once"),
        ((), "name at least one of"),
        (["heading"], "expected a tuple of critic names"),
    ],
)
def test_bad_critic_lists_are_refused_clearly(critics, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        PlannerConfig(critics=critics)


def test_a_scenario_file_naming_an_unknown_critic_names_the_key() -> None:
    with pytest.raises(ConfigError) as err:
        build(PlannerConfig, {"critics": ["heading", "speeed"]}, "bad.toml", "planner")
    msg = str(err.value)
    assert "bad.toml" in msg and "planner.critics[1]" in msg and '"speeed"' in msg
    assert '"heading"' in msg and '"rule"' in msg  # the valid names are listed
    ok = build(PlannerConfig, {"critics": ["rule", "heading"]}, "ok.toml", "planner")
    assert ok.critics == ("rule", "heading")


def test_sum_of_critics_is_the_written_out_sum_bit_for_bit() -> None:
    """The same operations in the same order as the terms written out one by one."""
    rng = np.random.default_rng(5)
    n = 420
    b = Trajectories(
        rng.uniform(0, 100, n),
        rng.uniform(0, 100, n),
        rng.uniform(-math.pi, math.pi, n),
        rng.uniform(0, 2, n),
        rng.uniform(0, 30, n),
        rng.uniform(-1, 20, n),
        rng.uniform(-1, 20, n),
    )
    ok = rng.uniform(size=n) < 0.7
    goal, v_des, avoid = (60.0, 40.0), 1.3, 0.4
    chart = GridMap(np.zeros((40, 40), dtype=bool), 1.0)
    core = DwaCore(CFG, LIMITS, ClearanceLookup(chart), chart.resolution)
    got = core.sum_critics(CycleInputs(goal, v_des, avoid, 1, 3), b, ok)

    smin = CFG.body_radius_m + CFG.static_margin_m
    want = CFG.w_heading * sc.normalise(sc.heading_score(b.end_x, b.end_y, b.end_phi, *goal), ok)
    want += CFG.w_clearance * sc.normalise(
        sc.clearance_score(b.static_clear - smin, CFG.clearance_cap_m), ok
    )
    want += CFG.w_speed * sc.normalise(sc.speed_score(b.end_v, v_des, LIMITS.v_max), ok)
    want += CFG.w_dynamic * sc.normalise(
        sc.clearance_score(b.dynamic_gap - CFG.dynamic_margin_m, CFG.dynamic_cap_m), ok
    )
    want += CFG.w_neighbours * sc.normalise(
        sc.clearance_score(b.neighbour_gap, CFG.neighbour_cap_m), ok
    )
    want += CFG.w_rule * sc.normalise(sc.rule_score(b.end_phi, avoid), ok)
    assert np.array_equal(got, want)

    # Critics with nothing to judge add nothing: no movers near, no rule.
    got = core.sum_critics(CycleInputs(goal, v_des, None, 0, 0), b, ok)
    want = CFG.w_heading * sc.normalise(sc.heading_score(b.end_x, b.end_y, b.end_phi, *goal), ok)
    want += CFG.w_clearance * sc.normalise(
        sc.clearance_score(b.static_clear - smin, CFG.clearance_cap_m), ok
    )
    want += CFG.w_speed * sc.normalise(sc.speed_score(b.end_v, v_des, LIMITS.v_max), ok)
    assert np.array_equal(got, want)


def test_angle_scores_equal_their_written_out_formulas_bit_for_bit() -> None:
    # heading and rule scores work in place; these are the formulas they stand for
    rng = np.random.default_rng(4)
    end_x, end_y = rng.uniform(0, 100, (2, 500))
    end_phi = rng.uniform(-4 * math.pi, 4 * math.pi, 500)
    end_phi[:4] = [0.0, math.pi, -math.pi, 2 * math.pi]

    def closeness(a: np.ndarray) -> np.ndarray:
        return 1.0 - np.abs(np.pi - np.mod(np.pi - a, 2.0 * np.pi)) / np.pi

    want = closeness(np.arctan2(40.0 - end_y, 60.0 - end_x) - end_phi)
    np.testing.assert_array_equal(sc.heading_score(end_x, end_y, end_phi, 60.0, 40.0), want)
    np.testing.assert_array_equal(sc.rule_score(end_phi, 1.3), closeness(end_phi - 1.3))
    kept = end_phi.copy()
    sc.rule_score(end_phi, 0.2)
    np.testing.assert_array_equal(end_phi, kept)  # the caller's array is left alone
