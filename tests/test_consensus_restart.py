"""Restart safety and message validation of the consensus node (issue: restart-safe Raft).

Each case is a sentence of the rule it checks, driven by hand-made messages as in
test_consensus_rules.py.
"""

from __future__ import annotations

import pytest

from agents.consensus import (
    FOLLOWER,
    LEADER,
    MAX_TERM,
    ConsensusConfig,
    HardState,
    Heartbeat,
    HeartbeatAck,
    PreVoteRequest,
    PreVoteResponse,
    RaftNode,
    VoteRequest,
    VoteResponse,
)
from agents.task import TaskState

IDS3 = (1, 2, 3)
IDS5 = (1, 2, 3, 4, 5)
CFG = ConsensusConfig()
LATE = 100.0


def plan(name: str) -> TaskState:
    return TaskState(reason=name)


def stand(node: RaftNode, now: float, voters: tuple[int, ...]) -> VoteRequest:
    """Time `node` out and let `voters` grant its pre-vote poll: it stands as a candidate."""
    node.tick(now)
    node.tick(now + CFG.election_timeout_max_s)
    t = now + CFG.election_timeout_max_s
    out: list = []
    for v in voters:
        out = node.receive(PreVoteResponse(node.term, v, True, node.term + 1), t)
    (req,) = [e.msg for e in out if isinstance(e.msg, VoteRequest)]
    return req


def two_leaders_after_restart(persisted: bool) -> tuple[RaftNode, RaftNode]:
    """A and B stand in term 1; C votes for A, restarts, then gets B's retried request."""
    a, b, c = (RaftNode(i, IDS3, CFG, seed=i) for i in IDS3)
    c.tick(0.0)
    req_a = stand(a, 0.0, voters=(3,))
    req_b = stand(b, 0.0, voters=(3,))
    assert req_a.term == req_b.term == 1
    t = LATE
    (vote,) = c.receive(req_a, t)
    assert vote.msg.granted
    a.receive(vote.msg, t)
    assert a.role == LEADER and a.term == 1
    # C's process dies and comes back: with its state file, or without one.
    saved = c.hard_state
    c = RaftNode(3, IDS3, CFG, seed=33, hard_state=saved if persisted else None)
    c.tick(t + 0.1)
    # B retries its term-1 request after C's restart bar (if any) has passed.
    t2 = t + 0.1 + CFG.election_timeout_max_s
    for e in c.receive(req_b, t2):
        b.receive(e.msg, t2)
    return a, b


def test_restart_without_state_elects_two_leaders_in_one_term() -> None:
    """The bug: a process that forgets its vote votes twice in term 1."""
    a, b = two_leaders_after_restart(persisted=False)
    assert a.role == b.role == LEADER and a.term == b.term == 1
    a.propose(plan("A's"), LATE + 5)
    b.propose(plan("B's"), LATE + 5)
    assert (a.task_term, a.task_version) == (b.task_term, b.task_version) == (1, 2)
    assert a.task != b.task  # one stamp, two plans


def test_restart_from_hard_state_keeps_the_vote() -> None:
    a, b = two_leaders_after_restart(persisted=True)
    assert a.role == LEADER and b.role != LEADER


def test_hard_state_round_trips() -> None:
    n = RaftNode(1, IDS5, CFG, seed=0)
    n.receive(Heartbeat(2, 4, 4, 2, 3, plan("p")), 0.0)
    n.receive(VoteRequest(3, 5, 2, 3), LATE)
    hs = n.hard_state
    assert hs == HardState(term=3, voted_for=5, task_term=2, task_version=3, task=plan("p"))
    assert n.hard_stamp == (3, 5, 2, 3)
    m = RaftNode(1, IDS5, CFG, seed=0, hard_state=hs)
    assert (m.term, m.voted_for, m.task_term, m.task_version, m.task) == (3, 5, 2, 3, plan("p"))
    assert m.role == FOLLOWER and m.leader_id is None


def test_restored_node_refuses_votes_for_a_lease_then_votes() -> None:
    """It may have acked a leader just before it died: that leader counts on its lease."""
    n = RaftNode(1, IDS5, CFG, seed=0, hard_state=HardState(term=2))
    n.tick(10.0)
    assert n.receive(PreVoteRequest(3, 2, 0, 0), 10.0 + 0.5) == []
    assert n.receive(VoteRequest(3, 2, 0, 0), 10.0 + 0.5) == [] and n.term == 2
    later = 10.0 + CFG.election_timeout_min_s
    (resp,) = n.receive(VoteRequest(3, 2, 0, 0), later)
    assert resp.msg.granted and n.voted_for == 2


