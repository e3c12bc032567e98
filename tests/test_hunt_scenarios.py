"""The paper's comparisons, scenario by scenario, over several seeds (not one lucky run).

Each seed changes the target-fix noise, obstacle noise and election timing and, as in
`swarm experiments`, perturbs the initial states (`PERTURB`): without that, seeds barely
move a tracking run. What our reading of the paper does and does not reproduce is in
the closing notes and the experiments report; these tests pin what holds across seeds.
"""

from __future__ import annotations

import os
import statistics
from functools import cache
from pathlib import Path

import pytest

from swarm.lab.jobs import Job, RunOutput, canonical_overrides
from swarm.lab.pool import run_jobs
from swarm.lab.tables import PERTURB
from swarm.mission.scenario import load_scenario
from swarm.sim.runner import InProcessRun

pytestmark = pytest.mark.slow  # whole missions over several seeds: minutes

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
SEEDS = (1, 2, 3, 4, 5)


# The seed sweeps whose results are enough (no world state needed): run once, as a
# campaign runs them, on every CPU (`swarm.lab.jobs`: the same result as in this process).
SWEPT = [
    ("table1", "proposed"),
    ("table1", "tracking"),
    ("table3", "proposed"),
    ("table3", "tracking"),
    ("table5_2kn", "proposed"),
    ("table5_2kn", "no-consensus"),
]
Results = dict[tuple[str, str, int], dict]


@pytest.fixture(scope="module")
def swept() -> Results:
    out: Results = {}

    def done(job: Job, o: RunOutput) -> None:
        assert o.error is None, f"{job}: {o.error}"
        out[(job.scenario, job.method, job.seed)] = o.result

    perturbed = canonical_overrides(PERTURB)
    jobs = [Job(sc, method, seed, perturbed) for sc, method in SWEPT for seed in SEEDS]
    run_jobs(jobs, os.cpu_count() or 1, done)
    return out


@cache
def run(scenario: str, method: str, seed: int) -> tuple[dict, InProcessRun]:
    r = InProcessRun(load_scenario(CONFIGS / f"{scenario}.toml", PERTURB), method, seed)
    return r.run().to_json(), r


def test_a_swept_run_is_the_run_in_this_process(swept: Results) -> None:
    def untimed(r: dict) -> dict:
        return {k: v for k, v in r.items() if k != "wall_time_s"}

    assert untimed(swept[("table1", "proposed", 1)]) == untimed(run("table1", "proposed", 1)[0])


def test_table1_proposed_succeeds_cheaper_than_tracking(swept: Results):
    prop = [swept[("table1", "proposed", s)] for s in SEEDS]
    track = [swept[("table1", "tracking", s)] for s in SEEDS]
    assert all(r["success"] for r in prop)
    # Straight to the ring instead of pursuit curves: less travel in every seed...
    for p, t in zip(prop, track, strict=True):
        assert p["travel_distance_m"] < t["travel_distance_m"]
    # ...and less turning on average (single seeds can have one AUV detour round a rock).
    assert statistics.mean(r["turning_cost_rad"] for r in prop) < statistics.mean(
        r["turning_cost_rad"] for r in track
    )


def test_table3_equal_speed_tracking_fails_and_proposed_succeeds(swept: Results):
    for s in SEEDS:
        p = swept[("table3", "proposed", s)]
        t = swept[("table3", "tracking", s)]
        # Trackers the target has passed are pursuers behind it at equal speed: no ring.
        assert not t["success"], s
        assert p["success"], s
        assert p["travel_distance_m"] < t["travel_distance_m"], s


def test_table5_with_2kn_target_reelection_succeeds_and_old_plan_fails(swept: Results):
    # At 4 kn (configs/table5.toml) the survivors can seldom reach any ring; at 2 kn they
    # can, and only re-electing and reassigning closes it: the dead leader's plan leaves
    # its ring with two empty points (a gap of at least 144 deg).
    prop = [swept[("table5_2kn", "proposed", s)] for s in SEEDS]
    stale = [swept[("table5_2kn", "no-consensus", s)] for s in SEEDS]
    assert all(len(r["failed_auvs"]) == 2 for r in prop + stale)
    # Which survivor wins the re-election decides a seed (the hunt follows the leader's own
    # track): 17 of seeds 1-20 succeed with the current election rules, 18 before them.
    assert sum(r["success"] for r in prop) >= 3
    assert not any(r["success"] for r in stale)


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_table7_traditional_dwa_gets_trapped_and_proposed_does_not(seed):
    d, drun = run("table7", "dwa-tracking", seed)
    p, _ = run("table7", "proposed", seed)
    assert not d["success"]
    # The traditional DWA stagnates in the concave traps: stalls detected, and AUVs end the
    # mission far from the target.
    assert d["planner"]["stalls"] > 0
    w = drun.world
    far = [
        aid
        for i, aid in enumerate(w.ids)
        if ((w.x[i] - w.target_xy[0]) ** 2 + (w.y[i] - w.target_xy[1]) ** 2) ** 0.5 > 80.0
    ]
    assert len(far) >= 2
    assert p["success"] and p["collisions"] == 0
    assert p["planner"]["sagrrt_runs"] > 0  # the improved planner searched its way out
