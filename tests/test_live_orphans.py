"""No orphaned swarms: when whoever started a launcher dies, the launcher stops its swarm.

`swarm bench live` starts a launcher (`--keep-running --duration 1000000`); killing
the bench, by SIGKILL or SIGTERM, must not leave that launcher and its six nodes
running under init. Nor may a launcher whose short-lived starter died.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from swarm.ops.parent_watch import ParentWatch, set_parent_death_signal
from tests.live_swarm import REPO, SCENARIO, swarm_pids, wait_for

pytestmark = pytest.mark.live

GONE_WITHIN_S = 3.0
UP_WITHIN_S = 60.0


def _env(runtime_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["SWARM_RUNTIME_DIR"] = str(runtime_dir)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _swarm_up(runtime_dir: Path) -> dict[str, Any] | None:
    """The registry entry of the one swarm in this runtime dir once all its nodes run."""
    for p in runtime_dir.glob("*.json"):
        with contextlib.suppress(OSError, json.JSONDecodeError):
            entry = json.loads(p.read_text())
            name = entry["swarm"]
            if len(swarm_pids(name)) == 2 + len(entry["ids"]):  # launcher, world, AUVs
                return entry
    return None


def _ps(name: str) -> str:
    """What `ps` shows of the swarm (for the failure message and the record)."""
    r = subprocess.run(["ps", "-ww", "-eo", "pid,ppid,args"], capture_output=True, text=True)
    return "\n".join(ln for ln in r.stdout.splitlines() if name in ln)


def _kill_all(name: str) -> None:
    for pid in swarm_pids(name):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def _assert_swarm_goes_when(starter: subprocess.Popen[bytes], sig: int, tmp_path: Path) -> None:
    entry = wait_for(lambda: _swarm_up(tmp_path) or starter.poll() is not None, UP_WITHIN_S)
    assert isinstance(entry, dict), "the swarm did not come up"
    name = entry["swarm"]
    try:
        starter.send_signal(sig)
        starter.wait(10)
        left = wait_for(lambda: not swarm_pids(name), GONE_WITHIN_S)
        assert left, f"still running {GONE_WITHIN_S} s after the starter died:\n{_ps(name)}"
        print(f"ps after {signal.Signals(sig).name} of the starter: {_ps(name)!r}")
        # stopped as on SIGTERM, not killed: the launcher removed its registry entry
        assert not (tmp_path / f"{name}.json").exists()
    finally:
        _kill_all(name)


def _bench(tmp_path: Path) -> subprocess.Popen[bytes]:
    argv = [sys.executable, "-m", "swarm.cli", "bench", "live", "--json", "--cpu-window", "600"]
    return subprocess.Popen(
        argv,
        env=_env(tmp_path),
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_killing_bench_live_stops_its_whole_swarm(tmp_path, sig):
    bench = _bench(tmp_path)
    try:
        _assert_swarm_goes_when(bench, sig, tmp_path)
    finally:
        if bench.poll() is None:
            bench.kill()
        bench.wait(10)


def test_a_launcher_whose_starter_died_stops_its_swarm(tmp_path):
    """A short-lived process starts `swarm launch` and is SIGKILLed: the launcher follows."""
    name = f"t{os.getpid()}-orphan"
    launch = [
        sys.executable, "-m", "swarm.cli", "launch", SCENARIO, "--rerun", "off", "--swarm", name,
        "--keep-running", "--duration", "1000000", "--quiet",
    ]  # fmt: skip
    code = f"import subprocess, time; subprocess.Popen({launch!r}); time.sleep(600)"
    starter = subprocess.Popen(
        [sys.executable, "-c", code],
        env=_env(tmp_path),
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        _assert_swarm_goes_when(starter, signal.SIGKILL, tmp_path)
    finally:
        if starter.poll() is None:
            starter.kill()
        starter.wait(10)


def test_the_poll_sees_a_parent_that_died_before_the_kernel_was_asked():
    """The race PR_SET_PDEATHSIG leaves open: a parent other than ours is taken as gone."""
    import asyncio

    fired: list[bool] = []

    async def main() -> None:
        watch = ParentWatch(lambda: fired.append(True), parent=os.getppid() + 1_000_000)
        watch.start(asyncio.get_running_loop())
        watch.close()

    asyncio.run(main())
    assert fired == [True]
    if sys.platform.startswith("linux"):
        assert set_parent_death_signal(0)  # the prctl call itself works here
