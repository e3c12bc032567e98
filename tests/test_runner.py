"""In-process runner: end to end on every scenario, deterministic per seed, messages only."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.mission.scenario import load_scenario
from swarm.sim.runner import InProcessRun, run_scenario

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
REQUIRED = {
    "scenario",
    "method",
    "seed",
    "success",
    "capture_time_s",
    "travel_distance_m",
    "turning_cost_rad",
    "min_separation_m",
    "collisions",
    "sim_time_s",
    "wall_time_s",
}


def strip_wall(d: dict) -> dict:
    return {k: v for k, v in d.items() if k != "wall_time_s"}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["table1", "table3", "table5", "table7"])
def test_tracking_hunt_runs_to_an_end_on_every_scenario(name):
    loaded = load_scenario(CONFIGS / f"{name}.toml")
    r = run_scenario(loaded, method="tracking").to_json()
    assert set(r) >= REQUIRED
    assert r["outcome"] in ("encircled", "target_escaped", "timeout")
    assert r["sim_time_s"] > 10.0
    assert r["travel_distance_m"] > 100.0  # the AUVs moved on their commands
    if r["success"]:
        assert r["capture_time_s"] == pytest.approx(r["sim_time_s"])
    else:
        assert r["capture_time_s"] is None
    json.dumps(r)  # JSON-serialisable


def test_same_seed_same_result_bit_for_bit_and_other_seed_differs():
    loaded = load_scenario(CONFIGS / "table5.toml")
    a = run_scenario(loaded, method="proposed", seed=7, until_s=60).to_json()
    b = run_scenario(loaded, method="proposed", seed=7, until_s=60).to_json()
    c = run_scenario(loaded, method="proposed", seed=8, until_s=60).to_json()
    assert json.dumps(strip_wall(a)) == json.dumps(strip_wall(b))
    assert strip_wall(a) != strip_wall(c)


def test_agents_only_know_what_messages_tell_them():
    """With every inter-AUV message lost, no leader can ever be elected and no plan replicated."""
    loaded = load_scenario(CONFIGS / "table1.toml", overrides={"network": {"loss": 1.0}})
    run = InProcessRun(loaded, method="proposed", until_s=30)
    while run.step():
        pass
    assert run.leader() is None
    for host in run.hosts.values():
        assert host.agent.raft.task is None
        assert host.agent.neighbours == {}  # never heard another AUV
    assert run.hub.stats["dropped_fault"] > 0
    # ...but the world still talked to them: every AUV got observations and sent commands.
    assert all(n > 0 for n in run.world_host.commands_received.values())
    assert len(run.world_host.commands_received) == 5


def test_scheduled_failures_stop_a_vehicle_and_its_messages():
    loaded = load_scenario(CONFIGS / "table5.toml")
    run = InProcessRun(loaded, method="proposed", until_s=40)
    while run.step():
        pass
    assert len(run.failed) == 2
    first = run.failed[0]
    kinds = [e.kind for e in run.events]
    assert "failure" in kinds
    sent_before = run.hosts[first].sent.copy()
    for _ in range(20):
        run.finished = False
        run.until_s = 1e9
        run.step()
    assert run.hosts[first].sent == sent_before  # a failed AUV answers nothing


def test_cli_sim_json_prints_exactly_one_object(capsys):
    assert (
        main(
            ["sim", str(CONFIGS / "table1.toml"), "--method", "tracking", "--until", "15", "--json"]
        )
        == 0
    )
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    d = json.loads(out[0])
    assert set(d) >= REQUIRED and d["sim_time_s"] == pytest.approx(15.0)
    assert d["method"] == "tracking" and d["scenario"] == "table1"


def test_cli_sim_table_output(capsys):
    assert main(["sim", str(CONFIGS / "table1.toml"), "--until", "5"]) == 0
    out = capsys.readouterr().out
    assert "travel distance" in out and "turning cost" in out and "success" in out


def test_a_failed_auv_is_a_hull_the_others_sense_and_plan_round():
    # AUV 1 fails 12 m ahead of AUV 2, which faces it: the sonar reports a "hull" with the
    # failed AUV's id to AUV 2 (not to the failed AUV itself).
    from swarm.mission.wiring import world_setup
    from world.simulation import World

    loaded = load_scenario(CONFIGS / "table1.toml")
    w = World(world_setup(loaded, seed=1))
    i1, i2 = w.index[1], w.index[2]
    w.x[i2], w.y[i2], w.phi[i2] = 150.0, 150.0, 0.0
    w.x[i1], w.y[i1] = 162.0, 150.0
    assert not any(c[0] == "hull" for s in w.sense() for c in s.contacts)
    w.fail(1, 0.0)
    sensed = {s.auv_id: s for s in w.sense()}
    hulls = [c for c in sensed[2].contacts if c[0] == "hull"]
    assert len(hulls) == 1 and hulls[0][1] == 1
    assert hulls[0][2] == pytest.approx(162.0, abs=2.0)
    assert not any(c[0] == "hull" for c in sensed[1].contacts)


def test_states_fanned_out_to_every_auv_give_the_run_one_by_one_deliveries_give():
    """The hub's fan-out of peer messages (`AuvHost.peer_msg_to_many`) changes nothing,
    with loss, duplicates, jitter and scheduled failures on the way."""
    network = {"loss": 0.1, "duplicate": 0.1, "jitter_s": 0.02, "latency_s": 0.01}
    loaded = load_scenario(CONFIGS / "table5.toml", overrides={"network": network})
    results = []
    for fan_out in (True, False):
        run = InProcessRun(loaded, method="proposed", until_s=45)
        if not fan_out:
            run.hub._fan_outs.clear()  # noqa: SLF001 - the plain path, to compare with
        out = strip_wall(run.run().to_json())
        out["drops"] = [sorted(h.drops.items()) for h in run.hosts.values()]
        out["fanned_keys"] = sum(v is not None for v in run.hub._fan_out_cache.values())  # noqa: SLF001
        results.append(out)
    assert results[0]["fanned_keys"] > 0 and results[1]["fanned_keys"] == 0
    del results[0]["fanned_keys"], results[1]["fanned_keys"]
    assert results[0] == results[1]
    assert results[0]["messages"]["hub_dropped_fault"] > 0 and len(results[0]["failed_auvs"]) == 2
