"""Property tests: Raft's safety invariants under random fault schedules and random inputs."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agents.consensus import (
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
from agents.task import TaskState
from swarm.lab.chaos import ChaosConfig, ChaosSchedule, simulate
from swarm.net.faults import FaultEvent

IDS = (1, 2, 3, 4, 5)
CHAOS = ChaosConfig(settle_s=1.0)

times = st.floats(0.0, 8.0, allow_nan=False)
nodes = st.integers(1, 5)


@st.composite
def link_args(draw: st.DrawFn) -> dict[str, float]:
    return {
        "latency_s": draw(st.floats(0.0, 0.5)),
        "jitter_s": draw(st.floats(0.0, 0.1)),
        "loss": draw(st.floats(0.0, 0.5)),
        "duplicate": draw(st.floats(0.0, 0.2)),
        "reorder": draw(st.floats(0.0, 0.3)),
    }


@st.composite
def partition_groups(draw: st.DrawFn) -> list[list[int]]:
    order = draw(st.permutations(list(IDS)))
    listed = draw(st.integers(2, 5))  # nodes beyond `listed` stay in no group (bridges)
    cut = draw(st.integers(1, listed - 1))
    return [list(order[:cut]), list(order[cut:listed])]


events = st.one_of(
    st.builds(
        lambda t, n, d: FaultEvent(t, "crash", {"node": n, "downtime_s": d}),
        times,
        st.one_of(nodes, st.just("leader")),
        st.floats(0.1, 10.0),
    ),
    st.builds(lambda t, n: FaultEvent(t, "restart", {"node": n}), times, nodes),
    st.builds(lambda t, g: FaultEvent(t, "partition", {"groups": g}), times, partition_groups()),
    st.builds(lambda t: FaultEvent(t, "heal"), times),
    st.builds(lambda t, a: FaultEvent(t, "link", a), times, link_args()),
)


@st.composite
def schedules(draw: st.DrawFn) -> ChaosSchedule:
    phase = draw(st.floats(2.0, 8.0))
    evs = [FaultEvent(0.0, "link", draw(link_args())), *draw(st.lists(events, max_size=8))]
    evs = sorted((e for e in evs if e.t < phase), key=lambda e: e.t)
    return ChaosSchedule(phase, tuple(evs))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(schedule=schedules(), seed=st.integers(0, 2**32))
def test_invariants_hold_under_random_fault_schedules(schedule: ChaosSchedule, seed: int) -> None:
    out = simulate(schedule, seed, ConsensusConfig(), CHAOS)
    assert out.violations == []
    assert out.heal_to_leader_s is not None


@settings(max_examples=25, deadline=None)
@given(schedule=schedules(), seed=st.integers(0, 2**32))
def test_invariants_hold_without_prevote_and_check_quorum(
    schedule: ChaosSchedule, seed: int
) -> None:
    """The safety rules do not depend on the liveness extensions."""
    cfg = ConsensusConfig(prevote=False, check_quorum=False, vote_retries=0)
    assert simulate(schedule, seed, cfg, CHAOS).violations == []


# --- one node fed arbitrary messages -------------------------------------------------
TASKS = [None, TaskState(reason="a"), TaskState(reason="b")]
terms = st.integers(0, 6)
peers = st.integers(2, 5)
stamps = st.integers(0, 6)
messages = st.one_of(
    st.builds(PreVoteRequest, terms, peers, stamps, stamps),
    st.builds(PreVoteResponse, terms, peers, st.booleans(), terms),
    st.builds(VoteRequest, terms, peers, stamps, stamps),
    st.builds(VoteResponse, terms, peers, st.booleans()),
    st.builds(Heartbeat, terms, peers, peers, terms, stamps, st.sampled_from(TASKS)),
    st.builds(HeartbeatAck, terms, peers, st.booleans(), stamps),
)
steps = st.lists(
    st.tuples(st.floats(0.0, 1.0), st.one_of(messages, st.just("tick"), st.just("lost"))),
    max_size=80,
)


@settings(max_examples=150, deadline=None)
@given(steps=steps, prevote=st.booleans(), seed=st.integers(0, 1000))
def test_single_node_rules_hold_for_any_input(steps: list, prevote: bool, seed: int) -> None:
    n = RaftNode(1, IDS, ConsensusConfig(prevote=prevote), seed=seed)
    now = 0.0
    votes_given: dict[int, int] = {}
    for dt, item in steps:
        now += dt
        term, vote, role = n.term, n.voted_for, n.role
        stamp = (n.task_term, n.task_version)
        if item == "tick":
            out = n.tick(now)
        elif item == "lost":
            out = n.peer_lost(2, now)
        else:
            out = n.receive(item, now)
            if isinstance(item, PreVoteRequest):
                assert n.term == term  # a pre-vote request never bumps the term
            if item.term < term:  # stale: nothing changes
                assert (n.term, n.voted_for, n.role) == (term, vote, role)
                assert (n.task_term, n.task_version) == stamp
        assert n.term >= term  # terms only grow
        if n.term == term and vote is not None:
            assert n.voted_for == vote  # at most one vote per term
        assert (n.task_term, n.task_version) >= stamp  # the register never goes back
        for e in out:
            if isinstance(e.msg, VoteResponse) and e.msg.granted:
                assert votes_given.setdefault(e.msg.term, e.to) == e.to
        if n.role == LEADER:
            assert n.voted_for == 1
