"""The wire format: msgpack envelopes around the project's message dataclasses.

An envelope is the msgpack array ``[schema_version, kind, swarm, sender, seq, body]``
where body lists the message's fields in declaration order (nested messages
as nested lists). Decoding is driven by each dataclass's type annotations,
compiled once per class into converters (`swarm.net.wiretypes`, run as
`swarm.net.wirecode`'s generated equivalents) that check every value: ints are
ints (not bools) of at most MAX_INT in size (terms, versions and sequence
numbers stay exact as floats and a term + 1 still encodes), floats are
finite, tuples have the declared arity and a bounded length, strings are
bounded. Anything that does not fit, including foreign swarms, other schema
versions, unknown kinds and oversized payloads, is dropped and counted:
`decode` returns None and never raises.
"""

from __future__ import annotations

import typing
from collections import Counter, OrderedDict
from collections.abc import Iterable
from typing import Any, NamedTuple

import msgpack

from swarm.net.wirecode import fast_converters
from swarm.net.wiretypes import (
    MAX_INT,
    MAX_PAYLOAD_BYTES,
    MAX_SEQUENCE,
    MAX_STRING,
    WireError,
)

SCHEMA_VERSION = 2  # 2: heartbeats and their acks carry the send time (leases)

__all__ = [
    "MAX_INT",
    "MAX_PAYLOAD_BYTES",
    "MAX_SEQUENCE",
    "MAX_STRING",
    "SCHEMA_VERSION",
    "Codec",
    "DecodeCache",
    "Received",
    "WireError",
    "default_message_types",
]


class Received(NamedTuple):
    """A decoded envelope (a named tuple: built for every message, at a fraction of a
    frozen dataclass's cost)."""

    kind: str
    sender: int
    seq: int
    msg: Any


class DecodeCache:
    """What each payload decoded to, shared by the codecs of one process.

    The in-memory bus hands the same payload object to every receiver of a
    publication; with a shared cache the envelope is parsed and validated once
    and every receiver gets the same (immutable) message. Drops are still
    counted by each receiving codec. Codecs may share a cache only if they
    decode alike (same swarm, same kinds). Entries are kept first in, first out
    up to `max_entries`; an evicted payload is simply decoded again.
    """

    def __init__(self, max_entries: int = 8192) -> None:
        self.max_entries = max_entries
        # Ordered, so the oldest entry goes in O(1) (a dict's first key after many
        # deletions at its front is found by a scan past the holes they leave).
        self._entries: OrderedDict[bytes, tuple[str | None, Received | None]] = OrderedDict()
        self._signature: tuple[str, tuple[tuple[str, type], ...]] | None = None
        self.misses = 0
        # `get(data)`: the outcome decoded for that payload, or None (one per receiver:
        # the dict's own method, without a Python call around it).
        self.get = self._entries.get

    def bind(self, swarm: str, kinds: dict[str, type]) -> None:
        """Check (or set) what the sharing codecs decode like."""
        sig = (swarm, tuple(sorted(kinds.items())))
        if self._signature is None:
            self._signature = sig
        elif sig != self._signature:
            raise ValueError("codecs sharing a DecodeCache must have the same swarm and kinds")

    def put(
        self, data: bytes, outcome: tuple[str | None, Received | None]
    ) -> tuple[str | None, Received | None]:
        """Remember what `data` decoded to (a miss of `get`); returns `outcome`."""
        self.misses += 1
        entries = self._entries
        if len(entries) >= self.max_entries:
            entries.popitem(last=False)
        entries[data] = outcome
        return outcome


class Codec:
    """Encodes and decodes envelopes for one swarm; counts what it drops."""

    def __init__(
        self,
        swarm: str,
        message_types: Iterable[type] | None = None,
        cache: DecodeCache | None = None,
    ) -> None:
        self.swarm = swarm
        self.kinds: dict[str, type] = {}
        self._converters: dict[type, tuple[Any, Any]] = {}  # class -> (to_wire, from_wire)
        for cls in message_types if message_types is not None else default_message_types():
            kind = cls.KIND
            if kind in self.kinds and self.kinds[kind] is not cls:
                raise ValueError(f"duplicate message kind {kind!r}")
            self.kinds[kind] = cls
            self._converters[cls] = fast_converters(cls)
        self.dropped: Counter[str] = Counter()
        self.cache = cache
        if cache is not None:
            cache.bind(swarm, self.kinds)
        self._pack = msgpack.Packer(use_bin_type=True).pack  # the same bytes as packb

    def encode(self, msg: Any, sender: int, seq: int) -> bytes:
        """The envelope's bytes; ValueError (or TypeError) if `msg` does not fit the wire."""
        if not 0 <= seq <= MAX_INT:
            raise ValueError(f"sequence number {seq} out of the wire's range")
        cls = type(msg)
        return self._pack(
            [SCHEMA_VERSION, cls.KIND, self.swarm, sender, seq, self._converters[cls][0](msg)]
        )

    def decode(self, data: bytes) -> Received | None:
        """Decode one envelope, or count why not and return None."""
        cache = self.cache
        if cache is None or type(data) is not bytes:
            reason, received = self.decode_uncounted(data)
        else:
            hit = cache.get(data)
            if hit is None:
                hit = cache.put(data, self.decode_uncounted(data))
            reason, received = hit
        if reason is not None:
            self.dropped[reason] += 1
        return received

    def decode_uncounted(self, data: bytes) -> tuple[str | None, Received | None]:
        """(why it was dropped, None) or (None, the decoded envelope); counts nothing
        (`decode` counts, and shares the outcome through the cache)."""
        if len(data) > MAX_PAYLOAD_BYTES:
            return "oversized", None
        try:
            env = msgpack.unpackb(data, raw=False, strict_map_key=True, use_list=True)
        except Exception:  # noqa: BLE001 - any parse failure is just malformed input
            return "malformed", None
        if type(env) is not list or len(env) != 6:
            return "malformed", None
        version, kind, swarm, sender, seq, body = env
        if version != SCHEMA_VERSION:
            return "version", None
        if swarm != self.swarm:
            return "foreign", None
        cls = self.kinds.get(kind) if type(kind) is str else None
        if cls is None:
            return "unknown_kind", None
        if type(sender) is not int or type(seq) is not int or not 0 <= seq <= MAX_INT:
            return "malformed", None
        try:
            msg = self._converters[cls][1](body)
        except (WireError, TypeError, ValueError):
            return "invalid", None
        return None, Received(kind, sender, seq, msg)

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())


def default_message_types() -> list[type]:
    """Every message kind the project sends."""
    from agents import messages as m
    from agents.consensus import messages as cm
    from swarm.net.messages import MESSAGE_TYPES as live_types

    kinds: list[type] = [m.Observation, m.Command, m.AuvState, m.PlanView, *live_types]
    kinds.extend(typing.get_args(cm.Message))
    return kinds
