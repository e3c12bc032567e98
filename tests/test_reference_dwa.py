"""The plain per-sample DWA and the vectorised one pick the same command."""

from __future__ import annotations

import pytest

from agents.planner import PlannerConfig
from swarm.lab.bench_planner import load_chart
from swarm.lab.loop_compare import captured_cycles, compare, loop_evaluate, loop_pick
from swarm.lab.reference_dwa import reference_evaluate
from world.kinematics import VehicleLimits


@pytest.fixture(scope="module")
def cycles():
    chart, _ = load_chart(0)
    core, got = captured_cycles(chart, PlannerConfig(), VehicleLimits(), seed=3, n=12)
    return chart, core, got


def test_loop_and_vectorised_pick_the_same_command(cycles) -> None:
    chart, core, got = cycles
    assert len(got) == 12
    picks = [(core.evaluate(*c).best, loop_pick(core, chart.resolution, c)) for c in got]
    assert all(vec == ref for vec, ref in picks), picks
    assert any(vec >= 0 for vec, _ in picks)  # the states leave something admissible


def test_loop_admissibility_and_totals_match(cycles) -> None:
    chart, core, got = cycles
    for c in got[:4]:
        ev = core.evaluate(*c)
        ref = loop_evaluate(core, chart.resolution, c)
        assert ref.admissible == ev.admissible.tolist()
        for a, b, ok in zip(ref.total, ev.total.tolist(), ref.admissible, strict=True):
            if ok:
                assert a == pytest.approx(b, rel=1e-6, abs=1e-9)


def test_loop_refuses_other_clearance_terms(cycles) -> None:
    chart, core, got = cycles
    x, y, phi, v, w, va, wa, goal, vd, obs, nbrs, avoid = got[0]
    cfg = PlannerConfig(clearance_term="distance_to_collision")
    with pytest.raises(ValueError, match="default clearance term"):
        reference_evaluate(
            cfg,
            core.limits,
            core.lookup,
            chart.resolution,
            x,
            y,
            phi,
            v,
            w,
            list(va),
            list(wa),
            goal,
            vd,
            obs,
            nbrs,
            avoid,
        )


def test_compare_reports_both_ratios_from_one_loop_median(cycles) -> None:
    chart, core, got = cycles
    r = compare(core, chart.resolution, got[:2])
    assert r["cycles"] == 2 and r["same_pick"] == 2
    # Both ratios divide the one loop median (the figures are rounded: compare loosely).
    warm = r["loop_cpu_ms"] / r["vectorised_cpu_ms"]
    cold = r["loop_cpu_ms"] / r["vectorised_cold_cpu_ms"]
    assert r["speedup_vs_loop"] == pytest.approx(warm, rel=0.01)
    assert r["speedup_vs_loop_cold"] == pytest.approx(cold, rel=0.01)
    assert r["vectorised_after_pause_cpu_ms"] > 0
