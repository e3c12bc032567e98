"""Consensus in the hunt (Table 5): a new leader re-plans among the live AUVs; without, no one."""

from __future__ import annotations

from pathlib import Path

import pytest

from swarm.mission.scenario import load_scenario
from swarm.sim.runner import InProcessRun

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def run_until(method: str, until: float, seed: int = 1) -> InProcessRun:
    run = InProcessRun(load_scenario(CONFIGS / "table5.toml"), method, seed, until_s=until)
    while run.step():
        pass
    return run


@pytest.fixture(scope="module")
def proposed() -> InProcessRun:
    return run_until("proposed", 45.0)


def test_survivors_elect_a_new_leader_after_the_leader_fails(proposed):
    run = proposed
    assert len(run.failed) == 2
    leaders = run.supervisor.leaders
    assert run.failed[0] == leaders[0].leader  # the scheduled "leader" failure hit the leader
    assert len(leaders) >= 2
    new = leaders[-1]
    assert new.leader not in run.failed and new.term > leaders[0].term
    # Every survivor agrees on the leader and its term.
    for aid in run.live_ids():
        raft = run.hosts[aid].agent.raft
        assert raft.leader_id == new.leader and raft.term == new.term


def test_new_leader_reallocates_the_points_among_the_live_auvs(proposed):
    run = proposed
    live = set(run.live_ids())
    for aid in live:
        task = run.hosts[aid].agent.raft.task
        assert task is not None
        assert set(task.live) == live  # planned for the survivors only
        assigned = {a for a, _ in task.assignment}
        assert assigned <= live and len(task.points) == len(assigned) <= 3
        assert task.reason in ("failure", "periodic", "deviation", "membership")


def test_without_consensus_followers_keep_the_old_assignment():
    run = run_until("no-consensus", 45.0)
    assert len(run.failed) == 2
    assert len(run.supervisor.leaders) == 1  # nobody stood again
    before = None
    for aid in run.live_ids():
        task = run.hosts[aid].agent.raft.task
        assert task is not None
        # Still the plan made before the failures: it counts the dead as live and keeps
        # the dead leader's slot.
        assert set(run.failed) <= set(task.live)
        assert run.failed[0] in {a for a, _ in task.assignment}
        assert task.t < 20.0
        before = before or task
        assert task == before  # all hold the same, last replicated plan
