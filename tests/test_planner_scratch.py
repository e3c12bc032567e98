"""Planners of one thread share their work buffers, and plan as if each had its own."""

from __future__ import annotations

import threading

import numpy as np

from agents.planner import Planner, PlannerConfig, scratch
from swarm.lab.bench_planner import load_chart
from swarm.lab.planner_states import cluttered_state, rock_band
from world.kinematics import VehicleLimits

LIMITS = VehicleLimits()


def _states(n: int, seed: int) -> list[tuple]:
    chart, _ = load_chart()
    rng = np.random.default_rng(seed)
    band = rock_band(chart)
    return [cluttered_state(chart, band, rng) for _ in range(n)]


def _plan(planner: Planner, k: int, state: tuple) -> tuple:
    x, y, phi, goal, obstacles, neighbours = state
    plan = planner.plan(0.5 * k, x, y, phi, 1.5, 0.0, goal, obstacles, neighbours)
    return plan.v_cmd, plan.w_cmd, plan.info.chosen_xy.tobytes(), plan.info.admissible


def _alone(planner: Planner, states: list[tuple]) -> list[tuple]:
    return [_plan(planner, k, s) for k, s in enumerate(states)]


def test_interleaved_planners_plan_what_each_plans_alone():
    """Near rocks with movers close (every buffer in use), cycle by cycle in turns."""
    chart, _ = load_chart()
    a_states, b_states = _states(12, 1), _states(12, 2)
    alone_a = _alone(Planner(PlannerConfig(), LIMITS, chart, seed=1), a_states)
    alone_b = _alone(Planner(PlannerConfig(), LIMITS, chart, seed=2), b_states)
    a = Planner(PlannerConfig(), LIMITS, chart, seed=1)
    b = Planner(PlannerConfig(), LIMITS, chart, seed=2)
    together_a, together_b = [], []
    for k, (sa, sb) in enumerate(zip(a_states, b_states, strict=True)):
        together_a.append(_plan(a, k, sa))
        together_b.append(_plan(b, k, sb))
    assert together_a == alone_a and together_b == alone_b
    assert a._core._rxy is b._core._rxy  # noqa: SLF001 - the point of the test: one set


def test_each_thread_has_its_own_buffers():
    here = scratch.shared("test key", list)
    there: list[object] = []
    worker = threading.Thread(target=lambda: there.append(scratch.shared("test key", list)))
    worker.start()
    worker.join()
    assert scratch.shared("test key", list) is here and there[0] is not here


def test_a_leading_view_grows_and_keeps_one_buffer():
    small = scratch.leading("test gaps", (2, 3, 4), 1, np.float32)
    assert small.shape == (2, 3, 4) and small.dtype == np.float32
    big = scratch.leading("test gaps", (2, 5, 4), 1, np.float32)
    again = scratch.leading("test gaps", (2, 2, 4), 1, np.float32)
    assert big.shape == (2, 5, 4) and again.shape == (2, 2, 4)
    assert np.shares_memory(big, again) and not np.shares_memory(small, big)
