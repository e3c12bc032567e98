"""The wire format: msgpack envelopes around the project's message dataclasses.

An envelope is the msgpack array ``[schema_version, kind, swarm, sender, seq, body]``
where body lists the message's fields in declaration order (nested messages
as nested lists). Decoding is driven by each dataclass's type annotations,
compiled once per class into a converter that checks every value: ints are
ints (not bools) of at most MAX_INT in size (terms, versions and sequence
numbers stay exact as floats and a term + 1 still encodes), floats are
finite, tuples have the declared arity and a bounded length, strings are
bounded. Anything that does not fit, including foreign swarms, other schema
versions, unknown kinds and oversized payloads, is dropped and counted:
`decode` returns None and never raises.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import types
import typing
from collections import Counter, OrderedDict
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import msgpack

SCHEMA_VERSION = 2  # 2: heartbeats and their acks carry the send time (leases)
MAX_PAYLOAD_BYTES = 256 * 1024
MAX_SEQUENCE = 4096
MAX_STRING = 256
MAX_INT = 2**53  # bound on every int, both ways


class WireError(ValueError):
    """A value does not match its declared type (internal to decoding)."""


@dataclass(frozen=True)
class Received:
    """A decoded envelope."""

    kind: str
    sender: int
    seq: int
    msg: Any


Converter = Callable[[Any], Any]
_call = operator.call  # _call(f, x) is f(x): maps converters over their values


def _int(v: Any) -> int:
    if type(v) is not int:
        raise WireError(f"expected int, got {type(v).__name__}")
    if not -MAX_INT <= v <= MAX_INT:
        raise WireError("int out of range")
    return v


def _int_out(v: Any) -> int:
    """Encode side of `_int`: a message this codec would refuse is not sent."""
    out = int(v)
    if not -MAX_INT <= out <= MAX_INT:
        raise ValueError(f"int {out} out of the wire's range (|x| <= 2**53)")
    return out


def _float(v: Any) -> float:
    if type(v) is float:
        if not math.isfinite(v):
            raise WireError("non-finite float")
        return v
    if type(v) is int:
        return float(v)
    raise WireError(f"expected float, got {type(v).__name__}")


def _bool(v: Any) -> bool:
    if type(v) is not bool:
        raise WireError(f"expected bool, got {type(v).__name__}")
    return v


def _str(v: Any) -> str:
    if type(v) is not str or len(v) > MAX_STRING:
        raise WireError("expected a short string")
    return v


def _compile(tp: Any) -> tuple[Converter, Converter]:
    """Return (to_wire, from_wire) converters for a type annotation."""
    if tp is int:
        return _int_out, _int
    if tp is float:
        return float, _float
    if tp is bool:
        return bool, _bool
    if tp is str:
        return (lambda v: v), _str
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (types.UnionType, typing.Union):
        inner = [a for a in args if a is not type(None)]
        if len(inner) != 1 or len(args) != 2:
            raise TypeError(f"only 'X | None' unions are supported, got {tp}")
        enc, dec = _compile(inner[0])
        return (lambda v: None if v is None else enc(v)), (lambda v: None if v is None else dec(v))
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            enc, dec = _compile(args[0])

            def dec_var(v: Any) -> tuple:
                if type(v) is not list or len(v) > MAX_SEQUENCE:
                    raise WireError("expected a bounded list")
                return tuple(map(dec, v))

            return (lambda v: list(map(enc, v))), dec_var
        pairs = [_compile(a) for a in args]
        encs = tuple(e for e, _ in pairs)
        decs = tuple(d for _, d in pairs)
        arity = len(decs)

        def enc_fixed(v: Any) -> list:
            out = list(map(_call, encs, v))
            if len(out) != arity or len(v) != arity:
                raise ValueError(f"expected {arity} values, got {len(v)}")
            return out

        def dec_fixed(v: Any) -> tuple:
            if type(v) is not list or len(v) != arity:
                raise WireError(f"expected a list of {arity}")
            return tuple(map(_call, decs, v))

        return enc_fixed, dec_fixed
    if dataclasses.is_dataclass(tp):
        return _compile_dataclass(tp)
    raise TypeError(f"unsupported wire type {tp!r}")


_COMPILED: dict[type, tuple[Converter, Converter]] = {}


def _field_values(names: list[str]) -> Callable[[Any], tuple]:
    """obj -> the values of its attributes `names`, as a tuple (attrgetter gives the bare
    value for a single name and is not defined for none)."""
    if len(names) > 1:
        return operator.attrgetter(*names)
    if names:
        get = operator.attrgetter(names[0])
        return lambda obj: (get(obj),)
    return lambda obj: ()


def _compile_dataclass(cls: type) -> tuple[Converter, Converter]:
    """(to_wire, from_wire) of a message dataclass: its fields as a list in declaration
    order, each through its own converter; trailing fields that have defaults may be
    missing on the wire."""
    if cls in _COMPILED:
        return _COMPILED[cls]
    hints = typing.get_type_hints(cls)
    fields = dataclasses.fields(cls)
    names = [f.name for f in fields]
    convs = [_compile(hints[n]) for n in names]
    encs = tuple(e for e, _ in convs)
    decs = tuple(d for _, d in convs)
    required = sum(
        1
        for f in fields
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    )
    values = _field_values(names)

    def enc(obj: Any) -> list:
        return list(map(_call, encs, values(obj)))

    def dec(v: Any) -> Any:
        if type(v) is not list or not required <= len(v) <= len(decs):
            raise WireError(f"{cls.__name__}: wrong field count")
        return cls(*map(_call, decs, v))

    _COMPILED[cls] = (enc, dec)
    return enc, dec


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
        for cls in message_types if message_types is not None else default_message_types():
            kind = cls.KIND
            if kind in self.kinds and self.kinds[kind] is not cls:
                raise ValueError(f"duplicate message kind {kind!r}")
            self.kinds[kind] = cls
            _compile_dataclass(cls)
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
            [SCHEMA_VERSION, cls.KIND, self.swarm, sender, seq, _COMPILED[cls][0](msg)]
        )

    def decode(self, data: bytes) -> Received | None:
        """Decode one envelope, or count why not and return None."""
        cache = self.cache
        if cache is None or type(data) is not bytes:
            reason, received = self._decode(data)
        else:
            hit = cache.get(data)
            if hit is None:
                hit = cache.put(data, self._decode(data))
            reason, received = hit
        if reason is not None:
            self.dropped[reason] += 1
        return received

    def _decode(self, data: bytes) -> tuple[str | None, Received | None]:
        """(why it was dropped, None) or (None, the decoded envelope)."""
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
            msg = _COMPILED[cls][1](body)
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
