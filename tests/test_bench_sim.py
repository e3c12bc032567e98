"""`swarm bench sim`: the JSON's shape and meaning on a tiny workload (no timing asserts)."""

from __future__ import annotations

from swarm.cli.main import build_parser
from swarm.lab.bench_sim import format_sim_bench, run_sim_bench


def test_bench_sim_reports_realtime_factors_per_scenario_and_swarm_size() -> None:
    r = run_sim_bench(
        scenarios=("table1",), auvs=(3, 6), repeats=1, scale_until_s=3.0, scenario_until_s=3.0
    )
    m = r["scenarios"]["table1"]
    assert m["sim_time_s"] == 3.0 and m["auvs"] == 5
    assert m["realtime_factor"] == m["realtime_factors"][0] > 0  # the median of one run
    assert [row["auvs"] for row in r["scale"]] == [3, 6]
    assert all(row["sim_time_s"] == 3.0 and row["realtime_factor"] > 0 for row in r["scale"])
    text = format_sim_bench(r)
    assert "table1" in text and "table1 x6" in text


def test_bench_sim_is_a_bench_choice() -> None:
    args = build_parser().parse_args(["bench", "sim", "--json", "--auvs", "5,50", "--until", "60"])
    assert (args.what, args.json, args.auvs, args.until) == ("sim", True, "5,50", 60.0)
