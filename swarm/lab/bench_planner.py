"""`swarm bench planner`: how long the improved DWA cycle and the RRT searches take.

The DWA cycle is timed inside a closed loop on a scenario map (500 m x 500 m,
1 m cells: configs/maps/scattered.txt when present, otherwise a seeded map of
scattered rocks built here) with one dynamic obstacle and four other AUVs in
range, at the default sampling (20 x 21 = 420 set-points, 3 s horizon at
0.1 s = 30 steps). Cycles in which the planner ran an RRT search are timed
separately, so `dwa_cycle_ms` is the steady-state cycle (wall clock);
`dwa_cycle_cpu_ms` is the same cycles' thread CPU time, which is what the wall
clock would read on an idle core when other processes share the machine. SAGRRT is timed on
start/goal pairs without line of sight, DAGRRT on crossing encounters; each
search is bounded by iterations, so the p95 is also a bound in practice.

`speedup_vs_loop` is the vectorised `DwaCore.evaluate` against a plain
per-sample loop of the same window, admissibility and critics
(`swarm.lab.reference_dwa`), both timed warm, in turn on the same captured
cycles in this run, in thread CPU time; the cycles are near rocks with every
mover close, the full path. `speedup_vs_loop_cold` times the vectorised call
just after the loop instead, with cold caches, as a call after any pause runs
(`vectorised_after_pause_cpu_ms`); see `loop_compare.compare`.

Single-threaded by construction (numpy element-wise work; the one small
matrix product stays below BLAS's threading threshold).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from agents.planner import NeighbourTrack, ObstacleTrack, Planner, PlannerConfig
from agents.planner import dagrrt as dag
from agents.planner.sagrrt import sagrrt
from swarm.lab.loop_compare import PAUSE_S, captured_cycles, compare
from swarm.lab.planner_states import cluttered_state, rock_band
from swarm.mission.paths import CONFIGS
from world.gridmap import GridMap
from world.kinematics import VehicleLimits, step

MAP_PATH = CONFIGS / "maps" / "scattered.txt"
DT = 0.1


def _built_map(seed: int) -> GridMap:
    """500 x 500 m of scattered rocks (used when the scenario map file is absent)."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((500, 500), dtype=bool)
    yy, xx = np.mgrid[0:500, 0:500]
    for _ in range(40):
        cx, cy = rng.uniform(30, 470, 2)
        r = rng.uniform(5, 20)
        occ |= (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
    return GridMap(occ, 1.0)


def load_chart(seed: int = 0) -> tuple[GridMap, str]:
    if MAP_PATH.exists():
        return GridMap.from_text(MAP_PATH.read_text(), str(MAP_PATH)), MAP_PATH.name
    return _built_map(seed), "built-in scattered 500x500"


def _stats(ms: list[float]) -> dict[str, float]:
    if not ms:
        return {"median": float("nan"), "p95": float("nan")}
    a = np.asarray(ms)
    return {"median": round(float(np.median(a)), 4), "p95": round(float(np.percentile(a, 95)), 4)}


_FREE: dict[tuple[GridMap, float], np.ndarray] = {}


def _free_point(chart: GridMap, rng: np.random.Generator, clearance: float) -> tuple[float, float]:
    """A random cell centre with at least `clearance` of free water round it."""
    key = (chart, clearance)
    if key not in _FREE:
        _FREE[key] = np.argwhere(chart.clearance >= clearance)
    free = _FREE[key]
    iy, ix = free[rng.integers(len(free))]
    return float(ix) + 0.5, float(iy) + 0.5


def _time_dwa(
    chart: GridMap, cfg: PlannerConfig, limits: VehicleLimits, repeats: int, seed: int
) -> dict[str, Any]:
    """Closed-loop cycles with four escorts and one crossing obstacle, restarted as needed."""
    rng = np.random.default_rng(seed)
    steady: list[float] = []
    steady_cpu: list[float] = []
    every: list[float] = []
    searches = 0
    per = int(round(cfg.control_period_s / DT))
    while len(every) < repeats:
        # one episode: start in open water, goal 150 m away, escorts 12-25 m round the AUV
        x, y = _free_point(chart, rng, 30.0)
        heading = float(rng.uniform(-math.pi, math.pi))
        goal = (
            float(np.clip(x + 150 * math.cos(heading), 5, chart.width - 5)),
            float(np.clip(y + 150 * math.sin(heading), 5, chart.height - 5)),
        )
        phi, v, w = heading, 1.0, 0.0
        offsets = [
            (r * math.cos(a), r * math.sin(a))
            for r, a in zip(rng.uniform(12, 25, 4), rng.uniform(-math.pi, math.pi, 4), strict=True)
        ]
        # a 1 kn obstacle crossing ahead from the left, close enough to matter
        ob = np.array(
            [
                x + 30 * math.cos(heading) - 15 * math.sin(heading),
                y + 30 * math.sin(heading) + 15 * math.cos(heading),
                0.5 * math.sin(heading),
                -0.5 * math.cos(heading),
            ]
        )
        planner = Planner(cfg, limits, chart, seed=seed)
        for cycle in range(60):
            if len(every) >= repeats:
                break
            now = cycle * cfg.control_period_s
            nbrs = [
                NeighbourTrack(i + 1, x + ox, y + oy, phi + 0.3 * (i - 1.5), 1.5)
                for i, (ox, oy) in enumerate(offsets)
            ]
            obs = [ObstacleTrack(float(ob[0]), float(ob[1]), float(ob[2]), float(ob[3]), 2.0)]
            before = planner.counters
            c0 = time.thread_time()
            t0 = time.perf_counter()
            plan = planner.plan(now, x, y, phi, v, w, goal, obs, nbrs)
            ms = (time.perf_counter() - t0) * 1e3
            cpu = (time.thread_time() - c0) * 1e3
            after = planner.counters
            every.append(ms)
            if (
                after["sagrrt_runs"] == before["sagrrt_runs"]
                and after["dagrrt_runs"] == before["dagrrt_runs"]
            ):
                steady.append(ms)
                steady_cpu.append(cpu)
            else:
                searches += 1
            if plan.info.mode == "arrived":
                break
            for _ in range(per):
                x, y, phi, v, w = (
                    float(a) for a in step(x, y, phi, v, w, plan.v_cmd, plan.w_cmd, limits, DT)
                )
            ob[:2] += ob[2:] * cfg.control_period_s
    return {"steady": steady, "steady_cpu": steady_cpu, "all": every, "search_cycles": searches}


def _time_dwa_cluttered(
    chart: GridMap, cfg: PlannerConfig, limits: VehicleLimits, repeats: int, seed: int
) -> list[float]:
    """The full path every time: near rocks (no open-water shortcut), every mover close."""
    rng = np.random.default_rng(seed + 3)
    planner = Planner(cfg, limits, chart, seed=seed)
    band = rock_band(chart)
    ms: list[float] = []
    i = 0
    while len(ms) < repeats:
        x, y, phi, goal, obs, nbrs = cluttered_state(chart, band, rng)
        before = planner.counters
        t0 = time.perf_counter()
        planner.plan(i * cfg.control_period_s, x, y, phi, 1.5, 0.0, goal, obs, nbrs)
        dt = (time.perf_counter() - t0) * 1e3
        after = planner.counters
        i += 1
        if (after["sagrrt_runs"], after["dagrrt_runs"]) == (
            before["sagrrt_runs"],
            before["dagrrt_runs"],
        ):
            ms.append(dt)
    return ms


def _time_sagrrt(chart: GridMap, cfg: PlannerConfig, repeats: int, seed: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed + 1)
    ms: list[float] = []
    found = 0
    while len(ms) < repeats:
        start = _free_point(chart, rng, 5.0)
        goal = _free_point(chart, rng, 5.0)
        d = math.dist(start, goal)
        if not 60.0 <= d <= 200.0 or chart.line_of_sight(*start, *goal, cfg.rrt_margin_m):
            continue
        t0 = time.perf_counter()
        res = sagrrt(chart, start, goal, cfg, np.random.default_rng([seed, len(ms)]))
        ms.append((time.perf_counter() - t0) * 1e3)
        found += res.found
    return {"ms": ms, "found_rate": found / max(1, len(ms))}


def _time_dagrrt(
    chart: GridMap, cfg: PlannerConfig, limits: VehicleLimits, repeats: int, seed: int
) -> dict[str, Any]:
    rng = np.random.default_rng(seed + 2)
    ms: list[float] = []
    found = 0
    while len(ms) < repeats:
        x, y = _free_point(chart, rng, 20.0)
        heading = float(rng.uniform(-math.pi, math.pi))
        goal = (x + 120 * math.cos(heading), y + 120 * math.sin(heading))
        if not (5 < goal[0] < chart.width - 5 and 5 < goal[1] < chart.height - 5):
            continue
        # an obstacle crossing from the right, aimed at where the AUV will be
        speed = float(rng.uniform(0.5, 1.5))
        meet = (x + 40 * math.cos(heading), y + 40 * math.sin(heading))
        cross = heading + math.pi / 2
        ob = ObstacleTrack(
            meet[0] - 20 * speed * math.cos(cross),
            meet[1] - 20 * speed * math.sin(cross),
            speed * math.cos(cross),
            speed * math.sin(cross),
            2.0,
        )
        zone = dag.danger_zone(ob, limits, cfg)
        t0 = time.perf_counter()
        res = dag.dagrrt(
            chart, (x, y), goal, [zone], limits, cfg, np.random.default_rng([seed, len(ms)])
        )
        ms.append((time.perf_counter() - t0) * 1e3)
        found += res.found
    return {"ms": ms, "found_rate": found / max(1, len(ms))}


def run_planner_bench(repeats: int = 200, seed: int = 0) -> dict[str, Any]:
    """Time the planner; returns a JSON-able dict (milliseconds)."""
    chart, map_name = load_chart(seed)
    cfg = PlannerConfig()
    limits = VehicleLimits()
    probe = Planner(cfg, limits, chart, seed=seed)
    dwa = _time_dwa(chart, cfg, limits, repeats, seed)
    full = _time_dwa_cluttered(chart, cfg, limits, repeats, seed)
    n_search = max(1, repeats)
    sa = _time_sagrrt(chart, cfg, n_search, seed)
    da = _time_dagrrt(chart, cfg, limits, n_search, seed)
    core, cycles = captured_cycles(chart, cfg, limits, seed, min(20, max(1, repeats)))
    loop = compare(core, chart.resolution, cycles)
    return {
        "samples": cfg.v_samples * cfg.w_samples,
        "horizon_steps": probe.steps,
        "dwa_cycle_ms": _stats(dwa["steady"]),
        "dwa_cycle_cpu_ms": _stats(dwa["steady_cpu"]),
        "dwa_cycle_cluttered_ms": _stats(full),
        "plan_all_cycles_ms": _stats(dwa["all"]),
        "cycles": len(dwa["all"]),
        "search_cycles": dwa["search_cycles"],
        "sagrrt_ms": _stats(sa["ms"]),
        "sagrrt_found_rate": round(sa["found_rate"], 3),
        "dagrrt_ms": _stats(da["ms"]),
        "dagrrt_found_rate": round(da["found_rate"], 3),
        "searches": n_search,
        "rrt_max_iterations": cfg.rrt_max_iterations,
        "map": map_name,
        "neighbours": 4,
        "dynamic_obstacles": 1,
        "loop": loop,
        "speedup_vs_loop": loop["speedup_vs_loop"],
        "speedup_vs_loop_cold": loop["speedup_vs_loop_cold"],
    }


def format_planner_bench(result: dict[str, Any]) -> str:
    """Human-readable summary of `run_planner_bench`."""
    d, a = result["dwa_cycle_ms"], result["plan_all_cycles_ms"]
    c, f = result["dwa_cycle_cpu_ms"], result["dwa_cycle_cluttered_ms"]
    s, g = result["sagrrt_ms"], result["dagrrt_ms"]
    lp = result["loop"]
    return "\n".join(
        [
            f"planner bench on {result['map']}: {result['samples']} samples x "
            f"{result['horizon_steps']} steps, {result['neighbours']} AUVs + "
            f"{result['dynamic_obstacles']} dynamic obstacle in range",
            f"  DWA cycle       median {d['median']:.3f} ms   p95 {d['p95']:.3f} ms"
            f"   ({result['cycles'] - result['search_cycles']} cycles)",
            f"  DWA cycle (CPU) median {c['median']:.3f} ms   p95 {c['p95']:.3f} ms"
            "   (this thread's CPU time: what wall time would be on an idle core)",
            f"  DWA near rocks  median {f['median']:.3f} ms   p95 {f['p95']:.3f} ms"
            "   (no open-water shortcut, all movers within 15 m)",
            f"  all cycles      median {a['median']:.3f} ms   p95 {a['p95']:.3f} ms"
            f"   ({result['search_cycles']} with an RRT search)",
            f"  SAGRRT search   median {s['median']:.3f} ms   p95 {s['p95']:.3f} ms"
            f"   (found {result['sagrrt_found_rate']:.0%} of {result['searches']})",
            f"  DAGRRT search   median {g['median']:.3f} ms   p95 {g['p95']:.3f} ms"
            f"   (found {result['dagrrt_found_rate']:.0%} of {result['searches']})",
            f"  vs a plain loop {lp['speedup_vs_loop']}x faster: evaluate median"
            f" {lp['vectorised_cpu_ms']} ms against {lp['loop_cpu_ms']} ms CPU per cycle,"
            f" both warm, same pick in {lp['same_pick']} of {lp['cycles']} cycles"
            " (near rocks, all movers close; swarm/lab/reference_dwa.py)",
            f"  vs a plain loop {lp['speedup_vs_loop_cold']}x faster with the vectorised call"
            f" just after the loop (cold caches): {lp['vectorised_cold_cpu_ms']} ms;"
            f" after a {PAUSE_S * 1e3:.0f} ms pause: {lp['vectorised_after_pause_cpu_ms']} ms",
        ]
    )


def main() -> None:
    import argparse
    import json

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    result = run_planner_bench(args.repeats, args.seed)
    print(json.dumps(result) if args.json else format_planner_bench(result))


if __name__ == "__main__":
    main()
