"""The table6-goal experiment: its key moves the target's goal, its plan, a tiny campaign."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.lab import goal_study
from swarm.lab.jobs import plan_entries
from swarm.lab.tables import Grid
from swarm.mission.config import ConfigError
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario

TABLE5 = CONFIGS / "table5.toml"


def test_goal_distance_puts_the_goal_on_the_initial_bow() -> None:
    t = load_scenario(TABLE5).config.target
    assert t.goal == (272.0, 40.0) and t.goal_distance_m == 0.0  # default: the file's goal
    moved = load_scenario(TABLE5, goal_study.overrides(250.0)).config.target
    assert moved.goal == pytest.approx(
        (t.x + 250.0 * math.cos(t.heading), t.y + 250.0 * math.sin(t.heading))
    )
    assert math.hypot(moved.goal[0] - t.x, moved.goal[1] - t.y) == pytest.approx(250.0)


def test_a_goal_distance_past_the_map_edge_is_refused() -> None:
    with pytest.raises(ConfigError, match="target.goal"):
        load_scenario(TABLE5, goal_study.overrides(300.0))


def test_plan_is_distances_times_methods_times_seeds() -> None:
    grid = Grid(goal_distances_m=(200.0, 250.0, 280.0))
    entries = plan_entries(4, experiments=["table6-goal"], grid=grid, seed0=1)
    got = {
        (
            e.job.method,
            e.job.seed,
            dict(e.param)["goal_distance_m"],
            json.loads(e.job.overrides)["target"]["goal_distance_m"],
        )
        for e in entries
    }
    want = {
        (m, s, d, d)
        for m in ("no-consensus", "proposed")
        for s in (1, 2, 3, 4)
        for d in (200.0, 250.0, 280.0)
    }
    assert len(entries) == len(want) and got == want
    assert {e.job.scenario for e in entries} == {"table5"}
    assert {e.experiment for e in entries} == {"table6-goal"}
    assert plan_entries(4, scenarios=["table1"], experiments=["table6-goal"], grid=grid) == []


def test_a_tiny_campaign_reports_each_distance_and_method(tmp_path: Path) -> None:
    out = tmp_path / "goal"
    argv = ["experiments", "--experiments", "table6-goal", "--runs", "1", "--quick"]
    argv += ["--until", "5", "--jobs", "1", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    lines = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    assert sorted((r["param"]["goal_distance_m"], r["method"]) for r in lines) == [
        (200.0, "no-consensus"),
        (200.0, "proposed"),
        (280.0, "no-consensus"),
        (280.0, "proposed"),
    ]
    report = (out / "report.md").read_text()
    assert "## Table 6 over the target's goal" in report
    rows = [x for x in report.splitlines() if x.startswith("| 200 m") or x.startswith("| 280 m")]
    assert len(rows) == 4 and all("0/1 (" in r for r in rows)
    assert (out / "table6_goal.png").stat().st_size > 0
    # Resuming a finished campaign runs nothing and writes the same table.
    assert main(["experiments", "--resume", str(out), "--jobs", "1", "--no-progress"]) == 0
    again = (out / "report.md").read_text()
    assert [x for x in again.splitlines() if x.startswith("| 2")] == rows


def test_the_paper_distance_is_placed_between_the_goals_that_bracket_it() -> None:
    pts = [(200.0, 600.0), (250.0, 700.0), (280.0, 760.0)]
    assert goal_study.goal_for_distance(pts, 650.0) == pytest.approx(225.0)
    assert goal_study.goal_for_distance(pts, 730.0) == pytest.approx(265.0)
    assert goal_study.goal_for_distance(pts, 796.6) is None
