"""The worst scenarios the fuzzer found before the fixes, kept as regression cases.

Each is a scenario `swarm fuzz --seed 1` drew (tests/data/fuzz/, with its map) in which,
on the code before the fixes of issue 32 (commit 8eb0269), a live AUV drove into
another that it knew of: fuzz-1-0152 (AUV 1 into AUV 4 at 197.1 s, both closing at a
relative 3.4 m/s, acoustic channel), fuzz-1-0225 (AUV 4 into AUV 5 at 501.1 s, 2.9 m/s,
acoustic) and fuzz-1-0016 (AUV 6 into AUV 4 at 315.0 s, 2.1 m/s, acoustic). They ranked
first, second and seventh of the first 259 runs of `swarm fuzz --scenarios 1000 --seed 1`
by their worst contact; the third and the others between (fuzz-1-0094, 0046, 0235, 0057)
still have an AUV-caused contact after the fixes (the closing note of issue 32).

One more from the same campaign, after those fixes (commit 2fb374e): fuzz-1-0126 (AUV
2, turning near its point, lost a moving obstacle out of its sonar's window and turned
back onto it at 94.5 s), answered by `agent.obstacle_memory_s`. fuzz-1-0918 (acoustic:
AUV 3, inside the disc AUV 6's 8 s old frame had grown to, fled it at 2 m/s onto AUV 7
at rest) is answered in `DwaCore._evade` and tested in tests/test_planner_core.py; it is
not kept here, as the changed run has another contact instead: AUV 9 passes the target
at 137.8 s while the target's fix lags its turn by 3 m.
"""

from __future__ import annotations

import pytest

from swarm.lab.fuzz.report import contact_class
from swarm.mission.scenario import load_scenario
from swarm.sim.runner import InProcessRun
from tests.golden import REPO

CASES = REPO / "tests" / "data" / "fuzz"


@pytest.mark.parametrize("name", ["fuzz-1-0152", "fuzz-1-0225", "fuzz-1-0016", "fuzz-1-0126"])
def test_no_auv_drives_into_a_body_it_knows_of(name: str) -> None:
    loaded = load_scenario(CASES / f"{name}.toml")
    result = InProcessRun(loaded, None, loaded.config.seed).run().to_json()
    bad = [
        (e["t"], e["cause"]["what"], e["cause"]["auv"], e["cause"]["other"])
        for e in result["collision_events"]
        if contact_class(e["cause"]) in ("AUV-caused", "avoidable target contact")
    ]
    assert bad == []
