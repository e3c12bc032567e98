"""The targets experiment: its plan, the live prediction probe, the adaptive predictor, a tiny
campaign end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agents.hunting.leader import HuntPlanner
from agents.hunting.prediction import (
    AdaptivePredictor,
    ConstantVelocityPredictor,
    PolynomialPredictor,
    PredictionConfig,
)
from swarm.cli import main
from swarm.lab import target_study
from swarm.lab.jobs import plan_entries
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.sim.probe import PredictionProbe
from swarm.sim.runner import InProcessRun
from world.kinematics import VehicleLimits


def test_plan_is_scenarios_times_behaviours_times_methods_times_seeds() -> None:
    entries = plan_entries(2, experiments=["targets"])
    assert len(entries) == 2 * 5 * 2 * 2
    assert all(e.job.probe for e in entries)
    assert {dict(e.param)["behaviour"] for e in entries} == set(target_study.KINDS)
    assert sum(e.job.trace for e in entries) == 2 * 5 * 2  # the first seed of each
    assert plan_entries(2, scenarios=["table5"], experiments=["targets"]) == []


def test_each_behaviours_overrides_load_and_the_dogleg_is_in_open_water() -> None:
    for s in target_study.SCENARIOS:
        for k in target_study.KINDS:
            c = load_scenario(CONFIGS / f"{s}.toml", target_study.overrides(s, k)).config
            assert c.target.behaviour.kind == k
        pts = target_study.dogleg(s)
        assert len(pts) == 3 and pts[-1] == load_scenario(CONFIGS / f"{s}.toml").config.target.goal


def test_a_probed_run_gives_the_same_result_and_scores_its_predictions() -> None:
    loaded = load_scenario(CONFIGS / "table1.toml", target_study.overrides("table1", "zigzag"))
    plain = InProcessRun(loaded, "proposed", 1, until_s=40.0).run().to_json()
    run = InProcessRun(loaded, "proposed", 1, until_s=40.0, probe_prediction=True)
    probed = run.run().to_json()
    plain.pop("wall_time_s"), probed.pop("wall_time_s")
    assert probed == plain
    s = run.prediction_summary()
    assert s is not None and s["horizons_s"][:2] == [5.0, 10.0]
    assert s["n"][0] > 0 and s["n"][-1] == 0  # nothing 60 s ahead of a 40 s run is scored
    for name in ("polynomial", "constant_velocity", "adaptive"):
        assert s["rmse"][name][0] is not None and 0.0 <= s["rmse"][name][0] < 50.0
    assert InProcessRun(loaded, "proposed", 1, until_s=1.0).prediction_summary() is None


def test_probe_scores_against_the_truth_h_seconds_later() -> None:
    p = PredictionProbe(dt=1.0, every_s=5.0, horizons_s=(5.0, 10.0))
    for tick in range(0, 20, 5):
        p.note_truth(tick, (float(tick), 0.0))
    for name in ("polynomial", "constant_velocity", "adaptive"):
        p.predicted[(0, name)] = [(5.0, 3.0), (10.0, 0.0)]  # 3 m off at 5 s, exact at 10 s
    s = p.summary()
    assert s["n"] == [1, 1] and s["rmse"]["polynomial"] == [3.0, 0.0]


def test_adaptive_fits_the_predictor_it_chooses() -> None:
    cfg = PredictionConfig()
    t = np.arange(0.0, 90.0, 1.0)
    rng = np.random.default_rng(3)
    turn = np.where(t < 70, 0.0, (t - 70) * 0.08)  # straight, then a hard turn at the end
    x = np.cumsum(np.cos(turn)) + rng.normal(0, 0.3, t.size)
    y = np.cumsum(np.sin(turn)) + rng.normal(0, 0.3, t.size)
    a = AdaptivePredictor(cfg)
    choice = a.choose(t, x, y, 1.0)
    assert choice in ("polynomial", "constant_velocity")
    ref = (
        PolynomialPredictor(cfg).fit(t, x, y, 1.0)
        if choice == "polynomial"
        else ConstantVelocityPredictor(cfg).fit(t, x, y)
    )
    ahead = np.array([100.0, 120.0])
    assert np.array_equal(a.fit(t, x, y, 1.0).predict(ahead)[0], ref.predict(ahead)[0])
    assert a.choose(t[:3], x[:3], y[:3]) == "polynomial"  # too little to tell: the default


def test_adaptive_is_a_named_option_of_the_leader() -> None:
    loaded = load_scenario(
        CONFIGS / "table1.toml", {"hunting": {"prediction": {"predictor": "adaptive"}}}
    )
    cfg = loaded.config.hunting
    hp = HuntPlanner(cfg, VehicleLimits(), [1, 2, 3, 4, 5])
    assert isinstance(hp._predictor, AdaptivePredictor)


def test_a_tiny_targets_campaign_reports_every_behaviour(tmp_path: Path) -> None:
    out = tmp_path / "targets"
    argv = ["experiments", "--experiments", "targets", "--scenarios", "table1", "--runs", "1"]
    argv += ["--until", "20", "--jobs", "1", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    lines = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    assert len(lines) == 10 and all(r["status"] == "ok" and r["probe"] for r in lines)
    assert all(r["prediction"]["n"][0] > 0 for r in lines)
    report = (out / "report.md").read_text()
    assert "## The hunt against each target behaviour" in report
    assert "**Where prediction fails.**" in report
    for k in target_study.KINDS:
        assert (out / f"targets_traj_{k}.png").stat().st_size > 0
        assert f"| table1 | {k} | proposed |" in report
    assert (out / "targets_prediction_error.png").stat().st_size > 0
    assert main(["experiments", "--resume", str(out), "--jobs", "1", "--no-progress"]) == 0
