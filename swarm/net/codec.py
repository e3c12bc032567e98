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
import types
import typing
from collections import Counter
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
            row_args = typing.get_args(args[0])
            if (
                typing.get_origin(args[0]) is tuple
                and row_args
                and all(a is float for a in row_args)
            ):
                return (lambda v: [enc(x) for x in v]), _generate_float_rows(len(row_args), dec)

            def dec_var(v: Any) -> tuple:
                if type(v) is not list or len(v) > MAX_SEQUENCE:
                    raise WireError("expected a bounded list")
                return tuple([dec(x) for x in v])

            return (lambda v: [enc(x) for x in v]), dec_var
        pairs = [_compile(a) for a in args]
        encs = tuple(e for e, _ in pairs)

        def enc_fixed(v: Any) -> list:
            return [e(x) for e, x in zip(encs, v, strict=True)]

        decs = tuple(d for _, d in pairs)
        arity = len(decs)

        def dec_fixed(v: Any) -> tuple:
            if type(v) is not list or len(v) != arity:
                raise WireError(f"expected a list of {arity}")
            return tuple([d(x) for d, x in zip(decs, v, strict=False)])

        if all(a is float for a in args):
            # All-float tuples (positions, track points) are most of the wire: msgpack
            # gives back floats, so one pass of type checks replaces a call per item.
            isfinite = math.isfinite

            def enc_floats(v: Any) -> list:
                out = list(map(float, v))
                if len(out) != arity:
                    raise ValueError(f"expected {arity} values, got {len(out)}")
                return out

            def dec_floats(v: Any) -> tuple:
                if type(v) is not list or len(v) != arity:
                    raise WireError(f"expected a list of {arity}")
                for x in v:
                    if type(x) is not float or not isfinite(x):
                        return dec_fixed(v)  # ints to convert, or an error to raise
                return tuple(v)

            return enc_floats, dec_floats
        return enc_fixed, dec_fixed
    if dataclasses.is_dataclass(tp):
        return _compile_dataclass(tp)
    raise TypeError(f"unsupported wire type {tp!r}")


def _generate_float_rows(arity: int, dec_row: Converter) -> Converter:
    """Decoder of a variable-length tuple of all-float rows (tracks, point lists).

    These are the bulk of the larger messages. A row of `arity` finite floats is
    accepted inline (their sum is finite only if each is); any other row goes
    through `dec_row`, which converts ints or raises, so the result is the same as
    decoding every row with `dec_row`, without a call per row.
    """
    names = ", ".join(f"a{i}" for i in range(arity))
    lines = [
        "def dec(v):",
        "    if type(v) is not list or len(v) > MAX_SEQUENCE:",
        "        raise WireError('expected a bounded list')",
        "    out = []",
        "    append = out.append",
        "    for row in v:",
        f"        if type(row) is list and len(row) == {arity}:",
        f"            {names}, = row",
        f"            if {' and '.join(f'type(a{i}) is float' for i in range(arity))} and isfinite("
        f"{' + '.join(f'a{i}' for i in range(arity))}):",
        f"                append(({names},))",
        "                continue",
        "        append(dec_row(row))",
        "    return tuple(out)",
    ]
    ns: dict[str, Any] = {
        "WireError": WireError,
        "MAX_SEQUENCE": MAX_SEQUENCE,
        "isfinite": math.isfinite,
        "dec_row": dec_row,
    }
    exec("\n".join(lines), ns)  # noqa: S102 - code built above from the arity only
    return ns["dec"]


_COMPILED: dict[type, tuple[Converter, Converter]] = {}


def _compile_dataclass(cls: type) -> tuple[Converter, Converter]:
    if cls in _COMPILED:
        return _COMPILED[cls]
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls)]
    convs = [_compile(hints[f.name]) for f in fields]
    names = [f.name for f in fields]
    required = sum(
        1
        for f in fields
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    )

    types_ = [hints[n] for n in names]
    enc_fields = _generate_encoder(cls, names, types_, [e for e, _ in convs])
    enc: Converter = enc_fields
    params = getattr(cls, "__dataclass_params__", None)
    if params is not None and params.frozen:
        # A frozen message is often sent many times (the task state in every heartbeat):
        # remember the last one encoded. Holding it keeps its id from being reused.
        last: list[Any] = [None, None]

        def enc_memo(obj: Any) -> list:
            if obj is last[0]:
                return last[1]
            out = enc_fields(obj)
            last[0], last[1] = obj, out
            return out

        enc = enc_memo

    dec = _generate_decoder(cls, types_, [d for _, d in convs], required)
    _COMPILED[cls] = (enc, dec)
    return enc, dec


