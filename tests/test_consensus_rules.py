"""One test per Raft election / term-handling rule, after etcd's raft_paper_test.go.

Single nodes are driven by hand-made messages; cluster-level rules (PreVote,
CheckQuorum, losing the majority) use a tiny virtual-clock network below.
"""

from __future__ import annotations

import heapq

import pytest

from agents.consensus import (
    CANDIDATE,
    FOLLOWER,
    LEADER,
    ConsensusConfig,
    Envelope,
    Heartbeat,
    HeartbeatAck,
    PreVoteRequest,
    PreVoteResponse,
    RaftNode,
    VoteRequest,
    VoteResponse,
)
from agents.task import TaskState

IDS = (1, 2, 3, 4, 5)
CFG = ConsensusConfig()
LATE = 100.0  # a time after any election timeout


def task(n: int) -> TaskState:
    return TaskState(t=float(n), reason=f"plan {n}")


def sent(envs: list[Envelope], kind: type) -> list[Envelope]:
    return [e for e in envs if isinstance(e.msg, kind)]


def make_leader(node: RaftNode, now: float = 0.0) -> list[Envelope]:
    """Drive `node` through PreVote and a vote to leadership by hand."""
    out = node.tick(now)  # arms the timer
    out = node.tick(now + CFG.election_timeout_max_s)
    t = now + CFG.election_timeout_max_s
    if node.config.prevote:
        polled = node.term + 1
        for p in node.members[1 : node.quorum_size]:
            out = node.receive(PreVoteResponse(node.term, p, True, polled), t)
    term = node.term
    for p in node.members[1 : node.quorum_size]:
        out = node.receive(VoteResponse(term, p, True), t)
    assert node.role == LEADER
    return out


def follower_of(leader: int, term: int, node_id: int = 1, now: float = 0.0) -> RaftNode:
    n = RaftNode(node_id, IDS, CFG, seed=1)
    n.receive(Heartbeat(term, leader, leader, term, 1, task(0)), now)
    assert n.role == FOLLOWER and n.leader_id == leader
    return n


# --- terms ---------------------------------------------------------------------------
def test_start_as_follower() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    assert (n.role, n.term, n.leader_id, n.task, n.has_quorum) == (FOLLOWER, 0, None, None, False)


@pytest.mark.parametrize("role", [FOLLOWER, CANDIDATE, LEADER])
def test_higher_term_adopted_from_any_message(role: str) -> None:
    n = RaftNode(1, IDS, ConsensusConfig(prevote=False), seed=0)
    if role == CANDIDATE:
        n.tick(0.0)
        n.tick(LATE)
    elif role == LEADER:
        make_leader(n)
    assert n.role == role
    before = n.term
    n.receive(VoteResponse(before + 5, 2, False), LATE + 1)
    assert n.term == before + 5
    assert n.role == FOLLOWER and n.leader_id is None and n.voted_for is None


def test_higher_term_heartbeat_names_the_new_leader() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.receive(Heartbeat(4, 3, 3, 4, 2, task(2)), 1.0)
    assert (n.term, n.role, n.leader_id, n.task, n.task_version) == (4, FOLLOWER, 3, task(2), 2)


def test_prevote_request_does_not_bump_receiver_term() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.tick(0.0)
    out = n.receive(PreVoteRequest(7, 2, 0, 0), LATE)
    assert n.term == 0 and n.voted_for is None
    (resp,) = sent(out, PreVoteResponse)
    assert resp.msg.granted and resp.msg.term == 0 and resp.msg.prevote_term == 7


@pytest.mark.parametrize(
    "msg",
    [
        Heartbeat(2, 3, 3, 2, 9, TaskState(reason="stale")),
        HeartbeatAck(2, 3, True, 9),
        VoteRequest(2, 3, 9, 9),
        VoteResponse(2, 3, True),
        PreVoteResponse(2, 3, True, 3),
    ],
    ids=lambda m: type(m).__name__,
)
def test_stale_messages_are_ignored(msg: object) -> None:
    n = follower_of(leader=2, term=5)
    before = (n.term, n.role, n.leader_id, n.voted_for, n.task, n.task_version)
    out = n.receive(msg, 0.5)
    assert (n.term, n.role, n.leader_id, n.voted_for, n.task, n.task_version) == before
    for e in out:  # answers only tell the stale sender our newer term
        assert e.msg.term == 5 and not getattr(e.msg, "granted", getattr(e.msg, "ok", False))


def test_stale_leader_is_told_the_newer_term() -> None:
    n = follower_of(leader=2, term=5)
    (ack,) = n.receive(Heartbeat(3, 4, 4, 3, 1, None), 0.5)
    assert ack.to == 4 and ack.msg == HeartbeatAck(5, 1, False, 1)


def test_stale_candidate_is_told_the_newer_term_and_no_one_else() -> None:
    """A vote request of an older term (a valid one: its stamp predates its term) is
    refused to its sender alone, with the voter's term, so that it steps down."""
    n = follower_of(leader=2, term=5)
    out = n.receive(VoteRequest(3, 4, 2, 1), 0.5)
    assert out == [Envelope(4, VoteResponse(5, 1, False))]
    assert (n.term, n.leader_id, n.voted_for) == (5, 2, None)


