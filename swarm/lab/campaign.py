"""`swarm experiments`: the paper's comparisons as Monte-Carlo campaigns, and a few more.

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
- scale: table 1 with `proposed` and 3..12 AUVs (`swarm.lab.scaling`);
- assignment: polar-angle against optimal assignment on tables 1 and 3.
Identical jobs (the zero-loss point is the zero-latency point) run once and are
listed under each experiment that uses them.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from swarm.lab.jobs import Campaign, Job, RunOutput, plan_entries, run_job, run_key
from swarm.lab.report import write_outputs
from swarm.lab.tables import EXPERIMENTS, FULL_GRID, QUICK_GRID


class CampaignError(ValueError):
    """A campaign that cannot be run as asked (the CLI prints it as a usage error)."""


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
    grid = QUICK_GRID if quick else FULL_GRID
    entries = plan_entries(runs, scenarios, experiments, grid, until_s=until_s)
    if not entries:
        raise CampaignError("nothing to run: no experiment uses the chosen scenarios")
    workers = workers or os.cpu_count() or 1
    trace_jobs = {run_key(e.job) for e in entries if e.job.trace}
    jobs = [
        Job(k.scenario, k.method, k.seed, k.overrides, k.auvs, k.until_s, trace=k in trace_jobs)
        for k in dict.fromkeys(run_key(e.job) for e in entries)
    ]
    bar = ProgressBar(len(jobs)) if progress else None
    t0 = time.monotonic()
    done = run_jobs(jobs, workers, bar.update if bar else None)
    if bar:
        bar.close()
    outputs = {run_key(j): r for j, r in done.items()}
    camp = Campaign(
        entries, outputs, Path(out_dir), runs, quick, grid, workers, time.monotonic() - t0
    )
    write_outputs(camp)
    return camp
