"""`swarm launch` and `swarm node` refuse bad input before anything starts.

Each bad option or scenario is one line on stderr and exit status 2, with no
child process started and nothing left in the run directory (XDG_RUNTIME_DIR is
a temporary directory here, so a real run's registry is never touched).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.cli.main import main
from swarm.lab.scaling import scaled_overrides
from swarm.mission.paths import CONFIGS, REPO_ROOT, child_env
from swarm.ops import reservation, supervisor
from swarm.ops.limits import MAX_LIVE_AUVS

TABLE1 = str(CONFIGS / "table1.toml")


@pytest.fixture
def no_spawn(xdg: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """As `xdg`, and any attempt of the launcher's supervisor to start a child fails the test."""

    def refuse(*a: object, **k: object) -> None:
        raise AssertionError(f"a child was spawned: {a}")

    monkeypatch.setattr(supervisor.subprocess, "Popen", refuse)
    return xdg


def _refused(run_parent: Path, capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """Run `swarm launch ...` in-process; assert exit 2, one line, nothing left behind."""
    code = main(["launch", *argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("swarm: error: ") and err.count("\n") == 1, err
    run = run_parent / "auv-swarm"
    left = sorted(p.name for p in run.iterdir()) if run.exists() else []
    assert left == [], left
    return err


def _ids(v: object) -> str | None:
    return " ".join(v) if isinstance(v, list) else None


BAD_OPTIONS = [
    (["--speed", "nan"], "--speed: expected a finite number > 0, got nan"),
    (["--speed", "inf"], "--speed: expected a finite number > 0, got inf"),
    (["--speed", "0"], "--speed"),
    (["--latency", "nan"], "--latency: expected a finite number >= 0"),
    (["--latency", "-1"], "--latency"),
    (["--jitter", "inf"], "--jitter"),
    (["--loss", "7"], "--loss: expected a probability in [0, 1], got 7.0"),
    (["--loss", "nan"], "--loss"),
    (["--duration", "nan"], "--duration: expected a finite number > 0"),
    (["--duration", "-5"], "--duration"),
    (["--duration", "inf"], "--duration"),
    (["--seed", str(2**70)], "--seed: expected an integer in 0..2**53"),
    (["--seed", "-1"], "--seed"),
    (["--rerun", "bogus"], "--rerun: expected spawn | web | save:PATH | off"),
    (["--set", "seed=18446744073709551616"], "key 'seed'"),
    (["--set", "world.map=/dev/zero"], "bad map: /dev/zero is not a regular file"),
    (["--set", "world.map=/tmp"], "is not a regular file"),
    (["--partition", "1,2|x"], "partition"),
]


@pytest.mark.parametrize(("argv", "says"), BAD_OPTIONS, ids=_ids)
def test_bad_launch_option_is_one_line_exit_2_and_nothing_spawned(no_spawn, capsys, argv, says):
    assert says in _refused(no_spawn, capsys, TABLE1, "--rerun", "off", *argv)


def _scenario_with_map(tmp: Path, map_text: str) -> str:
    (tmp / "m.txt").write_text(map_text)
    toml = (CONFIGS / "table1.toml").read_text()
    lines = [f'map = "{tmp / "m.txt"}"' if ln.startswith("map") else ln for ln in toml.splitlines()]
    (tmp / "s.toml").write_text("\n".join(lines) + "\n")
    return str(tmp / "s.toml")


def test_map_over_the_cell_limit_is_refused(no_spawn, capsys):
    scen = _scenario_with_map(no_spawn, "resolution_m = 1\n" + ("." * 2001 + "\n") * 2000)
    assert "more than 4,000,000 cells" in _refused(no_spawn, capsys, scen, "--rerun", "off")


def test_map_over_the_byte_limit_is_refused(no_spawn, capsys):
    scen = _scenario_with_map(no_spawn, "# " + "x" * (16 << 20) + "\nresolution_m = 1\n....\n")
    assert "over the limit of 16777216" in _refused(no_spawn, capsys, scen, "--rerun", "off")


def test_map_resolution_must_be_finite(no_spawn, capsys):
    scen = _scenario_with_map(no_spawn, "resolution_m = nan\n....\n")
    err = _refused(no_spawn, capsys, scen, "--rerun", "off")
    assert "resolution_m must be a number > 0" in err


def _toml(v: object) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v)


def test_more_auvs_than_a_live_launch_runs_is_refused(no_spawn, capsys):
    over = scaled_overrides(TABLE1, MAX_LIVE_AUVS + 1)
    sets = [f"auvs={_toml(over['auvs'])}"]
    sets += [f"{sec}.{k}={v!r}" for sec in ("hunting", "success") for k, v in over[sec].items()]
    argv = [x for s in sets for x in ("--set", s)]
    err = _refused(no_spawn, capsys, TABLE1, "--rerun", "off", *argv)
    assert f"{MAX_LIVE_AUVS + 1} AUVs: a live launch runs at most {MAX_LIVE_AUVS}" in err


def test_a_live_name_is_refused_and_nothing_spawned(no_spawn, capsys):
    held = reservation.reserve("taken")
    try:
        code = main(["launch", TABLE1, "--rerun", "off", "--swarm", "taken"])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1
        assert f"'taken' is already running (launcher pid {os.getpid()})" in err
        assert sorted(p.name for p in (no_spawn / "auv-swarm").iterdir()) == ["taken.lock"]
    finally:
        held.release()


NODE_BAD = [
    (["world", "--speed", "nan"], "--speed"),
    (["world", "--duration", "nan"], "--duration"),
    (["world", "--join-timeout", "inf"], "--join-timeout"),
    (["world", "--rerun", "x"], "--rerun"),
    (["auv", "--id", "1", "--loss", "7"], "--loss"),
    (["auv", "--id", "1", "--latency", "nan"], "--latency"),
    (["auv", "--id", "1", "--seed", str(2**70)], "--seed"),
]


@pytest.mark.parametrize(("argv", "says"), NODE_BAD, ids=_ids)
def test_bad_node_option_is_one_line_exit_2(no_spawn, capsys, argv, says):
    code = main(["node", argv[0], TABLE1, "--swarm", "n", *argv[1:]])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"swarm: error: {says}") and err.count("\n") == 1, err


def test_command_line_error_is_one_line_exit_2(xdg):
    env = {**child_env(), "XDG_RUNTIME_DIR": str(xdg)}
    env.pop("SWARM_RUNTIME_DIR", None)
    out = subprocess.run(
        [sys.executable, "-m", "swarm.cli", "launch", "--rerun", "off", "--loss", "7"],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO_ROOT,
        timeout=60,
    )
    assert out.returncode == 2
    assert out.stderr == "swarm: error: --loss: expected a probability in [0, 1], got 7.0\n"
    assert not (xdg / "auv-swarm").exists()
