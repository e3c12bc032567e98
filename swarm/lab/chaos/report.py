"""`swarm chaos` over many schedules: run them, aggregate what they showed, summarise it."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from agents.consensus import ConsensusConfig
from swarm.lab.chaos.cluster import simulate
from swarm.lab.chaos.schedules import ChaosConfig, heal_bound, random_schedule

EXAMPLES_KEPT = 5


def _percentiles_ms(samples_s: list[float]) -> dict[str, float | int | None]:
    if not samples_s:
        return {"p50": None, "p95": None, "max": None, "count": 0}
    a = np.asarray(samples_s) * 1000.0
    return {
        "p50": round(float(np.percentile(a, 50)), 1),
        "p95": round(float(np.percentile(a, 95)), 1),
        "max": round(float(a.max()), 1),
        "count": int(a.size),
    }


def run_chaos(
    schedules: int,
    seed: int,
    progress: Callable[[int, int], None] | None = None,
    *,
    consensus: ConsensusConfig | None = None,
    chaos: ChaosConfig | None = None,
) -> dict:
    """Run `schedules` random schedules; deterministic for `seed` (schedule i uses (seed, i))."""
    cc = consensus if consensus is not None else ConsensusConfig()
    cfg = chaos if chaos is not None else ChaosConfig()
    start = time.perf_counter()
    violations = 0
    examples: list[str] = []
    failovers: list[float] = []
    heal_times: list[float] = []
    unresolved = elections = leaderless = 0
    sim_time = 0.0
    events = 0
    for k in range(schedules):
        rng = np.random.default_rng((seed, k))
        schedule = random_schedule(rng, cfg)
        res = simulate(schedule, int(rng.integers(0, 2**63)), cc, cfg)
        violations += len(res.violations)
        for v in res.violations:
            if len(examples) < EXAMPLES_KEPT:
                examples.append(f"schedule {k}: {v}")
        failovers.extend(res.failovers_s)
        unresolved += res.failovers_unresolved
        elections += res.elections
        leaderless += res.leaderless_elections
        if res.heal_to_leader_s is not None:
            heal_times.append(res.heal_to_leader_s)
        sim_time += res.sim_time_s
        events += res.events
        if progress is not None:
            progress(k + 1, schedules)
    return {
        "schedules": schedules,
        "seed": seed,
        "violations": violations,
        "violation_examples": examples,
        "failover_ms": _percentiles_ms(failovers),
        "failovers_unresolved": unresolved,
        "split_vote_rate": round(leaderless / elections, 4) if elections else 0.0,
        "elections": elections,
        "heal_to_leader_ms": _percentiles_ms(heal_times),
        "heal_bound_s": round(heal_bound(cc, cfg), 3),
        "sim_time_s": round(sim_time, 1),
        "events": events,
        "wall_time_s": round(time.perf_counter() - start, 2),
        "consensus": dataclasses.asdict(cc),
        "liveliness_hints": cfg.liveliness_hints,
        "restart_mode": cfg.restart_mode,
    }


def format_chaos_report(result: dict) -> str:
    """A short human summary of `run_chaos`'s result."""
    f = result["failover_ms"]
    h = result.get("heal_to_leader_ms", {})

    def ms(v: float | None) -> str:
        return "-" if v is None else f"{v:.0f} ms"

    ok = "OK" if result["violations"] == 0 else "FAILED"
    lines = [
        f"chaos: {result['schedules']} schedules, seed {result['seed']}, "
        f"{result['restart_mode']} restarts: {ok}, {result['violations']} invariant violations",
        f"  failover (leader crash -> new leader acked by a majority, {f['count']} crashes): "
        f"p50 {ms(f['p50'])}, p95 {ms(f['p95'])}, max {ms(f['max'])}",
        f"  elections: {result['elections']}, "
        f"split-vote rate {100 * result['split_vote_rate']:.1f} %",
    ]
    if h:
        lines.append(
            f"  after heal, leader acked within: p50 {ms(h['p50'])}, p95 {ms(h['p95'])}, "
            f"max {ms(h['max'])} (bound {result['heal_bound_s']:.1f} s)"
        )
    lines.append(
        f"  simulated {result['sim_time_s']:.0f} s in {result['wall_time_s']:.1f} s wall time"
    )
    for ex in result["violation_examples"]:
        lines.append(f"  violation: {ex}")
    return "\n".join(lines)


__all__ = ["format_chaos_report", "run_chaos"]
