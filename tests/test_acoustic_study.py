"""`swarm experiments --experiments acoustic`: its plan and a tiny campaign's report."""

from __future__ import annotations

import json
from pathlib import Path

from swarm.cli import main
from swarm.lab import acoustic_study
from swarm.lab.jobs import plan_entries
from world.modems import PROFILES


def test_plan_is_ideal_plus_every_modem_under_every_mac_per_scenario_and_seed() -> None:
    """Today's messages under every MAC (the channel's baseline), then the frames."""
    entries = plan_entries(2, experiments=["acoustic"])
    per_scenario = 1 + len(PROFILES) * 3 + len(PROFILES) * len(acoustic_study.FRAME_MACS)
    assert len(entries) == len(acoustic_study.SCENARIOS) * per_scenario * 2
    assert {e.job.scenario for e in entries} == set(acoustic_study.SCENARIOS)
    assert {e.job.method for e in entries} == {"proposed"}
    for protocol in ("messages", "frames"):
        chosen = {"modem": "unet-1024", "mac": "tdma", "protocol": protocol}
        unet_tdma = [e for e in entries if dict(e.param) == chosen]
        assert len(unet_tdma) == len(acoustic_study.SCENARIOS) * 2
        assert all(json.loads(e.job.overrides)["comms"] == chosen for e in unet_tdma)
    ideal = [e for e in entries if dict(e.param)["modem"] == "ideal"]
    assert all("comms" not in json.loads(e.job.overrides) for e in ideal)


def test_the_default_campaign_does_not_run_the_acoustic_sweep() -> None:
    assert not [e for e in plan_entries(1) if e.experiment == "acoustic"]


def test_a_tiny_campaign_reports_each_channel(tmp_path: Path) -> None:
    out = tmp_path / "acoustic"
    argv = ["experiments", "--experiments", "acoustic", "--scenarios", "table1", "--runs", "1"]
    argv += ["--until", "15", "--jobs", "1", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    lines = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    assert len(lines) == 1 + len(PROFILES) * (3 + len(acoustic_study.FRAME_MACS))
    acoustic = [r for r in lines if r["param"]["modem"] != "ideal"]
    assert all(r["comms"]["modem"] == r["param"]["modem"] for r in acoustic)
    assert all(r["comms"]["total"]["offered_bps"] > 0 for r in lines)
    report = (out / "report.md").read_text()
    assert "## The swarm through the water (acoustic channel)" in report
    assert "Against the ideal links, seed by seed" in report
    rows = [x for x in report.splitlines() if x.startswith("| table1 |")]
    assert len(rows) == len(lines)
    assert (out / "acoustic_success.png").stat().st_size > 0
    assert (out / "acoustic_age.png").stat().st_size > 0


def test_new_collisions_are_counted_by_run_and_told_apart_by_what_was_struck() -> None:
    """The report says how many runs collided where the ideal did not, and with what."""
    rows = [
        {"collision_events": [{"kind": "obstacle"}, {"kind": "auv"}]},
        {"collision_events": [{"kind": "obstacle"}]},
    ]
    assert acoustic_study._new_collisions(rows) == "2 (auv 1, obstacle 2)"
    assert acoustic_study._new_collisions([]) == "0"
