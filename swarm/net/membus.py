"""An in-memory bus on a virtual clock: deterministic message passing for one process.

The hub keeps a priority queue of deliveries ordered by (time, sequence), so
the same seed and the same calls give the same order, bit for bit. Faults
(latency, jitter, loss, duplication, reordering, partitions, crashes) come from
a `swarm.net.faults.FaultModel` consulted once per (message, receiver) — the same
model the Zenoh bus uses. Links to and from the world node carry sensing and
actuation, not acoustic communication, so only crashes apply to them.
"""

from __future__ import annotations

import heapq
from collections import Counter

from swarm.net.bus import WORLD_ID, Handler, key_matches
from swarm.net.faults import FaultModel


class MemoryHub:
    """Routes publications between the nodes of one process on a virtual clock.

    Routing is cached: the receivers of a key (at publication) and the handlers of a
    (node, key) pair (at delivery) are computed once and kept until the next
    subscription, so a swarm of N nodes does not rescan every subscription for
    every one of its O(N^2) deliveries. Queue entries are plain tuples
    (t, seq, dst, key, payload); seq is unique, so ties never compare further.
    """

    def __init__(self, faults: FaultModel | None = None) -> None:
        self.now = 0.0
        self.faults = faults
        self._subs: list[tuple[int, str, Handler]] = []
        self._queue: list[tuple[float, int, int, str, bytes]] = []
        self._seq = 0
        self._match_cache: dict[tuple[str, str], bool] = {}
        self._dst_cache: dict[tuple[int, str], list[int]] = {}
        self._handler_cache: dict[tuple[int, str], list[Handler]] = {}
        self.stats: Counter[str] = Counter()

    def bus(self, node_id: int) -> MemoryBus:
        return MemoryBus(self, node_id)

    def _subscribe(self, node: int, expr: str, handler: Handler) -> None:
        self._subs.append((node, expr, handler))
        self._dst_cache.clear()
        self._handler_cache.clear()

    def _matches(self, expr: str, key: str) -> bool:
        ck = (expr, key)
        hit = self._match_cache.get(ck)
        if hit is None:
            hit = self._match_cache[ck] = key_matches(expr, key)
        return hit

    def _receivers(self, src: int, key: str) -> list[int]:
        """Sorted ids of the nodes other than src subscribed to key."""
        ck = (src, key)
        dsts = self._dst_cache.get(ck)
        if dsts is None:
            dsts = self._dst_cache[ck] = sorted(
                {node for node, expr, _ in self._subs if node != src and self._matches(expr, key)}
            )
        return dsts

    def _handlers(self, dst: int, key: str) -> list[Handler]:
        """dst's handlers for key, in subscription order."""
        ck = (dst, key)
        hs = self._handler_cache.get(ck)
        if hs is None:
            hs = self._handler_cache[ck] = [
                h for node, expr, h in self._subs if node == dst and self._matches(expr, key)
            ]
        return hs

    def _publish(self, src: int, key: str, payload: bytes) -> None:
        faults = self.faults
        if faults is not None and not faults.is_up(src):
            self.stats["dropped_src_down"] += 1
            return
        self.stats["published"] += 1
        now = self.now
        queue = self._queue
        push = heapq.heappush
        for dst in self._receivers(src, key):
            if faults is None or src == WORLD_ID or dst == WORLD_ID:
                self._seq += 1
                push(queue, (now, self._seq, dst, key, payload))
                continue
            times = faults.deliveries(src, dst, now)
            if not times:
                self.stats["dropped_fault"] += 1
            for t in times:
                self._seq += 1
                push(queue, (t if t > now else now, self._seq, dst, key, payload))

    def run_until(self, t: float) -> int:
        """Deliver everything due at or before t, in order; returns how many."""
        n = 0
        faults = self.faults
        queue = self._queue
        pop = heapq.heappop
        handlers = self._handlers
        while queue and queue[0][0] <= t:
            dt, _, dst, key, payload = pop(queue)
            self.now = dt
            if faults is not None and not faults.is_up(dst):
                self.stats["dropped_dst_down"] += 1
                continue
            for handler in handlers(dst, key):
                handler(key, payload)
            n += 1
        self.now = max(self.now, t)
        self.stats["delivered"] += n
        return n

    @property
    def pending(self) -> int:
        return len(self._queue)


class MemoryBus:
    """One node's view of the hub (implements swarm.net.bus.Bus)."""

    def __init__(self, hub: MemoryHub, node_id: int) -> None:
        self.hub = hub
        self.node_id = node_id

    def publish(self, key: str, payload: bytes) -> None:
        self.hub._publish(self.node_id, key, payload)

    def subscribe(self, key_expr: str, handler: Handler) -> None:
        self.hub._subscribe(self.node_id, key_expr, handler)
