"""The vectorised DWA against the plain loop, on the same cycles, in the same run.

`captured_cycles` drives the real planner through cycles near rocks with four
AUVs and a dynamic obstacle close by (the full path: no open-water shortcut)
and keeps the exact arguments each cycle handed to `DwaCore.evaluate`; then
both evaluators score those same inputs. `compare` times them alternately
(medians of thread CPU time) and counts how often they pick the same command.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from agents.planner import Planner, PlannerConfig
from agents.planner.dwa import DwaCore
from swarm.lab.planner_states import cluttered_state, rock_band
from swarm.lab.reference_dwa import LoopResult, reference_evaluate
from world.gridmap import GridMap
from world.kinematics import VehicleLimits

Cycle = tuple[Any, ...]  # DwaCore.evaluate's positional arguments


def captured_cycles(
    chart: GridMap, cfg: PlannerConfig, limits: VehicleLimits, seed: int, n: int
) -> tuple[DwaCore, list[Cycle]]:
    """`n` cycles' evaluate arguments from states near rocks, with movers close."""
    rng = np.random.default_rng(seed + 7)
    planner = Planner(cfg, limits, chart, seed=seed)
    core: DwaCore = planner._core  # noqa: SLF001 - the bench reads the planner's own core
    cycles: list[Cycle] = []
    evaluate = core.evaluate

    def record(*args: Any) -> Any:
        cycles.append(
            tuple(np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in args)
        )
        return evaluate(*args)

    core.evaluate = record  # type: ignore[method-assign]
    band = rock_band(chart)
    i = 0
    try:
        while len(cycles) < n:
            x, y, phi, goal, obs, nbrs = cluttered_state(chart, band, rng)
            planner.plan(i * cfg.control_period_s, x, y, phi, 1.5, 0.0, goal, obs, nbrs)
            i += 1
    finally:
        core.evaluate = evaluate  # type: ignore[method-assign]
    return core, cycles[:n]


def loop_evaluate(core: DwaCore, resolution: float, cycle: Cycle) -> LoopResult:
    """The plain loop on one captured cycle, with the core's config, limits and lookup."""
    x, y, phi, v, w, v_axis, w_axis, goal, v_des, obstacles, neighbours, avoid = cycle
    return reference_evaluate(
        core.cfg,
        core.limits,
        core.lookup,
        resolution,
        x,
        y,
        phi,
        v,
        w,
        [float(a) for a in v_axis],
        [float(a) for a in w_axis],
        goal,
        v_des,
        obstacles,
        neighbours,
        avoid,
    )


def loop_pick(core: DwaCore, resolution: float, cycle: Cycle) -> int:
    """The plain loop's pick for one captured cycle."""
    return loop_evaluate(core, resolution, cycle).best


STEADY_ROUNDS = 5  # back-to-back passes over the cycles for the steady-state figure


def compare(core: DwaCore, resolution: float, cycles: list[Cycle]) -> dict[str, Any]:
    """Alternate the two evaluators over the cycles: medians, ratio and agreement.

    Timed in this thread's CPU time: on a shared machine a 100 ms loop is
    preempted far more often than a 1 ms call, which would inflate the ratio.
    Alternating one call each is the conservative figure: every vectorised
    call runs just after 50-100 ms of interpreter work has filled the caches
    and branch predictors with other things, as a live node's planner runs
    after 100 ms of other processes. The steady-state figure times the
    vectorised calls back to back (`STEADY_ROUNDS` passes over the cycles),
    as the in-process simulator runs them; both ratios use the same loop median.
    """
    vec_ms: list[float] = []
    loop_ms: list[float] = []
    same = 0
    for cycle in cycles:
        t0 = time.thread_time()
        best = core.evaluate(*cycle).best
        vec_ms.append((time.thread_time() - t0) * 1e3)
        t0 = time.thread_time()
        ref = loop_pick(core, resolution, cycle)
        loop_ms.append((time.thread_time() - t0) * 1e3)
        same += ref == best
    steady_ms: list[float] = []
    for _ in range(STEADY_ROUNDS):
        for cycle in cycles:
            t0 = time.thread_time()
            core.evaluate(*cycle)
            steady_ms.append((time.thread_time() - t0) * 1e3)
    vec, loop = statistics.median(vec_ms), statistics.median(loop_ms)
    steady = statistics.median(steady_ms)
    return {
        "cycles": len(cycles),
        "vectorised_cpu_ms": round(vec, 4),
        "vectorised_steady_cpu_ms": round(steady, 4),
        "loop_cpu_ms": round(loop, 3),
        "speedup_vs_loop": round(loop / vec, 1),
        "speedup_vs_loop_steady": round(loop / steady, 1),
        "same_pick": same,
    }
