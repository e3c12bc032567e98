"""`AuvAgent.next_timer_at`: a host that calls `on_timer` only then misses nothing.

The live node sleeps until the agent's next deadline instead of polling it,
and the in-process runner skips agents that are not due, so every call of
`on_timer` before that deadline must be a no-op. Run real missions (an
election, a hunt, the leader's failure and a new election), call every live
agent's timer at every world tick as well, and check each early call.
"""

from __future__ import annotations

import math

import pytest

from agents.auv import AuvAgent
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.sim.runner import InProcessRun


def _visible(agent: AuvAgent) -> tuple[object, ...]:
    r = agent.raft
    return (r.role, r.term, r.leader_id, r.next_deadline, agent.next_timer_at)


@pytest.mark.parametrize(("scenario", "terms"), [("table1.toml", 1), ("table5.toml", 2)])
def test_on_timer_before_next_timer_at_does_nothing(scenario: str, terms: int) -> None:
    run = InProcessRun(load_scenario(CONFIGS / scenario), "proposed", 3, 90.0)
    early = due = 0
    while True:
        t = run.world.t
        for aid, host in run.hosts.items():
            if aid in run.failed:
                continue
            agent = host.agent
            before = _visible(agent)
            out = agent.on_timer(t)
            if t < before[-1] - 1e-9:
                early += 1
                assert out == [], f"AUV{aid} had work at {t} before {before[-1]}"
                assert _visible(agent) == before
            else:
                due += 1
                host.send(out)  # what the runner would have sent at this tick
        if not run.step():
            break
    assert early > due > 0, (early, due)  # followers are due every state period only
    assert max(h.agent.raft.term for h in run.hosts.values()) >= terms  # table5: re-election


def test_a_fresh_agent_is_due_at_its_first_election_and_never_before_being_observed() -> None:
    run = InProcessRun(load_scenario(CONFIGS / "table1.toml"), "proposed", 3, 1.0)
    agent = next(iter(run.hosts.values())).agent
    assert agent.obs is None
    agent.on_timer(0.0)  # arms the consensus node's election timeout
    due = agent.next_timer_at
    assert math.isfinite(due) and due == agent.raft.next_deadline > 0.0
