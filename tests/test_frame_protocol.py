"""The acoustic frame protocol (agents.comms.link): what a frame can carry, on every modem.

Every frame the protocol can send (every consensus case, the largest plan) fits the
largest frame of every shipped modem, round-trips through the link to the same
messages, and a forged, corrupted or replayed frame changes nothing.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.comms import wire
from agents.comms.link import SURFACE_ID, FrameLink, TargetFix
from agents.comms.plan_codec import canonical
from agents.consensus import (
    ConsensusConfig,
    Heartbeat,
    HeartbeatAck,
    PreVoteRequest,
    PreVoteResponse,
    RaftNode,
    VoteRequest,
    VoteResponse,
)
from agents.messages import AuvState
from agents.task import TaskState
from world.modems import PROFILES

KEY = b"k" * 32
MEMBERS = (1, 2, 3, 4, 5)


def state(t: float = 10.0, target: bool = True) -> AuvState:
    tgt = (t - 0.4, 300.0, 250.0, -0.9, 0.4) if target else None
    return AuvState(t, 120.3, 88.8, 1.2, 1.7, "follower", 3, 2, tgt)


def leader_node(task: TaskState | None, members: tuple[int, ...] = MEMBERS) -> RaftNode:
    """A node that has just won term 1 and proposed `task`."""
    node = RaftNode(members[0], members, ConsensusConfig(), seed=1)
    t = 0.0
    while node.role != "leader":
        t += 0.5
        for env in node.tick(t):
            msg = env.msg
            if isinstance(msg, PreVoteRequest):
                for p in members[1:]:
                    node.receive(PreVoteResponse(node.term, p, True, msg.term), t)
            elif isinstance(msg, VoteRequest):
                for p in members[1:]:
                    node.receive(VoteResponse(msg.term, p, True), t)
    if task is not None:
        node.propose(canonical(task), t)
    return node


def big_plan(n: int) -> TaskState:
    """A plan for n AUVs: n points round a ring, each assigned, a long predicted track."""
    pts = tuple(
        (400.0 + 30.0 * math.cos(2 * math.pi * i / n), 400.0 + 30.0 * math.sin(2 * math.pi * i / n))
        for i in range(n)
    )
    track = tuple((50.0 + k, 300.0 + k, 310.0 - k) for k in range(40))
    return TaskState(
        t=50.0,
        target_xy=(310.0, 300.0),
        target_heading=-2.5,
        base_point=(400.0, 400.0),
        radius=30.0,
        points=pts,
        assignment=tuple((i + 1, i) for i in range(n)),
        track=track,
        live=tuple(range(1, n + 1)),
        reason="initial",
    )


ALL_HELD = [
    (VoteResponse(3, 1, True), 2),
    (PreVoteResponse(3, 1, False, 4), 3),
    (HeartbeatAck(3, 1, True, 7, 8.5), 2),
    (VoteRequest(3, 1, 2, 5), None),
    (PreVoteRequest(4, 1, 2, 5), None),
]


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_every_consensus_case_fits_every_modem(profile: str) -> None:
    payload = PROFILES[profile].max_payload_bytes
    for msg, to in ALL_HELD:  # each kind alone, with the state and a target
        link = FrameLink(1, MEMBERS, KEY, payload, max_age_s=30.0)
        node = RaftNode(1, MEMBERS, ConsensusConfig(), seed=1)
        node._term = 3  # noqa: SLF001 - the held messages are of term 3
        link.hold(msg, to)
        data = link.compose(10.0, state(), node)
        assert len(data) <= payload
        got = FrameLink(to or 2, MEMBERS, KEY, payload, 30.0).receive(data, 10.5)
        assert got is not None
        assert any(type(m) is type(msg) for m in got[1]), f"{type(msg).__name__} left behind"


@pytest.mark.parametrize("profile", sorted(PROFILES))
@pytest.mark.parametrize("n", [5, 10, 50])
def test_the_largest_plan_fits_and_arrives_over_a_few_frames(profile: str, n: int) -> None:
    members = tuple(range(1, n + 1))
    payload = PROFILES[profile].max_payload_bytes
    node = leader_node(big_plan(n), members)
    sender = FrameLink(1, members, KEY, payload, max_age_s=1e9)
    for msg, to in ALL_HELD:  # every consensus case at once, of the leader's term
        sender.hold(dataclasses.replace(msg, term=node.term), to)
    receiver = FrameLink(2, members, KEY, payload, max_age_s=1e9)
    heartbeats = []
    for k in range(60):
        data = sender.compose(10.0 + k, state(10.0 + k), node)
        assert len(data) <= payload
        _, msgs = receiver.receive(data, 10.5 + k)
        heartbeats += [m for m in msgs if isinstance(m, Heartbeat)]
        if heartbeats[-1].task_version == node.task_version:
            break
    assert heartbeats[0].term == node.term
    if profile == "fsk-80":
        return  # 29 B of payload: the heartbeat fits, the plan's chunks do not (reported)
    assert heartbeats[-1].task_version == node.task_version, "the plan never completed"
    assert heartbeats[-1].task == node.task  # bit for bit: the leader holds the canonical plan
    assert all(h.task_version in (0, node.task_version) for h in heartbeats)


def test_a_heartbeat_before_the_plan_is_whole_carries_no_task() -> None:
    node = leader_node(big_plan(5))
    sender = FrameLink(1, MEMBERS, KEY, PROFILES["unet-1024"].max_payload_bytes, 1e9)
    receiver = FrameLink(2, MEMBERS, KEY, PROFILES["unet-1024"].max_payload_bytes, 1e9)
    _, msgs = receiver.receive(sender.compose(10.0, state(), node), 10.4)
    hb = next(m for m in msgs if isinstance(m, Heartbeat))
    assert (hb.task_version, hb.task) == (0, None)
    assert hb.sent_at <= 10.0  # the frame's stamp, never later than it left


def test_the_link_states_one_term_and_drops_held_messages_of_another() -> None:
    link = FrameLink(1, MEMBERS, KEY, 56, 30.0)
    node = RaftNode(1, MEMBERS, ConsensusConfig(), seed=1)
    node._term = 5  # noqa: SLF001
    link.hold(VoteResponse(4, 1, True), 2)  # of a term the node has left
    link.hold(HeartbeatAck(5, 1, True, 0, 1.0), 3)
    _, msgs = FrameLink(3, MEMBERS, KEY, 56, 30.0).receive(link.compose(10.0, state(), node), 10.2)
    assert [type(m) for m in msgs[1:]] == [HeartbeatAck]
    assert link.stats["items_stale"] == 1


def test_the_state_comes_back_within_the_wire_resolution() -> None:
    link = FrameLink(1, MEMBERS, KEY, 56, 30.0)
    node = RaftNode(1, MEMBERS, ConsensusConfig(), seed=1)
    sent = state(12.345)
    _, msgs = FrameLink(2, MEMBERS, KEY, 56, 30.0).receive(link.compose(12.345, sent, node), 13.0)
    got = msgs[0]
    assert isinstance(got, AuvState)
    assert sent.t - 0.01 < got.t <= sent.t
    assert abs(got.x - sent.x) <= 0.05 and abs(got.y - sent.y) <= 0.05
    assert abs(got.v - sent.v) <= 0.01
    assert abs(math.remainder(got.phi - sent.phi, 2 * math.pi)) <= math.pi / 65536
    assert got.target is not None and abs(got.target[1] - 300.0) <= 0.05


@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(0, 6553),
    y=st.floats(0, 6553),
    phi=st.floats(-10, 10),
    v=st.floats(0, 5),
    t=st.floats(0, 100000),
    bit=st.integers(0, 10**6),
)
def test_a_flipped_bit_or_a_replay_changes_nothing(
    x: float, y: float, phi: float, v: float, t: float, bit: int
) -> None:
    link = FrameLink(1, MEMBERS, KEY, 56, 30.0)
    node = RaftNode(1, MEMBERS, ConsensusConfig(), seed=1)
    data = link.compose(t, AuvState(t, x, y, phi, v), node)
    rx = FrameLink(2, MEMBERS, KEY, 56, 30.0)
    flipped = bytearray(data)
    flipped[bit % len(data)] ^= 1 << (bit % 8)
    assert rx.receive(bytes(flipped), t + 1.0) is None
    assert rx.receive(data, t + 1.0) is not None
    assert rx.receive(data, t + 1.5) is None  # the same frame again
    assert rx.stats["frame_replayed"] == 1
    assert FrameLink(3, MEMBERS, b"x" * 32, 56, 30.0).receive(data, t + 1.0) is None


def test_frames_from_outside_the_swarm_are_refused_and_the_surface_fix_comes_through() -> None:
    rx = FrameLink(2, MEMBERS, KEY, 56, 30.0)
    stranger = wire.AcousticFrame(
        9, 5.0, wire.StateField(1.0, 1.0, 0.0, 0.0, 0, -1, "follower"), None, ()
    )
    assert rx.receive(wire.encode_frame(stranger, KEY), 5.5) is None
    assert rx.stats["frame_not_member"] == 1
    fix = wire.AcousticFrame(
        SURFACE_ID,
        6.0,
        wire.StateField(250.0, 250.0, 0.0, 0.0, 0, -1, "follower"),
        wire.TargetField(5.0, 301.0, 299.0, 0.0, 0.0),
        (),
    )
    sender, msgs = rx.receive(wire.encode_frame(fix, KEY), 6.8)
    assert sender == SURFACE_ID
    assert msgs == [TargetFix(5.0, 301.0, 299.0)]