# --- elections -----------------------------------------------------------------------
def test_follower_polls_prevotes_on_timeout_without_bumping_term() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.tick(0.0)
    assert n.tick(n.election_timeout * 0.99) == []
    (req,) = n.tick(CFG.election_timeout_max_s)
    assert req.to is None and req.msg == PreVoteRequest(1, 1, 0, 0)
    assert n.term == 0 and n.role == FOLLOWER and n.pre_candidate


def test_prevote_majority_starts_real_election() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.tick(0.0)
    n.tick(LATE)
    assert n.receive(PreVoteResponse(0, 2, True, 1), LATE) == []
    (req,) = n.receive(PreVoteResponse(0, 3, True, 1), LATE)
    assert n.role == CANDIDATE and n.term == 1 and n.voted_for == 1
    assert req.to is None and req.msg == VoteRequest(1, 1, 0, 0)


def test_without_prevote_timeout_starts_election_directly() -> None:
    n = RaftNode(1, IDS, ConsensusConfig(prevote=False), seed=0)
    n.tick(0.0)
    (req,) = n.tick(LATE)
    assert n.role == CANDIDATE and n.term == 1 and n.votes_granted == 1
    assert req.msg == VoteRequest(1, 1, 0, 0)


def test_candidate_starts_new_election_after_timeout() -> None:
    n = RaftNode(1, IDS, ConsensusConfig(prevote=False), seed=0)
    n.tick(0.0)
    n.tick(10.0)
    assert (n.role, n.term) == (CANDIDATE, 1)
    n.tick(10.0 + CFG.election_timeout_max_s)
    assert (n.role, n.term) == (CANDIDATE, 2)


@pytest.mark.parametrize(
    ("size", "grants", "rejects", "role"),
    [
        (1, (), (), LEADER),
        (3, (2,), (), LEADER),
        (3, (), (2, 3), FOLLOWER),
        (3, (), (2,), CANDIDATE),
        (5, (2, 3), (), LEADER),
        (5, (2,), (3,), CANDIDATE),
        (5, (2,), (3, 4, 5), FOLLOWER),
    ],
)
def test_majority_of_configured_members_wins(
    size: int, grants: tuple[int, ...], rejects: tuple[int, ...], role: str
) -> None:
    members = tuple(range(1, size + 1))
    n = RaftNode(1, members, ConsensusConfig(prevote=False), seed=0)
    n.tick(0.0)
    n.tick(LATE)
    for p in grants:
        n.receive(VoteResponse(1, p, True), LATE)
    for p in rejects:
        n.receive(VoteResponse(1, p, False), LATE)
    assert n.role == role and n.term == 1


def test_duplicate_vote_counts_once() -> None:
    n = RaftNode(1, IDS, ConsensusConfig(prevote=False), seed=0)
    n.tick(0.0)
    n.tick(LATE)
    for _ in range(3):
        n.receive(VoteResponse(1, 2, True), LATE)
    assert n.role == CANDIDATE and n.votes_granted == 2


def test_at_most_one_vote_per_term() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.tick(0.0)
    (a,) = n.receive(VoteRequest(1, 2, 0, 0), LATE)
    (b,) = n.receive(VoteRequest(1, 3, 0, 0), LATE)
    (again,) = n.receive(VoteRequest(1, 2, 0, 0), LATE)  # a retry gets the same answer
    assert a.msg.granted and not b.msg.granted and again.msg.granted
    assert n.voted_for == 2
    later = LATE + CFG.election_timeout_min_s  # after the lease our vote gave node 2
    (c,) = n.receive(VoteRequest(2, 3, 0, 0), later)  # a new term frees the vote
    assert c.msg.granted and n.voted_for == 3 and n.term == 2


def test_a_vote_holds_off_other_candidates_for_a_lease() -> None:
    """Our addition: the candidate counts our vote as an acknowledgement (its lease runs
    from its campaign), so for election_timeout_min_s we take no other (pre)vote request."""
    n = RaftNode(1, IDS, CFG, seed=0)
    n.tick(0.0)
    (a,) = n.receive(VoteRequest(1, 2, 0, 0), LATE)
    assert a.msg.granted
    window = CFG.election_timeout_min_s
    assert n.receive(VoteRequest(2, 3, 0, 0), LATE + window - 0.01) == [] and n.term == 1
    assert n.receive(PreVoteRequest(2, 3, 0, 0), LATE + window - 0.01) == []
    (b,) = n.receive(PreVoteRequest(2, 3, 0, 0), LATE + window)
    assert b.msg.granted


def test_a_leader_counts_its_votes_as_acknowledgements() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    make_leader(n)
    start = CFG.election_timeout_max_s  # when make_leader's candidacy began
    assert n.has_quorum
    assert n.lease_expiry == pytest.approx(start + CFG.election_timeout_min_s)
    n.tick(start + CFG.election_timeout_min_s + 0.01)  # no heartbeat acked since: CheckQuorum
    assert n.role == FOLLOWER


