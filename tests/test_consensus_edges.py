"""The consensus node at the edges a mutation run found untested (tests/mutation/REPORT.md):
message validation at its bounds, a restore bar and a first election shorter than a
second, and what a candidate that steps down still reports."""

from __future__ import annotations

import dataclasses

import pytest

from agents.consensus import (
    CANDIDATE,
    FOLLOWER,
    LEADER,
    ConsensusConfig,
    Heartbeat,
    HeartbeatAck,
    PreVoteRequest,
    PreVoteResponse,
    RaftNode,
    VoteRequest,
    VoteResponse,
)
from agents.consensus.messages import HardState
from agents.consensus.node import MAX_TERM
from agents.task import TaskState
from tests.test_consensus_hints import _hinted_poller
from tests.test_consensus_rules import make_leader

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


# --- a campaign's flags once it is won ----------------------------------------------
def test_acknowledgements_exactly_a_window_old_no_longer_count() -> None:
    n = RaftNode(1, IDS, ConsensusConfig(), seed=1)
    make_leader(n)  # its votes are acknowledgements dated by its campaign
    won_at = n.lease_expiry - n.config.election_timeout_min_s
    n.tick(won_at + n.config.election_timeout_min_s - 1e-6)
    assert n.role == LEADER and n.has_quorum
    n.tick(won_at + n.config.election_timeout_min_s)  # CheckQuorum: none left in the window
    assert n.role == FOLLOWER


def test_a_candidate_and_a_leader_are_no_longer_polling() -> None:
    n = RaftNode(1, IDS, ConsensusConfig(), seed=1)
    n.tick(0.0)
    t = n.next_deadline
    n.tick(t)
    for v in (2, 3):
        n.receive(PreVoteResponse(0, v, True, 1), t)
    assert n.role == CANDIDATE and not n.pre_candidate
    assert (n.leader_id, n.elections_started, n.term) == (None, 1, 1)  # one term opened
    retry = n.tick(t + n.config.vote_retry_s)  # unanswered: asked again for votes, not pre-votes
    assert retry and {type(e.msg) for e in retry} == {VoteRequest}
    for v in (2, 3):
        n.receive(VoteResponse(1, v, True), t + n.config.vote_retry_s)
    assert n.role == LEADER and not n.pre_candidate


def _stand_on_a_hint() -> tuple[RaftNode, float]:
    """Node 1 polls on leader 2's lost token and stands once the confirm time is up."""
    n, confirm = _hinted_poller()
    for v in (3, 4):
        n.receive(PreVoteResponse(3, v, True, 4), confirm)
    assert n.role == CANDIDATE and n.term == 4
    return n, confirm


def _polls_at_once_when_next_it_polls(n: RaftNode) -> None:
    """Run the node's timers to its next poll; a majority then makes it stand at once."""
    while not n.pre_candidate:
        t = n.next_deadline
        n.tick(t)
    term = n.term
    for v in (3, 4):
        n.receive(PreVoteResponse(term, v, True, term + 1), t)
    assert n.role == CANDIDATE and n.term == term + 1  # no confirm time: the hint is over


def test_a_candidacy_ends_the_hint_so_a_later_poll_does_not_wait() -> None:
    n, _ = _stand_on_a_hint()  # then no votes come: the candidacy times out
    _polls_at_once_when_next_it_polls(n)


def test_a_leadership_ends_the_hint_so_a_poll_after_stepping_down_does_not_wait() -> None:
    n, confirm = _stand_on_a_hint()
    for v in (3, 4):
        n.receive(VoteResponse(4, v, True), confirm)
    assert n.role == LEADER
    while n.role == LEADER:  # no acknowledgement ever comes: CheckQuorum steps it down
        n.tick(n.next_deadline)
    _polls_at_once_when_next_it_polls(n)
