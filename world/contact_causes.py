"""Why each collision happened: who closed on whom, and could the AUV have seen it coming.

A collision event (`world.metrics.CollisionEvent`) says only that two bodies
touched. To tell an AUV that drove into something from one that was run over,
the World keeps about a second of truth, one snapshot a tick
(`ContactRecorder.record`), and classifies each new event from it
(`ContactRecorder.classify`): the velocities at contact, the constant-velocity
time to contact a second before, and whether the other body lay in the AUV's
sonar cone then and now (geometry only: no occlusion, no noise). What the
AUV's agent knew is not the world's to say; the in-process runner adds that
(swarm.sim.runner).

Rock has no velocity and no centre: the direction to it is down the chart's
clearance field (central differences), its distance the clearance itself.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from world.gridmap import GridMap
from world.metrics import CollisionEvent, MetricsConfig
from world.sonar import SonarConfig, visible

Array = NDArray[np.float64]

CLOSING_MPS = 0.05  # a body closes on another faster than this (below: rounding, drift)
MOVING_MPS = 0.1  # an AUV slower than this is holding still
ESCAPE_HEADINGS = 16  # headings tried for a way out, spread over +-90 deg from the target
ESCAPE_M = 3.0  # how far each of them must be free
WHATS = ("auv-rock", "auv-auv", "auv-hull", "auv-obstacle", "target-auv")


class Snapshot(NamedTuple):
    """The truth of one tick, copied: a tuple, as one is made every tick."""

    t: float
    auv: Array  # (4, n): x, y, phi, v
    failed: NDArray[np.bool_]
    obstacles: Array  # (5, k): x, y, vx, vy, radius
    target: tuple[float, float, float, float]  # x, y, phi, v


@dataclass(frozen=True)
class ContactCause:
    """One collision explained from the truth; indices are the world's.

    auv: the AUV the event is about (auv-auv: the one closing faster on the other);
    other: the other AUV's index, the obstacle's index, or None (rock, target).
    Closing speeds are velocity components towards the other body, positive
    towards. ttc_1s_before_s: from the snapshot `before_s` earlier (1 s, less for
    a contact in the first second, when the oldest snapshot is all there is), the
    constant-velocity time until the bodies come within contact distance; None if
    they were not closing then or would have missed, 0.0 if already within.
    """

    t: float
    what: str  # one of WHATS
    auv: int
    other: int | None
    auv_alive: bool
    rel_speed_mps: float
    auv_closing_mps: float
    other_closing_mps: float
    closer: str  # "auv" | "other" | "both" | "neither"
    auv_moving: bool
    ttc_1s_before_s: float | None
    in_sonar_before: bool
    in_sonar_now: bool
    before_s: float
    free_direction: bool | None = None  # target-auv only: a way out away from the target
    # auv-auv only: the same contact from the other AUV, so a reader can ask about either.
    mirror: ContactCause | None = field(default=None, repr=False, compare=False)


def closer_of(auv_closing: float, other_closing: float) -> str:
    """Who closed on whom, each side counted above CLOSING_MPS."""
    a, o = auv_closing > CLOSING_MPS, other_closing > CLOSING_MPS
    return "both" if a and o else "auv" if a else "other" if o else "neither"


def time_to_contact(
    pa: tuple[float, float],
    va: tuple[float, float],
    pb: tuple[float, float],
    vb: tuple[float, float],
    reach: float,
) -> float | None:
    """Constant-velocity time until two points come within `reach`; None if never or not
    closing, 0.0 if already within (contact is distance < reach, as metrics counts it)."""
    rx, ry = pb[0] - pa[0], pb[1] - pa[1]
    ux, uy = vb[0] - va[0], vb[1] - va[1]
    c = rx * rx + ry * ry - reach * reach
    if c < 0.0:
        return 0.0
    b = rx * ux + ry * uy  # half the linear coefficient
    a = ux * ux + uy * uy
    if not b < 0.0 or a == 0.0:
        return None
    disc = b * b - a * c
    if disc < 0.0:
        return None
    return float((-b - math.sqrt(disc)) / a)


def rock_direction(chart: GridMap, x: float, y: float) -> tuple[float, float] | None:
    """Unit vector towards the nearest rock: down the clearance field by central differences.

    The step starts at one cell and doubles (to 8 cells) where the field is flat, as
    deep inside rock; None if it is flat all the way (or the point is not finite).
    """
    if not (math.isfinite(x) and math.isfinite(y)):
        return None
    for k in (1, 2, 4, 8):
        h = k * chart.resolution
        c = chart.clearance_at([x + h, x - h, x, x], [y, y, y + h, y - h])
        gx, gy = float(c[0] - c[1]), float(c[2] - c[3])
        norm = math.hypot(gx, gy)
        if norm > 0.0:
            return -gx / norm, -gy / norm
    return None


class ContactRecorder:
    """About a second of truth, and the causes of the collisions scored from it.

    The World calls `record` once a tick, before it scores the tick, and
    `classify` for each event the scoring returns: the newest snapshot is the
    state at contact.
    """

    def __init__(
        self,
        chart: GridMap,
        metrics: MetricsConfig,
        sonar: SonarConfig,
        dt: float,
        history_s: float = 1.0,
    ) -> None:
        self.chart = chart
        self.metrics = metrics
        self.sonar = sonar
        # One snapshot more than history_s / dt ticks, so the oldest is history_s old.
        self.history: deque[Snapshot] = deque(maxlen=max(1, round(history_s / dt)) + 1)

    def record(
        self,
        t: float,
        x: Array,
        y: Array,
        phi: Array,
        v: Array,
        failed: NDArray[np.bool_],
        obstacles: Array,
        target: tuple[float, float, float, float],
    ) -> None:
        """Keep a copy of this tick's truth; obstacles is (5, k): x, y, vx, vy, radius."""
        self.history.append(Snapshot(t, np.array((x, y, phi, v)), failed.copy(), obstacles, target))

    def classify(self, event: CollisionEvent) -> ContactCause:
        """The cause of a collision that started at the newest snapshot."""
        now, before = self.history[-1], self.history[0]
        if event.kind == "map":
            return self._rock(event.ids[0], now, before)
        if event.kind == "auv":
            return self._auv_auv(event.ids[0], event.ids[1], now, before)
        if event.kind == "obstacle":
            return self._body("auv-obstacle", event.ids[0], event.ids[1], now, before)
        if event.kind == "target":
            return self._body("target-auv", event.ids[0], None, now, before)
        raise ValueError(f"unknown collision kind {event.kind!r}")

    # --- one kind each --------------------------------------------------------------
    def _rock(self, i: int, now: Snapshot, before: Snapshot) -> ContactCause:
        p, vel = _pose(now, i), _velocity(now, i)
        u = rock_direction(self.chart, *p) or _heading(now, i)
        closing = vel[0] * u[0] + vel[1] * u[1]
        ttc, seen_before = None, False
        pb, vb = _pose(before, i), _velocity(before, i)
        ub = rock_direction(self.chart, *pb)
        if ub is not None:
            clr = float(self.chart.clearance_at(pb[0], pb[1]))
            gap = clr - self.metrics.auv_radius_m
            closing_b = vb[0] * ub[0] + vb[1] * ub[1]
            ttc = 0.0 if gap < 0.0 else gap / closing_b if closing_b > 0.0 else None
            seen_before = self._in_sonar(before, i, _along(pb, ub, clr))
        clr_now = float(self.chart.clearance_at(p[0], p[1]))
        return ContactCause(
            t=now.t,
            what="auv-rock",
            auv=i,
            other=None,
            auv_alive=not bool(now.failed[i]),
            rel_speed_mps=float(math.hypot(*vel)),
            auv_closing_mps=float(closing),
            other_closing_mps=0.0,
            closer=closer_of(closing, 0.0),
            auv_moving=bool(now.auv[3, i] > MOVING_MPS),
            ttc_1s_before_s=ttc,
            in_sonar_before=seen_before,
            in_sonar_now=self._in_sonar(now, i, _along(p, u, clr_now)),
            before_s=now.t - before.t,
        )

    def _auv_auv(self, i: int, j: int, now: Snapshot, before: Snapshot) -> ContactCause:
        fi, fj = bool(now.failed[i]), bool(now.failed[j])
        ci = self._body("auv-auv", i, j, now, before)
        cj = self._body("auv-auv", j, i, now, before)
        if fi != fj:  # the failed one is a hull the live one met
            hit = cj if fi else ci
            return replace(hit, what="auv-hull")
        first, second = (ci, cj) if ci.auv_closing_mps >= cj.auv_closing_mps else (cj, ci)
        if fi and fj:
            return replace(first, what="auv-hull")
        return replace(first, mirror=second)

    def _body(
        self, what: str, i: int, k: int | None, now: Snapshot, before: Snapshot
    ) -> ContactCause:
        """An AUV against a body with a centre and a velocity: an AUV, an obstacle, the target."""
        p, vel = _pose(now, i), _velocity(now, i)
        q, w = self._other(what, k, now)
        closing = _towards(vel, p, q)
        other_closing = _towards(w, q, p)
        pb, vb = _pose(before, i), _velocity(before, i)
        qb, wb = self._other(what, k, before)
        return ContactCause(
            t=now.t,
            what=what,
            auv=i,
            other=k,
            auv_alive=not bool(now.failed[i]),
            rel_speed_mps=float(math.hypot(vel[0] - w[0], vel[1] - w[1])),
            auv_closing_mps=closing,
            other_closing_mps=other_closing,
            closer=closer_of(closing, other_closing),
            auv_moving=bool(now.auv[3, i] > MOVING_MPS),
            ttc_1s_before_s=time_to_contact(pb, vb, qb, wb, self._reach(what, k, now)),
            in_sonar_before=self._in_sonar(before, i, qb),
            in_sonar_now=self._in_sonar(now, i, q),
            before_s=now.t - before.t,
            free_direction=self._free_direction(now, i) if what == "target-auv" else None,
        )

    # --- geometry ----------------------------------------------------------------------
    def _other(
        self, what: str, k: int | None, s: Snapshot
    ) -> tuple[tuple[float, float], tuple[float, float]]:
        """Position and velocity of the other body in a snapshot."""
        if what == "target-auv":
            tx, ty, tphi, tv = s.target
            return (tx, ty), (tv * math.cos(tphi), tv * math.sin(tphi))
        assert k is not None
        if what == "auv-obstacle":
            ob = s.obstacles[:, k]
            return (float(ob[0]), float(ob[1])), (float(ob[2]), float(ob[3]))
        return _pose(s, k), _velocity(s, k)

    def _reach(self, what: str, k: int | None, s: Snapshot) -> float:
        """Contact distance between the two centres, as metrics counts it."""
        m = self.metrics
        if what == "target-auv":
            return m.auv_radius_m + m.target_radius_m
        if what == "auv-obstacle":
            assert k is not None
            return m.auv_radius_m + float(s.obstacles[4, k])
        return m.auv_collision_dist_m

    def _in_sonar(self, s: Snapshot, i: int, q: tuple[float, float]) -> bool:
        """Whether point q lies in AUV i's sonar range and opening (no occlusion)."""
        x, y, phi = s.auv[0, i], s.auv[1, i], s.auv[2, i]
        return bool(visible(x, y, phi, q[0], q[1], self.sonar)[0, 0])

    def _free_direction(self, s: Snapshot, i: int) -> bool:
        """Whether some heading within +-90 deg of straight away from the target leads
        ESCAPE_M through water the AUV would not touch rock in (clearance at least its
        radius, the metrics' rule, past the start) to a point no other AUV or obstacle
        is within contact distance of."""
        m = self.metrics
        x, y = float(s.auv[0, i]), float(s.auv[1, i])
        away = math.atan2(y - s.target[1], x - s.target[0])
        ang = away + np.linspace(-0.5 * np.pi, 0.5 * np.pi, ESCAPE_HEADINGS)
        n = max(2, math.ceil(ESCAPE_M / (0.5 * self.chart.resolution)))
        steps = np.linspace(0.0, ESCAPE_M, n + 1)[1:]  # every half cell, the start left out
        px = x + np.cos(ang)[:, None] * steps
        py = y + np.sin(ang)[:, None] * steps
        ok = (self.chart.clearance_at(px, py) >= m.auv_radius_m).all(axis=1)
        ex, ey = px[:, -1], py[:, -1]
        others = np.ones(s.auv.shape[1], dtype=bool)
        others[i] = False
        ax, ay = s.auv[0, others], s.auv[1, others]
        d_auv = np.hypot(ex[:, None] - ax[None, :], ey[:, None] - ay[None, :])
        ok &= ~(d_auv < m.auv_collision_dist_m).any(axis=1)
        ob = s.obstacles
        if ob.shape[1]:
            d_ob = np.hypot(ex[:, None] - ob[0][None, :], ey[:, None] - ob[1][None, :])
            ok &= ~(d_ob < m.auv_radius_m + ob[4][None, :]).any(axis=1)
        return bool(ok.any())


def _pose(s: Snapshot, i: int) -> tuple[float, float]:
    return float(s.auv[0, i]), float(s.auv[1, i])


def _velocity(s: Snapshot, i: int) -> tuple[float, float]:
    phi, v = float(s.auv[2, i]), float(s.auv[3, i])
    return v * math.cos(phi), v * math.sin(phi)


def _heading(s: Snapshot, i: int) -> tuple[float, float]:
    """Where the bow points: the rock's direction where the field says nothing (deep in it)."""
    phi = float(s.auv[2, i])
    return math.cos(phi), math.sin(phi)


def _along(p: tuple[float, float], u: tuple[float, float], d: float) -> tuple[float, float]:
    """The point d along u from p; at least a millimetre off, as a body in contact with
    rock may sit on a rock cell (clearance 0) and the sonar never sees its own position."""
    d = max(d, 1e-3)
    return p[0] + u[0] * d, p[1] + u[1] * d


def _towards(vel: tuple[float, float], p: tuple[float, float], q: tuple[float, float]) -> float:
    """Component of vel along p -> q (0 where the points coincide)."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    d = math.hypot(dx, dy)
    return float((vel[0] * dx + vel[1] * dy) / d) if d > 0.0 else 0.0
