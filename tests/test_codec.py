"""The wire codec: round trips, and everything malformed is dropped and counted, never raised."""

from __future__ import annotations

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.consensus import Heartbeat, VoteRequest
from agents.messages import AuvState, Command, Contact, Observation
from agents.task import TaskState
from swarm.net.codec import MAX_PAYLOAD_BYTES, SCHEMA_VERSION, Codec


@pytest.fixture
def codec() -> Codec:
    return Codec("s1")


def test_round_trip_of_every_message_kind(codec):
    task = TaskState(
        t=1.0,
        base_point=(1.0, 2.0),
        points=((1.0, 2.0), (3.0, 4.0)),
        assignment=((1, 0), (2, 1)),
        track=((1.0, 2.0, 3.0),),
        live=(1, 2),
        reason="initial",
    )
    msgs = [
        Observation(
            3,
            0.3,
            1.0,
            2.0,
            0.1,
            1.5,
            0.0,
            (Contact("target", 0, 5.0, 6.0, 0.5, 0.5, 1.0),),
            (0.3, 5.0, 6.0),
            False,
        ),
        Command(3, 1.0, -0.2),
        AuvState(0.3, 1.0, 2.0, 0.1, 1.5, "leader", 2, 1, (0.2, 5.0, 6.0, 0.5, 0.5), (7.0, 8.0)),
        Heartbeat(2, 1, 1, 2, 5, task),
        VoteRequest(3, 2, 2, 5),
    ]
    for i, m in enumerate(msgs):
        r = codec.decode(codec.encode(m, sender=1, seq=i))
        assert r is not None and r.msg == m and r.sender == 1 and r.seq == i
    assert codec.dropped_total == 0


def envelope(kind, body, swarm="s1", version=SCHEMA_VERSION, sender=1, seq=1):
    return msgpack.packb([version, kind, swarm, sender, seq, body])


@pytest.mark.parametrize(
    "data, reason",
    [
        (b"\xc1\xc1garbage", "malformed"),
        (msgpack.packb({"a": 1}), "malformed"),
        (envelope("cmd", [1, 1.0, 0.0], swarm="other"), "foreign"),
        (envelope("cmd", [1, 1.0, 0.0], version=99), "version"),
        (envelope("nope", [1]), "unknown_kind"),
        (envelope("cmd", [1, "fast", 0.0]), "invalid"),
        (envelope("cmd", [True, 1.0, 0.0]), "invalid"),  # a bool is not an int
        (envelope("cmd", [1, float("nan"), 0.0]), "invalid"),
        (envelope("cmd", [1, 1.0]), "invalid"),  # missing field
        (envelope("obs", [1, 0.0, 0, 0, 0, 0, 0, [[1, 2]]]), "invalid"),
        (envelope("cmd", [1, 1.0, 0.0], sender="me"), "malformed"),
        (b"\x00" * (MAX_PAYLOAD_BYTES + 1), "oversized"),
    ],
)
def test_bad_input_is_dropped_and_counted(codec, data, reason):
    assert codec.decode(data) is None
    assert codec.dropped[reason] == 1


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=512))
def test_random_bytes_never_raise(data):
    c = Codec("s1")
    r = c.decode(data)
    assert r is None or r.kind in c.kinds


@settings(max_examples=200, deadline=None)
@given(
    st.recursive(
        st.none()
        | st.booleans()
        | st.integers(-(2**63), 2**64 - 1)
        | st.floats()
        | st.text(max_size=5),
        lambda ch: st.lists(ch, max_size=6),
        max_leaves=30,
    ),
    st.sampled_from(["obs", "cmd", "state", "raft.heartbeat", "raft.vote"]),
)
def test_random_bodies_never_raise(body, kind):
    c = Codec("s1")
    c.decode(envelope(kind, body))


@pytest.mark.parametrize("term", [2**53 + 1, 2**64 - 1, -(2**63)])
def test_ints_beyond_two_to_the_53_are_dropped(codec, term: int):
    """A term of 2**64-1 once made every node adopt it and then fail to encode term + 1."""
    body = [term, 2, 2, term, 1, None, 0.0]
    data = msgpack.packb([SCHEMA_VERSION, "raft.heartbeat", "s1", 2, 1, body])
    assert codec.decode(data) is None and codec.dropped["invalid"] == 1
    seq_too_big = msgpack.packb([SCHEMA_VERSION, "raft.heartbeat", "s1", 2, 2**60, body[:1]])
    assert codec.decode(seq_too_big) is None and codec.dropped["malformed"] == 1


def test_ints_beyond_two_to_the_53_are_not_encoded(codec):
    assert codec.decode(codec.encode(Heartbeat(2**53, 2, 2, 2**53, 1, None), 2, 1)) is not None
    with pytest.raises(ValueError, match="range"):
        codec.encode(Heartbeat(2**53 + 1, 2, 2, 1, 1, None), 2, 1)
    with pytest.raises(ValueError, match="range"):
        codec.encode(VoteRequest(1, 2, 0, 0), 2, 2**53 + 1)
