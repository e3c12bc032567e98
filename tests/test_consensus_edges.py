"""The consensus node at the edges a mutation run found untested (tests/mutation/REPORT.md):
message validation at its bounds, a restore bar and a first election shorter than a
second, and what a candidate that steps down still reports."""

from __future__ import annotations

import dataclasses

import pytest

from agents.consensus import (
    FOLLOWER,
    ConsensusConfig,
    Heartbeat,
    HeartbeatAck,
    PreVoteRequest,
    RaftNode,
    VoteRequest,
    VoteResponse,
)
from agents.consensus.messages import HardState
from agents.consensus.node import MAX_TERM
from agents.task import TaskState

IDS = (1, 2, 3, 4, 5)
TASK = TaskState(t=1.0, reason="plan")


def _hb(version: int, task: TaskState | None) -> Heartbeat:
    return Heartbeat(3, 2, 2, 3, version, task)


@pytest.mark.parametrize(
    ("msg", "why"),
    [
        (_hb(0, None), None),  # version 0 names no task: proof of life only
        (_hb(0, TASK), "heartbeat_stamp"),  # a task needs a version
        (_hb(1, None), None),
        (_hb(MAX_TERM - 1, TASK), None),
        (_hb(MAX_TERM, TASK), "heartbeat_stamp"),
        (VoteRequest(3, 2, 2, MAX_TERM - 1), None),
        (VoteRequest(3, 2, 2, MAX_TERM), "request_stamp"),
        (PreVoteRequest(3, 2, 2, MAX_TERM), "request_stamp"),
        (HeartbeatAck(3, 2, True, MAX_TERM - 1), None),
        (HeartbeatAck(3, 2, True, MAX_TERM), "ack_stamp"),
    ],
    ids=lambda v: type(v).__name__ if not isinstance(v, str | None) else str(v),
)
def test_messages_are_validated_at_the_bounds_of_their_stamps(msg, why) -> None:
    n = RaftNode(1, IDS, ConsensusConfig(), seed=1)
    n.tick(0.0)
    n.receive(msg, 0.1)
    assert dict(n.rejected) == ({} if why is None else {why: 1})


def test_a_node_restored_with_a_short_timeout_is_barred_for_that_timeout() -> None:
    cfg = ConsensusConfig(election_timeout_min_s=0.5, election_timeout_max_s=1.0)
    n = RaftNode(1, IDS, cfg, seed=1, hard_state=HardState(2, None, 0, 0, None))
    n.tick(0.0)
    assert n.receive(VoteRequest(3, 2, 0, 0), 0.4) == []  # barred: min timeout, not 1 s
    assert (n.term, n.voted_for) == (2, None)
    (late,) = n.receive(VoteRequest(3, 2, 0, 0), 0.6)
    assert late.msg == VoteResponse(3, 1, True)


def test_a_fresh_node_polls_within_a_short_first_election_window() -> None:
    cfg = dataclasses.replace(ConsensusConfig(), first_election_max_s=0.5)
    deadlines = []
    for seed in range(8):
        n = RaftNode(1, IDS, cfg, seed=seed)
        assert n.tick(0.0) == []  # not at once: at a time drawn in the window
        deadlines.append(n.next_deadline)
        assert n.tick(n.next_deadline)  # the poll
    assert all(0.0 < d < 0.5 for d in deadlines) and len(set(deadlines)) == 8


def test_a_candidate_that_steps_down_counts_no_votes() -> None:
    n = RaftNode(1, IDS, ConsensusConfig(prevote=False), seed=1)
    n.tick(0.0)
    n.tick(n.next_deadline)  # stands at once without PreVote
    n.receive(VoteResponse(1, 2, True), n.next_deadline - 0.01)
    assert n.votes_granted == 2
    n.receive(Heartbeat(4, 3, 3, 4, 1, TASK), n.next_deadline - 0.01)
    assert (n.role, n.term, n.leader_id, n.votes_granted) == (FOLLOWER, 4, 3, 0)
