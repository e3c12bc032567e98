"""After standing aside for an earlier rank, a hinted follower is no longer hinted.

Standing aside ends the hint (`_on_prevote_request`): the node waits a full election
timeout, as after granting a vote, and when that timer fires its poll is an ordinary one,
which concludes as soon as a majority grants it instead of waiting out the hint's confirm
time (a mutation run found no test telling the two apart: tests/mutation/REPORT.md).
"""

from __future__ import annotations

from agents.consensus import (
    CANDIDATE,
    FOLLOWER,
    ConsensusConfig,
    Heartbeat,
    PreVoteRequest,
    PreVoteResponse,
    RaftNode,
)

IDS = (1, 2, 3, 4, 5)
CFG = ConsensusConfig()


def test_a_poll_after_standing_aside_concludes_without_the_confirm_wait() -> None:
    n = RaftNode(4, IDS, CFG, seed=1)
    n.receive(Heartbeat(3, 2, 2, 3, 1, None), 0.0)
    assert (n.role, n.leader_id) == (FOLLOWER, 2)
    n.peer_lost(2, 0.2)  # the leader's token vanished: a hint
    (resp,) = n.receive(PreVoteRequest(4, 1, 3, 1), 0.21)  # an earlier rank polls
    assert resp.msg.granted  # granted, and this node stands aside
    t = n.next_deadline
    assert t >= 0.21 + CFG.election_timeout_min_s
    n.tick(t)  # its own timer: an ordinary poll now
    assert n.pre_candidate
    for voter in (3, 5):  # a majority with its own
        n.receive(PreVoteResponse(3, voter, True, 4), t)
    assert n.role == CANDIDATE and n.term == 4  # at once: no confirm time to wait out


def test_a_poll_refused_by_a_majority_is_over_and_starts_no_election() -> None:
    n = RaftNode(1, IDS, CFG, seed=1)
    n.tick(0.0)
    t = n.next_deadline
    n.tick(t)
    assert n.pre_candidate
    for voter in (2, 3):
        n.receive(PreVoteResponse(0, voter, False, 1), t)
    assert n.pre_candidate  # two refusals of five: not lost yet
    n.receive(PreVoteResponse(0, 4, False, 1), t)  # a majority refused
    assert n.pre_candidate is False and n.role == FOLLOWER
    n.tick(t + 0.01)  # nothing until its timer fires again: no candidacy on a lost poll
    assert (n.role, n.term, n.elections_started) == (FOLLOWER, 0, 0)


def _hinted_poller() -> tuple[RaftNode, float]:
    """Node 1, first in rank after leader 2's token vanished at 1.0 s, polling at once."""
    n = RaftNode(1, IDS, CFG, seed=1)
    n.receive(Heartbeat(3, 2, 2, 3, 1, None), 0.9)
    n.peer_lost(2, 1.0)
    assert n.pre_candidate  # rank 0: its poll is due at the hint
    return n, 1.0 + CFG.peer_lost_confirm_s  # the round trip reported is 0


def test_a_hinted_poll_won_at_its_confirm_instant_stands_at_once() -> None:
    """The confirm time is the earliest a hinted poll may conclude, not a time it must
    pass: the grant that completes the majority at that instant starts the candidacy
    and its vote requests go out with the answer, not on a later tick."""
    n, confirm = _hinted_poller()
    n.receive(PreVoteResponse(3, 3, True, 4), confirm)
    out = n.receive(PreVoteResponse(3, 4, True, 4), confirm)
    assert n.role == CANDIDATE and n.term == 4
    assert [(e.to, type(e.msg).__name__) for e in out] == [(None, "VoteRequest")]
    # the control: a majority a microsecond earlier waits for the confirm instant
    early, confirm = _hinted_poller()
    early.receive(PreVoteResponse(3, 3, True, 4), confirm - 1e-6)
    assert early.receive(PreVoteResponse(3, 4, True, 4), confirm - 1e-6) == []
    assert early.role == FOLLOWER and early.next_deadline == confirm
