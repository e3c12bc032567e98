"""The wire codec: round trips, and everything malformed is dropped and counted, never raised."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.consensus import HardState, Heartbeat, VoteRequest
from agents.messages import AuvState, Command, Contact, Observation
from agents.task import TaskState
from swarm.net.codec import (
    MAX_INT,
    MAX_PAYLOAD_BYTES,
    MAX_SEQUENCE,
    MAX_STRING,
    SCHEMA_VERSION,
    Codec,
    DecodeCache,
    default_message_types,
)
from swarm.net.wirecode import fast_converters


@pytest.fixture(autouse=True)
def fresh_converters() -> None:
    """Generate the converters anew in each test: `fast_converters` caches them per process,
    so otherwise only the first test to build one runs the generator (and a mutation run
    would credit that test alone with covering it)."""
    fast_converters.cache_clear()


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


# --- every message kind, driven by its annotations -----------------------------------
# The kinds on the wire, and the Raft hard state, which the state file stores as an
# envelope of the same codec (`swarm.live.raft_store`).
MESSAGE_TYPES = [*default_message_types(), HardState]


def _optional_inner(tp: Any) -> Any | None:
    if typing.get_origin(tp) in (types.UnionType, typing.Union):
        return next(a for a in typing.get_args(tp) if a is not type(None))
    return None


def _is_var_tuple(tp: Any) -> bool:
    args = typing.get_args(tp)
    return typing.get_origin(tp) is tuple and len(args) == 2 and args[1] is Ellipsis


def messages_of(tp: Any) -> st.SearchStrategy:
    """Any value of wire type `tp` the codec must carry (ints within MAX_INT, finite floats)."""
    if tp is int:
        return st.integers(-MAX_INT, MAX_INT)
    if tp is float:
        return st.floats(allow_nan=False, allow_infinity=False) | st.sampled_from([0.0, -0.0])
    if tp is bool:
        return st.booleans()
    if tp is str:
        return st.text(max_size=12) | st.just("x" * MAX_STRING)
    if tp is bytes:
        return st.binary(max_size=64)
    inner = _optional_inner(tp)
    if inner is not None:
        return st.none() | messages_of(inner)
    if _is_var_tuple(tp):
        return st.lists(messages_of(typing.get_args(tp)[0]), max_size=4).map(tuple)
    if typing.get_origin(tp) is tuple:
        return st.tuples(*map(messages_of, typing.get_args(tp)))
    hints = typing.get_type_hints(tp)
    fields = [messages_of(hints[f.name]) for f in dataclasses.fields(tp)]
    return st.tuples(*fields).map(lambda values: tp(*values))


# Invalid values for a primitive wire type: wrong types, non-finite floats, out-of-range ints.
_BAD = {
    int: [True, 1.5, MAX_INT + 1, -MAX_INT - 1, 2**64 - 1, "1"],
    float: [math.nan, math.inf, -math.inf, True, "1.0"],
    bool: [1, 0, 1.0, "true"],
    str: [1, 1.5, "x" * (MAX_STRING + 1)],
    bytes: [1, "ab", [1, 2], b"\x00" * (MAX_PAYLOAD_BYTES + 1)],
}


def _not_a(tp: Any) -> Any:
    """A value of the wrong kind altogether for `tp` (None excepted: it may be optional)."""
    inner = _optional_inner(tp)
    if inner is not None:
        return _not_a(inner)
    return 1 if tp in (str, bool) else "x"


def _corrupt(data: st.DataObject, tp: Any, v: Any) -> Any:
    """The wire value `v` of type `tp` with one part made invalid."""
    if tp in _BAD:
        return data.draw(st.sampled_from(_BAD[tp]))
    inner = _optional_inner(tp)
    if inner is not None:
        return _not_a(inner) if v is None else _corrupt(data, inner, v)
    if _is_var_tuple(tp):
        item = typing.get_args(tp)[0]
        if not v or data.draw(st.booleans()):
            fits = v and len(msgpack.packb(v[0])) * (MAX_SEQUENCE + 1) < MAX_PAYLOAD_BYTES // 2
            too_long = [[v[0]] * (MAX_SEQUENCE + 1)] if fits else []
            return data.draw(st.sampled_from(["x", [*v, _not_a(item)], *too_long]))
        i = data.draw(st.integers(0, len(v) - 1))
        return [*v[:i], _corrupt(data, item, v[i]), *v[i + 1 :]]
    if typing.get_origin(tp) is tuple:
        items = typing.get_args(tp)
        wrong_count = [v[:-1], [*v, v[0]], "x"]
    else:  # a message: its fields as a list, trailing ones with defaults may be left out
        hints = typing.get_type_hints(tp)
        fields = dataclasses.fields(tp)
        items = [hints[f.name] for f in fields]
        required = sum(f.default is dataclasses.MISSING for f in fields)
        wrong_count = [*([v[: required - 1]] if required else []), [*v, 0], "x"]
    if data.draw(st.integers(0, 2)) == 0:
        return data.draw(st.sampled_from(wrong_count))
    i = data.draw(st.integers(0, len(items) - 1))
    return [*v[:i], _corrupt(data, items[i], v[i]), *v[i + 1 :]]


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(MESSAGE_TYPES).flatmap(messages_of))
def test_every_message_kind_round_trips_to_the_same_bytes(msg):
    c = Codec("s1", MESSAGE_TYPES)
    data = c.encode(msg, sender=3, seq=7)
    r = c.decode(data)
    assert r is not None and r.msg == msg and (r.kind, r.sender, r.seq) == (msg.KIND, 3, 7)
    assert c.encode(r.msg, sender=3, seq=7) == data


@settings(max_examples=600, deadline=None)
@given(st.sampled_from(MESSAGE_TYPES).flatmap(messages_of), st.data())
def test_every_message_kind_drops_an_invalid_part(msg, data):
    """Wrong types, non-finite floats, ints beyond 2**53, wrong counts anywhere: dropped."""
    c = Codec("s1", MESSAGE_TYPES)
    body = msgpack.unpackb(c.encode(msg, sender=1, seq=1))[5]
    bad = _corrupt(data, type(msg), body)
    raw = envelope(msg.KIND, bad)
    assert c.decode(raw) is None
    # A bytes field made longer than any payload makes the whole envelope too long: it is
    # refused for its size before its fields are read.
    assert dict(c.dropped) == {"oversized" if len(raw) > MAX_PAYLOAD_BYTES else "invalid": 1}


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(MESSAGE_TYPES).flatmap(messages_of), st.data())
def test_every_message_kind_refuses_to_encode_an_out_of_range_int(msg, data):
    hints = typing.get_type_hints(type(msg))
    ints = [f.name for f in dataclasses.fields(msg) if hints[f.name] is int]
    if not ints:
        return
    name = data.draw(st.sampled_from(ints))
    big = dataclasses.replace(
        msg, **{name: data.draw(st.sampled_from([MAX_INT + 1, -MAX_INT - 1]))}
    )
    with pytest.raises(ValueError, match="range"):
        Codec("s1", MESSAGE_TYPES).encode(big, sender=1, seq=1)


def test_a_shared_decode_cache_decodes_a_payload_once_and_forgets_the_oldest_first():
    cache = DecodeCache(max_entries=2)
    a, b = Codec("s1", cache=cache), Codec("s1", cache=cache)
    payloads = [a.encode(Command(i, 1.0, 0.0), 1, i) for i in range(3)]
    assert a.decode(payloads[0]) is b.decode(payloads[0])  # the same message, decoded once
    assert cache.misses == 1
    a.decode(payloads[1])
    a.decode(payloads[2])  # full: the first goes
    assert cache.get(payloads[0]) is None and cache.get(payloads[2]) is not None
    assert cache.misses == 3
