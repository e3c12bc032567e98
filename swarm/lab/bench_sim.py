"""`swarm bench sim`: how much faster than real time the in-process simulator runs.

The real-time factor is simulated seconds per wall second of `InProcessRun.run()`
on this process's single core (setup such as loading the map is timed apart);
`cpu_realtime_factor` divides by the process's CPU time instead, which other
load on a shared machine disturbs less.
Each paper scenario runs with `proposed` to its end (capture, escape or timeout);
scaled table-1 scenarios with 5..50 AUVs (`swarm.lab.scaling`) run for a fixed span
of simulated time so their factors compare like with like. Each figure is the
median of a few repeats of the same seed, i.e. of the same work.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Sequence
from typing import Any

from swarm.lab.scaling import load_scaled
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import LoadedScenario, load_scenario
from swarm.sim.runner import InProcessRun

SCENARIOS = ("table1", "table3", "table5", "table7")
SCALE_AUVS = (5, 10, 20, 50)


def measure(
    loaded: LoadedScenario,
    method: str,
    seed: int | None,
    until_s: float | None,
    repeats: int,
    authenticate: bool = False,
) -> dict[str, Any]:
    """Median real-time factor of `repeats` identical runs, with what they simulated."""
    rtfs: list[float] = []
    cpu_rtfs: list[float] = []
    walls: list[float] = []
    setups: list[float] = []
    sim = 0.0
    outcome = ""
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        run = InProcessRun(loaded, method, seed, until_s, authenticate=authenticate)
        t1 = time.perf_counter()
        c1 = time.process_time()
        res = run.run()
        wall = time.perf_counter() - t1
        cpu = time.process_time() - c1
        setups.append(t1 - t0)
        walls.append(wall)
        sim = res.sim_time_s
        outcome = res.outcome
        rtfs.append(sim / wall if wall > 0 else float("inf"))
        cpu_rtfs.append(sim / cpu if cpu > 0 else float("inf"))
    return {
        "realtime_factor": round(statistics.median(rtfs), 2),
        "realtime_factors": [round(r, 2) for r in rtfs],
        # Per CPU second of this process: less disturbed by other load on a shared machine.
        "cpu_realtime_factor": round(statistics.median(cpu_rtfs), 2),
        "sim_time_s": sim,
        "wall_time_s": round(statistics.median(walls), 3),
        "setup_s": round(statistics.median(setups), 3),
        "outcome": outcome,
        "auvs": len(loaded.config.auvs),
    }


def run_sim_bench(
    scenarios: Sequence[str] = SCENARIOS,
    auvs: Sequence[int] = SCALE_AUVS,
    repeats: int = 3,
    scale_until_s: float = 60.0,
    method: str = "proposed",
    progress: bool = False,
    scenario_until_s: float | None = None,
    authenticate: bool = False,
) -> dict[str, Any]:
    """The benchmark's JSON: {"scenarios": {name: {...}}, "scale": [{"auvs": n, ...}]}.

    Scenarios run to their end unless `scenario_until_s` caps them.
    """

    def say(text: str) -> None:
        if progress:
            print(f"  bench sim: {text}", file=sys.stderr, flush=True)

    out: dict[str, Any] = {
        "method": method,
        "repeats": repeats,
        "scale_until_s": scale_until_s,
        "authenticate": authenticate,
        "scenarios": {},
        "scale": [],
    }
    for name in scenarios:
        say(f"{name} ...")
        loaded = load_scenario(CONFIGS / f"{name}.toml")
        out["scenarios"][name] = measure(
            loaded, method, None, scenario_until_s, repeats, authenticate
        )
        say(f"{name}: {out['scenarios'][name]['realtime_factor']}x")
    for n in auvs:
        say(f"{n} AUVs ...")
        loaded = load_scaled(CONFIGS / "table1.toml", n)
        row = measure(loaded, method, None, scale_until_s, repeats, authenticate)
        out["scale"].append({"auvs": n, **row})
        say(f"{n} AUVs: {row['realtime_factor']}x")
    return out


def format_sim_bench(r: dict[str, Any]) -> str:
    """A human-readable table of `run_sim_bench`'s result."""
    lines = [
        f"simulator real-time factor ({r['method']}, median of {r['repeats']}, one core)",
        f"  {'run':<18} {'AUVs':>4} {'sim s':>8} {'wall s':>8} {'x real time':>12} "
        f"{'(per CPU s)':>11}  outcome",
    ]
    for name, m in r["scenarios"].items():
        lines.append(
            f"  {name:<18} {m['auvs']:>4} {m['sim_time_s']:>8.1f} {m['wall_time_s']:>8.2f} "
            f"{m['realtime_factor']:>12.1f} {m['cpu_realtime_factor']:>11.1f}  {m['outcome']}"
        )
    for m in r["scale"]:
        label = f"table1 x{m['auvs']}"
        lines.append(
            f"  {label:<18} {m['auvs']:>4} {m['sim_time_s']:>8.1f} {m['wall_time_s']:>8.2f} "
            f"{m['realtime_factor']:>12.1f} {m['cpu_realtime_factor']:>11.1f}  {m['outcome']} "
            f"(first {r['scale_until_s']:g} s)"
        )
    return "\n".join(lines)
