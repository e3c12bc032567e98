"""The vectorised DWA core: roll out every sample, filter, score with the critics, pick.

Samples form an n_v x n_w grid of set-points (v, w). Under the shared model
(`world.kinematics`) speed ramps towards v independently of w, and turn rate
towards w independently of v, so the speed profiles depend on the v index only
and the heading profiles on the w index only. The profiles are therefore
computed, with `world.kinematics.command_profiles`, on the n_v speeds and
the n_w turn rates alone, and the positions of all S = n_v * n_w samples follow from the model's own
position update, x_k = x + sum_{j<=k} v_j cos(phi_j) dt, as one outer product
and one triangular matrix product over (H, S). This is the same model to
rounding (a test compares it with a full `rollout`), at a fraction of the cost
of evaluating cos/sin on every (sample, step).

Arrays are time-major (H, S) so reductions over steps are row-wise, x and y are
stacked on a leading axis of 2 (offsets (2, H, S), movers (5, N)) so that each step
of the cycle is one numpy call for both, and work buffers are reused across cycles
(fresh ~100 kB arrays cost page faults), one set per thread for all its planners
(`agents.planner.scratch`). At these sizes a numpy call's overhead is
comparable to its work, so the hot paths also prefer ndarray methods (`a.clip`) to
the module functions that wrap them (`np.clip` costs several microseconds more).

A sample is inadmissible when, within the horizon, it
- comes closer to a static obstacle than body radius + static margin,
- comes within (obstacle radius + body radius + margin) of a dynamic obstacle
  on its constant-velocity prediction,
- comes inside R_d (+ neighbour margin) of another AUV on its constant-velocity
  prediction,
or when it cannot brake in time: continuing straight from its end pose, the
free distance is shorter than the braking distance at its end speed (a
straight stop is what the next cycle can always fall back to).

The admissible samples are then scored by the critics (`agents.planner.critics`,
listed in `PlannerConfig.critics`): the total is the sum, in that order, of
each critic's weight times its score normalised over the admissible set, and
the best total wins. So `evaluate` reads: rollout, admissibility, sum of critics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from agents.planner import scoring, scratch
from agents.planner.config import PlannerConfig
from agents.planner.critics import CycleInputs, Trajectories, make_critics
from agents.planner.field import ClearanceLookup
from agents.planner.free_distance import free_distance
from world.geometry import wrap_angle
from world.kinematics import VehicleLimits

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class MovingSet:
    """Constant-velocity movers as one (5, N) array: rows x, y, vx, vy and keep-out radius.

    One array, so that selecting, joining and predicting movers is one numpy call each.
    """

    state: Array  # (5, N): x, y, vx, vy, keep_out (centre distance below which a sample collides)

    @property
    def size(self) -> int:
        return int(self.state.shape[1])

    @property
    def x(self) -> Array:
        return self.state[0]

    @property
    def y(self) -> Array:
        return self.state[1]

    @property
    def vx(self) -> Array:
        return self.state[2]

    @property
    def vy(self) -> Array:
        return self.state[3]

    @property
    def keep_out(self) -> Array:
        return self.state[4]

    def near(self, x: float, y: float, reach: float, horizon: float, cap: float) -> MovingSet:
        """Only the movers that can come within keep_out + cap of a sample in the horizon."""
        keep = self.near_mask(x, y, reach, horizon, cap)
        return self if keep is None else MovingSet(self.state[:, keep])

    def near_mask(
        self,
        x: float,
        y: float,
        reach: float | Array,
        horizon: float | Array,
        cap: float | Array,
    ) -> NDArray[np.bool_] | None:
        """Which movers `near` keeps (reach, horizon, cap: one for all, or one each), None
        for all of them."""
        if not self.size:
            return None
        mx, my, vx, vy, keep_out = self.state
        dist = np.hypot(mx - x, my - y)
        speed = np.hypot(vx, vy)
        keep = dist - keep_out <= cap + reach + speed * horizon
        return None if keep.all() else keep

    def concat(self, other: MovingSet) -> MovingSet:
        if not other.size:
            return self
        if not self.size:
            return other
        return MovingSet(np.concatenate([self.state, other.state], axis=1))

    @classmethod
    def empty(cls) -> MovingSet:
        return cls(np.zeros((5, 0)))


class Evaluation(NamedTuple):
    """One cycle's samples: set-points, end states, admissibility, scores; best = -1 if none.

    A named tuple: immutable, and built every cycle at a fraction of a frozen
    dataclass's cost (about 0.5 against 1.6 us).

    rel_x/rel_y (H, S) are offsets from the start position held in reused
    buffers: valid until the next `evaluate` call.
    """

    v_cmd: Array  # (S,)
    w_cmd: Array  # (S,)
    rel_x: NDArray[np.float32]  # (H, S)
    rel_y: NDArray[np.float32]
    end_xy: Array  # (2, S) end positions, x then y
    end_phi: Array
    end_v: Array
    admissible: NDArray[np.bool_]  # (S,)
    total: Array  # (S,) -inf where inadmissible
    best: int
    v_profiles: Array  # (n_v, H) speed after each step, per speed set-point
    w_profiles: Array  # (n_w, H) turn rate after each step, per turn-rate set-point
    evade: int = -1  # when none is admissible only because of movers: the one keeping most gap


class _Buffers(NamedTuple):
    """A cycle's work arrays (`DwaCore._make_buffers`), shared by a thread's planners."""

    pts: Array  # (2, H + J, S) points looked up: the steps, then the stop probe
    trig64: Array  # (2, H, n_w) cos, sin of each heading profile
    trig: NDArray[np.float32]  # the same in float32
    prod: NDArray[np.float32]  # (2, H, n_v, n_w) speed x cos/sin per step
    rxy: NDArray[np.float32]  # (2, H, S) offsets from the start after each step


class _Rollout(NamedTuple):
    """Each sample's set-point and end state, and the profiles (offsets: in DwaCore's buffers)."""

    v_cmd: Array  # (S,)
    w_cmd: Array
    end_phi: Array
    end_v: Array
    v_profiles: Array  # (n_v, H)
    w_profiles: Array  # (n_w, H)
    origin: Array  # (2,) the start position
    end_xy: Array  # (2, S)

    @property
    def end_x(self) -> Array:
        return self.end_xy[0]

    @property
    def end_y(self) -> Array:
        return self.end_xy[1]


class _Admissibility(NamedTuple):
    """Admissible samples and the clearances the checks computed, for the critics."""

    ok: NDArray[np.bool_]  # (S,) admissible
    static_ok: NDArray[np.bool_]  # (S,) clear of static obstacles and able to brake
    static_clear: Array  # (S,) smallest static clearance along each sample
    free_dist: Array | None  # (S,) distance to collision along each sample, if a critic uses it
    dyn_gap: Array | None  # (S,) smallest gap to a near dynamic obstacle, None if none is near
    nbr_gap: Array | None  # (S,) smallest gap to a near AUV beyond its margin, None if none
    n_obstacles: int
    n_neighbours: int
    movers: MovingSet  # the near movers the gaps were measured to: obstacles, then AUVs
    gaps: Array | None  # (N, S) each mover's smallest gap beyond its keep-out (no margin)


# Samples whose worst gap to movers is within this of the best count as tied in `evade`.
EVADE_TIE_M = 0.1

# Where a sample's straight stop is checked against movers: fractions of its duration.
STOP_POINTS = np.array([0.25, 0.5, 0.75, 1.0])


class DwaCore:
    """Precomputed pieces (time grid, triangular sum, braking probe, buffers) reused every cycle."""

    def __init__(
        self,
        config: PlannerConfig,
        limits: VehicleLimits,
        lookup: ClearanceLookup,
        resolution: float,
    ) -> None:
        self.cfg = config
        self.limits = limits
        self.lookup = lookup
        self.steps = h = max(1, int(round(config.horizon_s / config.dt)))
        self.nv, self.nw = config.v_samples, config.w_samples
        self.samples = self.nv * self.nw
        self.t = config.dt * np.arange(1, h + 1, dtype=float)  # (H,)
        # Sample k = i * n_w + j: its speed and turn-rate indices (one gather each per cycle).
        self._vi = np.repeat(np.arange(self.nv), self.nw)
        self._wi = np.tile(np.arange(self.nw), self.nv)
        self._cum = (np.tril(np.ones((h, h))) * config.dt).astype(np.float32)  # running sum * dt
        self.static_min = config.body_radius_m + config.static_margin_m
        self.critics = make_critics(config, limits)
        # The paper's clearance term needs the free distance along each sample.
        self._wants_free = (
            "clearance" in config.critics and config.clearance_term == "distance_to_collision"
        )
        probe_step = 0.5 * resolution
        d_max = float(limits.braking_distance(limits.v_max))
        n_probe = max(1, int(np.ceil(d_max / probe_step)))
        self.probe = probe_step * np.arange(1, n_probe + 1, dtype=float)  # (J,)
        self.probe_step = probe_step
        self._cell_diag = float(np.sqrt(2.0) * resolution)
        self._open_water = (
            self.static_min + self._cell_diag + max(config.clearance_cap_m, d_max + self.probe_step)
        )
        # The rows of `profiles`: speed set-points, then turn rates, with their bounds, the
        # largest change after each step and a column for each row's start.
        nv, nw = self.nv, self.nw
        self._lo = np.repeat([0.0, -limits.w_max], [nv, nw])
        self._hi = np.repeat([limits.v_max, limits.w_max], [nv, nw])
        k = np.arange(1, h + 1, dtype=float)  # as world.kinematics' _step_changes computes it
        dv, dw = limits.a_max * config.dt * k, limits.alpha_max * config.dt * k
        self._up = np.concatenate((np.repeat([dv], nv, 0), np.repeat([dw], nw, 0)))
        self._down = -self._up
        self._starts = np.empty((nv + nw, 1))
        self._work_key = ("dwa", h, n_probe, self.nv, self.nw)
        self._take_buffers()

    def _make_buffers(self) -> _Buffers:
        """The cycle's work arrays. x and y are stacked on a leading axis of 2. Offsets
        from the start are metres, so float32 keeps them to ~1e-6 m and halves the memory
        traffic of the largest arrays of the cycle; the points looked up (the steps, then
        the stop probe) are absolute, float64."""
        h, s = self.steps, self.samples
        return _Buffers(
            np.empty((2, h + self.probe.size, s)),
            np.empty((2, h, self.nw)),
            np.empty((2, h, self.nw), np.float32),
            np.empty((2, h, self.nv, self.nw), np.float32),
            np.empty((2, h, s), np.float32),
        )

    def _take_buffers(self) -> None:
        """Use the thread's shared work arrays for this geometry (`agents.planner.scratch`)."""
        self._pts, self._trig64, self._trig, self._prod, self._rxy = scratch.shared(
            self._work_key, self._make_buffers
        )

    # --- rollout of the whole grid ----------------------------------------------------------
    def profiles(
        self, x: float, y: float, phi: float, v: float, w: float, v_axis: Array, w_axis: Array
    ) -> tuple[Array, Array, Array]:
        """Speed (n_v, H), heading and turn-rate (n_w, H) profiles from the shared model.

        `world.kinematics.command_profiles`, heading wrapped, to the bit
        (tests/test_planner_core.py), in fewer numpy calls: the speed and the
        turn-rate set-points ramp as the rows of one (n_v + n_w, H) array, each row
        from its own start within its own bounds and rate limit.
        """
        nv = self.nv
        set_points = np.concatenate((v_axis, w_axis)).clip(self._lo, self._hi)
        starts = self._starts
        starts[:nv], starts[nv:] = v, w
        # The change towards each set-point, clipped to [down, up] per step, (n_v + n_w, H):
        # maximum then minimum, the same values as ndarray.clip, whose loop for array
        # bounds is numpy's slow generic one.
        ramps = np.maximum(set_points[:, None] - starts, self._down)
        np.minimum(ramps, self._up, out=ramps)
        ramps += starts  # start + change: addition commutes exactly
        ws = ramps[nv:]
        heading = ws * self.cfg.dt
        heading.cumsum(axis=1, out=heading)
        heading += phi
        return ramps[:nv], np.asarray(wrap_angle(heading)), ws

    def _positions(self, vs: Array, phis: Array) -> None:
        """Fill self._rxy (2, H, S) with the offsets of every sample after every step.

        Leaves cos/sin of the heading profiles in self._trig64 (2, H, n_w): the
        braking probe reuses them at the end headings.
        """
        h = self.steps
        np.cos(phis.T, out=self._trig64[0])
        np.sin(phis.T, out=self._trig64[1])
        np.copyto(self._trig, self._trig64, casting="same_kind")
        vt = vs.T.astype(np.float32)[None, :, :, None]  # (1, H, n_v, 1)
        np.multiply(vt, self._trig[:, :, None, :], out=self._prod)
        np.matmul(self._cum, self._prod.reshape(2, h, self.samples), out=self._rxy)

    # --- admissibility pieces ---------------------------------------------------------
    def _min_gaps(self, roll: _Rollout, movers: MovingSet, n_obs: int) -> Array:
        """Per mover, smallest centre distance minus keep-out over the horizon, (N, S),
        and for the first n_obs (the obstacles, `mover_stop_check`) over the straight
        stop that follows it (`_stop_gaps`). Other AUVs avoid in turn: for them the
        horizon is enough, and a stop against their straight tracks would see a crowd
        where a ring of AUVs closes on the target.

        In float32 like the offsets: relative positions of tens of metres, ~1e-5 m.
        """
        origin = roll.origin
        n, h, s = movers.size, self.steps, self.samples
        p = scratch.leading("mover offsets", (2, n, h), 1, np.float32)
        d = scratch.leading("mover gaps", (2, n, h, s), 1, np.float32)
        st = movers.state
        # Each mover's offset from the start after each step, (2, N, H): float64, then float32.
        np.add((st[:2] - origin[:, None])[:, :, None], st[2:4, :, None] * self.t, out=p)
        np.subtract(self._rxy[:, None], p[..., None], out=d)
        np.multiply(d, d, out=d)
        sq = d[0]
        sq += d[1]
        closest = sq.min(axis=1).astype(np.float64)  # (N, S); float64, then its root:
        np.sqrt(closest, out=closest)  # the values of np.sqrt(..., dtype=np.float64)
        stopped = self._stopping(n, n_obs)
        if stopped:
            obs = MovingSet(st[:, :stopped])
            np.minimum(closest[:stopped], self._stop_gaps(roll, obs), out=closest[:stopped])
        closest -= st[4][:, None]
        return closest

    def _stopping(self, n: int, n_obs: int) -> int:
        """How many of the movers (obstacles first) the stop check covers."""
        mode = self.cfg.mover_stop_check
        return n if mode == "all" else n_obs if mode == "obstacles" else 0

    def _stop_gaps(self, roll: _Rollout, movers: MovingSet) -> Array:
        """Per mover, smallest centre distance over each sample's straight stop, (N, S).

        The static check asks that a straight stop from the end pose be clear (the next
        cycle can always fall back to it); a mover does not stop for it. At 2 m/s an
        AUV needs 4 s and 4 m to stop, longer than the 3 s horizon, so a sample that is
        clear of a mover only up to the horizon can leave no way out of its path. The
        stop is sampled at STOP_POINTS fractions of its duration while each mover goes
        on at constant velocity. Movers faster than the AUV's v_max are left out (inf).
        """
        a = self.limits.a_max
        st = movers.state
        tau = STOP_POINTS[:, None] * (roll.end_v / a)[None, :]  # (K, S) time into the stop
        run = roll.end_v[None, :] * tau - 0.5 * a * tau * tau  # (K, S) distance run
        ax = roll.end_x + run * np.cos(roll.end_phi)  # (K, S)
        ay = roll.end_y + run * np.sin(roll.end_phi)
        when = self.t[-1] + tau  # (K, S)
        dx = ax[None] - (st[0][:, None, None] + st[2][:, None, None] * when[None])  # (N, K, S)
        dy = ay[None] - (st[1][:, None, None] + st[3][:, None, None] * when[None])
        gaps = np.sqrt((dx * dx + dy * dy).min(axis=1))
        # A mover faster than the AUV cannot be kept clear of by stopping: the horizon's
        # check and DAGRRT's detours are what answer it (Table 7's 11 kn obstacle, which
        # the stop check let strike AUVs in `evade` that the horizon alone kept clear).
        faster = np.hypot(st[2], st[3]) > self.limits.v_max
        gaps[faster] = np.inf
        return gaps

    def _static_lookup(self, roll: _Rollout, v: float) -> tuple[Array, NDArray[np.bool_]]:
        """Static clearance at every step, (H, S), and where the straight stop is clear, (S,).

        One lookup for both: every sample's H positions, then the J probe points of the
        straight stop from its end pose (cos/sin of the end headings: the profiles'
        table at the last step, one per w). The clearances are in a reused buffer.
        """
        h, pts = self.steps, self._pts
        x, y = roll.origin
        # Every point is within this of the start: the rollout's path plus the probe.
        # (Speeds ramp from v towards set-points within [0, v_max].)
        r = max(abs(v), self.limits.v_max) * self.t[-1] + self.probe[-1]
        steps = pts[:, :h]
        np.copyto(steps, self._rxy)  # float32 to float64, exact; then the float64 sum:
        steps += roll.origin[:, None, None]  # the mixed-type add's values, unbuffered
        end_trig = self._trig64[:, -1].take(self._wi, axis=1)  # (2, S)
        np.multiply(end_trig[:, None, :], self.probe[:, None], out=pts[:, h:])
        pts[:, h:] += roll.end_xy[:, None, :]
        clr = self.lookup.at_points(pts, self.lookup.holds(x, y, r))  # (H + J, S)
        return clr[:h], self._can_brake(roll, clr[h - 1], clr[h:])

    def _can_brake(self, roll: _Rollout, end_clear: Array, probe_clear: Array) -> NDArray[np.bool_]:
        """True where the straight stop from the end pose stays clear of static obstacles.

        Where the clearance at the end point exceeds the braking distance (plus the
        minimum and a cell diagonal for the grid's cell-wise field), every point the
        stop can reach is clear already; elsewhere the probe points (J, S) within the
        braking distance (plus one probe step) must all be clear.
        """
        need = self.limits.braking_distance(roll.end_v)  # (S,)
        ok = end_clear >= need + self.static_min + self._cell_diag
        blocked = probe_clear < self.static_min
        blocked &= self.probe[:, None] <= need + self.probe_step
        ok |= ~blocked.any(axis=0)
        return ok

    # --- the cycle ------------------------------------------------------------------------
    def evaluate(
        self,
        x: float,
        y: float,
        phi: float,
        v: float,
        w: float,
        v_axis: Array,
        w_axis: Array,
        goal: tuple[float, float],
        v_desired: float,
        obstacles: MovingSet,
        neighbours: MovingSet,
        avoid_direction: float | None,
    ) -> Evaluation:
        """Score the grid v_axis x w_axis (sample k = i * n_w + j) from state (x, y, phi, v, w)."""
        roll = self._rollout(x, y, phi, v, w, v_axis, w_axis)
        adm = self._admissibility(x, y, v, v_axis, roll, obstacles, neighbours)
        if not adm.ok.any():
            total = np.full(self.samples, -np.inf)
            return self._evaluation(roll, adm.ok, total, -1, self._evade(adm, roll))
        batch = Trajectories(
            roll.end_x,
            roll.end_y,
            roll.end_phi,
            roll.end_v,
            adm.static_clear,
            adm.dyn_gap,
            adm.nbr_gap,
            adm.free_dist,
        )
        cycle = CycleInputs(goal, v_desired, avoid_direction, adm.n_obstacles, adm.n_neighbours)
        score = self.sum_critics(cycle, batch, adm.ok)
        total = np.where(adm.ok, score, -np.inf)
        return self._evaluation(roll, adm.ok, total, int(total.argmax()))

    def _rollout(
        self, x: float, y: float, phi: float, v: float, w: float, v_axis: Array, w_axis: Array
    ) -> _Rollout:
        """Every sample's profiles, offsets (into self._rxy) and end state."""
        self._take_buffers()  # another planner's cycle may have run since ours
        vs, phis, ws = self.profiles(x, y, phi, v, w, v_axis, w_axis)
        self._positions(vs, phis)
        vi, wi = self._vi, self._wi
        origin = np.array([x, y])
        end_xy = self._rxy[:, -1] + origin[:, None]  # float32 offsets + float64 origin: float64
        return _Rollout(
            v_axis.take(vi),  # take: the same gather as v_axis[vi], for less overhead
            w_axis.take(wi),
            phis[:, -1].take(wi),
            vs[:, -1].take(vi),
            vs,
            ws,
            origin,
            end_xy,
        )

    def _admissibility(
        self,
        x: float,
        y: float,
        v: float,
        v_axis: Array,
        roll: _Rollout,
        obstacles: MovingSet,
        neighbours: MovingSet,
    ) -> _Admissibility:
        """Which samples are admissible (module docstring), and the clearances found on the way."""
        cfg = self.cfg
        # Open water: if the AUV's own clearance exceeds everything any sample can
        # travel plus what the clearance term and a stop can use, every sample is
        # statically admissible with a saturated score: skip the (H, S) lookups.
        # (The field is 1-Lipschitz up to a cell diagonal, so this is exact.)
        reach = max(v, float(v_axis[-1])) * cfg.horizon_s
        here = self.lookup.point(x, y)
        clr = None
        if here >= reach + self._open_water:
            static_clear = np.full(self.samples, self.static_min + cfg.clearance_cap_m)
            ok = np.ones(self.samples, dtype=bool)
        else:
            clr, can_brake = self._static_lookup(roll, v)
            static_clear = clr.min(axis=0)
            # Squeezed against a rock, the cell-wise field reads up to a cell diagonal
            # lower one step on: demanding the full minimum then leaves only turning on
            # the spot, and the AUV spins there. So a sample may stay as tight as the
            # AUV already is, less a cell diagonal, but never tighter than its hull.
            floor = self.static_min
            if here < self.static_min + self._cell_diag:
                floor = max(min(floor, here - self._cell_diag), cfg.body_radius_m)
            ok = static_clear >= floor
            ok &= can_brake
        free_dist = self._free_distance(roll, clr) if self._wants_free else None
        movers, n_obs = self._near_movers(x, y, reach, obstacles, neighbours)
        n_nbrs = movers.size - n_obs
        static_ok = ok.copy()
        dyn_gap = nbr_gap = gaps = None
        if movers.size:
            gaps = self._min_gaps(roll, movers, n_obs)
            if n_obs:
                dyn_gap = gaps[:n_obs].min(axis=0)
                ok &= dyn_gap >= cfg.dynamic_margin_m
            if n_nbrs:
                nbr_gap = gaps[n_obs:].min(axis=0) - cfg.neighbour_margin_m
                ok &= nbr_gap >= 0.0
        return _Admissibility(
            ok, static_ok, static_clear, free_dist, dyn_gap, nbr_gap, n_obs, n_nbrs, movers, gaps
        )

    def _near_movers(
        self, x: float, y: float, reach: float, obstacles: MovingSet, neighbours: MovingSet
    ) -> tuple[MovingSet, int]:
        """The obstacles, then the neighbours, that can come within their score cap of a
        sample in the horizon, and how many of them are obstacles: `MovingSet.near` of
        each, in one pass. Movers farther off add a constant (saturated) term and can
        never collide: they are left out."""
        cfg = self.cfg
        n_obs = obstacles.size
        movers = obstacles.concat(neighbours)
        if not movers.size:
            return movers, 0
        caps = np.full(movers.size, cfg.neighbour_margin_m + cfg.neighbour_cap_m)
        caps[:n_obs] = cfg.dynamic_margin_m + cfg.dynamic_cap_m
        stopped = self._stopping(movers.size, n_obs)
        if stopped:  # those the stop check covers: over the samples' stops too
            horizon = np.full(movers.size, cfg.horizon_s)
            horizon[:stopped] += self.limits.v_max / self.limits.a_max
            reach_each = np.full(movers.size, reach)
            reach_each[:stopped] += float(self.limits.braking_distance(self.limits.v_max))
            keep = movers.near_mask(x, y, reach_each, horizon, caps)
        else:
            keep = movers.near_mask(x, y, reach, cfg.horizon_s, caps)
        if keep is None:
            return movers, n_obs
        return MovingSet(movers.state[:, keep]), int(np.count_nonzero(keep[:n_obs]))

    def _free_distance(self, roll: _Rollout, clr: NDArray[np.float64] | None) -> Array:
        """The paper's find_dist for every sample (`agents.planner.free_distance`).

        In open water (clr None) every point within d_max = clearance_cap_m of the
        start is clear, so every sample's free distance is d_max.
        """
        path_len = np.cumsum(roll.v_profiles * self.cfg.dt, axis=1).T[:, self._vi]  # (H, S)
        return free_distance(
            self.lookup,
            clr,
            path_len,
            roll.end_x,
            roll.end_y,
            roll.end_phi,
            roll.end_v,
            roll.w_profiles[:, -1].take(self._wi),
            self.static_min,
            self.cfg.clearance_cap_m,
            self.probe_step,
        )

    def _evade(self, adm: _Admissibility, roll: _Rollout) -> int:
        """With none admissible: the statically safe sample keeping most gap from movers, or -1.

        Movers block every sample (one heading at us, say): rather than braking
        blindly, keep the most distance among the statically safe ones. Two rules
        keep that from running onto something else:
        - A mover the AUV is outside the margin of now is not traded for one it is
          already inside: only the samples that keep clear of every mover it is clear
          of count, or if none can, those that enter their margins least
          (fuzz-1-0918: inside the 20 m disc a neighbour's stale frame had grown to, an
          AUV fled it at 2 m/s onto a neighbour at rest, known to the centimetre).
        - Once a mover is inside its margin, the closest approach is where the AUV is
          now, the same for most samples; among those within EVADE_TIE_M of the best,
          the one that ends the horizon farthest from the movers wins, so the AUV moves
          away rather than along (fuzz-1-0081: the first of 270 tied samples drove onto
          a neighbour at rest).
        """
        if not adm.static_ok.any() or adm.gaps is None:
            return -1
        cfg = self.cfg
        st = adm.movers.state
        margin = np.full(adm.movers.size, cfg.neighbour_margin_m)
        margin[: adm.n_obstacles] = cfg.dynamic_margin_m
        beyond = adm.gaps - margin[:, None]  # (N, S)
        worst = beyond.min(axis=0)
        worst[~adm.static_ok] = -np.inf
        x, y = roll.origin
        clear_now = np.hypot(st[0] - x, st[1] - y) - st[4] - margin >= 0.0
        if clear_now.any() and not clear_now.all():
            # first what the clear ones lose: nothing for a sample that keeps clear of them
            loss = np.minimum(beyond[clear_now].min(axis=0), 0.0)
            loss[~adm.static_ok] = -np.inf
            worst[loss < loss.max() - EVADE_TIE_M] = -np.inf
        tied = worst >= worst.max() - EVADE_TIE_M
        t_end = self.t[-1]
        dx = roll.end_x[None, :] - (st[0] + st[2] * t_end)[:, None]  # (N, S)
        dy = roll.end_y[None, :] - (st[1] + st[3] * t_end)[:, None]
        end_gap = (np.hypot(dx, dy) - (st[4] + margin)[:, None]).min(axis=0)
        end_gap[~tied] = -np.inf
        return int(np.argmax(end_gap))

    def sum_critics(
        self, cycle: CycleInputs, batch: Trajectories, admissible: NDArray[np.bool_]
    ) -> Array:
        """Sum over the critics, in order, of weight x score normalised over the admissible set.

        The first prepared critic's term starts the sum and the others are added to
        it in place: the same operations, in the same order, as the terms written out.
        """
        mask = admissible.astype(float)  # once, not a cast inside every critic's sum
        score: Array | None = None
        for critic in self.critics:
            if not critic.prepare(cycle):
                continue
            term = scoring.normalise(critic.score(batch), mask, critic.weight)
            if score is None:
                score = term
            else:
                score += term
        return np.zeros(self.samples) if score is None else score

    def _evaluation(
        self, roll: _Rollout, ok: NDArray[np.bool_], total: Array, best: int, evade: int = -1
    ) -> Evaluation:
        return Evaluation(
            roll.v_cmd,
            roll.w_cmd,
            self._rxy[0],
            self._rxy[1],
            roll.end_xy,
            roll.end_phi,
            roll.end_v,
            ok,
            total,
            best,
            roll.v_profiles,
            roll.w_profiles,
            evade,
        )

    def chosen(self, ev: Evaluation, b: int, x: float, y: float) -> tuple[Array, Array, Array]:
        """Sample b's positions (H, 2), speeds (H,) and turn rates (H,) (copies)."""
        i, j = divmod(b, self.nw)
        xy = np.empty((self.steps, 2))
        np.add(ev.rel_x[:, b], np.float64(x), out=xy[:, 0])  # float64 loop, as rel_x + x
        np.add(ev.rel_y[:, b], np.float64(y), out=xy[:, 1])
        return xy, ev.v_profiles[i].copy(), ev.w_profiles[j].copy()
