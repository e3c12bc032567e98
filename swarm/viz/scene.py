"""What the viewer shows, whatever draws it: roles, leader, fresh reports, trails, events.

The world knows the truth; a live world node only hears the AUVs' state
reports. These pieces turn either into what a viewer shows: each AUV's role
(failed beats silent beats the reported role), the leader, which reports are
recent enough to show an AUV's plans, decimated trails cut into windows, and,
live, the events (elections, leader changes, failures, silence, collisions)
derived from how the reports change. `swarm.viz.rerun_view` draws them.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from swarm.mission.supervisor import collision_ids

if TYPE_CHECKING:
    from swarm.mission.hosts import WorldHost
    from world.simulation import World

# Roles a viewer distinguishes; "silent" only live: no state report for a while.
ROLES = ("leader", "follower", "candidate", "failed", "silent")
TRAIL_STEP_S = 1.0  # sim time between stored trail samples
TRAIL_WINDOW_S = 30.0  # one trail entity per window, so each tick re-logs only the newest part


@dataclass(frozen=True)
class Frame:
    """What one logged tick shows besides the world's own state."""

    leader: tuple[int, int] | None  # (id, term) the swarm agrees on
    roles: dict[int, str]  # per AUV id: leader/follower/candidate/failed/silent
    fresh: set[int]  # AUVs whose latest state report is recent (their plans are shown)


class Freshness:
    """When each AUV's newest state report arrived (a new object in WorldHost.states)."""

    def __init__(self, clock: Callable[[], float], stale_s: float) -> None:
        self.clock = clock
        self.stale_s = stale_s
        self._seen: dict[int, tuple[object, float]] = {}

    def update(self, world_host: WorldHost) -> set[int]:
        now = self.clock()
        for aid, st in world_host.states.items():
            prev = self._seen.get(aid)
            if prev is None or prev[0] is not st:
                self._seen[aid] = (st, now)
        return {aid for aid, (_, t) in self._seen.items() if now - t <= self.stale_s}


def roles_of(world: World, world_host: WorldHost, fresh: set[int]) -> dict[int, str]:
    """Role per AUV as the world sees it: failed beats silent beats the reported role."""
    out: dict[int, str] = {}
    for i, aid in enumerate(world.ids):
        st = world_host.states.get(aid)
        if world.failed[i]:
            out[aid] = "failed"
        elif st is None or aid not in fresh:
            out[aid] = "silent"
        else:
            out[aid] = st.role if st.role in ROLES else "follower"
    return out


def reported_leader(world_host: WorldHost, roles: dict[int, str]) -> tuple[int, int] | None:
    """The highest-term AUV that currently reports itself leader (live runs)."""
    best: tuple[int, int] | None = None
    for aid, role in roles.items():
        st = world_host.states.get(aid)
        if role == "leader" and st is not None and (best is None or st.term > best[1]):
            best = (aid, st.term)
    return best


class Trails:
    """Decimated pose history of the AUVs and the target, cut into time windows."""

    def __init__(self, step_s: float = TRAIL_STEP_S, window_s: float = TRAIL_WINDOW_S) -> None:
        self.step_s = step_s
        self.window_s = window_s
        self.t: list[float] = []
        self.xy: list[NDArray[np.float64]] = []  # each (n_vehicles, 2)
        self._window = -1

    def add(self, t: float, xy: NDArray[np.float64]) -> None:
        k = int(t // self.window_s)
        if not self.t or t - self.t[-1] >= self.step_s - 1e-9 or k != self._window:
            self.t.append(t)
            self.xy.append(xy.copy())
        self._window = k

    def window(self, t: float, now_xy: NDArray[np.float64]) -> tuple[int, list[NDArray]]:
        """Window index and one strip per vehicle: last sample before it, samples in it, now."""
        k = int(t // self.window_s)
        start = bisect.bisect_left(self.t, k * self.window_s)
        first = max(start - 1, 0)
        pts = np.stack([*self.xy[first:], now_xy])  # (m, n, 2)
        return k, [pts[:, i] for i in range(pts.shape[1])]


class LiveWatch:
    """Turns what the world hears into events: elections, leader changes, failures, silence."""

    def __init__(self) -> None:
        self.roles: dict[int, str] = {}
        self.heard: set[int] = set()  # AUVs that have reported at least once
        self.leader: tuple[int, int] | None = None
        self.collisions = 0

    def changes(
        self, world: World, world_host: WorldHost, roles: dict[int, str]
    ) -> list[tuple[str, str]]:
        out: list[tuple[str, str]] = []
        for aid, role in roles.items():
            prev = self.roles.get(aid)
            self.roles[aid] = role
            if role == prev:
                continue
            st = world_host.states.get(aid)
            term = st.term if st is not None else 0
            heard = aid in self.heard
            if role != "silent":
                self.heard.add(aid)
            if role == "failed":
                out.append(("failure", f"AUV{aid} failed"))
            elif role == "silent":
                if heard:
                    out.append(("silent", f"AUV{aid} silent (no state report)"))
            elif not heard:
                out.append(("online", f"AUV{aid} online as {role} (term {term})"))
            elif prev == "silent":
                out.append(("online", f"AUV{aid} reporting again as {role} (term {term})"))
            if role == "candidate":
                out.append(("election", f"AUV{aid} stands for election (term {term})"))
        lead = reported_leader(world_host, roles)
        if lead is not None and lead != self.leader:
            out.append(("leader", f"AUV{lead[0]} leads (term {lead[1]})"))
        if lead is None and self.leader is not None:
            out.append(("election", "no leader reporting"))
        self.leader = lead
        cols = world.metrics.collisions
        for c in cols[self.collisions :]:
            out.append(("collision", f"{c.kind} collision {collision_ids(world, c)}"))
        self.collisions = len(cols)
        return out
