"""`swarm experiments --experiments acoustic-scale`: its plan, its safety count, its report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.lab import acoustic_scale
from swarm.lab.jobs import plan_entries
from swarm.lab.tables import QUICK_GRID, Grid


def test_plan_scales_table1_on_both_channels_with_each_sizes_seed_cap() -> None:
    grid = Grid(acoustic_scale=((10, None), (50, 2)))
    entries = plan_entries(5, experiments=["acoustic-scale"], grid=grid)
    by_size: dict[int, list] = {}
    for e in entries:
        by_size.setdefault(e.job.auvs, []).append(e)
    assert sorted(by_size) == [10, 50]
    assert len(by_size[10]) == 2 * 5 and len(by_size[50]) == 2 * 2  # two channels each
    assert {e.job.scenario for e in entries} == {"table1"}
    frames = [e for e in entries if dict(e.param)["protocol"] == "frames"]
    assert all(json.loads(e.job.overrides)["comms"]["modem"] == "unet-1024" for e in frames)
    ideal = [e for e in entries if dict(e.param)["modem"] == "ideal"]
    assert all("comms" not in json.loads(e.job.overrides) for e in ideal)
    assert not [e for e in plan_entries(1) if e.experiment == acoustic_scale.EXPERIMENT]
    assert QUICK_GRID.acoustic_scale[-1][0] == 50


def test_two_leaders_in_one_term_are_counted_and_one_leader_per_term_is_not() -> None:
    ok = {"leaders": [{"t": 1, "leader": 2, "term": 1}, {"t": 9, "leader": 3, "term": 2}]}
    assert acoustic_scale.leader_conflicts(ok) == 0
    bad = {"leaders": [*ok["leaders"], {"t": 12, "leader": 4, "term": 2}]}
    assert acoustic_scale.leader_conflicts(bad) == 1
    none = {"leaders": [{"t": 1, "leader": None, "term": 3}]}
    assert acoustic_scale.leader_conflicts(none) == 0


def test_a_tiny_campaign_reports_each_size_and_channel(tmp_path: Path, monkeypatch) -> None:
    from swarm.lab import tables

    monkeypatch.setattr(tables, "QUICK_GRID", Grid(acoustic_scale=((4, None), (6, 1))))
    monkeypatch.setattr("swarm.lab.campaign.QUICK_GRID", tables.QUICK_GRID)
    out = tmp_path / "scale"
    argv = ["experiments", "--experiments", "acoustic-scale", "--quick", "--runs", "2"]
    argv += ["--until", "12", "--jobs", "1", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    lines = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    assert len(lines) == 2 * 2 + 2 * 1
    frames = [r for r in lines if r["param"]["protocol"] == "frames"]
    assert all(r["comms"]["protocol"] == "frames" and r["comms"]["cycle_s"] > 0 for r in frames)
    report = (out / "report.md").read_text()
    assert "## Larger swarms through the water (acoustic-scale)" in report
    rows = [x for x in report.splitlines() if x.startswith(("| 4 |", "| 6 |"))]
    assert len(rows) == 4
    assert all(r.split(" | ")[8] == "0" for r in rows)  # no term with two leaders


def test_failover_is_timed_from_the_leaders_failure_and_counted_in_cycles() -> None:
    from swarm.lab.acoustic_failover import failover_rows, failover_s, leader_failure_s

    assert leader_failure_s("table5_2kn") == 20.0 and leader_failure_s("table1") is None
    run = {"leaders": [{"t": 6.5, "leader": 4, "term": 1}, {"t": 41.9, "leader": 2, "term": 3}]}
    assert failover_s(run, 20.0) == pytest.approx(21.9)
    assert failover_s({"leaders": run["leaders"][:1]}, 20.0) is None
    frames = ("unet-1024", "tdma", "frames")
    rows = [
        dict(run, comms={"cycle_s": 7.3, "election_cycles_max": 3.0}),
        {"leaders": [{"t": 60.0, "leader": 3, "term": 4}], "comms": {"cycle_s": 7.3}},
        {"leaders": [], "comms": {"cycle_s": 7.3}},
    ]
    by = {("table5_2kn", *frames): rows, ("table1", *frames): rows}
    (row,) = failover_rows(by, [frames], ("table1", "table5_2kn"))
    assert row[:4] == ["table5_2kn", *frames]
    assert row[4] == "2 (1 none)"
    assert row[5] == "30.9 / 40.0"  # median and max of 21.9 s and 40 s
    assert row[6] == f"{(21.9 / 7.3 + 40 / 7.3) / 2:.2f} / {40 / 7.3:.2f}"
    assert row[7] == "1/2 within 5"  # 3.0 cycles yes, 5.48 no
