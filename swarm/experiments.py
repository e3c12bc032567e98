"""`swarm experiments`: the paper's comparisons as Monte-Carlo experiments, and a few more.

Every run is a job: a scenario file (optionally scaled to N AUVs), a method, a
seed and scenario overrides. The seed drives sensor, target and obstacle noise
as in `swarm sim`; on top, every run perturbs the initial states (`PERTURB`:
each AUV's and the target's position by N(0, 3 m) per axis, every bow angle by
N(0, 0.05 rad)), so seeds differ in more than noise. Jobs run in worker
processes (`concurrent.futures.ProcessPoolExecutor`); a job's result depends on
nothing but the job, so the output is the same whatever the number of workers
or the order they finish in (apart from `wall_time_s`).

Experiments:
- paper: each paper table's scenario with the methods the paper compares there;
- loss / latency: table 1 with `proposed` over inter-AUV message loss and latency;
- scale: table 1 with `proposed` and 3..12 AUVs (`swarm.scaling`);
- assignment: polar-angle against optimal assignment on tables 1 and 3.
Identical jobs (the zero-loss point is the zero-latency point) run once and are
listed under each experiment that uses them.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm.runner import InProcessRun
from swarm.scaling import load_scaled, merge_overrides
from swarm.scenario import load_scenario
from swarm.trace import Trace

CONFIGS = Path(__file__).resolve().parent.parent / "configs"

PERTURB: dict[str, Any] = {"perturb": {"initial_position_m": 3.0, "initial_heading_rad": 0.05}}

# Paper table -> (scenario, compared methods, baseline first); NOTES.md "Reported results".
PAPER_TABLES: dict[str, tuple[str, tuple[str, ...]]] = {
    "Table 2": ("table1", ("tracking", "proposed")),
    "Table 4": ("table3", ("tracking", "proposed")),
    "Table 6": ("table5", ("no-consensus", "proposed")),
    # Not in the paper: Table 5 with a 2 kn target (configs/table5_2kn.toml says why).
    "Table 6, 2 kn target": ("table5_2kn", ("no-consensus", "proposed")),
    "Table 8": ("table7", ("dwa-tracking", "proposed")),
}
# What a reader of the report should know about a table that the numbers do not say.
TABLE_NOTES: dict[str, str] = {
    "Table 6": (
        "In our reading of Table 5 (target as fast as the AUVs, its goal 235 m along its bow) "
        "only AUVs 2, 3 and 4 can reach any ring before the target reaches its goal: AUV5 "
        "starts behind it at equal speed and AUV1 too far away. Failing the leader and one "
        "more AUV leaves a reachable ring in about 1 draw of 10, so neither method can show "
        "what the paper's Table 6 is about. 'Table 6, 2 kn target' runs the same scenario "
        "with a 2 kn target, where every AUV can reach a ring (configs/table5_2kn.toml)."
    ),
}
# The paper's single runs: (success, travel distance of all AUVs in m, turning cost in rad).
PAPER_RESULTS: dict[tuple[str, str], tuple[bool, float, float]] = {
    ("table1", "tracking"): (True, 1692.3, 126.7),
    ("table1", "proposed"): (True, 1123.8, 36.1),
    ("table3", "tracking"): (False, 2088.5, 63.9),
    ("table3", "proposed"): (True, 976.6, 44.7),
    ("table5", "no-consensus"): (False, 707.6, 20.5),
    ("table5", "proposed"): (True, 796.6, 22.8),
    ("table7", "dwa-tracking"): (False, 1835.9, 178.9),
    ("table7", "proposed"): (True, 1346.2, 44.3),
}

EXPERIMENTS = ("paper", "loss", "latency", "scale", "assignment")


class CampaignError(ValueError):
    """A campaign that cannot be run as asked (the CLI prints it as a usage error)."""


@dataclass(frozen=True)
class Grid:
    """The swept values of the experiments beyond the paper."""

    loss: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3, 0.5)
    latency_s: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0)
    auvs: tuple[int, ...] = (3, 4, 5, 6, 8, 10, 12)
    assignment_scenarios: tuple[str, ...] = ("table1", "table3")


FULL_GRID = Grid()
QUICK_GRID = Grid(loss=(0.0, 0.3), latency_s=(0.0, 1.0), auvs=(3, 8))


@dataclass(frozen=True)
class Job:
    """One run. `overrides` is canonical JSON so that equal jobs compare and hash equal."""

    scenario: str  # the scenario file's stem (configs/<scenario>.toml)
    method: str
    seed: int
    overrides: str = "{}"
    auvs: int | None = None  # scale the scenario to this many AUVs
    until_s: float | None = None
    trace: bool = False  # keep the trajectories (for figures)

    @property
    def path(self) -> Path:
        return CONFIGS / f"{self.scenario}.toml"


@dataclass(frozen=True)
class Entry:
    """A job as one experiment uses it, with the swept parameter's value."""

    experiment: str
    job: Job
    param: tuple[tuple[str, Any], ...] = ()


