"""The world as one object: AUVs, target, dynamic obstacles, sensing and scoring.

`World` owns the truth and simulated time. Each tick a host asks it for what
every AUV senses (`sense`), hands it the latest command of each AUV
(`set_command`), and calls `step`. It never does I/O; the hosts in swarm/
turn its outputs into messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from world.contact_causes import ContactCause, ContactRecorder
from world.gridmap import GridMap
from world.kinematics import VehicleLimits, step, step_one
from world.metrics import (
    EncirclementCriteria,
    EncirclementTracker,
    MetricsAccumulator,
    MetricsConfig,
    distance_to_encirclement,
)
from world.obstacles import DynamicObstacleSpec, ObstacleField
from world.sonar import SonarConfig, observe, static_returns
from world.target import TargetConfig, TargetController

Array = NDArray[np.float64]
_NO_OBSTACLES = np.zeros((5, 0))


@dataclass(frozen=True)
class TargetSetup:
    x: float
    y: float
    heading: float
    speed: float
    max_speed: float
    goal: tuple[float, float]
    behaviour: TargetConfig = field(default_factory=TargetConfig)


@dataclass(frozen=True, eq=False)
class WorldSetup:
    """Plain values a World is built from (the swarm layer fills it from a scenario)."""

    chart: GridMap
    dt: float
    auv_ids: tuple[int, ...]
    auv_init: tuple[tuple[float, float, float, float], ...]  # (x, y, heading, speed)
    limits: VehicleLimits
    target: TargetSetup
    obstacles: tuple[DynamicObstacleSpec, ...] = ()
    sonar: SonarConfig = field(default_factory=SonarConfig)
    criteria: EncirclementCriteria = field(default_factory=EncirclementCriteria)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    target_fix_period_s: float = 1.0
    target_fix_noise_m: float = 2.0
    nav_noise_m: float = 0.0
    static_returns: bool = False  # report each AUV's sonar returns off the static map
    sonar_sees_auvs: bool = False  # the sonar reports live AUVs too (kind "auv"), not only hulls
    static_scan_period_s: float = 0.0  # how often to scan them (0: every tick)
    # A command older than this (s) is dropped: the vehicle stops (0: never; the
    # scenario's vehicle.command_timeout_s)
    command_timeout_s: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class Sensed:
    """What one AUV senses this tick (converted into an Observation message by the host)."""

    auv_id: int
    x: float
    y: float
    phi: float
    v: float
    w: float
    contacts: tuple[tuple[str, int, float, float, float, float, float], ...]
    target_fix: tuple[float, float, float] | None
    failed: bool
    static_hits: tuple[tuple[float, float], ...] = ()  # sonar returns off the static map


class World:
    """Ground truth and physics of one mission."""

    def __init__(self, setup: WorldSetup) -> None:
        self.setup = setup
        self.chart = setup.chart
        self.dt = setup.dt
        self.rng = np.random.default_rng(np.random.SeedSequence([setup.seed, 0xA0]))
        init = np.asarray(setup.auv_init, float).reshape(-1, 4)
        self.ids = tuple(setup.auv_ids)
        self.index = {aid: i for i, aid in enumerate(self.ids)}
        n = len(self.ids)
        self.x, self.y, self.phi = init[:, 0].copy(), init[:, 1].copy(), init[:, 2].copy()
        self.v, self.w = init[:, 3].copy(), np.zeros(n)
        self.v_cmd, self.w_cmd = np.zeros(n), np.zeros(n)
        self.commanded_at = np.zeros(n)  # sim time of each AUV's newest command
        self.silent_ticks = np.zeros(n, dtype=np.int64)  # ticks stopped for want of one
        self.failed = np.zeros(n, dtype=bool)
        self.fail_turn = np.zeros(n)
        self.fail_decay = np.zeros(n)  # a failed AUV's speed decay rate (1/s)
        ts = setup.target
        self.target_limits = VehicleLimits(
            v_max=ts.max_speed,
            w_max=setup.limits.w_max,
            a_max=setup.limits.a_max,
            alpha_max=setup.limits.alpha_max,
        )
        self.target_ctl = TargetController(ts.behaviour, self.target_limits, seed=setup.seed)
        # The target's state in plain floats: one vehicle, stepped by `step_one`.
        self.tx, self.ty, self.tphi = float(ts.x), float(ts.y), float(ts.heading)
        self.tv, self.tw = float(ts.speed), 0.0
        self.obstacles = ObstacleField.from_specs(
            setup.obstacles,
            bounds=(0.0, 0.0, self.chart.width, self.chart.height),
            chart=self.chart,
        )
        self.metrics = MetricsAccumulator(n, setup.metrics)
        # Why each collision happened, in step with metrics.collisions (same order).
        self.contacts = ContactRecorder(self.chart, setup.metrics, setup.sonar, setup.dt)
        self.contact_causes: list[ContactCause] = []
        self.tracker = EncirclementTracker(setup.criteria)
        self.t = 0.0
        self.tick = 0
        self.target_reached = False
        self._next_fix_t = 0.0
        self._next_scan_t = 0.0
        self._score()

    # --- views ---------------------------------------------------------------------
    @property
    def target_xy(self) -> tuple[float, float]:
        return self.tx, self.ty

    @property
    def target_heading(self) -> float:
        return self.tphi

    @property
    def alive(self) -> NDArray[np.bool_]:
        return ~self.failed

    @property
    def done(self) -> bool:
        return self.tracker.formed or self.target_reached

    def live_xy(self) -> Array:
        return np.stack([self.x[self.alive], self.y[self.alive]], axis=1)

    def encirclement_error_m(self) -> float:
        return distance_to_encirclement(self.target_xy, self.live_xy(), self.setup.criteria)

    def _hunters_xy(self) -> Array:
        """Every AUV hull in the water, live or failed (the target's sensor filters them)."""
        xy = np.stack([self.x, self.y], axis=1)
        return xy[np.isfinite(xy).all(axis=1)]

    def _obstacles_xyr(self) -> Array:
        return self.obstacles.xy_r() if len(self.obstacles) else np.zeros((0, 3))

    # --- control inputs ------------------------------------------------------------
    def set_command(self, auv_id: int, v: float, w: float) -> None:
        """The AUV's computer commands speed and turn rate. The autopilot holds them for
        `command_timeout_s` and then stops the vehicle: a computer cut off from its
        vehicle (a killed node, a host cut off the network) must not leave it driving
        on its last command forever."""
        i = self.index.get(auv_id)
        if i is None or self.failed[i]:
            return
        self.v_cmd[i], self.w_cmd[i] = v, w
        self.commanded_at[i] = self.t

    def fail(
        self,
        auv_id: int,
        turn_rate: float,
        speed_decay_per_s: float = 0.02,
        stop: bool = False,
    ) -> None:
        """The vehicle fails: it no longer steers, drifts on a fixed turn rate and slows.

        Its speed decays by `speed_decay_per_s` of itself per second (the scenario's
        `failures[].speed_decay_per_s`). `stop`: it also comes to rest where it is (a
        hull that hit something does not drift on through it).
        """
        i = self.index[auv_id]
        self.failed[i] = True
        self.fail_turn[i] = turn_rate
        self.fail_decay[i] = speed_decay_per_s
        if stop:
            self.v[i] = 0.0
            self.w[i] = 0.0
            self.fail_turn[i] = 0.0

    # --- sensing ---------------------------------------------------------------
    def sense(self) -> list[Sensed]:
        """What every AUV senses now: own nav fix, sonar contacts, target fix if due."""
        s = self.setup
        n = len(self.ids)
        ox = self.obstacles
        nobs = len(ox)
        # Failed AUVs are hulls in the water: the sonar sees them like any other body,
        # and the live ones too where it is told to (kind "auv").
        bodies = np.isfinite(self.x) if s.sonar_sees_auvs else self.failed & np.isfinite(self.x)
        hulls = np.flatnonzero(bodies).tolist()
        if nobs or hulls:
            px = np.concatenate([[self.tx], ox.x, self.x[hulls]])
            py = np.concatenate([[self.ty], ox.y, self.y[hulls]])
        else:
            px, py = np.array([self.tx]), np.array([self.ty])
        seen = observe(self.x, self.y, self.phi, px, py, s.sonar, self.chart, self.rng)
        fix = None
        if s.target_fix_period_s > 0 and self.t >= self._next_fix_t - 1e-9:
            self._next_fix_t = self.t + s.target_fix_period_s
            noise = (
                self.rng.normal(0.0, s.target_fix_noise_m, 2) if s.target_fix_noise_m else (0, 0)
            )
            fix = (self.t, float(self.tx + noise[0]), float(self.ty + noise[1]))
        nav = self.rng.normal(0.0, s.nav_noise_m, (2, n)) if s.nav_noise_m > 0 else np.zeros((2, n))
        tvx = float(self.tv * np.cos(self.tphi))
        tvy = float(self.tv * np.sin(self.tphi))
        target_r = s.metrics.target_radius_m
        obstacle_rows = [
            ("obstacle", k, float(ox.vx[k]), float(ox.vy[k]), float(ox.radius[k]))
            for k in range(nobs)
        ]
        hull_r = s.metrics.auv_radius_m
        for h in hulls:
            vx, vy = self.v[h] * math.cos(self.phi[h]), self.v[h] * math.sin(self.phi[h])
            kind = "hull" if self.failed[h] else "auv"
            obstacle_rows.append((kind, self.ids[h], float(vx), float(vy), hull_r))
        # Plain-float lists once per tick, not numpy scalars per AUV (same values).
        vis, sx, sy = seen.visible.tolist(), seen.x.tolist(), seen.y.tolist()
        xs, ys = (self.x + nav[0]).tolist(), (self.y + nav[1]).tolist()
        phis, vs, ws, failed = self.phi.tolist(), self.v.tolist(), self.w.tolist(), self.failed
        hits: list[tuple[tuple[float, float], ...]] = [()] * n
        if s.static_returns and self.t >= self._next_scan_t - 1e-9:
            self._next_scan_t = self.t + s.static_scan_period_s
            hits = static_returns(self.x, self.y, self.phi, s.sonar, self.chart)
        out = []
        for i, aid in enumerate(self.ids):
            contacts = []
            row = vis[i]
            for j, hit in enumerate(row):
                if not hit or (j > nobs and hulls[j - nobs - 1] == i):
                    continue
                cx, cy = sx[i][j], sy[i][j]
                if j == 0:
                    contacts.append(("target", 0, cx, cy, tvx, tvy, target_r))
                else:
                    kind, k, vx, vy, r = obstacle_rows[j - 1]
                    contacts.append((kind, k, cx, cy, vx, vy, r))
            out.append(
                Sensed(
                    aid,
                    xs[i],
                    ys[i],
                    phis[i],
                    vs[i],
                    ws[i],
                    tuple(contacts),
                    fix,
                    bool(failed[i]),
                    hits[i],
                )
            )
        return out

    # --- physics ---------------------------------------------------------------------
    def step(self) -> None:
        """Advance the world by dt: target, obstacles, AUVs, then score."""
        dt = self.dt
        s = self.setup
        if not self.target_reached:
            tv, tw = self.target_ctl.command(
                self.tx,
                self.ty,
                self.tphi,
                self.tv,
                self.tw,
                s.target.goal,
                self.chart,
                self._obstacles_xyr(),
                self.rng,
                auvs_xy=self._hunters_xy() if self.target_ctl.needs_bodies else None,
                t=self.t,
            )
            self.tx, self.ty, self.tphi, self.tv, self.tw = step_one(
                self.tx, self.ty, self.tphi, self.tv, self.tw, tv, tw, self.target_limits, dt
            )
        if len(self.obstacles):
            self.obstacles.step(dt, self.rng)
        v_cmd, w_cmd = self.v_cmd, self.w_cmd
        if s.command_timeout_s > 0.0:
            silent = self.t - self.commanded_at > s.command_timeout_s + 1e-9
            if silent.any():
                self.silent_ticks += silent & ~self.failed
                v_cmd, w_cmd = np.where(silent, 0.0, v_cmd), np.where(silent, 0.0, w_cmd)
        v_cmd = np.where(self.failed, self.v * (1.0 - self.fail_decay * dt), v_cmd)
        w_cmd = np.where(self.failed, self.fail_turn, w_cmd)
        self.x, self.y, self.phi, self.v, self.w = step(
            self.x, self.y, self.phi, self.v, self.w, v_cmd, w_cmd, s.limits, dt
        )
        self.tick += 1
        self.t = self.tick * dt
        self._score()
        if not self.tracker.formed:
            self.tracker.update(self.t, self.target_xy, self.live_xy())
        if not self.tracker.formed and self.target_ctl.reached(*self.target_xy, s.target.goal):
            self.target_reached = True

    def _score(self) -> None:
        """Score the state now, and explain the collisions that started with it."""
        ox = self.obstacles
        self.contacts.record(
            self.t,
            self.x,
            self.y,
            self.phi,
            self.v,
            self.failed,
            np.concatenate((ox.pos, ox.vel, ox.radius[None])) if len(ox) else _NO_OBSTACLES,
            (self.tx, self.ty, self.tphi, self.tv),
        )
        events = self.metrics.update(
            self.t,
            self.x,
            self.y,
            self.phi,
            self.alive,
            self.chart,
            self._obstacles_xyr(),
            self.target_xy,
        )
        if events:
            self.contact_causes += [self.contacts.classify(e) for e in events]
