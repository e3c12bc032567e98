"""A campaign on a Dask LocalCluster gives exactly the process pool's runs.jsonl."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip(
    "dask.distributed", reason="Dask is optional: pip install -e '.[cluster]' (CI installs it)"
)

from swarm.lab.campaign import run_campaign  # noqa: E402
from swarm.lab.campaign_file import CampaignSpec  # noqa: E402

SPEC = CampaignSpec.of(2, ["table1"], ["paper"], True, 20.0)


def lines(out: Path) -> list[dict]:
    """runs.jsonl's lines in a fixed order, without the one field that is a timing."""
    got = []
    for text in (out / "runs.jsonl").read_text().splitlines():
        rec = json.loads(text)
        rec.pop("wall_time_s", None)
        got.append(rec)
    return sorted(got, key=lambda r: json.dumps(r, sort_keys=True))


@pytest.mark.slow  # starts a LocalCluster of two worker processes
def test_local_cluster_gives_the_process_pools_runs(tmp_path: Path) -> None:
    pool = run_campaign(tmp_path / "pool", SPEC, workers=2, progress=False)
    dask = run_campaign(tmp_path / "dask", SPEC, workers=2, progress=False, scheduler="local")
    assert len(lines(tmp_path / "pool")) == len(pool.entries) == len(dask.entries) > 0
    assert lines(tmp_path / "dask") == lines(tmp_path / "pool")
    assert (tmp_path / "dask" / "report.md").is_file()


def _kill_worker_on_seed_3(job):
    """A job that kills whichever worker runs it (as the OOM killer would); others pass."""
    import os

    from swarm.lab.jobs import RunOutput

    if job.seed == 3:
        os._exit(9)
    return RunOutput({"seed": job.seed})


@pytest.mark.slow  # starts a LocalCluster and lets Dask retire a task that kills its workers
def test_a_task_that_kills_its_workers_fails_alone(monkeypatch) -> None:
    from swarm.lab import dask_pool
    from swarm.lab.jobs import Job

    monkeypatch.setattr(dask_pool, "run_job_safe", _kill_worker_on_seed_3)
    got = {}
    jobs = [Job("table1", "proposed", seed) for seed in (1, 2, 3, 4)]
    dask_pool.run_jobs_dask(jobs, "local", 2, lambda job, out: got.setdefault(job.seed, out))
    assert sorted(got) == [1, 2, 3, 4]  # the campaign goes on: every job has its line
    assert got[3].error is not None and got[3].error["type"] == "KilledWorker"
    # Dask counts every task assigned to a worker that dies, so a job queued behind the
    # killer may be failed too (--resume retries it); none is lost or wrong.
    for s in (1, 2, 4):
        assert got[s].result == {"seed": s} or got[s].error["type"] == "KilledWorker"
