"""One capture in the fast tier: a paper scenario run to its end, checked as a success.

The goldens stop at 90 simulated seconds and every paper scenario captures later, so no
fast test saw "success" before: a world that never detects the encirclement, or a result
that always reports failure, passed them all. Table 3's proposed method captures at
124.6 s, about 3 s of wall time here. The capture is checked three ways: the result, the
world's tracker, and the encirclement test recomputed on the final positions.
"""

from __future__ import annotations

import pytest

from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.sim.runner import InProcessRun
from world.metrics import encircled

SCENARIO, METHOD, SEED = "table3", "proposed", 3
# A change that moves it (the scenario, the planner, the hunting) says so in its commit and
# updates this, as for the goldens.
CAPTURE_S = 124.6


@pytest.fixture(scope="module")
def run() -> InProcessRun:
    r = InProcessRun(load_scenario(CONFIGS / f"{SCENARIO}.toml"), METHOD, SEED, None)
    r.result = r.run()
    return r


def test_the_run_ends_at_its_capture_and_reports_success(run) -> None:
    out = run.result.to_json()
    assert (out["success"], out["outcome"]) == (True, "encircled")
    assert out["capture_time_s"] == CAPTURE_S
    assert out["sim_time_s"] == CAPTURE_S  # the mission ends at the capture, not the timeout
    assert run.until_s > CAPTURE_S  # well before the scenario's 600 s


def test_the_final_positions_are_an_encirclement_held_long_enough(run) -> None:
    world = run.world
    criteria = world.setup.criteria
    check = encircled(world.target_xy, world.live_xy(), criteria)
    assert check.ok and check.n_auvs >= criteria.min_auvs
    tracker = world.tracker
    assert tracker.formed and tracker.capture_time == pytest.approx(CAPTURE_S)
    assert tracker.capture_time - tracker.ok_since >= criteria.hold_s - 1e-9