def _canon(d: dict[str, Any]) -> str:
    return json.dumps(d, sort_keys=True, separators=(",", ":"))


def plan_entries(
    runs: int,
    scenarios: Sequence[str] | None = None,
    experiments: Sequence[str] = EXPERIMENTS,
    grid: Grid = FULL_GRID,
    seed0: int = 1,
    until_s: float | None = None,
) -> list[Entry]:
    """Every (experiment, job) of a campaign, in report order."""
    chosen = set(scenarios) if scenarios else None

    def want(name: str) -> bool:
        return chosen is None or name in chosen

    seeds = range(seed0, seed0 + runs)
    out: list[Entry] = []

    def add(exp: str, scenario: str, method: str, over: dict[str, Any], **kw: Any) -> None:
        param = tuple(kw.pop("param", {}).items())
        for i, s in enumerate(seeds):
            job = Job(
                scenario,
                method,
                s,
                _canon(merge_overrides(PERTURB, over)),
                until_s=until_s,
                trace=kw.get("trace", False) and i == 0,
                auvs=kw.get("auvs"),
            )
            out.append(Entry(exp, job, param))

    if "paper" in experiments:
        for scenario, methods in PAPER_TABLES.values():
            if want(scenario):
                for m in methods:
                    add("paper", scenario, m, {}, trace=True)
    if want("table1"):
        if "loss" in experiments:
            for p in grid.loss:
                over = {"network": {"loss": p}} if p else {}
                add("loss", "table1", "proposed", over, param={"loss": p})
        if "latency" in experiments:
            for lat in grid.latency_s:
                over = {"network": {"latency_s": lat}} if lat else {}
                add("latency", "table1", "proposed", over, param={"latency_s": lat})
        if "scale" in experiments:
            for n in grid.auvs:
                add("scale", "table1", "proposed", {}, auvs=n, param={"auvs": n})
    if "assignment" in experiments:
        for scenario in grid.assignment_scenarios:
            if want(scenario):
                for a in ("polar", "optimal"):
                    over = {} if a == "polar" else {"hunting": {"assignment": a}}
                    add("assignment", scenario, "proposed", over, param={"assignment": a})
    return out


def _run_key(job: Job) -> Job:
    """Jobs that differ only in whether a trace is kept are the same run."""
    return Job(job.scenario, job.method, job.seed, job.overrides, job.auvs, job.until_s)


@dataclass
class RunOutput:
    result: dict[str, Any]
    trace: Trace | None = None


def run_job(job: Job) -> RunOutput:
    """Run one job in this process (what a worker does)."""
    over = json.loads(job.overrides)
    if job.auvs is not None:
        loaded = load_scaled(job.path, job.auvs, over)
    else:
        loaded = load_scenario(job.path, over)
    run = InProcessRun(
        loaded, job.method, job.seed, job.until_s, trace_every=5 if job.trace else None
    )
    result = run.run().to_json()
    return RunOutput(result, run.trace)


