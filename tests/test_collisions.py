"""Collision consequences (`world.collision_disables`): a collided AUV is failed from then on.

Two AUVs of the Table 1 scenario start 2 m apart, inside R_d (planner.r_d_m, 4 m):
the world scores an AUV-AUV collision at t = 0, and the mission supervisor fails
both at the next tick through the same `due_failures` the scheduled failures use,
so the in-process runner crashes their links and the live world node sends them a
FailNotice. With the key off the collision is only counted, as before.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from swarm.mission.scenario import load_scenario
from swarm.mission.supervisor import MissionSupervisor
from swarm.mission.wiring import world_setup
from swarm.sim.runner import InProcessRun
from world.metrics import CollisionEvent
from world.simulation import World

TABLE1 = Path(__file__).resolve().parents[1] / "configs" / "table1.toml"


def _close_pair(disables: bool) -> dict[str, Any]:
    auvs = [
        {"id": 1, "x": 50.0, "y": 250.0, "heading": -0.1},
        {"id": 2, "x": 52.0, "y": 250.0, "heading": -0.1},  # 2 m from AUV1: inside R_d
        {"id": 3, "x": 250.0, "y": 50.0, "heading": 1.5},
        {"id": 4, "x": 410.0, "y": 110.0, "heading": 2.4},
        {"id": 5, "x": 450.0, "y": 290.0, "heading": -2.8},
    ]
    return {"auvs": auvs, "world": {"collision_disables": disables}}


def test_an_auv_auv_collision_fails_both_and_they_stop() -> None:
    run = InProcessRun(load_scenario(TABLE1, _close_pair(True)), "proposed", 1, until_s=20.0)
    w = run.world
    run.step()  # the collision scored at t = 0 fails both at the first tick
    assert sorted(run.failed) == [1, 2]
    assert w.failed[[w.index[1], w.index[2]]].all()
    failures = [e for e in run.events if e.kind == "failure"]
    assert [(e.data["auv"], e.data["who"]) for e in failures] == [(1, "auv collision")] + [
        (2, "auv collision")
    ]
    at = np.array([[w.x[w.index[a]], w.y[w.index[a]]] for a in (1, 2)])
    res = run.run()
    after = np.array([[w.x[w.index[a]], w.y[w.index[a]]] for a in (1, 2)])
    assert np.allclose(at, after)  # at rest where they hit, no longer controlled
    assert sorted(res.failed_auvs) == [1, 2]
    assert res.collisions >= 1 and res.collision_events[0]["kind"] == "auv"
    # The failed AUVs do not count in the ring: the world scores live AUVs only.
    assert w.live_xy().shape == (3, 2)
    # Their links are down, as a scheduled failure's: the survivors elect among themselves.
    assert {1, 2}.isdisjoint(run.live_ids())


def test_with_the_key_off_a_collision_is_only_counted() -> None:
    run = InProcessRun(load_scenario(TABLE1, _close_pair(False)), "proposed", 1, until_s=20.0)
    res = run.run()
    assert res.failed_auvs == []
    assert res.collisions >= 1
    w = run.world
    assert np.hypot(w.x[w.index[2]] - 52.0, w.y[w.index[2]] - 250.0) > 5.0  # it kept going


def test_the_supervisor_fails_map_and_obstacle_contacts_not_target_contacts() -> None:
    """What both runtimes call: `due_failures` returns the collided AUVs, once each."""
    loaded = load_scenario(TABLE1)
    world = World(world_setup(loaded, 1))
    sup = MissionSupervisor(loaded, world, 1, lambda: (3, 1))
    m = world.metrics
    m.collisions += [
        CollisionEvent(1.0, "map", (0,)),
        CollisionEvent(1.0, "obstacle", (1, 0)),
        CollisionEvent(1.0, "target", (2,)),
        CollisionEvent(1.0, "auv", (0, 3)),
    ]
    got = sup.due_failures(1.0)
    assert [(f.victim, f.who) for f in got] == [
        (1, "map collision"),
        (2, "obstacle collision"),
        (4, "auv collision"),
    ]
    assert [f.text for f in got][0] == "AUV1 failed (map collision)"
    assert sup.failed == [1, 2, 4]
    assert world.failed.tolist() == [True, True, False, True, False]
    assert sup.due_failures(1.1) == []  # each collision once


def test_a_scheduled_failure_after_a_collision_skips_the_wrecked_auv() -> None:
    loaded = load_scenario(TABLE1, {"failures": [{"at_s": 2.0, "who": "1"}]})
    world = World(world_setup(loaded, 1))
    sup = MissionSupervisor(loaded, world, 1, lambda: None)
    world.metrics.collisions.append(CollisionEvent(1.0, "map", (0,)))
    assert [f.victim for f in sup.due_failures(1.0)] == [1]
    late = sup.due_failures(2.0)
    assert [(f.victim, f.who) for f in late] == [(None, "1")]  # already failed
    assert sup.failed == [1]
