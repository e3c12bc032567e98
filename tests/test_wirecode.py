"""The generated wire converters equal the plain ones: same bytes out, same messages in, and
a refusal wherever the plain converter refuses."""

from __future__ import annotations

import dataclasses
from typing import Any

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.messages import AuvState, Contact, Observation
from swarm.net.codec import Codec
from swarm.net.wirecode import fast_converters
from swarm.net.wiretypes import WireError, plain_converters
from tests.test_codec import MESSAGE_TYPES, _corrupt, messages_of

REFUSALS = (WireError, TypeError, ValueError)  # what Codec.decode counts as invalid


@pytest.fixture(autouse=True)
def fresh_converters() -> None:
    """Generate the converters anew in each test: `fast_converters` caches them per process,
    so otherwise only the first test to build one runs the generator (and a mutation run
    would credit that test alone with covering it)."""
    fast_converters.cache_clear()


def outcome(convert: Any, value: Any) -> tuple[str, Any]:
    try:
        return "ok", convert(value)
    except REFUSALS:
        return "refused", None


def same_object(a: Any, b: Any) -> bool:
    """Equal, of the same types all the way down, with attributes stored in the same order."""
    if type(a) is not type(b):
        return False
    if dataclasses.is_dataclass(a):
        fields = [f.name for f in dataclasses.fields(a)]
        if hasattr(a, "__dict__") and list(vars(a)) != list(vars(b)):
            return False
        return all(same_object(getattr(a, f), getattr(b, f)) for f in fields)
    if isinstance(a, tuple):
        return len(a) == len(b) and all(map(same_object, a, b))
    return a == b or (a != a and b != b)


def body_of(msg: Any) -> Any:
    return msgpack.unpackb(Codec("s", MESSAGE_TYPES).encode(msg, sender=1, seq=1))[5]


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(MESSAGE_TYPES).flatmap(messages_of))
def test_generated_converters_encode_and_decode_every_message_as_the_plain_ones(msg):
    fast_enc, fast_dec = fast_converters(type(msg))
    plain_enc, plain_dec = plain_converters(type(msg))
    assert fast_enc(msg) == plain_enc(msg)
    body = msgpack.unpackb(msgpack.packb(plain_enc(msg)))
    assert same_object(fast_dec(body), plain_dec(body))


@settings(max_examples=800, deadline=None)
@given(st.sampled_from(MESSAGE_TYPES).flatmap(messages_of), st.data())
def test_generated_decoders_refuse_what_the_plain_ones_refuse(msg, data):
    bad = _corrupt(data, type(msg), body_of(msg))
    fast = outcome(fast_converters(type(msg))[1], bad)
    plain = outcome(plain_converters(type(msg))[1], bad)
    assert fast[0] == plain[0] == "refused"


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(MESSAGE_TYPES).flatmap(messages_of), st.data())
def test_generated_decoders_take_the_plain_path_for_what_they_do_not_inline(msg, data):
    """Ints where floats are declared (converted), trailing fields left out (defaults)."""
    body = body_of(msg)
    cut = data.draw(st.integers(0, len(body)))
    mangled = [int(v) if type(v) is float and v.is_integer() else v for v in body[:cut]]
    fast = outcome(fast_converters(type(msg))[1], mangled)
    plain = outcome(plain_converters(type(msg))[1], mangled)
    assert fast[0] == plain[0]
    assert same_object(fast[1], plain[1])


WRONG_VALUES = (True, 7, 1.5, "x", None, [], {})  # one of each wire type


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(MESSAGE_TYPES).flatmap(messages_of))
def test_a_value_of_another_type_in_any_field_is_decoded_as_the_plain_decoder_does(msg):
    """Each field in turn given a value of each other wire type: the generated decoder's
    inline checks may send a value to the plain decoder, never past it."""
    body = body_of(msg)
    fast_dec, plain_dec = fast_converters(type(msg))[1], plain_converters(type(msg))[1]
    for i in range(len(body)):
        for wrong in WRONG_VALUES:
            bad = [*body[:i], wrong, *body[i + 1 :]]
            fast, plain = outcome(fast_dec, bad), outcome(plain_dec, bad)
            assert fast[0] == plain[0], (type(msg).__name__, i, wrong)
            assert same_object(fast[1], plain[1]), (type(msg).__name__, i, wrong)


@dataclasses.dataclass(frozen=True)
class _AllOptional:
    """A message whose inline-checked parts are all optional (none of the project's is)."""

    a: int | None = None
    b: float | None = None


