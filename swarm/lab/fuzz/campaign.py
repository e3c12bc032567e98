"""`swarm fuzz`: draw N scenarios, run each once, and keep every finished run.

The directory it writes:
- `fuzz.json`: what was asked (seed, scenarios, channels, cut-off), written first;
- `scenarios/NAME.toml` and `NAME.map.txt`: each scenario, replayable alone;
- `runs.jsonl`: one line per finished run, appended and fsynced as it finishes
  (swarm.lab.run_log), so Ctrl-C, SIGTERM or a dead worker loses nothing finished;
- `report.md`, `summary.json` and `min_distances.png` (swarm.lab.fuzz.report).

The runs go through the campaigns' job pool (swarm.lab.pool), or a Dask cluster
with `scheduler`; `resume` runs only what has no ok line yet. A run's record is
its `swarm sim --json` object with the scenario's draw beside it.
"""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from swarm.lab.atomic import atomic_write
from swarm.lab.campaign import CampaignStopped
from swarm.lab.fuzz.files import scenario_path, write_drawn
from swarm.lab.fuzz.generate import CHANNELS, draw
from swarm.lab.jobs import Job, RunOutput
from swarm.lab.pool import Stopped, run_jobs, stop_on_signals
from swarm.lab.progress import ProgressBar
from swarm.lab.run_log import RunLog, read_runs, rewrite_runs

SPEC_FILE = "fuzz.json"
RUNS_FILE = "runs.jsonl"
SPEC_VERSION = 1


class FuzzError(ValueError):
    """A fuzz directory or request that cannot be run; the message says why."""


@dataclass(frozen=True)
class FuzzSpec:
    """What a fuzz campaign is: the same spec always draws and runs the same scenarios."""

    seed: int
    scenarios: int
    channels: tuple[str, ...] = CHANNELS
    method: str = "proposed"
    until_s: float | None = None
    version: int = SPEC_VERSION

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> FuzzSpec:
        if d.get("version") != SPEC_VERSION:
            raise FuzzError(f"{SPEC_FILE} is version {d.get('version')!r}, not {SPEC_VERSION}")
        return cls(
            int(d["seed"]),
            int(d["scenarios"]),
            tuple(d["channels"]),
            str(d["method"]),
            d["until_s"],
        )


def read_spec(out: Path) -> FuzzSpec:
    try:
        return FuzzSpec.from_json(json.loads((out / SPEC_FILE).read_text()))
    except FileNotFoundError:
        raise FuzzError(f"{out} holds no fuzz campaign ({SPEC_FILE} is missing)") from None
    except (ValueError, KeyError, TypeError) as e:
        raise FuzzError(f"{out / SPEC_FILE} is not a fuzz campaign's spec: {e}") from None


def write_scenarios(out: Path, spec: FuzzSpec) -> list[tuple[dict[str, Any], Job]]:
    """Draw and write every scenario; (its record's head, its job) in index order."""
    planned = []
    for i in range(spec.scenarios):
        d = draw(spec.seed, i, spec.channels)
        path = write_drawn(out, d, spec.seed)
        head = {
            "index": i,
            "name": d.name,
            "file": str(path.relative_to(out)),
            **d.summary,
        }
        job = Job(str(path.resolve()), spec.method, int(d.keys["seed"]), until_s=spec.until_s)
        planned.append((head, job))
    return planned


def fuzz_record(head: dict[str, Any], out: RunOutput) -> dict[str, Any]:
    """One runs.jsonl line: the draw, then the run's JSON or its error."""
    if out.error is not None:
        return {**head, "status": "failed", "error": out.error}
    res = {k: v for k, v in out.result.items() if k not in ("scenario", "seed")}
    return {**head, "status": "ok", "seed": out.result["seed"], **res}


def run_fuzz(
    out_dir: str | Path,
    spec: FuzzSpec,
    workers: int | None = None,
    progress: bool = True,
    resume: bool = False,
    scheduler: str | None = None,
) -> list[dict[str, Any]]:
    """Draw, run (or finish, with `resume`) and report a fuzz campaign; its records.

    Raises CampaignStopped after SIGINT or SIGTERM, with every finished run kept.
    """
    out = Path(out_dir)
    if resume:
        stored = read_spec(out)
        if stored != spec:
            raise FuzzError(f"--resume {out}: asked for {spec}, the directory holds {stored}")
    else:
        out.mkdir(parents=True, exist_ok=True)
        for old in ("report.md", "summary.json", "min_distances.png"):
            (out / old).unlink(missing_ok=True)
        atomic_write(out / SPEC_FILE, json.dumps(spec.to_json(), indent=2) + "\n")
    planned = write_scenarios(out, spec)
    heads = {job: head for head, job in planned}
    kept = _kept(read_runs(out / RUNS_FILE), planned) if resume else []
    rewrite_runs(out / RUNS_FILE, kept)
    done_names = {r["name"] for r in kept}
    todo = [job for head, job in planned if head["name"] not in done_names]
    done, not_encircled, failed = len(kept), sum(not r["success"] for r in kept), 0
    bar = ProgressBar(len(planned), done) if progress else None

    def note(job: Job, res: RunOutput) -> None:
        nonlocal done, not_encircled, failed
        log.append([fuzz_record(heads[job], res)])
        done += 1
        failed += res.error is not None
        not_encircled += res.error is None and not res.result["success"]
        if bar:
            bar.update(done, not_encircled, failed)

    try:
        with RunLog(out / RUNS_FILE) as log, stop_on_signals():
            if scheduler is None:
                run_jobs(todo, workers or os.cpu_count() or 1, note)
            else:
                from swarm.lab.dask_pool import run_jobs_dask

                run_jobs_dask(todo, scheduler, workers or os.cpu_count() or 1, note)
    except Stopped as e:
        raise CampaignStopped(
            f"stopped by {signal.Signals(e.signum).name}: {done} of {len(planned)} runs are in "
            f"{out / RUNS_FILE}; `swarm fuzz --resume {out}` runs the rest",
            128 + e.signum,
        ) from None
    finally:
        if bar:
            bar.close()
    records = _kept(read_runs(out / RUNS_FILE), planned, keep_failed=True)
    from swarm.lab.fuzz.report import write_report

    write_report(out, spec, records)
    return records


def report_only(out: Path) -> dict[str, Any]:
    """Write the report of the runs `out` holds now (a stopped or running campaign)."""
    from swarm.lab.fuzz.report import write_report

    spec = read_spec(out)
    latest = {r.get("name"): r for r in read_runs(out / RUNS_FILE)}
    records = sorted(latest.values(), key=lambda r: r.get("index", 0))
    return write_report(out, spec, records)


def _kept(
    records: Sequence[dict[str, Any]],
    planned: Sequence[tuple[dict[str, Any], Job]],
    keep_failed: bool = False,
) -> list[dict[str, Any]]:
    """The latest line of each planned scenario (ok ones only unless `keep_failed`)."""
    latest = {r.get("name"): r for r in records}
    out = []
    for head, _ in planned:
        r = latest.get(head["name"])
        if r is not None and (keep_failed or r.get("status") == "ok"):
            out.append(r)
    return out


def replay_command(out: Path, record: dict[str, Any]) -> str:
    """The command that runs one scenario of the campaign again, alone."""
    return f"swarm sim {scenario_path(out, record['name'])} --json"
