"""One run of a campaign as a value: the job, the entry that uses it, running it, its record.

A job's result depends on nothing but the job (scenario, method, seed,
overrides, size, cut-off), so equal jobs run once and a worker's answer is
the same in any process.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm.lab import acoustic_scale, acoustic_study, draw_study, goal_study, target_study
from swarm.lab.ablation import ABLATION_METHOD, ABLATION_SCENARIOS, variants
from swarm.lab.scaling import load_scaled, merge_overrides
from swarm.lab.tables import DEFAULT_EXPERIMENTS, FULL_GRID, PAPER_TABLES, PERTURB, Grid
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.mission.trace import Trace
from swarm.sim.runner import InProcessRun


@dataclass(frozen=True)
class Job:
    """One run. `overrides` is canonical JSON so that equal jobs compare and hash equal."""

    scenario: str  # the scenario file's stem (configs/<scenario>.toml), or a .toml file's path
    method: str
    seed: int
    overrides: str = "{}"
    auvs: int | None = None  # scale the scenario to this many AUVs
    until_s: float | None = None
    trace: bool = False  # keep the trajectories (for figures)
    probe: bool = False  # measure the leader's prediction on the live track (swarm.sim.probe)

    @property
    def path(self) -> Path:
        if self.scenario.endswith(".toml"):  # a file of its own (a fuzzed scenario)
            return Path(self.scenario)
        return CONFIGS / f"{self.scenario}.toml"


@dataclass(frozen=True)
class Entry:
    """A job as one experiment uses it, with the swept parameter's value."""

    experiment: str
    job: Job
    param: tuple[tuple[str, Any], ...] = ()


def canonical_overrides(d: dict[str, Any]) -> str:
    """Overrides as canonical JSON (sorted keys, no spaces): equal overrides, equal jobs."""
    return json.dumps(d, sort_keys=True, separators=(",", ":"))