def test_hint_about_the_candidate_we_voted_for_starts_the_ranked_poll() -> None:
    """It may have won and died before its first heartbeat reached us."""
    n = RaftNode(3, IDS, CFG, seed=0)
    n.tick(0.0)
    (a,) = n.receive(VoteRequest(1, 2, 0, 0), LATE)
    assert a.msg.granted and n.leader_id is None
    n.peer_lost(2, LATE + 0.1)
    assert n.next_deadline == pytest.approx(LATE + 0.1 + CFG.peer_lost_rank_step_s)  # rank 1
    (b,) = n.receive(PreVoteRequest(2, 1, 0, 0), LATE + 0.11)
    assert b.msg.granted


@pytest.mark.parametrize(
    ("cand", "granted"),
    [((1, 3), True), ((1, 4), True), ((2, 1), True), ((1, 2), False), ((0, 9), False)],
)
def test_vote_only_for_up_to_date_candidate(cand: tuple[int, int], granted: bool) -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.receive(Heartbeat(1, 5, 5, 1, 3, task(3)), 0.0)  # holds stamp (1, 3)
    (resp,) = n.receive(VoteRequest(3, 2, *cand), LATE)
    assert resp.msg.granted is granted
    (pre,) = RaftNode(1, IDS, CFG).receive(PreVoteRequest(1, 2, 0, 0), LATE)
    assert pre.msg.granted  # an empty voter accepts anyone
    n2 = RaftNode(1, IDS, CFG, seed=0)
    n2.receive(Heartbeat(1, 5, 5, 1, 3, task(3)), 0.0)
    (pv,) = n2.receive(PreVoteRequest(3, 2, *cand), LATE)
    assert pv.msg.granted is granted


@pytest.mark.parametrize("term", [1, 2])
def test_candidate_steps_down_on_valid_leader(term: int) -> None:
    n = RaftNode(1, IDS, ConsensusConfig(prevote=False), seed=0)
    n.tick(0.0)
    n.tick(LATE)
    out = n.receive(Heartbeat(term, 4, 4, term, 1, task(1)), LATE)
    assert n.role == FOLLOWER and n.leader_id == 4 and n.term == term and n.task == task(1)
    assert sent(out, HeartbeatAck)[0].msg.ok


def test_candidate_ignores_heartbeat_of_older_term() -> None:
    n = RaftNode(1, IDS, ConsensusConfig(prevote=False), seed=0)
    n.tick(0.0)
    n.tick(LATE)
    n.tick(LATE + CFG.election_timeout_max_s)
    assert n.term == 2
    n.receive(Heartbeat(1, 4, 4, 1, 1, task(1)), LATE + 4)
    assert n.role == CANDIDATE and n.term == 2


def test_leader_steps_down_on_higher_term() -> None:
    """A recovered old leader reverts to follower when it hears the new leader (paper 5.1)."""
    n = RaftNode(1, IDS, CFG, seed=0)
    make_leader(n)
    n.propose(task(1), LATE)
    out = n.receive(Heartbeat(n.term + 1, 3, 3, n.term + 1, 1, task(9)), LATE + 1)
    assert n.role == FOLLOWER and n.leader_id == 3 and n.task == task(9)
    assert sent(out, HeartbeatAck)[0].msg.ok


def test_leader_steps_down_on_rejecting_ack_with_higher_term() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    make_leader(n)
    n.receive(HeartbeatAck(n.term + 2, 4, False, 0), LATE + 1)
    assert n.role == FOLLOWER and n.term == 3 and n.leader_id is None


def test_election_timeouts_spread_over_their_range() -> None:
    n = RaftNode(1, IDS, CFG, seed=3)
    samples = []
    for k in range(400):
        n.receive(Heartbeat(1, 2, 2, 1, 1, None), float(k))  # each valid heartbeat resets
        samples.append(n.election_timeout)
    lo, hi = CFG.election_timeout_min_s, CFG.election_timeout_max_s
    assert all(lo <= s < hi for s in samples)
    assert min(samples) < lo + 0.05 * (hi - lo) and max(samples) > hi - 0.05 * (hi - lo)
    # Nodes handed the same seed still draw different timeouts.
    firsts = set()
    for i in IDS:
        m = RaftNode(i, IDS, CFG, seed=7)
        m.tick(0.0)
        firsts.add(m.election_timeout)
    assert len(firsts) == len(IDS)


def test_timeout_fires_at_its_randomised_deadline() -> None:
    n = RaftNode(1, IDS, CFG, seed=5)
    n.tick(2.0)
    deadline = n.next_deadline
    assert deadline == pytest.approx(2.0 + n.election_timeout)
    assert n.tick(deadline - 1e-6) == []
    assert sent(n.tick(deadline), PreVoteRequest)


# --- leaders and the task register --------------------------------------------------
def test_new_leader_republishes_its_task_under_its_term() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.receive(Heartbeat(1, 2, 2, 1, 4, task(4)), 0.0)
    (hb,) = make_leader(n, now=1.0)
    assert n.term == 2 and (n.task_term, n.task_version, n.task) == (2, 1, task(4))
    sent_at = 1.0 + CFG.election_timeout_max_s  # when make_leader won
    assert hb.to is None and hb.msg == Heartbeat(2, 1, 1, 2, 1, task(4), sent_at)


