"""`swarm bench sim`: the JSON's shape and meaning on a tiny workload (no timing asserts)."""

from __future__ import annotations

from pathlib import Path

from swarm.cli.main import build_parser
from swarm.lab.bench_sim import format_sim_bench, run_sim_bench, write_sim_bench


def test_bench_sim_reports_realtime_factors_per_scenario_and_swarm_size(tmp_path: Path) -> None:
    r = run_sim_bench(
        scenarios=("table1",), auvs=(3, 6), repeats=1, scale_until_s=3.0, scenario_until_s=3.0
    )
    m = r["scenarios"]["table1"]
    assert m["sim_time_s"] == 3.0 and m["auvs"] == 5
    assert m["realtime_factor"] == m["realtime_factors"][0] > 0  # the median of one run
    assert [row["auvs"] for row in r["scale"]] == [3, 6]
    assert all(row["sim_time_s"] == 3.0 and row["realtime_factor"] > 0 for row in r["scale"])
    # CPU per AUV-step: the run's CPU over AUVs x world steps (3 s at dt 0.1 = 30 steps).
    for row in r["scale"]:
        cpu_s = row["sim_time_s"] / row["cpu_realtime_factor"]
        assert (
            abs(row["cpu_us_per_auv_step"] - cpu_s / (30 * row["auvs"]) * 1e6)
            < 0.1 * (row["cpu_us_per_auv_step"])
        )
        assert row["area_m"] == 500.0
    assert r["machine"]["loop_ms"] > 0 and r["machine"]["cpus"] >= 1
    text = format_sim_bench(r)
    assert "table1" in text and "table1 x6" in text and "us/AUV-step" in text
    files = write_sim_bench(r, tmp_path / "bench")
    assert [f.name for f in files] == ["bench_sim.json", "sim_scale.png"]
    assert all(f.stat().st_size > 0 for f in files)


def test_bench_sim_is_a_bench_choice() -> None:
    args = build_parser().parse_args(["bench", "sim", "--json", "--auvs", "5,50", "--until", "60"])
    assert (args.what, args.json, args.auvs, args.until) == ("sim", True, "5,50", 60.0)
    assert args.out == "out/bench-sim"
    assert build_parser().parse_args(["bench", "sim"]).auvs == "5,10,20,50,100,200"
