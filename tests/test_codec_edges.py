"""The codec's envelope checks at their edges: sizes, sequence numbers, senders, shapes.

What `tests/test_codec.py` checks one step inside each bound, here on the bound itself, so
that moving a bound by one (a mutation run's `<` for `<=`) fails a test.
"""

from __future__ import annotations

import msgpack
import pytest

from agents.messages import Command
from swarm.net.codec import MAX_INT, MAX_PAYLOAD_BYTES, SCHEMA_VERSION, Codec, DecodeCache

CMD = Command(3, 1.0, -0.2)


def envelope(body=None, **over) -> bytes:
    fields = {"version": SCHEMA_VERSION, "kind": "cmd", "swarm": "s1", "sender": 1, "seq": 1}
    fields.update(over)
    body = [3, 1.0, -0.2] if body is None else body
    return msgpack.packb([*fields.values(), body])


def outcome(data: bytes) -> str:
    c = Codec("s1")
    r = c.decode(data)
    return "ok" if r is not None else next(iter(c.dropped))


def test_a_payload_of_the_bound_is_read_one_byte_more_is_not() -> None:
    assert outcome(b"\xc1" * MAX_PAYLOAD_BYTES) == "malformed"  # parsed, then refused
    assert outcome(b"\xc1" * (MAX_PAYLOAD_BYTES + 1)) == "oversized"


@pytest.mark.parametrize(
    ("seq", "ok"), [(0, True), (MAX_INT, True), (-1, False), (MAX_INT + 1, False)]
)
def test_sequence_numbers_within_the_wire_range(seq: int, ok: bool) -> None:
    assert outcome(envelope(seq=seq)) == ("ok" if ok else "malformed")
    c = Codec("s1")
    if ok:
        assert c.decode(c.encode(CMD, 1, seq)).seq == seq
    else:
        with pytest.raises(ValueError, match="sequence number"):
            c.encode(CMD, 1, seq)


@pytest.mark.parametrize("sender", [1.0, True, None, "1"])
def test_a_sender_that_is_not_an_int_is_malformed(sender) -> None:
    assert outcome(envelope(sender=sender)) == "malformed"


@pytest.mark.parametrize("sender", [0, -1, 7, MAX_INT])
def test_any_int_sender_decodes(sender: int) -> None:
    c = Codec("s1")
    assert c.decode(envelope(sender=sender)).sender == sender


@pytest.mark.parametrize("n", [5, 7])
def test_an_envelope_of_another_length_is_malformed(n: int) -> None:
    fields = [SCHEMA_VERSION, "cmd", "s1", 1, 1, [3, 1.0, -0.2], 0][:n]
    assert outcome(msgpack.packb(fields)) == "malformed"


def test_a_kind_that_is_not_a_string_is_unknown() -> None:
    assert outcome(envelope(kind=1)) == "unknown_kind"
    assert outcome(envelope(kind=b"cmd")) == "unknown_kind"  # bytes are not the kind's name
    # unhashable: never looked up (a lookup would raise out of the decoder)
    assert outcome(envelope(kind=["cmd"])) == "unknown_kind"
    assert outcome(envelope(kind={"k": "cmd"})) == "unknown_kind"


def test_a_map_with_non_string_keys_is_malformed() -> None:
    assert outcome(envelope(body={1: 2})) == "malformed"


def test_a_cached_payload_is_counted_each_time_it_is_dropped() -> None:
    cache = DecodeCache()
    c = Codec("s1", cache=cache)
    bad = envelope(kind="nope")
    for _ in range(3):
        assert c.decode(bad) is None
    assert dict(c.dropped) == {"unknown_kind": 3}
    good = envelope()
    assert c.decode(good).msg == CMD and c.decode(good).msg == CMD
    assert dict(c.dropped) == {"unknown_kind": 3}


def test_a_decoded_envelope_names_its_kind_sender_and_sequence() -> None:
    r = Codec("s1").decode(envelope(sender=4, seq=9))
    assert (r.kind, r.sender, r.seq, r.msg) == ("cmd", 4, 9, CMD)
