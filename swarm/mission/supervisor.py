"""The mission supervisor: what both runtimes decide about a mission beyond stepping the world.

It owns the scenario's failure schedule (who fails when, drawn from the
mission's own seeded stream), the scheduled network faults that are due, the
log of leader changes, the collisions seen so far, the outcome and the scores.
With `world.collision_disables` a collision fails the AUVs in it the same way,
through `due_failures`. The in-process runner, the live world node and the viewer all ask it, so a
simulation and a live run fail the same AUV at the same time, name the same
outcome and score alike. How a runtime learns who leads differs (the runner
reads the agents' consensus state, the world node their state messages), so
the supervisor is handed a `leader` function; what a runtime does with a
failure or a fault (crash a memory-bus link, or publish a notice) stays with
the runtime.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm.mission.scenario import LoadedScenario
from swarm.net.faults import FaultEvent
from swarm.net.messages import CollisionEvent, LeaderChange
from world.metrics import CollisionEvent as WorldCollision
from world.simulation import World

Leader = Callable[[], tuple[int, int] | None]  # (leader id, term) as the runtime sees it

# Contacts that disable an AUV under `world.collision_disables`: rock, a dynamic obstacle,
# another AUV inside R_d. Touching the target is what a hunt aims near, not a wreck.
DISABLING_KINDS = ("map", "obstacle", "auv")


@dataclass(frozen=True)
class Failure:
    """A scheduled failure that came due: the AUV that failed, or None with the reason."""

    t: float
    who: str  # the schedule's entry: an id, "leader" or "random"; or "map collision" etc.
    victim: int | None

    @property
    def text(self) -> str:
        if self.victim is None:
            return f"no AUV to fail for '{self.who}'"
        return f"AUV{self.victim} failed ({self.who})"


def collision_ids(world: World, c: WorldCollision) -> list[int]:
    """AUV ids of a collision (an obstacle contact: [AUV id, obstacle index])."""
    if c.kind == "obstacle":
        return [world.ids[c.ids[0]], int(c.ids[1])]
    return [world.ids[i] for i in c.ids]


def outcome_of(world: World, interrupted: bool = False) -> str:
    """'encircled', 'target_escaped', 'timeout', or 'interrupted' (stopped early from outside)."""
    if world.tracker.formed:
        return "encircled"
    if interrupted:
        return "interrupted"
    return "target_escaped" if world.target_reached else "timeout"


def outcome_text(world: World) -> str:
    """The outcome as a sentence, for a viewer's log."""
    if world.tracker.formed:
        return f"target encircled at t = {world.t:.1f} s"
    if world.target_reached:
        return f"target reached its goal at t = {world.t:.1f} s (escaped)"
    return f"mission ended at t = {world.t:.1f} s without encirclement"