@pytest.mark.parametrize("body", [["x", None], [None, "x"], [1.5, None], [True, 2.0], [1, 2.0]])
def test_a_message_of_optional_scalars_only_is_decoded_as_the_plain_decoder_does(body):
    fast, plain = (
        outcome(fast_converters(_AllOptional)[1], body),
        outcome(plain_converters(_AllOptional)[1], body),
    )
    assert fast[0] == plain[0] and same_object(fast[1], plain[1])


@dataclasses.dataclass(frozen=True)
class _OneContact:
    """A message of one part (none of the project's has one): its decoder unpacks one."""

    c: Contact


def test_a_message_and_a_tuple_of_one_part_decode_as_the_plain_decoder_does():
    contact = plain_converters(Contact)[0](Contact("target", 0, 5.0, 6.0, 0.5, 0.5, 1.0))
    for tp in (_OneContact, tuple[Contact]):
        for body in ([contact], [contact, contact], [], [None]):
            fast, plain = (
                outcome(fast_converters(tp)[1], body),
                outcome(plain_converters(tp)[1], body),
            )
            assert fast[0] == plain[0] and same_object(fast[1], plain[1]), (tp, body)
    assert outcome(fast_converters(_OneContact)[1], [contact])[0] == "ok"


def test_an_int_in_a_float_field_decodes_to_a_float_in_both():
    body = body_of(AuvState(t=1.0, x=2.0, y=3.0, phi=0.0, v=1.0))
    body[1] = 2
    fast = fast_converters(AuvState)[1](body)
    assert type(fast.x) is float and same_object(fast, plain_converters(AuvState)[1](body))


def test_a_decoded_message_is_frozen_and_hashes_like_one_built_by_its_class():
    c = Contact("obstacle", 3, 1.0, 2.0, 0.5, 0.5, 3.0)
    msg = Observation(1, 0.5, 1.0, 2.0, 0.1, 1.0, 0.0, contacts=(c,), static_hits=((1.0, 2.0),))
    got = fast_converters(Observation)[1](body_of(msg))
    assert got == msg and hash(got) == hash(msg) and repr(got) == repr(msg)
    with pytest.raises(dataclasses.FrozenInstanceError):
        got.x = 3.0  # type: ignore[misc]


def test_encoders_refuse_a_fixed_tuple_of_the_wrong_length_as_the_plain_one_does():
    msg = AuvState(t=1.0, x=2.0, y=3.0, phi=0.0, v=1.0, goal=(1.0, 2.0, 3.0))  # type: ignore[arg-type]
    for enc in (fast_converters(AuvState)[0], plain_converters(AuvState)[0]):
        with pytest.raises(ValueError):
            enc(msg)


@pytest.mark.parametrize("item", [int, float, Contact])
def test_generated_sequence_decoders_hold_the_sequence_bound(item: Any) -> None:
    """MAX_SEQUENCE items decode; one more is refused, as the plain decoder refuses it."""
    from swarm.net.wiretypes import MAX_SEQUENCE

    contact = Contact("target", 0, 5.0, 6.0, 0.5, 0.5, 1.0)
    one = plain_converters(Contact)[0](contact) if item is Contact else item(1)
    fast_dec = fast_converters(tuple[item, ...])[1]
    plain_dec = plain_converters(tuple[item, ...])[1]
    full = [one] * MAX_SEQUENCE
    assert outcome(fast_dec, full) == outcome(plain_dec, full)
    assert outcome(fast_dec, full)[0] == "ok" and len(fast_dec(full)) == MAX_SEQUENCE
    assert outcome(fast_dec, [*full, one]) == outcome(plain_dec, [*full, one]) == ("refused", None)
    # refused as the plain decoder refuses it: a WireError with its reason, not any error
    for bad in ([*full, one], {"a": one}):
        with pytest.raises(WireError) as fast_err:
            fast_dec(bad)
        with pytest.raises(WireError) as plain_err:
            plain_dec(bad)
        assert str(fast_err.value) == str(plain_err.value)


def test_a_message_with_one_item_too_many_is_dropped_as_invalid() -> None:
    from agents.consensus import Heartbeat
    from agents.task import TaskState
    from swarm.net.wiretypes import MAX_SEQUENCE

    c = Codec("s")
    hb = Heartbeat(2, 1, 1, 2, 1, TaskState(live=tuple(range(MAX_SEQUENCE))))
    data = c.encode(hb, sender=1, seq=1)
    assert c.decode(data).msg == hb
    env = msgpack.unpackb(data)
    task = env[5][_field_index(Heartbeat, "task")]
    task[_field_index(TaskState, "live")] = list(range(MAX_SEQUENCE + 1))
    assert c.decode(msgpack.packb(env)) is None
    assert dict(c.dropped) == {"invalid": 1}


def _field_index(cls: type, name: str) -> int:
    return [f.name for f in dataclasses.fields(cls)].index(name)
