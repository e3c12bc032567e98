"""The vectorised DWA against the plain loop, on the same cycles, in the same run.

`captured_cycles` drives the real planner through cycles near rocks with four
AUVs and a dynamic obstacle close by (the full path: no open-water shortcut)
and keeps the exact arguments each cycle handed to `DwaCore.evaluate`; then
both evaluators score those same inputs. `compare` times them in turn on each
cycle (medians of thread CPU time) and counts how often they pick the same command.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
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


WARM_UP = 4  # vectorised calls after the first that are not timed: the caches fill over several
WARM_CALLS = 6  # then the calls timed for the warm figure, per cycle
PAUSE_S = 0.05  # the pause before the after-a-pause figure: a live node's planner wakes like this


def _cpu_ms(call: Callable[..., Any], *args: Any) -> tuple[Any, float]:
    """call(*args) and the thread CPU time it took, in ms."""
    t0 = time.thread_time()
    out = call(*args)
    return out, (time.thread_time() - t0) * 1e3


def compare(core: DwaCore, resolution: float, cycles: list[Cycle]) -> dict[str, Any]:
    """Time both evaluators on each cycle in turn: medians, ratios and agreement.

    Timed in this thread's CPU time: on a shared machine a 50 ms loop is
    preempted far more often than a 1 ms call, which would inflate the ratio.
    Per cycle, in this order: the loop; the vectorised call just after it
    (cold); `WARM_UP` more vectorised calls, not timed, then `WARM_CALLS` timed
    (warm), all back to back; then, after a `PAUSE_S` sleep, one more (after a
    pause). The calls get faster over the first few after the loop, as the
    caches refill, hence the warm-up. Everything of one cycle runs
    within ~0.1 s, so a machine whose speed drifts during the bench slows both
    evaluators alike.

    `speedup_vs_loop` compares like with like: the loop runs for ~50 ms at a
    time, warm after its first microseconds, and the warm vectorised call is
    the same state of the core. The first call after the loop is about twice as
    slow, and so is a call after a pause with nothing else running
    (`vectorised_after_pause_cpu_ms`): that extra is the core refilling its
    caches and predictors after any switch or idle spell, which every short
    call pays, textbook loop or not; `speedup_vs_loop_cold` reports it.
    """
    loop_ms: list[float] = []
    cold_ms: list[float] = []
    warm_ms: list[float] = []
    pause_ms: list[float] = []
    same = 0
    for cycle in cycles:
        ref, ms = _cpu_ms(loop_pick, core, resolution, cycle)
        loop_ms.append(ms)
        ev, ms = _cpu_ms(core.evaluate, *cycle)
        cold_ms.append(ms)
        same += ref == ev.best
        for _ in range(WARM_UP):
            core.evaluate(*cycle)
        warm_ms += [_cpu_ms(core.evaluate, *cycle)[1] for _ in range(WARM_CALLS)]
        time.sleep(PAUSE_S)
        pause_ms.append(_cpu_ms(core.evaluate, *cycle)[1])
    loop = statistics.median(loop_ms)
    warm, cold = statistics.median(warm_ms), statistics.median(cold_ms)
    return {
        "cycles": len(cycles),
        "loop_cpu_ms": round(loop, 3),
        "vectorised_cpu_ms": round(warm, 4),
        "vectorised_cold_cpu_ms": round(cold, 4),
        "vectorised_after_pause_cpu_ms": round(statistics.median(pause_ms), 4),
        "speedup_vs_loop": round(loop / warm, 1),
        "speedup_vs_loop_cold": round(loop / cold, 1),
        "same_pick": same,
    }
