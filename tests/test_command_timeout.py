"""A vehicle whose computer goes silent stops (vehicle.command_timeout_s).

Before, the world applied an AUV's last command forever: a node killed or a host
cut off the network left its vehicle driving on, through the others and the
target, while the swarm had already counted it out.
"""

from __future__ import annotations

import numpy as np

from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import world_setup
from swarm.sim.runner import InProcessRun
from tests.live_swarm import SCENARIO
from world.simulation import World


def _world(timeout_s: float) -> World:
    return World(
        world_setup(load_scenario(SCENARIO, {"vehicle": {"command_timeout_s": timeout_s}}), 1)
    )


def _run_for(w: World, seconds: float, commanded: tuple[int, ...] = ()) -> None:
    for _ in range(round(seconds / w.dt)):
        for aid in commanded:
            w.set_command(aid, 1.5, 0.1)
        w.step()


def test_the_scenario_default_reaches_the_world() -> None:
    assert _world(2.0).setup.command_timeout_s == 2.0
    assert World(world_setup(load_scenario(SCENARIO), 1)).setup.command_timeout_s == 2.0


def test_a_vehicle_holds_its_last_command_for_the_timeout_then_stops() -> None:
    w = _world(2.0)
    one, two = w.index[1], w.index[2]
    _run_for(w, 4.0, commanded=(1, 2))
    assert w.v[one] > 1.4
    _run_for(w, 1.9, commanded=(2,))  # AUV1 silent, still inside the timeout
    assert w.v[one] > 1.4 and w.silent_ticks[one] == 0
    _run_for(w, 4.0, commanded=(2,))  # past it: braking at a_max from 1.5 m/s takes 3 s
    assert w.v[one] == 0.0 and w.w[one] == 0.0
    assert w.silent_ticks[one] > 0
    assert w.v[two] > 1.4 and w.silent_ticks[two] == 0  # the commanded one drives on
    _run_for(w, 1.0, commanded=(1, 2))  # a fresh command drives it again
    assert w.v[one] > 0.0


def test_a_zero_timeout_holds_the_last_command_forever() -> None:
    w = _world(0.0)
    _run_for(w, 4.0, commanded=(1,))
    _run_for(w, 10.0)
    assert w.v[w.index[1]] > 1.4 and not w.silent_ticks.any()


def test_a_failed_vehicle_drifts_as_before_and_is_not_counted_silent() -> None:
    w = _world(2.0)
    _run_for(w, 4.0, commanded=(1,))
    w.fail(1, turn_rate=0.15)
    v0 = w.v[w.index[1]]
    _run_for(w, 5.0)
    assert 0.0 < w.v[w.index[1]] < v0  # it coasts and slows by its decay, not by braking
    assert w.silent_ticks[w.index[1]] == 0


def _speed_of(run: InProcessRun, aid: int, until_s: float) -> float:
    """AUV aid's speed once the run reaches until_s (table1's AUVs set off at 13 s)."""
    while run.world.t < until_s - 1e-9 and run.step():
        pass
    return float(run.world.v[run.world.index[aid]])


def test_a_crashed_node_s_vehicle_stops_and_drives_again_once_it_restarts() -> None:
    faults = [
        {"at_s": 25.0, "action": "crash", "node": 3},
        {"at_s": 40.0, "action": "restart", "node": 3},
    ]
    for timeout_s, stops in ((2.0, True), (0.0, False)):
        loaded = load_scenario(
            SCENARIO, {"faults": faults, "vehicle": {"command_timeout_s": timeout_s}}
        )
        run = InProcessRun(loaded, "proposed", 1, until_s=70.0)
        assert _speed_of(run, 3, 25.0) > 0.5
        at_crash = np.array([run.world.x[run.world.index[3]], run.world.y[run.world.index[3]]])
        v = _speed_of(run, 3, 35.0)
        moved = np.hypot(
            *(at_crash - [run.world.x[run.world.index[3]], run.world.y[run.world.index[3]]])
        )
        if stops:
            # 2 s on at 2 m/s, then braking from 2 m/s at 0.5 m/s^2
            assert v == 0.0 and moved < 2.0 * 2.0 + 2.0**2 / (2 * 0.5) + 0.5, moved
            assert _speed_of(run, 3, 50.0) > 0.5  # restarted, it commands again
        else:
            assert v > 0.5 and moved > 15.0
