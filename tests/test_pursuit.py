"""The paper's tracking baseline (`tracking-pursuit`): pursue the target's position, always.

Beside today's `tracking` (close to a standoff, then hold station), the pursuit
variant never stops chasing: its goal is the target itself at every range, passed
through at speed, so a pursuer that reaches the target turns back and pursues again.
Both are reported on Tables 2 and 4 with the paper's tracking numbers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.hunting.formation import HuntingConfig
from agents.hunting.strategy import PursuitStrategy, Situation, TrackingStrategy, build_strategy
from agents.methods import get_method
from agents.target_track import TargetEstimate
from swarm.lab.tables import PAPER_RESULTS, PAPER_TABLES
from swarm.mission.scenario import load_scenario
from swarm.sim.runner import InProcessRun

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _at(x: float, y: float) -> Situation:
    return Situation(10.0, x, y, TargetEstimate(10.0, 100.0, 100.0, 1.0, 0.0), None)


def test_pursuit_steers_at_the_target_at_every_range() -> None:
    p = PursuitStrategy()
    track = TrackingStrategy(standoff_m=30.0, standoff_band_m=10.0)
    for d in (300.0, 35.0, 20.0, 1.0):
        g = p.goal(_at(100.0 + d, 100.0))
        assert g is not None and g.xy == (100.0, 100.0) and not g.final and g.velocity is None
    # today's tracking holds station inside the standoff instead
    held = track.goal(_at(120.0, 100.0))
    assert held is not None and held.final and held.xy == (120.0, 100.0)
    assert p.goal(Situation(0.0, 0.0, 0.0, None, None)) is None  # no target known: hold


def test_the_method_and_its_tables() -> None:
    m = get_method("tracking-pursuit")
    assert (m.strategy, m.planner, m.reelect) == ("pursuit", "improved", True)
    s = build_strategy(
        "pursuit",
        auv_id=1,
        hunting=HuntingConfig(),
        standoff_m=30.0,
        standoff_band_m=10.0,
        await_plan_s=1.0,
    )
    assert isinstance(s, PursuitStrategy)
    for table, scenario in (("Table 2", "table1"), ("Table 4", "table3")):
        assert PAPER_TABLES[table] == (scenario, ("tracking", "tracking-pursuit", "proposed"))
        paper = PAPER_RESULTS[(scenario, "tracking")]
        assert PAPER_RESULTS[(scenario, "tracking-pursuit")] == paper


def test_pursuers_keep_moving_where_trackers_hold_station() -> None:
    """Table 1, seed 1, 150 s: the trackers hold at the standoff (three at rest, as the
    ring forms at 145.5 s), the pursuers crowd the target itself and keep moving."""
    end = {}
    for method in ("tracking", "tracking-pursuit"):
        run = InProcessRun(load_scenario(CONFIGS / "table1.toml"), method, 1, until_s=150.0)
        run.run()
        w = run.world
        end[method] = (np.hypot(w.x - w.tx, w.y - w.ty), w.v.copy())
    d, v = end["tracking"]
    assert (d > 20.0).all() and (v < 0.05).sum() >= 3
    d, v = end["tracking-pursuit"]
    assert (d < 20.0).all() and v.mean() > 1.0
