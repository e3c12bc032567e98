"""The `swarm` command: one module per command, and `swarm bench prediction`."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib
import json
import pkgutil

import pytest

import swarm.cli
import swarm.lab.prediction
from agents.hunting.prediction_eval import PATH_KINDS, PREDICTORS, PredictionEvalConfig
from swarm.cli import main
from swarm.cli.main import build_parser

NOT_COMMANDS = {"main", "common", "__main__"}
SMALL = dataclasses.replace(PredictionEvalConfig(), n_trials=1, n_origins=1)


def _command_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(swarm.cli.__path__))


def _runners(parser: argparse.ArgumentParser) -> set[str]:
    """The modules of the `func` defaults of every subcommand under `parser`, nested ones too."""
    found = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for p in action.choices.values():
                func = p.get_default("func")
                if func is not None:
                    found.add(func.__module__)
                found |= _runners(p)
    return found


@pytest.fixture
def small_prediction_eval(monkeypatch: pytest.MonkeyPatch) -> None:
    """`swarm bench prediction` on one path and one instant per kind, so it takes milliseconds."""
    table = functools.partial(swarm.lab.prediction.prediction_rmse_table, config=SMALL)
    monkeypatch.setattr(swarm.lab.prediction, "prediction_rmse_table", table)


def test_every_command_module_has_add_parser_and_run() -> None:
    names = [n for n in _command_modules() if n not in NOT_COMMANDS]
    assert names, "no command modules found under swarm/cli/"
    for name in names:
        mod = importlib.import_module(f"swarm.cli.{name}")
        assert callable(getattr(mod, "add_parser", None)), f"swarm.cli.{name} has no add_parser"
        assert callable(getattr(mod, "run", None)), f"swarm.cli.{name} has no run"
    # And build_parser registers each of them: some (sub)subcommand runs each module's `run`.
    assert _runners(build_parser()) == {f"swarm.cli.{n}" for n in names}


def test_bench_prediction_json_is_the_rmse_table(
    capsys: pytest.CaptureFixture[str], small_prediction_eval: None
) -> None:
    assert main(["bench", "prediction", "--json", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    got = json.loads(out)
    want = swarm.lab.prediction.prediction_rmse_table(seed=1)
    assert got["seed"] == 1 and got["horizons_s"] == want["horizons_s"] == [10.0, 30.0, 60.0]
    assert set(got["rmse"]) == set(PATH_KINDS)
    for kind in PATH_KINDS:
        assert set(got["rmse"][kind]) == set(PREDICTORS)
        for name in PREDICTORS:
            row = got["rmse"][kind][name]
            assert row == {str(h): want["rmse"][kind][name][h] for h in want["horizons_s"]}
            assert all(v >= 0.0 for v in row.values())
    assert got["config"]["trials_per_path"] == 1 and got["config"]["instants_per_trial"] == 1


def test_bench_prediction_prints_the_markdown_table(
    capsys: pytest.CaptureFixture[str], small_prediction_eval: None
) -> None:
    assert main(["bench", "prediction", "--seed", "1"]) == 0
    table = swarm.lab.prediction.prediction_rmse_table(seed=1)
    assert capsys.readouterr().out == swarm.lab.prediction.format_prediction_table(table) + "\n"