def test_leader_broadcasts_heartbeats_with_the_task() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    make_leader(n)
    t = CFG.election_timeout_max_s
    assert n.tick(t + CFG.heartbeat_s / 2) == []
    (hb,) = n.tick(t + CFG.heartbeat_s)
    assert isinstance(hb.msg, Heartbeat) and hb.to is None and hb.msg.term == n.term


def test_propose_only_on_leader_and_bumps_version() -> None:
    f = RaftNode(2, IDS, CFG, seed=0)
    assert f.propose(task(1), 0.0) == [] and f.task is None
    n = RaftNode(1, IDS, CFG, seed=0)
    make_leader(n)
    (hb,) = n.propose(task(1), LATE)
    assert (n.task, n.task_version) == (task(1), 2)
    assert hb.msg.task == task(1) and hb.msg.task_version == 2
    n.propose(task(2), LATE)
    assert n.task_version == 3


def test_follower_never_regresses_on_reordered_heartbeat() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.receive(Heartbeat(1, 2, 2, 1, 3, task(3)), 0.0)
    (ack,) = n.receive(Heartbeat(1, 2, 2, 1, 2, task(2)), 0.1)
    assert (n.task, n.task_version) == (task(3), 3) and ack.msg.task_version == 3


def test_acks_give_leader_quorum_and_acked_version() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    make_leader(n)
    n.propose(task(1), LATE)
    assert not n.has_quorum
    n.receive(HeartbeatAck(n.term, 2, True, 2, LATE), LATE)
    assert not n.has_quorum and n.acked_version == 0
    n.receive(HeartbeatAck(n.term, 3, True, 1, LATE), LATE)
    assert n.has_quorum and n.acked_version == 1
    n.receive(HeartbeatAck(n.term, 4, True, 2, LATE), LATE)
    assert n.acked_version == 2


def test_follower_lease_ignores_vote_requests() -> None:
    """Raft 4.2.3: soon after hearing a leader, no term bump and no vote for anyone."""
    n = follower_of(leader=2, term=3)
    assert n.receive(VoteRequest(9, 4, 9, 9), 0.5) == []
    assert n.receive(PreVoteRequest(9, 4, 8, 9), 0.5) == []
    assert n.term == 3 and n.voted_for is None and n.has_quorum
    later = CFG.election_timeout_min_s + 0.01
    (resp,) = n.receive(VoteRequest(9, 4, 8, 9), later)
    assert resp.msg.granted and n.term == 9


def test_peer_lost_hint_polls_in_rank_order() -> None:
    """Lowest surviving id first, the others one rank step apart; no term bump yet."""
    n = follower_of(leader=2, term=3)
    assert n.peer_lost(4, 0.2) == [] and n.leader_id == 2  # not our leader: ignored
    out = n.peer_lost(2, 0.2)
    assert n.leader_id is None and not n.has_quorum
    assert sent(out, PreVoteRequest) and n.term == 3  # rank 0 of (1, 3, 4, 5): at once
    step = CFG.peer_lost_rank_step_s
    for node_id, rank in ((3, 1), (5, 3)):
        m = follower_of(leader=2, term=3, node_id=node_id)
        assert m.peer_lost(2, 0.2) == []
        assert m.next_deadline == pytest.approx(0.2 + rank * step)
        assert sent(m.tick(0.2 + rank * step), PreVoteRequest)
    # Ranks ignore other losses: every follower must compute the same ones.
    m = follower_of(leader=2, term=3, node_id=5)
    m.peer_lost(4, 0.1)
    m.peer_lost(2, 0.2)
    assert m.next_deadline == pytest.approx(0.2 + 3 * step)


def test_leader_reports_the_round_trip_of_a_majority() -> None:
    """Acks echo the heartbeat's send time; the next heartbeat carries the smoothed round trip
    within which a majority answers (with two followers heard, the slower of them)."""
    lead = RaftNode(1, IDS, CFG, seed=1)
    make_leader(lead)
    t = CFG.election_timeout_max_s
    lead.receive(HeartbeatAck(lead.term, 2, True, 1, t), t + 0.010)
    lead.receive(HeartbeatAck(lead.term, 3, True, 1, t), t + 0.300)
    (hb,) = lead.propose(task(1), t + 0.3)
    assert hb.msg.round_trip_s == pytest.approx(0.3)
    # Smoothed (1/8 per ack): one fast ack moves the estimate an eighth of the way.
    lead.receive(HeartbeatAck(lead.term, 3, True, 1, t + 0.3), t + 0.310)
    (hb,) = lead.propose(task(2), t + 0.31)
    assert hb.msg.round_trip_s == pytest.approx(0.3 + (0.01 - 0.3) / 8)
    # A follower silent for a lease window no longer counts.
    late = t + 0.3 + CFG.election_timeout_min_s + 0.01
    lead.receive(HeartbeatAck(lead.term, 2, True, 1, late - 0.001), late)
    (hb,) = lead.propose(task(3), late)
    assert hb.msg.round_trip_s == pytest.approx(0.01 + (0.001 - 0.01) / 8)