class MissionSupervisor:
    """Failure schedule, due faults, leader log, collisions, outcome and scores of one mission."""

    def __init__(self, loaded: LoadedScenario, world: World, seed: int, leader: Leader) -> None:
        self.world = world
        self.leader = leader
        self.fault_schedule = loaded.faults
        self.ids = tuple(a.id for a in loaded.config.auvs)
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0xF1]))
        self._failures = sorted(loaded.config.failures, key=lambda f: f.at_s)
        self.failed: list[int] = []
        self.leaders: list[LeaderChange] = []
        self._last_leader: tuple[int, int] | None = None
        self._collisions_seen = 0
        self.collision_disables = loaded.config.world.collision_disables
        self._collisions_disabled = 0  # world collisions already turned into failures

    def due_failures(self, t: float) -> list[Failure]:
        """Fail every AUV whose scheduled failure is due in the world; say who (or why no one).

        With `world.collision_disables`, an AUV in a collision the world scored since the
        last call fails first, at once and at rest (`collision_failures`). The runtime
        then cuts the failed AUV off in its own way.
        """
        out = self.collision_failures(t)
        while self._failures and self._failures[0].at_s <= t + 1e-9:
            f = self._failures.pop(0)
            live = [a for a in self.ids if a not in self.failed]
            lead = self.leader()
            victim: int | None
            if f.who == "leader":
                victim = lead[0] if lead else None
            elif f.who == "random":
                pool = [a for a in live if lead is None or a != lead[0]]
                victim = int(self.rng.choice(pool)) if pool else None
            else:
                victim = int(f.who)
            if victim is not None and victim not in live:
                victim = None
            if victim is not None:
                self.failed.append(victim)
                self.world.fail(victim, f.turn_rate, f.speed_decay_per_s)
            out.append(Failure(t, str(f.who), victim))
        return out

    def collision_failures(self, t: float) -> list[Failure]:
        """Fail the live AUVs in rock, obstacle or AUV-AUV collisions scored since the last call."""
        cols = self.world.metrics.collisions
        new = cols[self._collisions_disabled :]
        self._collisions_disabled = len(cols)
        if not self.collision_disables:
            return []
        out = []
        for c in new:
            if c.kind not in DISABLING_KINDS:
                continue
            hit = c.ids if c.kind == "auv" else c.ids[:1]  # world indices of the AUVs
            for i in hit:
                victim = self.world.ids[i]
                if victim in self.failed:
                    continue
                self.failed.append(victim)
                self.world.fail(victim, 0.0, stop=True)
                out.append(Failure(t, f"{c.kind} collision", victim))
        return out

    def due_faults(self, t: float) -> list[FaultEvent]:
        """The scenario's network fault events due now (each runtime applies them its way)."""
        return list(self.fault_schedule.due(t))

    def note_leader(self, t: float) -> LeaderChange | None:
        """Log a change of the agreed leader; the new entry, or None if nothing changed."""
        lead = self.leader()
        if lead is None or lead == self._last_leader:
            return None
        self._last_leader = lead
        change = LeaderChange(round(t, 6), lead[0], lead[1])
        self.leaders.append(change)
        return change

    def new_collisions(self) -> list[WorldCollision]:
        """Collisions the world scored since the last call."""
        cols = self.world.metrics.collisions
        new = cols[self._collisions_seen :]
        self._collisions_seen = len(cols)
        return list(new)

    def closest_approaches(self) -> dict[str, float | None]:
        """The closest live approaches to rock, the obstacles and the target, rounded as
        min_separation_m. Not in `scores`: the live world node's result message
        (swarm.net.messages.MissionResult) carries a fixed set of fields."""
        m = self.world.metrics.summary()
        return {
            "min_rock_clearance_m": _rounded(m.min_rock_clearance_m),
            "min_obstacle_distance_m": _rounded(m.min_obstacle_distance_m),
            "min_target_distance_m": _rounded(m.min_target_distance_m),
        }

    def scores(self, interrupted: bool = False) -> dict[str, Any]:
        """The mission's result fields both runtimes share, rounded as they are reported."""
        w = self.world
        m = w.metrics.summary()
        err = w.encirclement_error_m()
        capture = w.tracker.capture_time
        return {
            "success": bool(w.tracker.formed),
            "outcome": outcome_of(w, interrupted),
            "capture_time_s": None if capture is None else round(float(capture), 6),
            "travel_distance_m": round(float(m.travel_distance_m), 3),
            "turning_cost_rad": round(float(m.turning_cost_rad), 3),
            "min_separation_m": None
            if not math.isfinite(m.min_separation_m)
            else round(float(m.min_separation_m), 3),
            "collisions": m.n_collisions,
            "collision_events": tuple(
                CollisionEvent(round(c.t, 6), c.kind, tuple(collision_ids(w, c)))
                for c in m.collisions
            ),
            "sim_time_s": round(w.t, 6),
            "final_encirclement_error_m": round(float(err), 3) if math.isfinite(err) else None,
        }


def _rounded(v: float) -> float | None:
    """A distance to 3 decimals; None if never measured (inf)."""
    return round(float(v), 3) if math.isfinite(v) else None
