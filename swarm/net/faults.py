"""Network and node faults, seeded and bus-independent: what happens to one message.

`FaultModel` answers a single question for a bus: a message from `src` to
`dst` sent at `now` arrives when (if at all, and how many times)? Both the
in-memory bus and the Zenoh bus ask it, so a scenario's faults mean the same
on either. It is pure apart from its own seeded random stream: no clocks, no
I/O, and the same seed and the same calls give the same answers.

Semantics:
- latency and jitter: delay = latency_s + uniform(-jitter_s, +jitter_s),
  clipped at 0. Jitter alone already reorders messages.
- reorder: with that probability a copy gets an extra uniform delay in
  [0, reorder_delay_s), so it overtakes or is overtaken by later messages.
- loss drops the message; duplicate delivers a second, independently delayed copy.
- partition(groups): nodes in different groups cannot talk. Nodes listed in
  no group keep talking to everyone (they bridge the groups, which makes
  connectivity non-transitive, a case Raft must survive). A new partition
  replaces the previous one; heal() removes it (not link faults or crashes).
- crash(node): a down node neither sends nor receives. deliveries() checks
  both ends at send time; a bus must also check is_up(dst) at delivery time
  (a node may crash while a message is in flight).

`FaultSchedule` holds timed `FaultEvent`s (from a scenario's `[[faults]]`
tables via `parse_fault_events`) and applies them to a model. Crash and
restart events only mark the model; the host also stops and restarts the node.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from world.params import param
from world.random_stream import uniforms

ACTIONS = ("partition", "heal", "crash", "restart", "link")


@dataclass(frozen=True)
class LinkFaults:
    """Faults on one directed link (or the default for all links)."""

    latency_s: float = param(0.0, min=0.0, max=60.0, unit="s", help="one-way base delay")
    jitter_s: float = param(
        0.0,
        min=0.0,
        max=60.0,
        unit="s",
        help="delay varies uniformly by +-jitter_s around latency_s (clipped at 0)",
    )
    loss: float = param(0.0, min=0.0, max=1.0, help="probability a message is dropped")
    duplicate: float = param(0.0, min=0.0, max=1.0, help="probability a message is delivered twice")
    reorder: float = param(
        0.0,
        min=0.0,
        max=1.0,
        help="probability a copy is held back by an extra random delay (reordering)",
    )
    reorder_delay_s: float = param(
        0.2,
        min=0.0,
        max=60.0,
        unit="s",
        help="the extra delay of a reordered copy is uniform in [0, reorder_delay_s)",
    )

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Ranges the model relies on; names the field at fault."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            lo, hi = f.metadata.get("min"), f.metadata.get("max")
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ValueError(f"{f.name}: expected a finite number, got {v!r}")
            if lo is not None and v < lo or hi is not None and v > hi:
                raise ValueError(f"{f.name}: expected a value between {lo:g} and {hi:g}, got {v!r}")


class FaultModel:
    """Per-link faults, partitions and crashed nodes, with one seeded random stream."""

    def __init__(self, seed: int, default: LinkFaults | None = None) -> None:
        self._u = uniforms(np.random.default_rng(seed)).__next__
        self._default = default if default is not None else LinkFaults()
        self._links: dict[tuple[int, int], LinkFaults] = {}
        self._group: dict[int, int] = {}
        # The crashed nodes. Read-only outside this class: a bus's per-delivery check
        # tests membership here rather than calling is_up once per receiver.
        self.crashed: set[int] = set()

    # --- configuration ---------------------------------------------------------------
    @property
    def default(self) -> LinkFaults:
        return self._default

    def set_default(self, faults: LinkFaults) -> None:
        """Faults of every link without its own setting."""
        self._default = faults

    def set_link(self, src: int, dst: int, faults: LinkFaults | None) -> None:
        """Faults of the directed link src -> dst; None returns it to the default."""
        if faults is None:
            self._links.pop((src, dst), None)
        else:
            self._links[(src, dst)] = faults

    def link(self, src: int, dst: int) -> LinkFaults:
        """The faults in force on src -> dst."""
        return self._links.get((src, dst), self._default)

    def clear_links(self) -> None:
        """Drop every per-link setting."""
        self._links.clear()

    def partition(self, groups: Sequence[Iterable[int]]) -> None:
        """Cut the network between groups; unlisted nodes still reach everyone."""
        group: dict[int, int] = {}
        for gi, members in enumerate(groups):
            for node in members:
                if node in group:
                    raise ValueError(f"node {node} is in more than one partition group")
                group[node] = gi
        self._group = group

    def heal(self) -> None:
        """Remove the partition (link faults and crashes stay)."""
        self._group = {}

    @property
    def partitioned(self) -> bool:
        return bool(self._group)

    def can_talk(self, src: int, dst: int) -> bool:
        """Whether the partition lets src reach dst (ignores crashes and loss)."""
        gs = self._group.get(src)
        gd = self._group.get(dst)
        return gs is None or gd is None or gs == gd

    def crash(self, node: int) -> None:
        self.crashed.add(node)

    def restart(self, node: int) -> None:
        self.crashed.discard(node)

    def is_up(self, node: int) -> bool:
        return node not in self.crashed

    @property
    def down(self) -> frozenset[int]:
        return frozenset(self.crashed)

    # --- the question a bus asks ----------------------------------------------------
    def common_delay(self) -> float | None:
        """The delay of every message on every link, when the network is that simple.

        Not None only with no crash, no partition, no per-link setting and a default
        that neither loses, duplicates, jitters nor reorders: then `deliveries` is
        [now + delay] for any pair and draws no random number, so a bus may skip it.
        """
        if self.crashed or self._group or self._links:
            return None
        f = self._default
        if f.loss > 0.0 or f.duplicate > 0.0 or f.jitter_s > 0.0 or f.reorder > 0.0:
            return None
        return f.latency_s

    def deliveries(self, src: int, dst: int, now: float) -> list[float]:
        """Delivery times of one message src -> dst sent at `now`: [] dropped, 2 = duplicated."""
        down = self.crashed
        if down and (src in down or dst in down):
            return []
        group = self._group
        if group:
            gs = group.get(src)
            gd = group.get(dst)
            if gs is not None and gd is not None and gs != gd:
                return []
        f = self._links.get((src, dst), self._default) if self._links else self._default
        u = self._u
        if f.loss > 0.0 and u() < f.loss:
            return []
        copies = 2 if f.duplicate > 0.0 and u() < f.duplicate else 1
        out = []
        for _ in range(copies):
            d = f.latency_s
            if f.jitter_s > 0.0:
                d += f.jitter_s * (2.0 * u() - 1.0)
                if d < 0.0:
                    d = 0.0
            if f.reorder > 0.0 and u() < f.reorder:
                d += f.reorder_delay_s * u()
            out.append(now + d)
        return out

    def transport_delivery(self, src: int, dst: int, now: float) -> float | None:
        """When a transport event from src (a liveliness change) sent at `now` reaches dst.

        The link's latency and jitter apply, but not loss, duplication or
        reordering: those are injected on messages, and the transport itself
        retransmits (a live bus hands liveliness over outside the fault model).
        None across a partition or when either end is down.
        """
        if src in self.crashed or dst in self.crashed or not self.can_talk(src, dst):
            return None
        f = self.link(src, dst)
        d = f.latency_s
        if f.jitter_s > 0.0:
            d = max(0.0, d + f.jitter_s * (2.0 * self._u() - 1.0))
        return now + d


@dataclass(frozen=True)
class FaultEvent:
    """One scheduled change: at time `t` do `action` with `args` (see ACTIONS)."""

    t: float
    action: str
    args: Mapping[str, Any] = field(default_factory=dict)


class FaultSchedule:
    """Timed fault events in time order (stable for equal times), consumed by `due`."""

    def __init__(self, events: Iterable[FaultEvent] = ()) -> None:
        self._events = sorted(events, key=lambda e: e.t)
        self._next = 0

    @property
    def events(self) -> tuple[FaultEvent, ...]:
        return tuple(self._events)

    def __len__(self) -> int:
        return len(self._events)

    @property
    def next_time(self) -> float:
        """Time of the next pending event (inf when none is left)."""
        return self._events[self._next].t if self._next < len(self._events) else math.inf

    def due(self, now: float) -> list[FaultEvent]:
        """Events with t <= now not returned before, in order."""
        start = self._next
        while self._next < len(self._events) and self._events[self._next].t <= now:
            self._next += 1
        return self._events[start : self._next]

    def reset(self) -> None:
        """Replay from the start."""
        self._next = 0

    @staticmethod
    def apply(model: FaultModel, event: FaultEvent) -> None:
        """Apply one event to the model (crash/restart also need the host to stop the node)."""
        a = event.args
        if event.action == "partition":
            model.partition([set(g) for g in a["groups"]])
        elif event.action == "heal":
            model.heal()
        elif event.action == "crash":
            model.crash(int(a["node"]))
        elif event.action == "restart":
            model.restart(int(a["node"]))
        elif event.action == "link":
            changes = {k: float(v) for k, v in a.items() if k in _LINK_FIELDS}
            if "src" in a:
                src, dst = int(a["src"]), int(a["dst"])
                model.set_link(src, dst, dataclasses.replace(model.link(src, dst), **changes))
            else:
                model.set_default(dataclasses.replace(model.default, **changes))
        else:
            raise ValueError(f"unknown fault action {event.action!r}; expected one of {ACTIONS}")


_LINK_FIELDS = {f.name: f for f in dataclasses.fields(LinkFaults)}
_ALLOWED: dict[str, set[str]] = {
    "partition": {"groups"},
    "heal": set(),
    "crash": {"node"},
    "restart": {"node"},
    "link": {"src", "dst", *_LINK_FIELDS},
}


def _is_int(v: Any) -> bool:
    return type(v) is int


def _is_number(v: Any) -> bool:
    return type(v) in (int, float) and math.isfinite(v)


def parse_fault_event(table: Mapping[str, Any], where: str = "faults") -> FaultEvent:
    """One `[[faults]]` table -> FaultEvent; ValueError names the key and what was expected.

    A `link` event changes only the fields it names, on top of what the link
    (src, dst given) or the default (neither given) had before.
    """
    if not isinstance(table, Mapping):
        raise ValueError(f"{where}: expected a table, got {table!r}")
    if "at_s" not in table:
        raise ValueError(f"{where}: missing key 'at_s' (expected the event time in seconds, >= 0)")
    at = table["at_s"]
    if not _is_number(at) or at < 0:
        raise ValueError(f"{where}.at_s: expected a number >= 0 (seconds), got {at!r}")
    action = table.get("action")
    if action not in ACTIONS:
        expected = ", ".join(f'"{a}"' for a in ACTIONS)
        if "action" not in table:
            raise ValueError(f"{where}: missing key 'action' (expected one of {expected})")
        raise ValueError(f"{where}.action: expected one of {expected}, got {action!r}")
    args = {k: v for k, v in table.items() if k not in ("at_s", "action")}
    allowed = _ALLOWED[action]
    for k in args:
        if k not in allowed:
            ok = ", ".join(["at_s", "action", *sorted(allowed)])
            raise ValueError(f"{where}.{k}: unknown key for action '{action}' (allowed: {ok})")
    if action in ("crash", "restart"):
        if "node" not in args:
            raise ValueError(f"{where}: missing key 'node' (expected an integer node id)")
        if not _is_int(args["node"]):
            raise ValueError(f"{where}.node: expected an integer node id, got {args['node']!r}")
    elif action == "partition":
        args["groups"] = _parse_groups(args.get("groups"), f"{where}.groups")
    elif action == "link":
        _check_link_args(args, where)
    return FaultEvent(float(at), action, args)


def _parse_groups(groups: Any, where: str) -> tuple[tuple[int, ...], ...]:
    expected = "a list of lists of integer node ids, e.g. [[1, 2], [3, 4, 5]]"
    if groups is None:
        raise ValueError(f"{where}: missing (expected {expected})")
    if not isinstance(groups, (list, tuple)) or not groups:
        raise ValueError(f"{where}: expected {expected}, got {groups!r}")
    seen: set[int] = set()
    out = []
    for i, g in enumerate(groups):
        if not isinstance(g, (list, tuple)) or not g or not all(_is_int(n) for n in g):
            raise ValueError(f"{where}[{i}]: expected a non-empty list of integer ids, got {g!r}")
        dup = seen.intersection(g)
        if dup or len(set(g)) != len(g):
            raise ValueError(f"{where}[{i}]: node {sorted(dup or g)[0]} is listed more than once")
        seen.update(g)
        out.append(tuple(g))
    return tuple(out)


def _check_link_args(args: dict[str, Any], where: str) -> None:
    if ("src" in args) != ("dst" in args):
        raise ValueError(f"{where}: give both 'src' and 'dst' (one directed link) or neither")
    for k in ("src", "dst"):
        if k in args and not _is_int(args[k]):
            raise ValueError(f"{where}.{k}: expected an integer node id, got {args[k]!r}")
    given = [k for k in args if k in _LINK_FIELDS]
    if not given:
        names = ", ".join(_LINK_FIELDS)
        raise ValueError(f"{where}: a 'link' event needs at least one of {names}")
    for k in given:
        v = args[k]
        meta = _LINK_FIELDS[k].metadata
        lo, hi = meta["min"], meta["max"]
        if not _is_number(v) or v < lo or v > hi:
            unit = f" {meta['unit']}" if meta.get("unit") else ""
            raise ValueError(
                f"{where}.{k}: expected a number between {lo:g} and {hi:g}{unit}, got {v!r}"
            )


def parse_fault_events(tables: Sequence[Mapping[str, Any]]) -> list[FaultEvent]:
    """All `[[faults]]` tables of a scenario, in file order (FaultSchedule sorts them)."""
    if not isinstance(tables, (list, tuple)):
        raise ValueError(f"faults: expected a list of [[faults]] tables, got {tables!r}")
    return [parse_fault_event(t, f"faults[{i}]") for i, t in enumerate(tables)]


__all__ = [
    "ACTIONS",
    "FaultEvent",
    "FaultModel",
    "FaultSchedule",
    "LinkFaults",
    "parse_fault_event",
    "parse_fault_events",
]
