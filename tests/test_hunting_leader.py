"""Leader replanning (HuntPlanner) and the follower's goal_for."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.hunting.follower import goal_for
from agents.hunting.formation import HuntingConfig
from agents.hunting.leader import HuntPlanner
from agents.task import TaskState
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


def _planner(**changes) -> HuntPlanner:
    hp = HuntPlanner(dataclasses.replace(HuntingConfig(), **changes), LIM, IDS)
    for t in range(31):
        hp.observe_target(float(t), *_target(t))
    return hp


def test_initial_plan_contents() -> None:
    hp = _planner()
    task = hp.plan(30.0, STATES, IDS, None)
    assert isinstance(task, TaskState)
    assert task.reason == "initial" and task.live == IDS and task.t == 30.0
    assert len(task.points) == 5 and task.radius == 30.0
    assert sorted(i for i, _ in task.assignment) == list(IDS)
    assert sorted(j for _, j in task.assignment) == list(range(5))
    assert 2 <= len(task.track) <= 40
    assert task.target_xy == pytest.approx(_target(30.0), abs=1e-6)
    assert task.target_heading == pytest.approx(HEADING, abs=1e-6)
    # The base point is on the target's predicted line, ahead of it.
    bx, by = task.base_point
    along = (bx - 450.0) * math.cos(HEADING) + (by - 390.0) * math.sin(HEADING)
    across = -(bx - 450.0) * math.sin(HEADING) + (by - 390.0) * math.cos(HEADING)
    assert along > SPEED * 30.0 and abs(across) < 1e-6
    for p in task.points:
        assert math.dist(p, task.base_point) == pytest.approx(30.0)
    # The track is what the plan predicts: the target's line, from now on.
    tr = np.array(task.track)
    assert tr[0, 0] == 30.0 and np.all(np.diff(tr[:, 0]) > 0)
    np.testing.assert_allclose(tr[:, 1:], np.array([_target(t) for t in tr[:, 0]]), atol=1e-6)


def test_no_plan_without_observations_or_live_auvs() -> None:
    empty = HuntPlanner(HuntingConfig(), LIM, IDS)
    assert empty.plan(0.0, STATES, IDS, None) is None
    assert _planner().plan(30.0, STATES, (), None) is None


def test_observe_target_dedupes_same_time_and_sorts() -> None:
    hp = HuntPlanner(HuntingConfig(), LIM, IDS)
    hp.observe_target(2.0, 1.0, 1.0)
    hp.observe_target(1.0, 0.0, 0.0)
    hp.observe_target(2.0, 9.0, 9.0)  # the same fused observation again
    t, x, _ = hp.observations
    assert t.tolist() == [1.0, 2.0] and x.tolist() == [0.0, 1.0]


def test_observation_history_is_bounded() -> None:
    hp = HuntPlanner(HuntingConfig(), LIM, IDS)
    for t in range(2000):
        hp.observe_target(float(t), float(t), 0.0)
    t, _, _ = hp.observations
    assert t[-1] - t[0] <= HuntingConfig().prediction.history_s + HuntingConfig().track_dt


def test_no_replan_when_nothing_changed_then_periodic() -> None:
    hp = _planner()
    task = hp.plan(30.0, STATES, IDS, None)
    hp.observe_target(31.0, *_target(31.0))
    assert hp.plan(31.0, STATES, IDS, task) is None
    assert hp.plan(30.0 + hp.config.period_s - 0.1, STATES, IDS, task) is None
    again = hp.plan(30.0 + hp.config.period_s, STATES, IDS, task)
    assert again is not None and again.reason == "periodic"


def test_deviation_triggers_replan() -> None:
    hp = _planner()
    task = hp.plan(30.0, STATES, IDS, None)
    x, y = _target(32.0)
    hp.observe_target(32.0, x + 15.0, y)  # 15 m off the predicted track (threshold 10)
    new = hp.plan(32.0, STATES, IDS, task)
    assert new is not None and new.reason == "deviation"
    # A small deviation does not.
    hp2 = _planner()
    task2 = hp2.plan(30.0, STATES, IDS, None)
    hp2.observe_target(32.0, x + 3.0, y)
    assert hp2.plan(32.0, STATES, IDS, task2) is None


@pytest.mark.parametrize("speed, slides", [(2.0, True), (SPEED, False)])
def test_kept_ring_slides_sideways_onto_the_track_only_for_a_fast_target(
    speed: float, slides: bool
) -> None:
    # A ring laid 6 m to the side of the target's line (as a noisy early prediction
    # leaves it): a target as fast as the AUVs could not be caught up with sideways once
    # past, so the replan slides the ring onto its line; a slower one keeps the ring.
    def target(t: float) -> tuple[float, float]:
        return 450.0 + speed * t * math.cos(HEADING), 390.0 + speed * t * math.sin(HEADING)

    hp = HuntPlanner(HuntingConfig(), LIM, IDS)
    for t in range(31):
        hp.observe_target(float(t), *target(t))
    task = hp.plan(30.0, STATES, IDS, None)
    nx, ny = -math.sin(HEADING), math.cos(HEADING)
    bx, by = task.base_point[0] + 6.0 * nx, task.base_point[1] + 6.0 * ny
    off = dataclasses.replace(
        task,
        base_point=(bx, by),
        points=tuple((x + 6.0 * nx, y + 6.0 * ny) for x, y in task.points),
    )
    t1 = 30.0 + hp.config.period_s
    hp.observe_target(t1, *target(t1))
    new = hp.plan(t1, STATES, IDS, off)
    assert new is not None and new.reason == "periodic"
    moved = np.subtract(new.base_point, (bx, by))
    along = moved[0] * math.cos(HEADING) + moved[1] * math.sin(HEADING)
    across = moved[0] * nx + moved[1] * ny
    assert along == pytest.approx(0.0, abs=1e-6)  # never along the track
    assert across == pytest.approx(-6.0 if slides else 0.0, abs=0.5)
    assert new.target_heading == off.target_heading
    for p in new.points:
        assert math.dist(p, new.base_point) == pytest.approx(30.0)


def test_deviation_replans_are_rate_limited() -> None:
    hp = _planner(min_replan_interval_s=5.0)
    task = hp.plan(30.0, STATES, IDS, None)
    x, y = _target(32.0)
    hp.observe_target(32.0, x + 50.0, y)
    assert hp.plan(32.0, STATES, IDS, task) is None
    assert hp.plan(35.0, STATES, IDS, task).reason == "deviation"


def test_failure_changes_m_and_assigns_only_live_auvs() -> None:
    hp = _planner()
    task = hp.plan(30.0, STATES, IDS, None)
    live = (1, 2, 4, 5)
    new = hp.plan(31.0, STATES, live, task)
    assert new is not None and new.reason == "failure" and new.live == live
    assert len(new.points) == 4
    assert sorted(i for i, _ in new.assignment) == list(live)
    assert sorted(j for _, j in new.assignment) == [0, 1, 2, 3]
    gaps = [math.dist(new.points[i], new.points[(i + 1) % 4]) for i in range(4)]
    assert gaps == pytest.approx([30.0 * math.sqrt(2)] * 4)
    back = hp.plan(32.0, STATES, IDS, new)
    assert back is not None and back.reason == "membership" and len(back.points) == 5


def _swapped(task: TaskState) -> TaskState:
    ids = [i for i, _ in task.assignment]
    cols = [j for _, j in task.assignment]
    rotated = cols[1:] + cols[:1]
    return dataclasses.replace(task, assignment=tuple(zip(ids, rotated, strict=True)))


@pytest.mark.parametrize("method", ["polar", "optimal"])
def test_hysteresis_keeps_the_previous_assignment(method: str) -> None:
    """A worse previous assignment survives only when the margin forbids switching."""
    for hysteresis, keep in ((1.0, True), (0.0, False)):
        hp = _planner(assignment=method, hysteresis=hysteresis)
        fresh = hp.plan(30.0, STATES, IDS, None)
        current = _swapped(fresh)
        new = hp.plan(30.0 + hp.config.period_s, STATES, IDS, current)
        assert new.reason == "periodic"
        expected = current.assignment if keep else fresh.assignment
        assert new.assignment == expected


def test_hysteresis_prevents_flapping_under_jitter() -> None:
    """Two AUVs side by side north of a loitering target, jittered: no flapping with a margin."""
    ids = (1, 2)
    flips = {}
    for method in ("optimal", "polar"):
        for hysteresis in (0.0, 0.2):
            cfg = dataclasses.replace(
                HuntingConfig(), assignment=method, hysteresis=hysteresis, min_track_s=0.0
            )
            hp = HuntPlanner(cfg, LIM, ids)
            rng = np.random.default_rng(5)
            task, changes = None, 0
            for k in range(30):
                now = k * cfg.period_s
                hp.observe_target(now, 250.0, 250.0)
                # Slots are E and W of the target; which AUV is further east is noise.
                j = rng.normal(0.0, 0.5, 2)
                states = {
                    1: (250.0 + j[0], 400.0, -1.57, 0.0, 0.0),
                    2: (250.0 + j[1], 400.0, -1.57, 0.0, 0.0),
                }
                new = hp.plan(now, states, ids, task)
                assert new is not None
                if task is not None and new.assignment != task.assignment:
                    changes += 1
                task = new
            flips[method, hysteresis] = changes
    for method in ("optimal", "polar"):
        assert flips[method, 0.0] >= 5  # the set-up really is ambiguous
        assert flips[method, 0.2] == 0


def _task() -> TaskState:
    hp = _planner()
    return hp.plan(30.0, STATES, IDS, None)


def test_goal_for_waits_at_the_assigned_point_before_the_target_arrives() -> None:
    task = _task()
    est = (30.0, *_target(30.0), SPEED * math.cos(HEADING), SPEED * math.sin(HEADING))
    for aid, j in task.assignment:
        g = goal_for(task, aid, est, STATES[aid][:2], 30.0, HuntingConfig())
        assert g.xy == task.points[j] and not g.moving
        assert (
            goal_for(task, aid, None, STATES[aid][:2], 30.0, HuntingConfig()).xy == task.points[j]
        )


def test_goal_for_moves_the_ring_with_the_target_once_it_arrives() -> None:
    task = _task()
    cfg = HuntingConfig()
    vx, vy = SPEED * math.cos(HEADING), SPEED * math.sin(HEADING)
    bx, by = task.base_point
    aid, slot = task.assignment[2]
    px, py = task.points[slot]
    lead = cfg.goal_lead_s
    # The target at the base point: the slot keeps its offset, led along the target's velocity.
    g1 = goal_for(task, aid, (100.0, bx, by, vx, vy), (0.0, 0.0), 100.0, cfg)
    assert g1.xy == pytest.approx((px + vx * lead, py + vy * lead))
    assert (g1.vx, g1.vy) == (vx, vy)
    assert math.dist((g1.x - vx * lead, g1.y - vy * lead), (bx, by)) == pytest.approx(30.0)
    # 10 s later (extrapolated estimate) the ring has moved with the target.
    g2 = goal_for(task, aid, (90.0, bx, by, vx, vy), (0.0, 0.0), 100.0, cfg)
    assert (g2.x - g1.x, g2.y - g1.y) == pytest.approx((10 * vx, 10 * vy))
    # Past the base point along the planned heading it stays engaged (latches), even far away.
    ux, uy = math.cos(task.target_heading), math.sin(task.target_heading)
    far = (bx + 200 * ux, by + 200 * uy)
    g3 = goal_for(task, aid, (100.0, *far, vx, vy), (0.0, 0.0), 100.0, cfg)
    assert g3.moving and math.dist((g3.x - vx * lead, g3.y - vy * lead), far) == pytest.approx(30)


def test_goal_for_close_auv_rule_is_optional_and_unplanned_auv_tracks() -> None:
    task = _task()
    tx, ty = _target(30.0)
    est = (30.0, tx, ty, 0.0, 0.0)  # far before the base point
    aid, slot = task.assignment[0]
    off = goal_for(task, aid, est, (tx + 20.0, ty), 30.0, HuntingConfig())
    assert off.xy == task.points[slot]  # default: no chasing before the ring is ready
    on_cfg = dataclasses.replace(HuntingConfig(), close_in_auv_m=60.0)
    on = goal_for(task, aid, est, (tx + 20.0, ty), 30.0, on_cfg)
    bx, by = task.base_point
    assert on.xy == pytest.approx((tx + task.points[slot][0] - bx, ty + task.points[slot][1] - by))
    assert goal_for(task, 99, est, (0.0, 0.0), 30.0, HuntingConfig()).xy == (tx, ty)
    assert goal_for(task, 99, None, (0.0, 0.0), 30.0, HuntingConfig()).xy == task.base_point
