"""Raft's invariants for `swarm chaos`, checked by the cluster after every event.

Invariants:
- election safety: at most one leader per term, over the whole run;
- lease safety: no two up leaders both hold a lease (`RaftNode.lease_expiry`)
  at the same moment;
- register safety: no two nodes ever hold different task states under the
  same (task_term, task_version) stamp;
- durability: a new leader of term T holds, before it re-publishes, a stamp
  at least the highest stamp of an earlier term that a leader had seen
  acknowledged by a majority (the single-register form of Raft's leader
  completeness; a late leader of a lower term need not know a later term's
  plan, and is deposed by it);
- liveness after heal: a leader acknowledged by a majority within
  `heal_bound_s` of the heal (see `heal_bound`).

Measured on the way: failover, from the crash of a majority-acknowledged
leader to a new leader (higher term) acknowledged by a majority, in simulated
ms, under whatever faults are active then; and split votes: the elections
(terms in which some node became a candidate) that never had a leader.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from agents.consensus import LEADER, RaftNode
from agents.consensus.node import CANDIDATE

_MISSING = object()


class Invariants:
    """The invariants over one schedule, fed by the cluster as its nodes change.

    `nodes[i]` is node i's current object, the cluster's own list (it puts a new
    object there on a restart and then calls `restarted(i)`). The cluster calls
    `observe(i, now)` after every call on node i, `crashed(i, now)` just before
    it crashes node i, `healed(now)` at the heal and `overdue(now)` when
    `bound` seconds have passed since. `on_live(now)` is called once, when a
    leader is acknowledged by a majority after the heal.
    """

    __slots__ = (
        "nodes",
        "ids",
        "bound",
        "on_live",
        "violations",
        "failovers_s",
        "heal_to_leader_s",
        "leader_of",
        "candidate_terms",
        "registry",
        "committed",
        "stamp",
        "pending",
        "heal_t",
        "heal_done",
    )

    def __init__(
        self,
        nodes: list[RaftNode | None],
        ids: tuple[int, ...],
        bound: float,
        on_live: Callable[[float], None],
    ) -> None:
        self.nodes = nodes
        self.ids = ids
        self.bound = bound
        self.on_live = on_live
        self.violations: list[str] = []
        self.failovers_s: list[float] = []
        self.heal_to_leader_s: float | None = None
        self.leader_of: dict[int, int] = {}
        self.candidate_terms: set[int] = set()
        self.registry: dict[tuple[int, int], object] = {(0, 0): None}
        self.committed: dict[int, int] = {}  # term -> highest version its leader saw majority-acked
        self.stamp = [(0, 0)] * len(nodes)  # the stamp each node was last seen with
        # Failover bookkeeping: (crash time, crashed leader's term) while waiting.
        self.pending: list[tuple[float, int]] = []
        self.heal_t = math.inf
        self.heal_done = False

    def violation(self, now: float, text: str) -> None:
        self.violations.append(f"t={now:.3f}s: {text}")

    def observe(self, i: int, now: float) -> None:
        """Check node i after a call on it: the per-event path, kept direct."""
        n = self.nodes[i]
        role = n.role
        if role == LEADER:
            term = n.term
            leader_of = self.leader_of
            prev = leader_of.get(term)
            if prev is None:
                leader_of[term] = i
                earlier = max(
                    ((t, v) for t, v in self.committed.items() if t < term), default=(0, 0)
                )
                if self.stamp[i] < earlier:
                    self.violation(
                        now,
                        f"node {i} leads term {term} from stamp {self.stamp[i]}, older than the"
                        f" majority-acknowledged {earlier}",
                    )
            elif prev != i:
                self.violation(now, f"two leaders in term {term}: nodes {prev} and {i}")
            acked_version = n.acked_version
            committed = self.committed
            if acked_version > committed.get(term, 0):
                committed[term] = acked_version
            if (self.pending or (now >= self.heal_t and not self.heal_done)) and n.has_quorum:
                self.acknowledged(term, now)
            lease = n.lease_expiry
            if lease > now:
                nodes = self.nodes
                for j in self.ids:
                    other = nodes[j]
                    if j != i and other.up and other.role == LEADER and other.lease_expiry > now:
                        self.violation(
                            now,
                            f"leases overlap: node {i} (term {term}) and node {j}"
                            f" (term {other.term}) both hold one",
                        )
        elif role == CANDIDATE:
            self.candidate_terms.add(n.term)
        key = (n.task_term, n.task_version)
        stamp = self.stamp
        if key != stamp[i]:
            stamp[i] = key
            task = n.task
            registry = self.registry
            seen = registry.get(key, _MISSING)
            if seen is _MISSING:
                registry[key] = task
            elif seen is not task and seen != task:
                self.violation(now, f"node {i} holds a different task state for stamp {key}")

    def acknowledged(self, term: int, now: float) -> None:
        """A leader of `term` is acknowledged by a majority at `now`."""
        pending = self.pending
        if pending and term > pending[0][1]:
            self.failovers_s.append(now - pending[0][0])
            pending.clear()
        if now >= self.heal_t and not self.heal_done:
            self.heal_done = True
            self.heal_to_leader_s = now - self.heal_t
            self.on_live(now)

    def crashed(self, i: int, now: float) -> None:
        """Node i (up) is about to crash: a failover starts if it led with a majority."""
        n = self.nodes[i]
        if n.role == LEADER and n.has_quorum and not self.pending:
            self.pending.append((now, n.term))

    def restarted(self, i: int) -> None:
        """`nodes[i]` is a new object: check its register again."""
        self.stamp[i] = (-1, -1)

    def healed(self, now: float) -> None:
        """The faults end: from now on a majority-acknowledged leader is due."""
        self.heal_t = now

    def overdue(self, now: float) -> bool:
        """`bound` after the heal: a violation (and True) if no leader was acknowledged."""
        if self.heal_done:
            return False
        self.violation(
            now, f"no leader acknowledged by a majority within {self.bound:.1f} s of the heal"
        )
        return True

    @property
    def failovers_unresolved(self) -> int:
        return len(self.pending)

    @property
    def elections(self) -> int:
        return len(self.candidate_terms)

    @property
    def leaderless_elections(self) -> int:
        return sum(1 for term in self.candidate_terms if term not in self.leader_of)


__all__ = ["Invariants"]