def test_one_slow_follower_does_not_stretch_the_reported_round_trip() -> None:
    """A follower busy starting up (slow acks) is outside the majority's round trip."""
    lead = RaftNode(1, IDS, CFG, seed=1)
    make_leader(lead)
    t = CFG.election_timeout_max_s
    for p, rtt in ((2, 0.002), (3, 0.003), (4, 0.004), (5, 0.050)):
        lead.receive(HeartbeatAck(lead.term, p, True, 1, t), t + rtt)
    (hb,) = lead.propose(task(1), t + 0.05)
    assert hb.msg.round_trip_s == pytest.approx(0.003)  # 2 of 4 followers: the quorum of 5


def test_hint_ranks_skip_a_peer_that_just_restarted() -> None:
    """A restarted peer cannot poll during its restart bar: the ranks do not wait for it."""
    step = CFG.peer_lost_rank_step_s
    m = follower_of(leader=2, term=3, node_id=4)  # ranks among (1, 3, 4, 5): 2
    m.peer_joined(1, 0.1)
    m.peer_joined(9, 0.1)  # not a member: ignored
    m.peer_lost(2, 0.2)
    assert m.next_deadline == pytest.approx(0.2 + 1 * step)
    later = follower_of(leader=2, term=3, node_id=4)
    later.peer_joined(1, 0.1)
    t = 0.1 + CFG.election_timeout_max_s  # long enough ago: counted again
    later.receive(Heartbeat(3, 2, 2, 3, 1, task(0)), t - 0.05)
    later.peer_lost(2, t)
    assert later.next_deadline == pytest.approx(t + 2 * step)


def test_hint_ranks_and_confirm_grow_with_the_reported_round_trip() -> None:
    rtt = 0.4
    m = RaftNode(3, IDS, CFG, seed=1)
    m.receive(Heartbeat(3, 2, 2, 3, 1, task(0), 0.0, rtt), 0.0)
    m.peer_lost(2, 0.2)
    assert m.next_deadline == pytest.approx(0.2 + (CFG.peer_lost_rank_step_s + rtt))
    n = RaftNode(1, IDS, CFG, seed=1)
    n.receive(Heartbeat(3, 2, 2, 3, 1, task(0), 0.0, rtt), 0.0)
    n.peer_lost(2, 0.2)
    n.receive(PreVoteResponse(3, 3, True, 4), 0.3)
    n.receive(PreVoteResponse(3, 4, True, 4), 0.3)
    assert n.next_deadline == pytest.approx(0.2 + CFG.peer_lost_confirm_s + rtt)


def test_heartbeat_in_flight_at_the_hint_restores_no_lease() -> None:
    """The dead leader's last heartbeats can land after its token vanished (injected latency
    and jitter delay messages, not liveliness): within half a round trip of the hint they
    carry their task state but not the lease, so this node still answers the survivors."""
    rtt = 0.4
    n = RaftNode(3, IDS, CFG, seed=1)
    n.receive(Heartbeat(3, 2, 2, 3, 1, task(0), 10.0, rtt), 0.0)
    n.peer_lost(2, 0.2)
    assert n.receive(Heartbeat(3, 2, 2, 3, 2, task(1), 10.1, rtt), 0.2 + 0.19) == []
    assert n.task == task(1) and n.leader_id is None and not n.has_quorum
    (grant,) = n.receive(PreVoteRequest(4, 1, 3, 2), 0.4)
    assert grant.msg.granted


def test_heartbeat_after_the_in_flight_window_refutes_the_hint() -> None:
    rtt = 0.4
    n = RaftNode(3, IDS, CFG, seed=1)
    n.receive(Heartbeat(3, 2, 2, 3, 1, task(0), 10.0, rtt), 0.0)
    n.peer_lost(2, 0.2)
    assert sent(n.receive(Heartbeat(3, 2, 2, 3, 1, task(0), 10.5, rtt), 0.2 + 0.21), HeartbeatAck)
    assert n.leader_id == 2 and n.has_quorum
    assert n.receive(PreVoteRequest(4, 1, 3, 1), 0.45) == []  # in the lease again


def test_reordered_older_heartbeat_does_not_extend_the_lease() -> None:
    n = RaftNode(3, IDS, CFG, seed=1)
    n.receive(Heartbeat(3, 2, 2, 3, 1, task(0), 10.2), 0.0)
    late = CFG.election_timeout_min_s + 0.1
    assert n.receive(Heartbeat(3, 2, 2, 3, 1, task(0), 10.1), late) == []  # overtaken copy
    assert not n.has_quorum
    (grant,) = n.receive(PreVoteRequest(4, 1, 3, 1), late)
    assert grant.msg.granted


@pytest.mark.parametrize("rtt", [-0.1, float("nan")])
def test_heartbeat_with_a_bad_round_trip_is_rejected(rtt: float) -> None:
    n = RaftNode(1, IDS, CFG, seed=1)
    assert n.receive(Heartbeat(3, 2, 2, 3, 1, task(0), 0.0, rtt), 0.0) == []
    assert n.leader_id is None and n.rejected["heartbeat_stamp"] == 1


def test_hinted_follower_granting_an_earlier_rank_stands_aside() -> None:
    """After a hint, a follower that grants a poll waits a full timeout instead of its rank."""
    m = follower_of(leader=2, term=3, node_id=4)
    m.peer_lost(2, 0.2)
    (resp,) = m.receive(PreVoteRequest(4, 1, 3, 1), 0.21)
    assert resp.msg.granted
    assert m.next_deadline >= 0.21 + CFG.election_timeout_min_s