def _generate_encoder(
    cls: type,
    names: list[str],
    types_: list[Any],
    encs: list[Converter],
) -> Converter:
    """The body encoder of one dataclass as generated Python: the field list with
    `int`, `float` and `bool` applied inline and other fields through their
    converters, the same values as calling each field's converter in turn.
    """
    ns: dict[str, Any] = {}
    items: list[str] = []
    for i, (n, tp, e) in enumerate(zip(names, types_, encs, strict=True)):
        if tp is int:
            ns["_int_out"] = _int_out
            items.append(f"_int_out(o.{n})")
        elif tp in (float, bool):
            items.append(f"{tp.__name__}(o.{n})")
        elif tp is str:
            items.append(f"o.{n}")
        else:
            ns[f"e{i}"] = e
            items.append(f"e{i}(o.{n})")
    src = f"def enc(o):\n    return [{', '.join(items)}]"
    exec(src, ns)  # noqa: S102 - code built above from field names and types only
    return ns["enc"]


def _generate_decoder(
    cls: type, types_: list[Any], decs: list[Converter], required: int
) -> Converter:
    """The decoder of one dataclass as generated Python: the checks of `_int`, `_float`,
    `_bool` and `_str` inlined field by field, other fields through their converters.

    The same checks and the same constructor call (only the fields present, in order)
    as looping over the converters, without a function call per primitive field.
    """
    n_fields = len(decs)
    ns: dict[str, Any] = {
        "cls": cls,
        "WireError": WireError,
        "isfinite": math.isfinite,
        "MAX_STRING": MAX_STRING,
        "MAX_INT": MAX_INT,
        "_float": _float,
        "_int": _int,
        "_bool": _bool,
    }
    lines = [
        "def dec(v):",
        f"    if type(v) is not list or not ({required} <= len(v) <= {n_fields}):",
        f"        raise WireError({cls.__name__ + ': wrong field count'!r})",
        "    n = len(v)",
    ]
    args: list[str] = []
    for i, (tp, d) in enumerate(zip(types_, decs, strict=True)):
        if i >= required:
            lines.append(f"    if n == {i}:")
            lines.append(f"        return cls({', '.join(args)})")
        a = f"a{i}"
        lines.append(f"    {a} = v[{i}]")
        if tp is float:
            lines += [
                f"    if type({a}) is not float:",
                f"        {a} = _float({a})",
                f"    elif not isfinite({a}):",
                "        raise WireError('non-finite float')",
            ]
        elif tp is int:
            lines += [
                f"    if type({a}) is not int or not -MAX_INT <= {a} <= MAX_INT:",
                f"        _int({a})",
            ]
        elif tp is bool:
            lines += [f"    if type({a}) is not bool:", f"        _bool({a})"]
        elif tp is str:
            lines += [
                f"    if type({a}) is not str or len({a}) > MAX_STRING:",
                "        raise WireError('expected a short string')",
            ]
        else:
            ns[f"d{i}"] = d
            lines.append(f"    {a} = d{i}({a})")
        args.append(a)
    lines.append(f"    return cls({', '.join(args)})")
    exec("\n".join(lines), ns)  # noqa: S102 - code built above from field types only
    return ns["dec"]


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
        self._entries: dict[bytes, tuple[str | None, Received | None]] = {}
        self._signature: tuple[str, tuple[tuple[str, type], ...]] | None = None
        self.hits = 0
        self.misses = 0

    def bind(self, swarm: str, kinds: dict[str, type]) -> None:
        """Check (or set) what the sharing codecs decode like."""
        sig = (swarm, tuple(sorted(kinds.items())))
        if self._signature is None:
            self._signature = sig
        elif sig != self._signature:
            raise ValueError("codecs sharing a DecodeCache must have the same swarm and kinds")

    def get(self, data: bytes) -> tuple[str | None, Received | None] | None:
        hit = self._entries.get(data)
        if hit is None:
            self.misses += 1
        else:
            self.hits += 1
        return hit

    def put(self, data: bytes, outcome: tuple[str | None, Received | None]) -> None:
        entries = self._entries
        if len(entries) >= self.max_entries:
            del entries[next(iter(entries))]
        entries[data] = outcome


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
                hit = self._decode(data)
                cache.put(data, hit)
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
