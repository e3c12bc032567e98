"""`swarm kill`: SIGKILLs the AUV the registry names, and nothing that merely has its pid."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.ops import registry
from swarm.ops.errors import OpsError
from swarm.ops.kill import kill
from swarm.ops.process import start_time

NAME = "killtest"


@pytest.fixture
def entry(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict:
    run_dir = tmp_path / "run"
    run_dir.mkdir(mode=0o700)
    monkeypatch.setenv("SWARM_RUNTIME_DIR", str(run_dir))
    me = os.getpid()
    e = {"swarm": NAME, "launcher_pid": me, "launcher_start": start_time(me), "ids": [1, 2, 3]}
    e |= {"endpoints": {}, "pids": {"auv": {}}}
    return e


def sleeper(*argv: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)", *argv])


def test_kills_the_process_that_is_that_auv_of_that_swarm(entry: dict) -> None:
    auv = sleeper("--id", "3", "--swarm", NAME)
    try:
        entry["pids"]["auv"]["3"] = auv.pid
        registry.write(entry)
        assert kill(NAME, 3) == auv.pid
        assert auv.wait(timeout=10) == -9
    finally:
        auv.kill()
        auv.wait()


def test_refuses_a_pid_that_now_names_another_process(entry: dict) -> None:
    other = sleeper("--id", "2", "--swarm", NAME)  # the pid of AUV3 reused by something else
    try:
        entry["pids"]["auv"]["3"] = other.pid
        registry.write(entry)
        with pytest.raises(OpsError, match="no longer AUV3"):
            kill(NAME, 3)
        assert other.poll() is None, "a process that is not AUV3 was killed"
    finally:
        other.kill()
        other.wait()


def test_unknown_auv_dead_pid_and_unknown_swarm_are_errors(entry: dict) -> None:
    gone = sleeper()
    gone.kill()
    gone.wait()
    entry["pids"]["auv"]["1"] = gone.pid
    registry.write(entry)
    with pytest.raises(OpsError, match="has no AUV 9"):
        kill(NAME, 9)
    with pytest.raises(OpsError, match="is not running"):
        kill(NAME, 1)
    with pytest.raises(OpsError, match="no running swarm named"):
        kill("nosuch", 1)