def test_hinted_poller_stands_aside_only_for_a_lower_id() -> None:
    n = follower_of(leader=2, term=3, node_id=3)
    n.peer_lost(2, 0.2)
    n.tick(n.next_deadline)
    assert n.pre_candidate
    n.receive(PreVoteRequest(4, 5, 3, 1), 0.3)  # higher id, equally up to date: keep polling
    assert n.pre_candidate
    n.receive(PreVoteRequest(4, 1, 3, 1), 0.3)
    assert not n.pre_candidate and n.next_deadline >= 0.3 + CFG.election_timeout_min_s


def test_standing_aside_happens_once_until_a_leader_is_heard() -> None:
    """A poller that can never win (it reaches us but not a majority) delays us only once."""
    n = RaftNode(4, IDS, CFG, seed=1)
    n.tick(0.0)
    first = n.next_deadline
    n.receive(PreVoteRequest(1, 1, 0, 0), first - 0.1)  # grants, defers once
    deferred = n.next_deadline
    assert deferred > first
    n.receive(PreVoteRequest(1, 1, 0, 0), deferred - 0.1)  # grants, but no second deferral
    assert n.next_deadline == deferred
    assert sent(n.tick(deferred), PreVoteRequest)


def test_a_poll_that_beat_the_hint_is_answered_when_the_hint_comes() -> None:
    m = follower_of(leader=2, term=3, node_id=4)
    assert m.receive(PreVoteRequest(4, 1, 3, 1), 0.1) == []  # in lease: held
    out = m.peer_lost(2, 0.102)
    (resp,) = sent(out, PreVoteResponse)
    assert resp.to == 1 and resp.msg.granted and resp.msg.prevote_term == 4
    # Held polls are dropped once the leader is heard again.
    k = follower_of(leader=2, term=3, node_id=4)
    k.receive(PreVoteRequest(4, 1, 3, 1), 0.1)
    k.receive(Heartbeat(3, 2, 2, 3, 1, task(0)), 0.15)
    assert sent(k.peer_lost(2, 0.2), PreVoteResponse) == []


def test_hint_lifts_the_lease_for_others_polls() -> None:
    m = follower_of(leader=2, term=3)
    assert m.receive(PreVoteRequest(4, 5, 3, 1), 0.1) == []  # in lease
    m.peer_lost(2, 0.1)
    assert m.receive(PreVoteRequest(4, 5, 3, 1), 0.1)[0].msg.granted


def test_hinted_poll_waits_for_the_confirm_time() -> None:
    n = follower_of(leader=2, term=3)
    n.peer_lost(2, 0.2)
    assert n.receive(PreVoteResponse(3, 3, True, 4), 0.201) == []
    assert n.receive(PreVoteResponse(3, 4, True, 4), 0.202) == []  # won, held
    assert n.pre_candidate and n.term == 3
    confirm = 0.2 + CFG.peer_lost_confirm_s
    assert n.next_deadline == pytest.approx(confirm)
    assert n.tick(confirm - 0.001) == []
    out = n.tick(confirm)
    assert sent(out, VoteRequest) and n.role == CANDIDATE and n.term == 4


def test_live_leader_refutes_a_false_hint() -> None:
    """A leader in its lease answers a pre-vote with a heartbeat; the poller stands down."""
    lead = RaftNode(1, IDS, CFG, seed=1)
    make_leader(lead)
    t = CFG.election_timeout_max_s
    for p in (2, 3):
        lead.receive(HeartbeatAck(lead.term, p, True, 1, t), t)
    term = lead.term
    n = follower_of(leader=1, term=term, node_id=2, now=t)
    (poll,) = n.peer_lost(1, t + 0.01)
    (refute,) = lead.receive(poll.msg, t + 0.011)
    assert isinstance(refute.msg, Heartbeat) and refute.to is None
    n.receive(PreVoteResponse(term, 3, True, term + 1), t + 0.012)
    n.receive(PreVoteResponse(term, 4, True, term + 1), t + 0.012)
    n.receive(refute.msg, t + 0.013)
    assert not n.pre_candidate and n.leader_id == 1 and n.has_quorum
    assert n.tick(t + 0.01 + CFG.peer_lost_confirm_s) == [] and n.term == term


def test_without_hint_a_won_poll_is_not_held() -> None:
    n = follower_of(leader=2, term=3)
    n.tick(LATE)
    n.receive(PreVoteResponse(3, 3, True, 4), LATE)
    out = n.receive(PreVoteResponse(3, 4, True, 4), LATE)
    assert sent(out, VoteRequest) and n.term == 4


def test_random_spread_still_available() -> None:
    cfg = ConsensusConfig(peer_lost_delay_max_s=0.3, peer_lost_rank_step_s=0.0)
    n = RaftNode(1, IDS, cfg, seed=0)
    n.receive(Heartbeat(3, 2, 2, 3, 1, None), 0.0)
    n.peer_lost(2, 0.1)
    assert 0.1 <= n.next_deadline < 0.4


