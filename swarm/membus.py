"""An in-memory bus on a virtual clock: deterministic message passing for one process.

The hub keeps a priority queue of deliveries ordered by (time, sequence), so
the same seed and the same calls give the same order, bit for bit. Faults
(latency, jitter, loss, duplication, reordering, partitions, crashes) come from
a `swarm.faults.FaultModel` consulted once per (message, receiver) — the same
model the Zenoh bus uses. Links to and from the world node carry sensing and
actuation, not acoustic communication, so only crashes apply to them.
"""

from __future__ import annotations

import heapq
from collections import Counter
from dataclasses import dataclass, field

from swarm.bus import WORLD_ID, Handler, key_matches
from swarm.faults import FaultModel


@dataclass(order=True)
class _Delivery:
    t: float
    seq: int
    dst: int = field(compare=False)
    key: str = field(compare=False)
    payload: bytes = field(compare=False)


class MemoryHub:
    """Routes publications between the nodes of one process on a virtual clock."""

    def __init__(self, faults: FaultModel | None = None) -> None:
        self.now = 0.0
        self.faults = faults
        self._subs: list[tuple[int, str, Handler]] = []
        self._queue: list[_Delivery] = []
        self._seq = 0
        self._match_cache: dict[tuple[str, str], bool] = {}
        self.stats: Counter[str] = Counter()

    def bus(self, node_id: int) -> MemoryBus:
        return MemoryBus(self, node_id)

    def _subscribe(self, node: int, expr: str, handler: Handler) -> None:
        self._subs.append((node, expr, handler))

    def _matches(self, expr: str, key: str) -> bool:
        ck = (expr, key)
        hit = self._match_cache.get(ck)
        if hit is None:
            hit = self._match_cache[ck] = key_matches(expr, key)
        return hit

    def _publish(self, src: int, key: str, payload: bytes) -> None:
        faults = self.faults
        if faults is not None and not faults.is_up(src):
            self.stats["dropped_src_down"] += 1
            return
        self.stats["published"] += 1
        dsts = sorted(
            {node for node, expr, _ in self._subs if node != src and self._matches(expr, key)}
        )
        for dst in dsts:
            if faults is None or src == WORLD_ID or dst == WORLD_ID:
                times = [self.now]
            else:
                times = faults.deliveries(src, dst, self.now)
                if not times:
                    self.stats["dropped_fault"] += 1
            for t in times:
                self._seq += 1
                heapq.heappush(
                    self._queue, _Delivery(max(t, self.now), self._seq, dst, key, payload)
                )

    def run_until(self, t: float) -> int:
        """Deliver everything due at or before t, in order; returns how many."""
        n = 0
        faults = self.faults
        while self._queue and self._queue[0].t <= t:
            d = heapq.heappop(self._queue)
            self.now = d.t
            if faults is not None and not faults.is_up(d.dst):
                self.stats["dropped_dst_down"] += 1
                continue
            for node, expr, handler in self._subs:
                if node == d.dst and self._matches(expr, d.key):
                    handler(d.key, d.payload)
            n += 1
        self.now = max(self.now, t)
        self.stats["delivered"] += n
        return n

    @property
    def pending(self) -> int:
        return len(self._queue)


class MemoryBus:
    """One node's view of the hub (implements swarm.bus.Bus)."""

    def __init__(self, hub: MemoryHub, node_id: int) -> None:
        self.hub = hub
        self.node_id = node_id

    def publish(self, key: str, payload: bytes) -> None:
        self.hub._publish(self.node_id, key, payload)

    def subscribe(self, key_expr: str, handler: Handler) -> None:
        self.hub._subscribe(self.node_id, key_expr, handler)
