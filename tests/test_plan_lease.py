"""An AUV cut off from the majority stops hunting on the last plan (agent.plan_lease_elections).

Before, every AUV kept following the last agreed plan for as long as it was cut
off: a minority that could never hear a leader again went on to slots nobody kept
current. Now it holds where it is once the lease (3 election timeouts after it last
stood in a quorum) runs out, and hunts again as soon as it hears a leader. A
failover keeps everyone going, and without re-election (method no-consensus, the
paper's Table 6 baseline) followers keep their assignment as before.
"""

from __future__ import annotations

from typing import Any

import pytest

from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import agent_params
from swarm.sim.runner import InProcessRun
from tests.live_swarm import SCENARIO

SPLIT_AT_S, HEAL_AT_S = 30.0, 70.0
SPLIT = [
    {"at_s": SPLIT_AT_S, "action": "partition", "groups": [[1, 2], [3, 4, 5]]},
    {"at_s": HEAL_AT_S, "action": "heal"},
]


def _speeds(overrides: dict[str, Any], method: str, at: list[float]) -> list[list[float]]:
    """Each AUV's speed at each time of `at` (sim s), in id order."""
    run = InProcessRun(load_scenario(SCENARIO, overrides), method, 1, until_s=max(at) + 0.5)
    out = []
    for t in at:
        while run.world.t < t - 1e-9 and run.step():
            pass
        out.append([float(v) for v in run.world.v])
    return out


def test_the_lease_is_counted_in_election_timeouts() -> None:
    s = load_scenario(SCENARIO).config
    p = agent_params(s, 1, "proposed", 1, False)
    assert p.plan_lease_s == pytest.approx(3.0 * s.consensus.election_timeout_max_s)
    off = load_scenario(SCENARIO, {"agent": {"plan_lease_elections": 0.0}}).config
    assert agent_params(off, 1, "proposed", 1, False).plan_lease_s == float("inf")


def test_a_minority_holds_once_its_plan_lapses_and_hunts_again_when_healed() -> None:
    consensus = load_scenario(SCENARIO).config.consensus
    lease_s = 3.0 * consensus.election_timeout_max_s
    # The two stop standing in a quorum election_timeout_min_s after the last heartbeat
    # they heard; braking from 2 m/s at 0.5 m/s^2 takes 4 s.
    lapsed_at = SPLIT_AT_S + consensus.election_timeout_min_s + lease_s
    times = [29.0, lapsed_at - 1.0, lapsed_at + 4.0 + 2.0, 80.0]
    before, leased, still, healed = _speeds({"faults": SPLIT}, "proposed", times)
    assert min(before) > 1.5  # all under way before the split
    assert min(leased[:2]) > 1.5  # within the lease the two keep to the plan
    assert still[0] == still[1] == 0.0  # past it they hold
    assert min(still[2:]) > 1.5  # the three hunt on
    assert min(healed[:2]) > 1.0  # healed, the two hear the leader and hunt again


def test_with_the_lease_off_the_minority_drives_on_the_last_plan() -> None:
    overrides = {"faults": SPLIT, "agent": {"plan_lease_elections": 0.0}}
    (still,) = _speeds(overrides, "proposed", [50.0])
    assert min(still[:2]) > 1.5


def test_without_re_election_followers_keep_their_assignment_after_the_leader_fails() -> None:
    """Table 6's baseline: the leader fails at 30 s and nobody is elected again."""
    failures = [{"at_s": 30.0, "who": "leader"}]
    (late,) = _speeds({"failures": failures}, "no-consensus", [50.0])
    assert sorted(late, reverse=True)[3] > 1.5  # the four survivors drive on
