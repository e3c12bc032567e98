"""`swarm experiments`: a small campaign writes its files and the report agrees with runs.jsonl.

One campaign (2 seeds, quick grid, table 1 only, runs capped at 150 s of simulated
time) is run once for the module through the CLI on two worker processes; the
report's tables are parsed back and compared with statistics recomputed from
the JSON lines. Also: Wilson intervals, the scaled-scenario generator, and that
a job gives the same JSON in this process as it did in a worker.
"""

from __future__ import annotations

import json
import math
import re
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.hunting.formation import HuntingConfig, capacity, validate_formation
from swarm.cli import main
from swarm.lab.ablation import variants
from swarm.lab.jobs import Job, run_job
from swarm.lab.scaling import formation_overrides, load_scaled
from swarm.lab.stats import spread, wilson_interval

FIGURES = (
    "traj_table1_tracking.png",
    "traj_table1_proposed.png",
    "traj_table1_tracking-pursuit.png",
    "success_by_method.png",
    "network.png",
    "scale.png",
    "assignment.png",
)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("exp")
    argv = ["experiments", "--runs", "2", "--quick", "--scenarios", "table1"]
    argv += ["--until", "150", "--jobs", "2", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    return out


def load_lines(out: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]


def report_tables(text: str) -> dict[str, list[list[str]]]:
    """Section heading -> the body rows (cells) of the tables under it (headers dropped)."""
    tables: dict[str, list[list[str]]] = {}
    heading = ""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        elif line.startswith("| "):
            is_header = i + 1 < len(lines) and lines[i + 1].startswith("|---")
            if not is_header:
                cells = [c.strip() for c in line.strip().strip("|").split("|")]
                tables.setdefault(heading, []).append(cells)
    return tables


RATE = re.compile(r"^(\d+)/(\d+) \((\d+)%; 95% CI (\d+)-(\d+)%\)$")
SPREAD = re.compile(r"^([\d.]+) ± ([\d.]+) \(median ([\d.]+), IQR ([\d.]+)-([\d.]+)\)$")
CAPTURE = re.compile(r"^([\d.]+) ± ([\d.]+) \(n=(\d+)\)$")
COLLISIONS = re.compile(r"^(\d+)/(\d+) runs, (\d+) events( \(.*\))?$")


def check_cells(cells: list[str], runs: list[dict[str, Any]]) -> None:
    """success, distance, turning, capture, collision cells against the runs they summarise."""
    assert runs, "a table row without runs"
    m = RATE.match(cells[0])
    assert m, cells[0]
    k = sum(r["success"] for r in runs)
    lo, hi = wilson_interval(k, len(runs))
    assert (int(m[1]), int(m[2])) == (k, len(runs))
    assert int(m[3]) == round(100 * k / len(runs))
    assert (int(m[4]), int(m[5])) == (round(100 * lo), round(100 * hi))
    for cell, key in ((cells[1], "travel_distance_m"), (cells[2], "turning_cost_rad")):
        m = SPREAD.match(cell)
        assert m, cell
        vals = np.array([r[key] for r in runs])
        q1, med, q3 = np.percentile(vals, [25, 50, 75])
        want = (vals.mean(), vals.std(ddof=1), med, q1, q3)
        for got, w in zip(m.groups(), want, strict=True):
            assert float(got) == pytest.approx(w, abs=0.051)
    caps = [r["capture_time_s"] for r in runs if r["success"]]
    if not caps:
        assert cells[3] == "-"
    else:
        m = CAPTURE.match(cells[3])
        assert m, cells[3]
        assert int(m[3]) == len(caps)
        assert float(m[1]) == pytest.approx(np.mean(caps), abs=0.051)
    m = COLLISIONS.match(cells[4])
    assert m, cells[4]
    assert int(m[1]) == sum(1 for r in runs if r["collisions"])
    assert int(m[2]) == len(runs)
    assert int(m[3]) == sum(r["collisions"] for r in runs)


@pytest.mark.slow  # runs a whole (quick) campaign in worker processes
def test_campaign_writes_report_runs_and_figures(campaign: Path) -> None:
    assert (campaign / "report.md").is_file()
    for name in FIGURES:
        data = (campaign / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name
        assert f"]({name})" in (campaign / "report.md").read_text()
    lines = load_lines(campaign)
    want = {"paper", "loss", "latency", "scale", "assignment", "ablation", "targets"}
    assert {x["experiment"] for x in lines} == want
    for x in lines:
        for key in ("experiment", "scenario", "method", "seed", "param", "success"):
            assert key in x
        assert x["sim_time_s"] <= 150.0 + 1e-6
    paper = [x for x in lines if x["experiment"] == "paper"]
    assert sorted((x["method"], x["seed"]) for x in paper) == [
        ("proposed", 1),
        ("proposed", 2),
        ("tracking", 1),
        ("tracking", 2),
        ("tracking-pursuit", 1),
        ("tracking-pursuit", 2),
    ]


@pytest.mark.slow  # runs a whole (quick) campaign in worker processes
def test_report_numbers_agree_with_json_lines(campaign: Path) -> None:
    lines = load_lines(campaign)
    by: dict[tuple[str, ...], list[dict[str, Any]]] = defaultdict(list)
    for x in lines:
        p = x["param"]
        if x["experiment"] == "paper":
            key = ("paper", x["method"])
        elif x["experiment"] == "loss":
            key = ("loss", f"{100 * p['loss']:.0f}%")
        elif x["experiment"] == "latency":
            key = ("latency", f"{p['latency_s']:g} s")
        elif x["experiment"] == "scale":
            key = ("scale", str(p["auvs"]))
        elif x["experiment"] == "assignment":
            key = ("assignment", x["scenario_file"], p["assignment"])
        elif x["experiment"] == "targets":
            key = ("targets", x["scenario_file"], p["behaviour"], x["method"])
        else:
            key = ("ablation", x["scenario_file"], p["variant"])
        by[key].append(x)
    tables = report_tables((campaign / "report.md").read_text())
    checked = 0
    for heading, rows in tables.items():
        for cells in rows:
            if heading.startswith("Table 2"):
                check_cells(cells[1:6], by[("paper", cells[0])])
            elif "message loss" in heading:
                exp = "loss" if cells[0].endswith("%") else "latency"
                check_cells(cells[1:6], by[(exp, cells[0])])
            elif "number of AUVs" in heading:
                check_cells(cells[2:7], by[("scale", cells[0])])
                per = spread(
                    [r["travel_distance_m"] / int(cells[0]) for r in by[("scale", cells[0])]]
                )
                assert cells[7].startswith(f"{per.mean:.1f} ± ")
            elif "assignment" in heading:
                check_cells(cells[2:7], by[("assignment", cells[0], cells[1])])
            elif heading.startswith("Ablation"):
                check_cells(cells[2:7], by[("ablation", cells[0], cells[1])])
            elif heading.endswith("(targets)"):
                check_cells(cells[3:8], by[("targets", cells[0], cells[1], cells[2])])
            else:
                continue
            checked += 1
    # 3 methods + (2 loss + 2 latency) + 2 sizes + 2 assignments + the ablation's variants
    # + table1 under 5 target behaviours x 2 methods
    assert checked == 11 + len(variants()) + 10


@pytest.mark.slow  # runs a whole (quick) campaign in worker processes
def test_a_job_gives_the_same_json_in_this_process(campaign: Path) -> None:
    """Runs are deterministic per seed, whichever process (and pool size) ran them."""
    line = next(
        x for x in load_lines(campaign) if x["experiment"] == "scale" and x["param"]["auvs"] == 3
    )
    job = Job(
        "table1",
        "proposed",
        line["seed"],
        json.dumps(line["overrides"], sort_keys=True, separators=(",", ":")),
        auvs=3,
        until_s=150.0,
    )
    here = run_job(job).result
    for d in (here, line):
        d.pop("wall_time_s")
    assert here == {k: v for k, v in line.items() if k in here}


def test_wilson_interval_known_values() -> None:
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    lo, hi = wilson_interval(1, 3)
    assert 0 < lo < 1 / 3 < hi < 1
    with pytest.raises(ValueError):
        wilson_interval(4, 3)


@pytest.mark.parametrize(("n", "map_scale"), [(3, 1), (12, 1), (50, 1), (100, 2), (200, 3)])
def test_scaled_scenarios_are_valid(n: int, map_scale: int) -> None:
    loaded = load_scaled("configs/table1.toml", n)
    s = loaded.config
    # Swarms that fit round the table's 500 m area keep it; larger ones get it drawn
    # map_scale times larger, with room for their encirclement ring.
    assert s.world.map_scale == map_scale
    assert loaded.chart.width == loaded.chart.height == 500.0 * map_scale
    assert 2 * s.hunting.r_h <= loaded.chart.width
    assert (s.target.x, s.target.y) == (450.0 * map_scale, 390.0 * map_scale)
    assert [a.id for a in s.auvs] == list(range(1, n + 1))
    xy = np.array([(a.x, a.y) for a in s.auvs])
    assert (loaded.chart.clearance_at(xy[:, 0], xy[:, 1]) >= 8.0).all()
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    assert d[~np.eye(n, dtype=bool)].min() >= 25.0
    validate_formation(s.hunting, n)
    assert s.success.radius_m == s.hunting.r_h
    assert loaded.name == f"table1-{n}auv"


def test_formation_grows_with_the_swarm_by_the_capacity_formula() -> None:
    h = HuntingConfig()
    assert formation_overrides(8, h, 30.0) == {}  # the defaults hold 8
    o = formation_overrides(12, h, 30.0)
    r_h = o["hunting"]["r_h"]
    assert r_h == math.ceil(12 * 2 * math.pi * 30.0 / 8 / (2 * math.pi))  # 45 m
    assert o["success"]["radius_m"] == pytest.approx(r_h)
    cap = capacity(h.r_p, h.r_d, h.d_s, h.beta1, o["hunting"]["beta2"])
    assert cap >= 12


def test_table_note_follows_its_table(tmp_path: Path) -> None:
    # Table 6 at 4 kn cannot show the paper's comparison; the report says so under it.
    from swarm.lab.tables import TABLE_NOTES

    argv = ["experiments", "--runs", "1", "--scenarios", "table5", "--experiments", "paper"]
    argv += ["--until", "5", "--jobs", "1", "--out", str(tmp_path), "--no-progress"]
    assert main(argv) == 0
    report = (tmp_path / "report.md").read_text()
    section = report.split("### Table 6: table5 ", 1)[1].split("\n### ", 1)[0]
    assert TABLE_NOTES["Table 6"] in section
    assert report.count(TABLE_NOTES["Table 6"]) == 1