class ProgressBar:
    """One line on stderr: a bar, done/total, failures to encircle, elapsed and ETA."""

    def __init__(self, total: int, stream: Any = None, width: int = 28) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.t0 = time.monotonic()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_line_pct = -1

    def update(self, done: int, failed: int) -> None:
        frac = done / self.total if self.total else 1.0
        elapsed = time.monotonic() - self.t0
        eta = elapsed / done * (self.total - done) if done else float("nan")
        fill = int(round(frac * self.width))
        bar = "#" * fill + "." * (self.width - fill)
        eta_s = "--:--" if eta != eta else f"{int(eta) // 60:02d}:{int(eta) % 60:02d}"
        line = (
            f"[{bar}] {done}/{self.total} runs, {failed} not encircled, "
            f"{int(elapsed) // 60:02d}:{int(elapsed) % 60:02d} elapsed, eta {eta_s}"
        )
        if self.tty:
            print("\r" + line, end="", file=self.stream, flush=True)
        else:  # a log file: a line every 10%
            pct = int(frac * 10)
            if pct != self._last_line_pct:
                self._last_line_pct = pct
                print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)


def run_jobs(
    jobs: Iterable[Job],
    workers: int,
    on_done: Callable[[int, int], None] | None = None,
) -> dict[Job, RunOutput]:
    """Run distinct jobs on `workers` processes (in this process if workers <= 1)."""
    todo = list(dict.fromkeys(jobs))
    # Long jobs first (more AUVs, traces) so the pool does not end on one straggler.
    todo.sort(key=lambda j: (-(j.auvs or 5), not j.trace))
    out: dict[Job, RunOutput] = {}
    failed = 0

    def note(job: Job, res: RunOutput) -> None:
        nonlocal failed
        out[job] = res
        failed += not res.result["success"]
        if on_done is not None:
            on_done(len(out), failed)

    if workers <= 1:
        for job in todo:
            note(job, run_job(job))
        return out
    with ProcessPoolExecutor(max_workers=workers) as pool:
        pending: dict[Future[RunOutput], Job] = {pool.submit(run_job, j): j for j in todo}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                note(pending.pop(fut), fut.result())
    return out


@dataclass
class Campaign:
    """The outcome of `run_campaign`: every entry's run, and where it was written."""

    entries: list[Entry]
    outputs: dict[Job, RunOutput]
    out_dir: Path
    runs: int
    quick: bool
    grid: Grid
    workers: int
    wall_s: float
    files: list[Path] = field(default_factory=list)

    def result(self, e: Entry) -> dict[str, Any]:
        return self.outputs[_run_key(e.job)].result

    def trace(self, e: Entry) -> Trace | None:
        return self.outputs[_run_key(e.job)].trace


def run_record(e: Entry, result: dict[str, Any]) -> dict[str, Any]:
    """One runs.jsonl line: the run's JSON with what it was part of."""
    return {
        "experiment": e.experiment,
        "scenario": result["scenario"],
        "scenario_file": e.job.scenario,
        "method": e.job.method,
        "seed": e.job.seed,
        "param": dict(e.param),
        "overrides": json.loads(e.job.overrides),
        **{k: v for k, v in result.items() if k not in ("scenario", "method", "seed")},
    }


def run_campaign(
    out_dir: str | Path,
    runs: int = 10,
    workers: int | None = None,
    scenarios: Sequence[str] | None = None,
    experiments: Sequence[str] = EXPERIMENTS,
    quick: bool = False,
    until_s: float | None = None,
    progress: bool = True,
) -> Campaign:
    """Plan, run and write a whole campaign: runs.jsonl, report.md and the figures."""
    from swarm.exp_report import write_outputs

    grid = QUICK_GRID if quick else FULL_GRID
    entries = plan_entries(runs, scenarios, experiments, grid, until_s=until_s)
    if not entries:
        raise CampaignError("nothing to run: no experiment uses the chosen scenarios")
    workers = workers or os.cpu_count() or 1
    trace_jobs = {_run_key(e.job) for e in entries if e.job.trace}
    jobs = [
        Job(k.scenario, k.method, k.seed, k.overrides, k.auvs, k.until_s, trace=k in trace_jobs)
        for k in dict.fromkeys(_run_key(e.job) for e in entries)
    ]
    bar = ProgressBar(len(jobs)) if progress else None
    t0 = time.monotonic()
    done = run_jobs(jobs, workers, bar.update if bar else None)
    if bar:
        bar.close()
    outputs = {_run_key(j): r for j, r in done.items()}
    camp = Campaign(
        entries, outputs, Path(out_dir), runs, quick, grid, workers, time.monotonic() - t0
    )
    write_outputs(camp)
    return camp