def plan_entries(
    runs: int,
    scenarios: Sequence[str] | None = None,
    experiments: Sequence[str] = DEFAULT_EXPERIMENTS,
    grid: Grid = FULL_GRID,
    seed0: int = 1,
    until_s: float | None = None,
    preset: str = "project",
) -> list[Entry]:
    """Every (experiment, job) of a campaign, in report order.

    `preset` applies to every run but the ablation's, which sets its own keys.
    """
    chosen = set(scenarios) if scenarios else None

    def want(name: str) -> bool:
        return chosen is None or name in chosen

    seeds = range(seed0, seed0 + runs)
    out: list[Entry] = []

    def add(exp: str, scenario: str, method: str, over: dict[str, Any], **kw: Any) -> None:
        param = tuple(kw.pop("param", {}).items())
        if preset != "project" and exp != "ablation":
            over = merge_overrides({"preset": preset}, over)
        most = kw.get("max_runs")
        for i, s in enumerate(seeds if most is None else seeds[:most]):
            job = Job(
                scenario,
                method,
                s,
                canonical_overrides(merge_overrides(PERTURB, over)),
                until_s=until_s,
                trace=kw.get("trace", False) and i == 0,
                auvs=kw.get("auvs"),
                probe=kw.get("probe", False),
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
    if "sensed-map" in experiments and want("table7"):
        for m in ("chart", "sonar"):
            over = {} if m == "chart" else {"sensing": {"static_map": "sonar"}}
            add("sensed-map", "table7", "proposed", over, param={"static_map": m})
    if "ablation" in experiments:
        for scenario in ABLATION_SCENARIOS:
            if want(scenario):
                for name, over in variants():
                    add("ablation", scenario, ABLATION_METHOD, over, param={"variant": name})
    if "table6-goal" in experiments and want(goal_study.SCENARIO):
        for d in grid.goal_distances_m:
            for m in goal_study.METHODS:
                over = goal_study.overrides(d)
                add("table6-goal", goal_study.SCENARIO, m, over, param={goal_study.PARAM: d})
    if "table6-draw" in experiments:
        for scenario in draw_study.SCENARIOS:
            if want(scenario):
                for j in draw_study.second_auvs(scenario):
                    over = draw_study.overrides(scenario, j)
                    for m in draw_study.METHODS:
                        add(draw_study.EXPERIMENT, scenario, m, over, param={draw_study.PARAM: j})
    if "targets" in experiments:
        for scenario in target_study.SCENARIOS:
            if want(scenario):
                for kind in target_study.KINDS:
                    over = target_study.overrides(scenario, kind)
                    for m in target_study.METHODS:
                        p = {target_study.PARAM: kind}
                        add("targets", scenario, m, over, param=p, trace=True, probe=True)
    if "acoustic" in experiments:
        for scenario in acoustic_study.SCENARIOS:
            if want(scenario):
                for modem, mac, proto in acoustic_study.channels(grid.acoustic_channels):
                    over = acoustic_study.overrides(modem, mac, proto)
                    p = {"modem": modem, "mac": mac, "protocol": proto}
                    add("acoustic", scenario, acoustic_study.METHOD, over, param=p)
    if acoustic_scale.EXPERIMENT in experiments and want(acoustic_scale.SCENARIO):
        for n, most in grid.acoustic_scale:
            for channel in acoustic_scale.CHANNELS:
                add(
                    acoustic_scale.EXPERIMENT,
                    acoustic_scale.SCENARIO,
                    acoustic_scale.METHOD,
                    acoustic_scale.overrides(channel),
                    auvs=n,
                    max_runs=most,
                    param=acoustic_scale.param(n, channel),
                )
    return out


def run_key(job: Job) -> Job:
    """Jobs that differ only in whether a trace is kept are the same run."""
    return Job(
        job.scenario, job.method, job.seed, job.overrides, job.auvs, job.until_s, probe=job.probe
    )


@dataclass
class RunOutput:
    """What a worker hands back: the run's JSON, or the error that stopped it."""

    result: dict[str, Any]
    trace: Trace | None = None
    error: dict[str, str] | None = None  # {"type": ..., "message": ...} of a job that raised


def run_job(job: Job) -> RunOutput:
    """Run one job in this process (what a worker does)."""
    over = json.loads(job.overrides)
    if job.auvs is not None:
        loaded = load_scaled(job.path, job.auvs, over)
    else:
        loaded = load_scenario(job.path, over)
    run = InProcessRun(
        loaded,
        job.method,
        job.seed,
        job.until_s,
        trace_every=5 if job.trace else None,
        probe_prediction=job.probe,
    )
    result = run.run().to_json()
    if job.probe:
        result["prediction"] = run.prediction_summary()
    return RunOutput(result, run.trace)


def run_job_safe(job: Job) -> RunOutput:
    """`run_job` with an exception as a failed output: one bad run does not end a campaign."""
    try:
        return run_job(job)
    except Exception as e:  # noqa: BLE001 - any error of one run is that run's result
        return RunOutput({}, None, {"type": type(e).__name__, "message": str(e)})


EntryKey = tuple[str, Job, tuple[tuple[str, Any], ...]]


def entry_key(e: Entry) -> EntryKey:
    """What identifies an entry's line in runs.jsonl."""
    return (e.experiment, run_key(e.job), e.param)


def run_record(e: Entry, out: RunOutput) -> dict[str, Any]:
    """One runs.jsonl line: the run's JSON (or its error) with what it was part of."""
    head = {
        "experiment": e.experiment,
        "scenario_file": e.job.scenario,
        "method": e.job.method,
        "seed": e.job.seed,
        "param": dict(e.param),
        "overrides": json.loads(e.job.overrides),
        "auvs": e.job.auvs,
        "until_s": e.job.until_s,
    }
    if e.job.probe:  # only then: the lines of every other experiment stay as they were
        head["probe"] = True
    if out.error is not None:
        return {**head, "status": "failed", "error": out.error}
    res = out.result
    return {
        **head,
        "status": "ok",
        "scenario": res["scenario"],
        **{k: v for k, v in res.items() if k not in ("scenario", "method", "seed")},
    }


def record_key(rec: dict[str, Any]) -> EntryKey:
    """The entry a runs.jsonl line belongs to (inverse of `run_record`'s head)."""
    job = Job(
        rec["scenario_file"],
        rec["method"],
        int(rec["seed"]),
        canonical_overrides(rec["overrides"]),
        rec["auvs"],
        rec["until_s"],
        probe=bool(rec.get("probe", False)),
    )
    return (rec["experiment"], job, tuple(rec["param"].items()))


def is_failed(rec: dict[str, Any]) -> bool:
    return rec.get("status") == "failed"


@dataclass
class Campaign:
    """A campaign as the report reads it: every entry's runs.jsonl line and the kept traces."""

    entries: list[Entry]
    records: dict[EntryKey, dict[str, Any]]
    traces: dict[Job, Trace]
    out_dir: Path
    runs: int
    quick: bool
    grid: Grid
    workers: int
    wall_s: float
    files: list[Path] = field(default_factory=list)
    preset: str = "project"  # the scenario preset of every run but the ablation's

    def result(self, e: Entry) -> dict[str, Any]:
        return self.records[entry_key(e)]

    def failed(self, e: Entry) -> bool:
        return is_failed(self.result(e))

    def trace(self, e: Entry) -> Trace | None:
        return self.traces.get(run_key(e.job))

    @property
    def distinct_runs(self) -> int:
        return len({run_key(e.job) for e in self.entries})