def test_prevote_poller_stands_aside_for_more_up_to_date_poller() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.receive(Heartbeat(1, 2, 2, 1, 3, task(3)), 0.0)
    n.tick(LATE)
    assert n.pre_candidate
    n.receive(PreVoteRequest(2, 4, 1, 2), LATE)  # less up to date: keep polling
    assert n.pre_candidate
    (resp,) = n.receive(PreVoteRequest(2, 5, 1, 4), LATE)
    assert resp.msg.granted and not n.pre_candidate
    n.receive(PreVoteResponse(1, 3, True, 2), LATE)
    n.receive(PreVoteResponse(1, 4, True, 2), LATE)
    assert n.role == FOLLOWER and n.term == 1


def test_unanswered_requests_are_retried_a_few_times() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.tick(0.0)
    t = n.next_deadline
    n.tick(t)
    n.receive(PreVoteResponse(0, 2, False, 1), t)
    next_campaign = t + n.election_timeout
    resent = []
    while n.next_deadline < next_campaign:
        resent.append(n.tick(n.next_deadline))
    assert len(resent) == CFG.vote_retries
    for r in resent:  # point to point, not to the one that answered
        assert sorted(e.to for e in r) == [3, 4, 5] and sent(r, PreVoteRequest) == r


def test_crash_and_restart_keep_only_persistent_state() -> None:
    n = RaftNode(1, IDS, CFG, seed=0)
    n.receive(Heartbeat(1, 2, 2, 1, 2, task(2)), 0.0)
    n.receive(VoteRequest(2, 3, 1, 2), LATE)
    n.crash()
    assert n.tick(LATE + 10) == [] and n.receive(Heartbeat(3, 2, 2, 3, 1, None), LATE) == []
    n.restart(LATE + 20)
    assert (n.term, n.voted_for, n.task, n.task_version) == (2, 3, task(2), 2)
    assert (n.role, n.leader_id, n.has_quorum) == (FOLLOWER, None, False)
    after_bar = LATE + 20 + CFG.election_timeout_min_s
    (resp,) = n.receive(VoteRequest(2, 4, 1, 9), after_bar)
    assert not resp.msg.granted  # the vote of term 2 survived the crash


def test_disabled_node_is_inert() -> None:
    n = RaftNode(1, IDS, ConsensusConfig(enabled=False), seed=0)
    assert n.tick(0.0) == [] and n.tick(LATE) == []
    assert n.receive(VoteRequest(1, 2, 0, 0), LATE) == []
    assert n.role == FOLLOWER and n.term == 0


def test_rejects_bad_membership_and_timings() -> None:
    with pytest.raises(ValueError, match="not among"):
        RaftNode(9, IDS)
    with pytest.raises(ValueError, match="unique"):
        RaftNode(1, (1, 1, 2))
    with pytest.raises(ValueError, match="election_timeout_min_s"):
        ConsensusConfig(election_timeout_min_s=2.0, election_timeout_max_s=1.0)
    with pytest.raises(ValueError, match="heartbeat_s"):
        ConsensusConfig(heartbeat_s=2.0)


# --- cluster-level rules on a virtual-clock network -----------------------------------
class Cluster:
    """Five nodes, fixed latency, ticked every `dt`; links can be cut and nodes crashed."""

    def __init__(self, config: ConsensusConfig = CFG, latency: float = 0.02, seed: int = 0):
        self.nodes = {i: RaftNode(i, IDS, config, seed=seed) for i in IDS}
        self.latency = latency
        self.extra: dict[int, float] = {}  # added one-way latency to and from a node
        self.now = 0.0
        self.queue: list[tuple[float, int, int, int, object]] = []
        self.seq = 0
        self.cut: set[frozenset[int]] = set()
        self.down: set[int] = set()

    def _send(self, src: int, envs: list[Envelope]) -> None:
        for e in envs:
            for dst in [j for j in IDS if j != src] if e.to is None else [e.to]:
                if frozenset((src, dst)) not in self.cut:
                    self.seq += 1
                    delay = self.latency + self.extra.get(src, 0.0) + self.extra.get(dst, 0.0)
                    heapq.heappush(self.queue, (self.now + delay, self.seq, src, dst, e.msg))

    def run(self, duration: float, dt: float = 0.01) -> None:
        end = self.now + duration
        while self.now < end - 1e-9:
            step_end = self.now + dt
            while self.queue and self.queue[0][0] <= step_end:
                t, _, src, dst, msg = heapq.heappop(self.queue)
                self.now = t
                if dst not in self.down and frozenset((src, dst)) not in self.cut:
                    self._send(dst, self.nodes[dst].receive(msg, t))
            self.now = step_end
            for i in IDS:
                if i not in self.down:
                    self._send(i, self.nodes[i].tick(self.now))

    def isolate(self, i: int) -> None:
        self.cut |= {frozenset((i, j)) for j in IDS if j != i}

    def heal(self) -> None:
        self.cut.clear()

    def crash(self, i: int) -> None:
        self.down.add(i)
        self.nodes[i].crash()

    def leaders(self) -> list[int]:
        return [i for i, n in self.nodes.items() if i not in self.down and n.role == LEADER]

    def propose(self, t: TaskState) -> None:
        (lead,) = self.leaders()
        self._send(lead, self.nodes[lead].propose(t, self.now))


