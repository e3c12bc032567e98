"""The scenario fuzzer: deterministic draws, feasible and loadable files, runs that replay,
a campaign that resumes, and a report that ranks contacts by cause."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from swarm.cli.main import main
from swarm.lab.fuzz import report
from swarm.lab.fuzz.campaign import FuzzError, FuzzSpec, read_spec, run_fuzz
from swarm.lab.fuzz.files import toml_text, write_drawn
from swarm.lab.fuzz.generate import (
    ROUTE_CLEARANCE_M,
    START_CLEARANCE_M,
    _water,
    draw,
)
from swarm.lab.jobs import Job, run_job
from swarm.mission.scenario import load_scenario


def test_a_draw_depends_on_its_seed_and_index_only():
    a, b = draw(7, 3), draw(7, 3)
    assert a.keys == b.keys
    assert np.array_equal(a.chart.occupied, b.chart.occupied)
    assert draw(7, 4).keys != a.keys
    assert draw(8, 3).keys != a.keys


def test_draws_cover_what_the_issue_asks_for():
    drawn = [draw(1, i) for i in range(60)]
    maps = {d.summary["map"] for d in drawn}
    assert maps == {"rocks", "traps", "walls", "mix"}
    sizes = [d.summary["auvs"] for d in drawn]
    assert min(sizes) >= 3 and max(sizes) <= 10 and len(set(sizes)) >= 5
    assert {d.summary["failures"] for d in drawn} == {"none", "leader", "some"}
    assert {d.summary["channel"] for d in drawn} == {"ideal", "acoustic"}
    assert len({d.summary["behaviour"] for d in drawn}) == 5
    movers = [d.summary["movers"] for d in drawn]
    assert min(movers) == 0 and max(movers) == 4
    for d in drawn:
        v_max = d.keys["vehicle"]["v_max"]
        assert d.keys["target"]["max_speed"] <= v_max
        assert all(o["max_speed"] <= v_max for o in d.keys.get("obstacles", []))
        failures = d.keys.get("failures", [])
        assert len(failures) <= max(1, d.summary["auvs"] - 3)


def test_only_the_asked_channels_are_drawn():
    assert {draw(1, i, ("ideal",)).summary["channel"] for i in range(20)} == {"ideal"}
    acoustic = [draw(1, i, ("acoustic",)) for i in range(5)]
    assert all(d.keys["comms"]["modem"] == "unet-1024" for d in acoustic)


def test_every_start_and_the_route_lie_in_one_clear_water():
    for i in range(30):
        d = draw(2, i)
        water = _water(d.chart)
        points = [(a["x"], a["y"]) for a in d.keys["auvs"]]
        t = d.keys["target"]
        points += [(t["x"], t["y"]), tuple(t["goal"])]
        points += [tuple(p) for p in t["behaviour"].get("waypoints", {}).get("points", [])]
        for x, y in points:
            ix, iy = int(x), int(y)
            assert water[iy, ix], (i, x, y)
            assert d.chart.clearance[iy, ix] >= ROUTE_CLEARANCE_M
        for a in d.keys["auvs"]:
            assert d.chart.clearance_at(a["x"], a["y"]) >= START_CLEARANCE_M
        starts = [(a["x"], a["y"]) for a in d.keys["auvs"]]
        gaps = [math.dist(p, q) for k, p in enumerate(starts) for q in starts[k + 1 :]]
        assert min(gaps) >= 20.0


def test_toml_text_reads_back_to_the_same_values():
    doc = {
        "name": 'a "quoted" name',
        "seed": 3,
        "world": {"dt_s": 0.1, "flag": True},
        "target": {
            "goal": [1.5, 2.0],
            "behaviour": {"kind": "waypoints", "waypoints": {"points": [[1.0, 2.0]]}},
        },
        "auvs": [{"id": 1, "x": 0.5}, {"id": 2, "x": -1e-3}],
    }
    assert tomllib.loads(toml_text(doc)) == doc
    with pytest.raises(ValueError):
        toml_text({"x": math.inf})


def test_every_written_scenario_loads(tmp_path):
    for i in range(40):
        d = draw(5, i)
        path = write_drawn(tmp_path, d, 5)
        loaded = load_scenario(path)
        assert loaded.config.name == d.name
        assert len(loaded.config.auvs) == d.summary["auvs"]
        assert np.array_equal(loaded.chart.occupied, d.chart.occupied)


def test_a_written_scenario_replays_exactly(tmp_path):
    for i in (0, 1):
        path = write_drawn(tmp_path, draw(5, i), 5)
        job = Job(str(path), "proposed", load_scenario(path).config.seed, until_s=40.0)
        a, b = run_job(job).result, run_job(job).result
        a.pop("wall_time_s"), b.pop("wall_time_s")
        assert a == b


def test_a_campaign_writes_its_runs_and_resumes_what_is_missing(tmp_path):
    spec = FuzzSpec(seed=3, scenarios=3, until_s=20.0)
    out = tmp_path / "fz"
    records = run_fuzz(out, spec, workers=1, progress=False)
    assert [r["index"] for r in records] == [0, 1, 2]
    assert all(r["status"] == "ok" for r in records)
    assert read_spec(out) == spec
    for name in ("report.md", "summary.json", "min_distances.png"):
        assert (out / name).exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 3 and summary["ok"] == 3

    # Lose the last run's line, as a kill between runs would: --resume runs only that one.
    lines = (out / "runs.jsonl").read_text().splitlines(keepends=True)
    (out / "runs.jsonl").write_text("".join(lines[:2]))
    again = run_fuzz(out, spec, workers=1, progress=False, resume=True)
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in again]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time_s"} for r in records]
    assert len((out / "runs.jsonl").read_text().splitlines()) == 3

    with pytest.raises(FuzzError):
        run_fuzz(out, FuzzSpec(seed=4, scenarios=3, until_s=20.0), workers=1, resume=True)

    # The report of what a directory holds now, without running: the same summary.
    (out / "summary.json").unlink()
    assert main(["fuzz", "--report", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text()) == summary


def test_bad_fuzz_options_are_one_line_and_status_2(tmp_path, capsys):
    assert main(["fuzz", "--scenarios", "0", "--out", str(tmp_path)]) == 2
    assert main(["fuzz", "--report", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert "--scenarios must be at least 1" in err and "no fuzz campaign" in err


def _record(name: str, *causes: dict) -> dict:
    return {
        "name": name,
        "status": "ok",
        "success": False,
        "outcome": "timeout",
        "map": "rocks",
        "auvs": 5,
        "behaviour": "goal",
        "movers": 1,
        "failures": "none",
        "channel": "ideal",
        "min_separation_m": 10.0,
        "collision_events": [
            {"t": 10.0 + k, "kind": "x", "ids": [1], "cause": c} for k, c in enumerate(causes)
        ],
    }


def test_the_report_ranks_scenarios_by_their_worst_contact(tmp_path):
    caused = {"what": "auv-obstacle", "auv_caused": True, "rel_speed_mps": 0.5}
    not_caused = {"what": "auv-obstacle", "auv_caused": False, "rel_speed_mps": 3.0}
    avoidable = {"what": "target-auv", "avoidable": True, "rel_speed_mps": 1.0}
    stuck = {"what": "target-auv", "avoidable": False, "rel_speed_mps": 2.0}
    assert report.contact_class(caused) == "AUV-caused"
    assert report.contact_class(not_caused) == "not caused"
    assert report.contact_class(avoidable) == "avoidable target contact"
    assert report.contact_class(stuck) == "target contact"
    records = [
        _record("a", stuck),
        _record("b", not_caused, avoidable),
        _record("c", caused),
        _record("d"),
    ]
    s = report.summarise(records, tmp_path)
    assert [w["name"] for w in s["worst"]] == ["c", "b", "a"]
    assert s["contacts"]["auv-obstacle"] == {
        "AUV-caused": 1,
        "not caused": 1,
        "total": 2,
        "auv_moving": 0,
    }
    assert s["contacts_by_class"]["avoidable target contact"] == 1
    assert s["scenarios_by_class"]["target contact"] == 1
    text = report.report_text(s, 1)
    assert "1. **c**" in text and "swarm sim" in text