def test_node_that_lost_its_state_waits_a_full_election_timeout() -> None:
    """Raft's rule for a lost disk: no vote and no campaign for election_timeout_max_s."""
    n = RaftNode(1, IDS5, CFG, seed=0, lost_state=True)
    n.tick(10.0)
    assert n.next_deadline >= 10.0 + CFG.election_timeout_max_s
    barred = 10.0 + CFG.election_timeout_max_s - 0.01
    assert n.tick(barred) == []
    assert n.receive(PreVoteRequest(1, 2, 0, 0), barred) == []
    n.receive(Heartbeat(4, 3, 3, 4, 1, None), barred)  # learns the term: harmless
    (resp,) = n.receive(VoteRequest(4, 2, 3, 0), barred)
    assert not resp.msg.granted and n.voted_for is None
    after = barred + CFG.election_timeout_min_s  # bar and the heard leader's lease both over
    (resp,) = n.receive(VoteRequest(5, 2, 4, 1), after)
    assert resp.msg.granted


def test_leader_dates_acks_by_heartbeat_send_time() -> None:
    """A lease ends election_timeout_min_s after the acknowledged heartbeat left."""
    n = RaftNode(1, IDS3, CFG, seed=0)
    stand(n, 0.0, voters=(2,))
    t = CFG.election_timeout_max_s
    (hb,) = n.receive(VoteResponse(1, 2, True), t)
    assert n.role == LEADER and hb.msg.sent_at == t
    n.receive(HeartbeatAck(1, 2, True, 1, hb.msg.sent_at), t + 0.9)  # a slow round trip
    assert n.lease_expiry == pytest.approx(t + CFG.election_timeout_min_s)
    assert n.has_quorum
    n.tick(t + CFG.election_timeout_min_s + 0.01)
    assert not n.has_quorum


def test_ack_of_a_heartbeat_never_sent_is_rejected() -> None:
    n = RaftNode(1, IDS3, CFG, seed=0)
    stand(n, 0.0, voters=(2,))
    t = CFG.election_timeout_max_s
    n.receive(VoteResponse(1, 2, True), t)
    n.receive(HeartbeatAck(1, 2, True, 1, t + 50.0), t + 0.1)  # sent in the future
    n.receive(HeartbeatAck(1, 2, True, 99, t), t + 0.1)  # a version never written
    assert n.rejected["ack_from_future"] == 2
    # The vote is the only acknowledgement: the lease runs from the campaign, not from t + 50.
    assert n.acked_version == 0 and n.lease_expiry <= t + CFG.election_timeout_min_s


# --- forged or absurd messages ------------------------------------------------------
def follower(term: int = 3, leader: int = 2) -> RaftNode:
    n = RaftNode(1, IDS5, CFG, seed=0)
    n.receive(Heartbeat(term, leader, leader, term, 1, plan("real 1")), 0.0)
    return n


def test_forged_heartbeat_task_term_is_dropped_and_the_real_leader_still_followed() -> None:
    n = follower()
    assert n.receive(Heartbeat(3, 4, 4, 99, 1, plan("forged")), 0.1) == []
    assert n.rejected["heartbeat_stamp"] == 1
    assert (n.task_term, n.task_version, n.leader_id) == (3, 1, 2)
    n.receive(Heartbeat(3, 2, 2, 3, 2, plan("real 2")), 0.2)
    assert n.task == plan("real 2")
    # An honest candidate of the next term is still granted, once the lease is over.
    (resp,) = n.receive(VoteRequest(4, 5, 3, 2), LATE)
    assert resp.msg.granted


def test_heartbeat_whose_leader_is_not_its_sender_is_dropped() -> None:
    n = follower()
    assert n.receive(Heartbeat(3, 4, 2, 3, 5, plan("x")), 0.1) == []
    assert n.rejected["heartbeat_stamp"] == 1 and n.task_version == 1


@pytest.mark.parametrize(
    "req",
    [VoteRequest(4, 5, 4, 1), VoteRequest(4, 5, 9, 1), PreVoteRequest(4, 5, 7, 0)],
    ids=["stamp of its own term", "stamp from the future", "pre-vote from the future"],
)
def test_request_with_a_stamp_not_older_than_its_term_is_dropped(req: object) -> None:
    n = follower()
    assert n.receive(req, LATE) == []
    assert n.rejected["request_stamp"] == 1 and n.term == 3 and n.voted_for is None


@pytest.mark.parametrize("term", [MAX_TERM, 2**64 - 1])
def test_huge_term_is_not_adopted_and_the_node_still_campaigns(term: int) -> None:
    n = RaftNode(1, IDS5, CFG, seed=0)
    n.tick(0.0)
    assert n.receive(VoteResponse(term, 2, False), 0.1) == []
    assert n.rejected["term_out_of_range"] == 1 and n.term == 0
    (poll,) = n.tick(CFG.election_timeout_max_s)
    assert isinstance(poll.msg, PreVoteRequest) and poll.msg.term == 1
