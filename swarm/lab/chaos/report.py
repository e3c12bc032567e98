"""`swarm chaos` over many schedules: run them, aggregate what they showed, summarise it.

With acoustic timings the consensus timings default to `on_cycle` of the
channel's cycle, and the report gives failover and heal times in seconds and
in cycles as well.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from agents.consensus import ConsensusConfig
from swarm.lab.chaos.cluster import ScheduleOutcome, simulate
from swarm.lab.chaos.schedules import ChaosConfig, default_consensus, heal_bound, random_schedule
from swarm.lab.pool import WorkerDied, worker_pool

EXAMPLES_KEPT = 5


def _percentiles_ms(samples_s: list[float]) -> dict[str, float | int | None]:
    return _percentiles(samples_s, 1000.0, 1)


def _percentiles(samples_s: list[float], scale: float, digits: int) -> dict:
    """p50, p95, max and count of `samples_s` times `scale`, rounded to `digits`."""
    if not samples_s:
        return {"p50": None, "p95": None, "max": None, "count": 0}
    a = np.asarray(samples_s) * scale
    return {
        "p50": round(float(np.percentile(a, 50)), digits),
        "p95": round(float(np.percentile(a, 95)), digits),
        "max": round(float(a.max()), digits),
        "count": int(a.size),
    }


CHUNK = 20  # schedules per worker task: a few per cent of a run each, for progress


def schedule_outcome(seed: int, k: int, cc: ConsensusConfig, cfg: ChaosConfig) -> ScheduleOutcome:
    """Schedule k of `seed`: its own generator, (seed, k), whichever process runs it."""
    rng = np.random.default_rng((seed, k))
    schedule = random_schedule(rng, cfg)
    return simulate(schedule, int(rng.integers(0, 2**63)), cc, cfg)


def _chunk(seed: int, ks: range, cc: ConsensusConfig, cfg: ChaosConfig) -> list[ScheduleOutcome]:
    return [schedule_outcome(seed, k, cc, cfg) for k in ks]


def _outcomes(
    schedules: int,
    seed: int,
    cc: ConsensusConfig,
    cfg: ChaosConfig,
    workers: int,
    progress: Callable[[int, int], None] | None,
) -> Iterator[ScheduleOutcome]:
    """Every schedule's outcome, in schedule order, run here or on `workers` processes.

    In parallel, chunks finish in any order; they are held until the ones
    before them are in, so the aggregate is the serial one, bit for bit.
    """
    if workers <= 1:
        for k in range(schedules):
            yield schedule_outcome(seed, k, cc, cfg)
            if progress is not None:
                progress(k + 1, schedules)
        return
    starts = range(0, schedules, CHUNK)
    done: dict[int, list[ScheduleOutcome]] = {}
    finished = 0
    with worker_pool(workers) as pool:
        futures = {
            pool.submit(_chunk, seed, range(a, min(a + CHUNK, schedules)), cc, cfg): a
            for a in starts
        }
        for fut in as_completed(futures):
            try:
                chunk = fut.result()
            except BrokenProcessPool:
                raise WorkerDied(
                    "a chaos worker process died (killed, or out of memory?)"
                ) from None
            done[futures[fut]] = chunk
            finished += len(chunk)
            if progress is not None:
                progress(finished, schedules)
    for a in starts:
        yield from done.pop(a)


def run_chaos(
    schedules: int,
    seed: int,
    progress: Callable[[int, int], None] | None = None,
    *,
    consensus: ConsensusConfig | None = None,
    chaos: ChaosConfig | None = None,
    workers: int = 1,
) -> dict:
    """Run `schedules` random schedules; deterministic for `seed` (schedule i uses (seed, i)).

    `workers` > 1 runs them on that many processes; the result is the same but
    for `workers`, `wall_time_s` and `schedules_per_s`.
    """
    cfg = chaos if chaos is not None else ChaosConfig()
    cc = consensus if consensus is not None else default_consensus(cfg)
    start = time.perf_counter()
    violations = 0
    examples: list[str] = []
    failovers: list[float] = []
    heal_times: list[float] = []
    unresolved = elections = leaderless = 0
    sim_time = 0.0
    events = 0
    for k, res in enumerate(_outcomes(schedules, seed, cc, cfg, workers, progress)):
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
    wall = time.perf_counter() - start
    result = {
        "schedules": schedules,
        "seed": seed,
        "workers": max(1, workers),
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
        "wall_time_s": round(wall, 2),
        "schedules_per_s": round(schedules / max(wall, 1e-9), 1),
        "consensus": dataclasses.asdict(cc),
        "liveliness_hints": cfg.liveliness_hints,
        "restart_mode": cfg.restart_mode,
        "write_ms": round(cfg.write_s * 1e3, 3),
    }
    ch = cfg.acoustic
    if ch is not None:
        result["timings"] = "acoustic"
        result["acoustic"] = dataclasses.asdict(ch)
        result["cycle_s"] = round(ch.cycle_s, 4)
        result["failover_s"] = _percentiles(failovers, 1.0, 2)
        result["failover_cycles"] = _percentiles(failovers, 1.0 / ch.cycle_s, 2)
        result["heal_to_leader_s"] = _percentiles(heal_times, 1.0, 2)
        result["heal_to_leader_cycles"] = _percentiles(heal_times, 1.0 / ch.cycle_s, 2)
        result["heal_bound_cycles"] = round(heal_bound(cc, cfg) / ch.cycle_s, 2)
    return result


def format_chaos_report(result: dict) -> str:
    """A short human summary of `run_chaos`'s result."""
    f = result["failover_ms"]
    h = result.get("heal_to_leader_ms", {})

    def ms(v: float | None) -> str:
        return "-" if v is None else f"{v:.0f} ms"

    ok = "OK" if result["violations"] == 0 else "FAILED"
    if result.get("timings") == "acoustic":
        return _format_acoustic(result, ok)
    lines = [
        f"chaos: {result['schedules']} schedules, seed {result['seed']}, "
        f"{result['restart_mode']} restarts"
        + (f" (writes of {result['write_ms']:g} ms)" if result.get("write_ms") else "")
        + f": {ok}, {result['violations']} invariant violations",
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
        f" ({result['schedules_per_s']:.0f} schedules/s on {result['workers']} process"
        f"{'es' if result['workers'] > 1 else ''})"
    )
    for ex in result["violation_examples"]:
        lines.append(f"  violation: {ex}")
    return "\n".join(lines)


