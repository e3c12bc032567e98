"""`swarm experiments` keeps what it finished: a stopped campaign resumes to the same report.

One tiny campaign (table 1: the paper's three methods and the quick loss sweep,
2 seeds, 30 s of simulated time; 8 distinct runs, 10 lines) is run once
uninterrupted in this process as the reference. Then: the same campaign in a
subprocess on 2 workers, stopped by SIGINT once some of its runs are in
runs.jsonl, leaves no worker behind and only whole lines, and `--resume`
finishes it to the reference's runs and report; a hard kill's torn last line
is dropped with a warning; a run that raises is a failed line and the others
complete; a resume with other arguments, or of a directory without a
campaign, is refused.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.lab import jobs as jobs_module
from swarm.lab.campaign import run_campaign
from swarm.lab.campaign_file import CampaignSpec
from swarm.lab.jobs import Job, RunOutput
from swarm.lab.pool import run_jobs
from tests.processes import alive, children

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["--runs", "2", "--scenarios", "table1", "--experiments", "paper", "loss", "--quick"]
ARGS += ["--until", "30", "--no-progress"]
LINES = 10  # 3 methods (Table 2) x 2 seeds + 2 loss points x 2 seeds


def runs_set(out: Path) -> set[str]:
    """runs.jsonl's lines as a set, without the one field that is not a function of the job."""
    lines = (out / "runs.jsonl").read_text().splitlines()
    recs = [json.loads(x) for x in lines]
    for r in recs:
        r.pop("wall_time_s", None)
    return {json.dumps(r, sort_keys=True) for r in recs}


def report_text(out: Path) -> str:
    """report.md without this invocation's worker count and wall time."""
    text = (out / "report.md").read_text()
    return re.sub(r"runs on \d+ worker processes in \d+ s", "runs on W workers in T s", text)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reference")
    assert main(["experiments", *ARGS, "--jobs", "1", "--out", str(out)]) == 0
    assert len((out / "runs.jsonl").read_text().splitlines()) == LINES
    return out


def swarm_cmd(*argv: str) -> list[str]:
    return [sys.executable, "-m", "swarm.cli", "experiments", *argv]


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def whole_lines(path: Path) -> int:
    data = path.read_bytes()
    assert not data or data.endswith(b"\n"), "a torn line after a graceful stop"
    for line in data.splitlines():
        json.loads(line)
    return len(data.splitlines())


def test_sigint_stops_the_workers_and_resume_gives_the_same_report(
    reference: Path, tmp_path: Path
) -> None:
    out = tmp_path / "camp"
    proc = subprocess.Popen(
        swarm_cmd(*ARGS, "--jobs", "2", "--out", str(out)),
        env=env(),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 60
        runs = out / "runs.jsonl"
        while time.monotonic() < deadline and proc.poll() is None:
            workers |= children(proc.pid)
            if runs.exists() and runs.read_bytes().count(b"\n") >= 1:
                break
            time.sleep(0.02)
        workers |= children(proc.pid)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signal.SIGINT, err
    assert "--resume" in err
    n = whole_lines(out / "runs.jsonl")
    assert 0 < n < LINES, "the campaign was not stopped halfway"
    assert workers, "no worker process was seen"
    assert not [p for p in workers if alive(p)], "a worker outlived the campaign"
    assert not (out / "report.md").exists()

    done = subprocess.run(
        swarm_cmd("--resume", str(out), "--jobs", "2", "--no-progress"),
        env=env(),
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert runs_set(out) == runs_set(reference)
    assert report_text(out) == report_text(reference)
    for png in ("traj_table1_proposed.png", "traj_table1_tracking.png", "network.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_torn_last_line_is_ignored_on_resume(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # What a SIGKILL in the middle of a write leaves: whole lines, then part of one.
    out = tmp_path / "camp"
    out.mkdir()
    (out / "campaign.json").write_bytes((reference / "campaign.json").read_bytes())
    for f in (reference / "traces").glob("*.npz"):
        (out / "traces").mkdir(exist_ok=True)
        (out / "traces" / f.name).write_bytes(f.read_bytes())
    lines = (reference / "runs.jsonl").read_bytes().splitlines(keepends=True)
    (out / "runs.jsonl").write_bytes(b"".join(lines[:3]) + lines[3][: len(lines[3]) // 2])
    assert main(["experiments", "--resume", str(out), "--jobs", "1", "--no-progress"]) == 0
    assert "torn last line" in capsys.readouterr().err
    assert runs_set(out) == runs_set(reference)
    assert report_text(out) == report_text(reference)


def test_a_raising_run_is_a_failed_line_and_the_rest_complete(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = jobs_module.run_job

    def flaky(job: Job) -> RunOutput:
        if job.method == "tracking" and job.seed == 2:
            raise RuntimeError("planner blew up")
        return real(job)

    monkeypatch.setattr(jobs_module, "run_job", flaky)
    spec = CampaignSpec.of(2, ["table1"], ["paper"], True, 5.0)
    camp = run_campaign(tmp_path, spec, workers=1, progress=False)
    recs = [json.loads(x) for x in (tmp_path / "runs.jsonl").read_text().splitlines()]
    failed = [r for r in recs if r["status"] == "failed"]
    assert len(recs) == 6 and len(failed) == 1  # Table 2: 3 methods x 2 seeds
    assert failed[0]["error"] == {"type": "RuntimeError", "message": "planner blew up"}
    assert (failed[0]["method"], failed[0]["seed"]) == ("tracking", 2)
    assert all("success" in r for r in recs if r["status"] == "ok")
    report = (tmp_path / "report.md").read_text()
    assert "1 of the 6 runs failed with an error" in report
    assert "## Failed runs (1)" in report and "RuntimeError: planner blew up" in report
    assert "| tracking | 1/1 " in report or "| tracking | 0/1 " in report
    assert camp.failed(
        next(e for e in camp.entries if e.job.seed == 2 and e.job.method == "tracking")
    )

    monkeypatch.setattr(jobs_module, "run_job", real)  # the resume reruns the failed run only
    assert main(["experiments", "--resume", str(tmp_path), "--no-progress", "--jobs", "1"]) == 0
    recs = [json.loads(x) for x in (tmp_path / "runs.jsonl").read_text().splitlines()]
    assert len(recs) == 6 and all(r["status"] == "ok" for r in recs)
    assert "Failed runs" not in (tmp_path / "report.md").read_text()


def test_a_raising_job_in_a_worker_is_a_failed_output() -> None:
    got: dict[Job, RunOutput] = {}
    bad = Job("no_such_scenario", "proposed", 1, until_s=2.0)
    good = Job("table1", "proposed", 1, until_s=2.0)
    run_jobs([bad, good], 2, lambda j, r: got.__setitem__(j, r))
    assert got[bad].error is not None and "no_such_scenario" in got[bad].error["message"]
    assert got[good].error is None and got[good].result["sim_time_s"] == pytest.approx(2.0)


def test_resume_refuses_other_arguments_or_no_campaign(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = (reference / "runs.jsonl").read_bytes()
    assert main(["experiments", "--resume", str(reference), "--runs", "3"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--runs 2, not 3" in err
    assert main(["experiments", "--resume", str(reference), "--until", "31"]) == 2
    assert "--until" in capsys.readouterr().err
    assert (reference / "runs.jsonl").read_bytes() == before
    assert main(["experiments", "--resume", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "has no campaign" in err
