"""Consensus messages follow the wire-message rule and survive the swarm codec."""

from __future__ import annotations

import dataclasses

import pytest

from agents.consensus import messages as cm
from agents.task import TaskState
from swarm.net.codec import Codec

TASK = TaskState(
    t=1.5,
    target_xy=(10.0, 20.0),
    points=((1.0, 2.0),),
    assignment=((1, 0),),
    live=(1, 2, 3),
    reason="initial",
)
SAMPLES = [
    cm.PreVoteRequest(3, 1, 2, 7),
    cm.PreVoteResponse(2, 4, True, 3),
    cm.VoteRequest(3, 1, 2, 7),
    cm.VoteResponse(3, 2, False),
    cm.Heartbeat(3, 1, 1, 3, 2, TASK),
    cm.Heartbeat(3, 1, 1, 3, 1, None),
    cm.HeartbeatAck(3, 5, True, 2),
]


def test_every_message_is_frozen_with_a_unique_kind_term_and_sender() -> None:
    kinds = [cls.KIND for cls in {type(m) for m in SAMPLES}]
    assert len(kinds) == len(set(kinds)) == 6
    for m in SAMPLES:
        names = [f.name for f in dataclasses.fields(m)]
        assert names[:2] == ["term", "sender"]
        with pytest.raises(dataclasses.FrozenInstanceError):
            m.term = 9  # type: ignore[misc]


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip_through_the_codec(msg: object) -> None:
    codec = Codec("test")
    got = codec.decode(codec.encode(msg, sender=1, seq=4))
    assert got is not None and got.msg == msg and got.kind == type(msg).KIND


def test_codec_drops_a_mistyped_heartbeat() -> None:
    codec = Codec("test")
    data = codec.encode(cm.VoteResponse(3, 2, True), sender=2, seq=1)
    bad = data.replace(b"\xc3", b"\x01")  # msgpack true -> int 1
    assert codec.decode(bad) is None and codec.dropped_total == 1