def _format_acoustic(result: dict, ok: str) -> str:
    """The summary of an acoustic run: times in seconds and in TDMA cycles."""
    ch = result["acoustic"]

    def both(key: str, q: str) -> str:
        s, c = result[f"{key}_s"][q], result[f"{key}_cycles"][q]
        return "-" if s is None else f"{s:.1f} s = {c:.2f} cycles"

    f = result["failover_s"]
    lines = [
        f"chaos (acoustic TDMA, cycle {result['cycle_s']:.2f} s, frame loss"
        f" {ch['min_loss']:g}-{ch['max_loss']:g}, spread up to {ch['max_spread_m']:g} m):"
        f" {result['schedules']} schedules, seed {result['seed']},"
        f" {result['restart_mode']} restarts"
        + (f" (writes of {result['write_ms']:g} ms)" if result.get("write_ms") else "")
        + f": {ok}, {result['violations']} invariant violations",
        f"  failover (leader crash -> new leader acked by a majority, {f['count']} crashes):",
        f"    p50 {both('failover', 'p50')}, p95 {both('failover', 'p95')},"
        f" max {both('failover', 'max')}",
        f"  elections: {result['elections']}, "
        f"split-vote rate {100 * result['split_vote_rate']:.1f} %",
        "  after heal, leader acked within:",
        f"    p50 {both('heal_to_leader', 'p50')}, p95 {both('heal_to_leader', 'p95')},"
        f" max {both('heal_to_leader', 'max')}"
        f" (bound {result['heal_bound_s']:.0f} s = {result['heal_bound_cycles']:.1f} cycles)",
        f"  simulated {result['sim_time_s']:.0f} s in {result['wall_time_s']:.1f} s wall time"
        f" ({result['schedules_per_s']:.0f} schedules/s on {result['workers']} process"
        f"{'es' if result['workers'] > 1 else ''})",
    ]
    for ex in result["violation_examples"]:
        lines.append(f"  violation: {ex}")
    return "\n".join(lines)


__all__ = ["format_chaos_report", "run_chaos"]
