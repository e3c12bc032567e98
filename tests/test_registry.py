"""The run directory and the registry trust nothing they did not make.

Each test points XDG_RUNTIME_DIR (and unsets SWARM_RUNTIME_DIR) at its own
temporary directory, so no test sees a real run's registry.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.mission import rundir
from swarm.mission.paths import REPO_ROOT, child_env, runtime_dir
from swarm.mission.rundir import RunDirError
from swarm.ops import registry, reservation
from swarm.ops.process import start_time


def test_missing_run_dir_is_created_private(xdg):
    d = runtime_dir()
    assert d == xdg / "auv-swarm"
    assert d.is_dir() and (d.stat().st_mode & 0o777) == 0o700


def test_symlinked_run_dir_is_refused(xdg):
    open_dir = xdg / "open"
    open_dir.mkdir()
    open_dir.chmod(0o777)
    (xdg / "auv-swarm").symlink_to(open_dir)
    with pytest.raises(RunDirError, match=r"auv-swarm is a symlink"):
        runtime_dir()
    with pytest.raises(RunDirError):
        registry.write({"swarm": "s", **registry.launcher_identity(os.getpid())})
    assert list(open_dir.iterdir()) == []


def test_world_writable_run_dir_is_refused(xdg):
    d = xdg / "auv-swarm"
    d.mkdir()
    d.chmod(0o777)
    with pytest.raises(RunDirError, match=r"mode 0777, open to group or others"):
        runtime_dir()


def test_foreign_owned_run_dir_is_refused(xdg, monkeypatch):
    d = xdg / "auv-swarm"
    d.mkdir(mode=0o700)
    if os.geteuid() == 0:
        os.chown(d, 54321, -1)  # as root: a real foreign owner
    else:  # otherwise: pretend to be someone else
        me = os.geteuid()
        monkeypatch.setattr(rundir.os, "geteuid", lambda: me + 1)
    with pytest.raises(RunDirError, match=r"owned by uid \d+, not by you"):
        runtime_dir()


def test_run_dir_error_is_one_line_and_exit_2(xdg):
    (xdg / "auv-swarm").symlink_to("/tmp")
    out = subprocess.run(
        [sys.executable, "-m", "swarm.cli", "status"],
        capture_output=True,
        text=True,
        env={**child_env(), "XDG_RUNTIME_DIR": str(xdg)},
        cwd=REPO_ROOT,
        timeout=60,
    )
    assert out.returncode == 2
    assert out.stderr.startswith("swarm: error: run directory ") and out.stderr.count("\n") == 1


def test_planted_tmp_symlink_is_not_written_through(xdg):
    d = runtime_dir()
    victim = xdg / "victim"
    victim.write_text("precious")
    (d / "s.json.tmp").symlink_to(victim)
    (d / ".s.json.tmp").symlink_to(victim)
    registry.write({"swarm": "s", **registry.launcher_identity(os.getpid())})
    assert victim.read_text() == "precious"
    assert registry.read("s")["swarm"] == "s"
    # A planted entry symlink is replaced, not followed.
    (d / "t.json").symlink_to(victim)
    registry.write({"swarm": "t", **registry.launcher_identity(os.getpid())})
    assert victim.read_text() == "precious" and not (d / "t.json").is_symlink()
    assert (d / "t.json").stat().st_mode & 0o777 == 0o600


HOLDER = """
import sys
from swarm.ops import reservation
held = reservation.try_reserve(sys.argv[1])
print("won" if held else "lost", flush=True)
sys.stdin.read()
"""


def _holders(xdg: Path, name: str, n: int) -> list[subprocess.Popen[str]]:
    env = {**child_env(), "XDG_RUNTIME_DIR": str(xdg)}
    env.pop("SWARM_RUNTIME_DIR", None)
    return [
        subprocess.Popen(
            [sys.executable, "-c", HOLDER, name],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        for _ in range(n)
    ]


def test_concurrent_reservations_of_one_name_exactly_one_wins(xdg):
    runtime_dir()
    procs = _holders(xdg, "race", 4)
    try:
        said = [p.stdout.readline().strip() for p in procs]
        assert sorted(said) == ["lost", "lost", "lost", "won"]
        assert reservation.try_reserve("race") is None  # the winner still holds it
        with pytest.raises(reservation.NameInUse, match=r"'race' is already running \(launcher"):
            reservation.reserve("race")
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_dead_owners_reservation_is_reclaimed(xdg):
    runtime_dir()
    (proc,) = _holders(xdg, "gone", 1)
    assert proc.stdout.readline().strip() == "won"
    os.kill(proc.pid, signal.SIGKILL)  # no chance to clean up
    proc.wait()
    held = reservation.reserve("gone")
    try:
        assert json.loads(held.path.read_text())["pid"] == os.getpid()
    finally:
        held.release()
    assert not held.path.exists()


def test_malformed_entries_are_skipped_with_one_warning_each(xdg, capsys):
    d = runtime_dir()
    me = registry.launcher_identity(os.getpid())
    registry.write({"swarm": "good", **me})
    bad = {
        "nojson": b"{not json",
        "list": b"[1, 2]",
        "nopid": {"swarm": "nopid", "launcher_start": 1},
        "strpid": {"swarm": "strpid", "launcher_pid": "12", "launcher_start": 1},
        "hugepid": {"swarm": "hugepid", "launcher_pid": 2**70, "launcher_start": 1},
        "nostart": {"swarm": "nostart", "launcher_pid": os.getpid()},
        "other": {"swarm": "elsewhere", **me},
    }
    for name, raw in bad.items():
        text = raw if isinstance(raw, bytes) else json.dumps(raw).encode()
        (d / f"{name}.json").write_bytes(text)
    assert [e["swarm"] for e in registry.live_swarms()] == ["good"]
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == len(bad)
    assert all(ln.startswith("swarm: warning: skipping malformed registry entry") for ln in lines)
    assert registry.find(None)["swarm"] == "good"


def test_pid_reuse_makes_an_entry_stale(xdg):
    me = os.getpid()
    registry.write({"swarm": "reused", "launcher_pid": me, "launcher_start": start_time(me) + 1})
    assert registry.read("reused") is None  # a live pid, but not the process that wrote it
    assert not registry.path_of("reused").exists()
    registry.write({"swarm": "same", **registry.launcher_identity(me)})
    assert registry.read("same") is not None


def test_stale_entry_is_kept_while_a_launcher_holds_its_name(xdg):
    held = reservation.reserve("relaunch")
    try:
        registry.write({"swarm": "relaunch", "launcher_pid": 2**22, "launcher_start": None})
        assert registry.read("relaunch") is None
        assert registry.path_of("relaunch").exists()  # its new launcher may be writing it
    finally:
        held.release()
    assert registry.read("relaunch") is None and not registry.path_of("relaunch").exists()