def elected(c: Cluster) -> int:
    c.run(8.0)
    (lead,) = c.leaders()
    assert c.nodes[lead].has_quorum
    return lead


def test_cluster_elects_one_leader_and_replicates() -> None:
    c = Cluster()
    lead = elected(c)
    c.propose(task(1))
    c.run(0.5)
    assert all(n.task == task(1) and n.leader_id == lead for n in c.nodes.values())


def test_prevote_keeps_rejoining_node_from_disrupting_healthy_leader() -> None:
    c = Cluster()
    lead = elected(c)
    other = next(i for i in IDS if i != lead)
    term = c.nodes[lead].term
    c.isolate(other)
    c.run(20.0)  # many election timeouts alone
    assert c.nodes[other].term == term  # polls never bumped its term
    c.heal()
    c.run(5.0)
    assert c.leaders() == [lead] and c.nodes[lead].term == term
    assert c.nodes[other].leader_id == lead


def test_without_prevote_rejoining_node_deposes_leader() -> None:
    """The disruption PreVote prevents (shows the test above can fail)."""
    c = Cluster(ConsensusConfig(prevote=False, check_quorum=False))
    lead = elected(c)
    other = next(i for i in IDS if i != lead)
    term = c.nodes[lead].term
    c.isolate(other)
    c.run(20.0)
    assert c.nodes[other].term > term + 3
    c.heal()
    c.run(10.0)
    assert c.nodes[lead].term > term and len(c.leaders()) == 1


def test_check_quorum_leader_cut_off_steps_down() -> None:
    c = Cluster()
    lead = elected(c)
    term = c.nodes[lead].term
    c.isolate(lead)
    c.run(CFG.election_timeout_min_s + 0.2)
    assert c.nodes[lead].role == FOLLOWER and not c.nodes[lead].has_quorum
    assert c.nodes[lead].term == term  # stepped down on its own, nobody told it
    c.run(8.0)
    (new,) = c.leaders()
    assert new != lead and c.nodes[new].term > term


def test_without_check_quorum_cut_off_leader_leads_on() -> None:
    c = Cluster(ConsensusConfig(check_quorum=False))
    lead = elected(c)
    c.isolate(lead)
    c.run(8.0)
    assert c.nodes[lead].role == LEADER and not c.nodes[lead].has_quorum
    assert len(c.leaders()) == 2  # two leaders, necessarily of different terms
    assert len({c.nodes[i].term for i in c.leaders()}) == 2


@pytest.mark.parametrize("leader_survives", [True, False])
def test_no_quorum_no_leader_and_survivors_keep_last_task(leader_survives: bool) -> None:
    c = Cluster()
    lead = elected(c)
    c.propose(task(7))
    c.run(1.0)
    others = [i for i in IDS if i != lead]
    dead = others[:3] if leader_survives else [lead, *others[:2]]
    for i in dead:
        c.crash(i)
    c.run(30.0)
    survivors = [i for i in IDS if i not in dead]
    assert c.leaders() == []
    for i in survivors:
        n = c.nodes[i]
        assert n.task == task(7) and not n.has_quorum and n.role != LEADER
    # A majority back: a leader again, still carrying the agreed task.
    c.down.discard(dead[0])
    c.nodes[dead[0]].restart(c.now)
    c.run(10.0)
    (new,) = c.leaders()
    assert c.nodes[new].has_quorum and c.nodes[new].task == task(7)


def hint_all(c: Cluster, lost: int) -> None:
    """Every live follower hears that `lost`'s liveliness token vanished."""
    for i in IDS:
        if i != lost and i not in c.down:
            c._send(i, c.nodes[i].peer_lost(lost, c.now))


@pytest.mark.parametrize("phase", [0.0, 0.013, 0.031, 0.05, 0.077, 0.099])
def test_false_hint_while_leader_heartbeats_starts_no_election(phase: float) -> None:
    """A liveliness loss of a leader whose traffic goes on changes no role, term or plan.

    The leader's links are slower than the others' (2 ms against 1 ms), so the
    poll's grants arrive before the leader's answer: only the confirm wait
    keeps the poll from turning into an election.
    """
    c = Cluster(latency=0.001)
    lead = elected(c)
    c.extra[lead] = 0.0015
    c.propose(task(1))
    c.run(0.5 + phase, dt=0.001)
    terms = {i: n.term for i, n in c.nodes.items()}
    hint_all(c, lead)
    c.run(2.0, dt=0.001)
    assert c.leaders() == [lead]
    assert {i: n.term for i, n in c.nodes.items()} == terms
    assert all(n.task == task(1) and n.leader_id == lead for n in c.nodes.values())


def test_true_hint_elects_the_lowest_survivor_within_a_few_round_trips() -> None:
    c = Cluster(latency=0.002)
    lead = elected(c)
    c.run(0.05, dt=0.001)
    c.crash(lead)
    c.run(0.002, dt=0.001)  # the token vanishes one hop later
    t0 = c.now
    hint_all(c, lead)
    while not c.leaders() and c.now < t0 + 1.0:
        c.run(0.001, dt=0.001)
    assert c.leaders() == [min(i for i in IDS if i != lead)]
    assert c.now - t0 < CFG.peer_lost_confirm_s + 6 * 0.002 + 0.002
