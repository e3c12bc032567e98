"""A worker that dies (OOM killer, kill -9) costs the campaign only the job that killed it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from swarm.lab import pool
from swarm.lab.jobs import Job, RunOutput

MARKS: Path | None = None  # set by the fixture; inherited by the forked workers


def _fake_run(job: Job) -> RunOutput:
    """Seed 3 always kills its worker; seed 5 kills it the first time only."""
    assert MARKS is not None
    if job.seed == 3:
        os._exit(9)
    if job.seed == 5:
        mark = MARKS / "seed5"
        if not mark.exists():
            mark.write_text("died once")
            os._exit(9)
    return RunOutput({"seed": job.seed, "pid": os.getpid()})


@pytest.fixture
def fake_runs(tmp_path, monkeypatch):
    global MARKS
    MARKS = tmp_path
    monkeypatch.setattr(pool, "run_job_safe", _fake_run)
    yield
    MARKS = None


def test_a_dying_worker_fails_only_its_own_job(fake_runs) -> None:
    jobs = [Job("table1", "proposed", seed) for seed in range(1, 9)]
    got: dict[int, RunOutput] = {}

    def on_done(job: Job, out: RunOutput) -> None:
        assert job.seed not in got, f"seed {job.seed} reported twice"
        got[job.seed] = out

    pool.run_jobs(jobs, 2, on_done)
    assert sorted(got) == list(range(1, 9))
    assert got[3].error is not None and got[3].error["type"] == "WorkerDied"
    assert "seed=3" in got[3].error["message"]
    for seed in (1, 2, 4, 5, 6, 7, 8):  # seed 5 died once and was run again
        assert got[seed].error is None and got[seed].result["seed"] == seed
