"""Mission scoring, independent of the hunting method.

Two parts:
- `MetricsAccumulator`: the paper's travel distance and turning cost
  (Tables 2/4/6/8), plus the minimum AUV-AUV separation, the closest live
  approaches to rock, the dynamic obstacles and the target, and collision
  events, updated once per world tick with the truth arrays.
- Encirclement: an exact test of "the AUVs have encircled the target"
  (`encircled`) and a tracker that declares the formation formed once the
  test has held continuously for `hold_s` (`EncirclementTracker`). The paper
  shows encirclement only in figures; the criteria are ours and named here.

Conventions: positions of AUVs absent from the world are NaN and ignored
everywhere. Travel distance and turning cost count every AUV with a finite
position, alive or not (a failed AUV that drifts still travels); minimum
separation and the closest approaches are taken over live AUVs only
(a hull drifting onto rock is no near miss); collisions count every present
AUV (a failed AUV is still a body to hit).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from world.geometry import TWO_PI
from world.gridmap import GridMap
from world.params import param

Array = NDArray[np.float64]

COLLISION_KINDS = ("map", "auv", "obstacle", "target")


@dataclass(frozen=True)
class MetricsConfig:
    """Body sizes the collision counts use."""

    auv_radius_m: float = param(
        1.0,
        min=0.0,
        unit="m",
        help="AUV body radius for map/obstacle/target contact (our choice: ~2 m hull)",
    )
    auv_collision_dist_m: float = param(
        3.0,
        min=0.0,
        unit="m",
        help="R_d of paper 4.1: two AUVs closer than this have collided (value is our choice)",
    )
    target_radius_m: float = param(
        1.0, min=0.0, unit="m", help="target body radius for AUV-target contact (our choice)"
    )


@dataclass(frozen=True)
class CollisionEvent:
    """Start of one contact: kind is map | auv | obstacle | target.

    ids: (auv,) for map and target, (auv_i, auv_j) with i < j for auv,
    (auv, obstacle_index) for obstacle.
    """

    KIND: ClassVar[str] = "collision_event"
    t: float
    kind: str
    ids: tuple[int, ...]


@dataclass(frozen=True)
class MetricsSummary:
    """The scores of one mission so far."""

    KIND: ClassVar[str] = "metrics_summary"
    travel_distance_m: float
    turning_cost_rad: float
    min_separation_m: float  # inf if never two live AUVs
    min_separation_t: float  # time of the minimum (nan if none)
    # Closest live approaches (inf if never measured): rock as the chart's clearance of the
    # AUV's centre, an obstacle's surface (centre distance - its radius), the target's centre.
    min_rock_clearance_m: float
    min_obstacle_distance_m: float
    min_target_distance_m: float
    n_collisions: int
    collisions: tuple[CollisionEvent, ...]
    distance_per_auv: tuple[float, ...]
    turning_per_auv: tuple[float, ...]


class MetricsAccumulator:
    """Accumulates the scores tick by tick; one instance per mission."""

    def __init__(self, n_auvs: int, config: MetricsConfig | None = None) -> None:
        self.n = int(n_auvs)
        self.config = config or MetricsConfig()
        self.distance_per_auv = np.zeros(self.n)
        self.turning_per_auv = np.zeros(self.n)
        self.min_separation = float("inf")
        self.min_separation_t = float("nan")
        # Closest live approaches so far, kept per AUV (per AUV and obstacle): one ufunc
        # call a tick each, the minimum over them taken only when asked.
        self._min_clearance = np.full(self.n, np.inf)
        self._min_target = np.full(self.n, np.inf)
        self._min_surface = np.full((self.n, 0), np.inf)
        self._min_surface_before = float("inf")  # of obstacles no longer in the field
        self.collisions: list[CollisionEvent] = []
        self.collided = np.zeros(self.n, dtype=bool)  # ever in any contact
        self.n_updates = 0
        self._prev: tuple[Array, Array, Array, bool] | None = None
        self._in_map = np.zeros(self.n, dtype=bool)
        self._in_obs = np.zeros((self.n, 0), dtype=bool)
        self._in_target = np.zeros(self.n, dtype=bool)
        self._iu = np.triu_indices(self.n, k=1)
        self._in_auv = np.zeros(self._iu[0].shape[0], dtype=bool)  # per pair i < j

    @property
    def travel_distance(self) -> float:
        return float(self.distance_per_auv.sum())

    @property
    def turning_cost(self) -> float:
        return float(self.turning_per_auv.sum())

    @property
    def min_rock_clearance(self) -> float:
        """Least chart clearance of a live AUV's centre (inf if never measured)."""
        return float(self._min_clearance.min(initial=np.inf))

    @property
    def min_obstacle_distance(self) -> float:
        """Least distance from a live AUV's centre to an obstacle's surface (inf: none)."""
        return min(self._min_surface_before, float(self._min_surface.min(initial=np.inf)))

    @property
    def min_target_distance(self) -> float:
        """Least distance between a live AUV's centre and the target's (inf: none)."""
        return float(self._min_target.min(initial=np.inf))

    def update(
        self,
        t: float,
        x: ArrayLike,
        y: ArrayLike,
        phi: ArrayLike,
        alive: ArrayLike,
        chart: GridMap | None = None,
        obstacles_xy_r: ArrayLike | None = None,
        target_xy: tuple[float, float] | None = None,
    ) -> list[CollisionEvent]:
        """Take the state after a tick; returns the collision events that started now."""
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        phi = np.asarray(phi, float)
        alive = np.asarray(alive, bool)
        present = np.isfinite(x + y + phi)
        all_present = bool(present.all())
        if self._prev is not None:
            px, py, pphi, prev_all = self._prev
            step = np.hypot(x - px, y - py)
            turn = np.abs(np.mod(phi - pphi + np.pi, TWO_PI) - np.pi)
            if all_present and prev_all:
                self.distance_per_auv += step
                self.turning_per_auv += turn
            else:
                self.distance_per_auv += np.nan_to_num(step, nan=0.0)
                self.turning_per_auv += np.nan_to_num(turn, nan=0.0)
        self._prev = (x, y, phi, all_present)
        self.n_updates += 1

        cfg = self.config
        iu = self._iu
        i, j = iu
        # Each pair i < j once (the same differences as the full matrix, half the work).
        pair_d = np.hypot(x[i] - x[j], y[i] - y[j])  # nan where either is absent
        # None: every AUV is present and alive (the common case, no masking needed).
        live = None if all_present and bool(alive.all()) else present & alive
        if live is None:
            dmin = float(pair_d.min(initial=np.inf))
        else:
            live_pair = live[i] & live[j]
            dmin = float(np.where(live_pair, pair_d, np.inf).min(initial=np.inf))
        if dmin < self.min_separation:
            self.min_separation = dmin
            self.min_separation_t = float(t)

        events: list[CollisionEvent] = []
        # AUV-map
        if chart is not None:
            if all_present:
                clr = chart.clearance_at(x, y)
            else:
                clr = np.full(self.n, np.inf)
                clr[present] = chart.clearance_at(x[present], y[present])
            np.minimum(self._min_clearance, _of_live(clr, live), out=self._min_clearance)
            in_map = clr < cfg.auv_radius_m
            new = in_map & ~self._in_map
            if new.any():
                events += [CollisionEvent(float(t), "map", (int(i),)) for i in np.flatnonzero(new)]
            self._in_map = in_map
        # AUV-AUV: each pair once (i < j); nan distances compare False
        in_auv = pair_d < cfg.auv_collision_dist_m
        new = in_auv & ~self._in_auv
        if new.any():
            events += [
                CollisionEvent(float(t), "auv", (int(iu[0][k]), int(iu[1][k])))
                for k in np.flatnonzero(new)
            ]
        self._in_auv = in_auv
        # AUV-dynamic obstacle
        if obstacles_xy_r is not None and len(obstacles_xy_r):
            ob = np.asarray(obstacles_xy_r, float).reshape(-1, 3)
            dob = np.hypot(x[:, None] - ob[None, :, 0], y[:, None] - ob[None, :, 1])
            surface = _of_live(dob - ob[None, :, 2], live)
            if surface.shape != self._min_surface.shape:  # the field changed: keep its minimum
                self._min_surface_before = self.min_obstacle_distance
                self._min_surface = np.full(surface.shape, np.inf)
            np.minimum(self._min_surface, surface, out=self._min_surface)
            in_obs = dob < (ob[None, :, 2] + cfg.auv_radius_m)
            prev = self._in_obs if self._in_obs.shape == in_obs.shape else np.zeros_like(in_obs)
            new = in_obs & ~prev
            if new.any():
                events += [
                    CollisionEvent(float(t), "obstacle", (int(i), int(k)))
                    for i, k in zip(*np.nonzero(new), strict=True)
                ]
            self._in_obs = in_obs
        # AUV-target
        if target_xy is not None:
            d_t = np.hypot(x - target_xy[0], y - target_xy[1])
            np.minimum(self._min_target, _of_live(d_t, live), out=self._min_target)
            in_target = d_t < cfg.auv_radius_m + cfg.target_radius_m
            new = in_target & ~self._in_target
            if new.any():
                events += [
                    CollisionEvent(float(t), "target", (int(i),)) for i in np.flatnonzero(new)
                ]
            self._in_target = in_target

        for e in events:
            self.collided[list(e.ids) if e.kind == "auv" else [e.ids[0]]] = True
        self.collisions.extend(events)
        return events

    def summary(self) -> MetricsSummary:
        return MetricsSummary(
            travel_distance_m=self.travel_distance,
            turning_cost_rad=self.turning_cost,
            min_separation_m=self.min_separation,
            min_separation_t=self.min_separation_t,
            min_rock_clearance_m=self.min_rock_clearance,
            min_obstacle_distance_m=self.min_obstacle_distance,
            min_target_distance_m=self.min_target_distance,
            n_collisions=len(self.collisions),
            collisions=tuple(self.collisions),
            distance_per_auv=tuple(float(v) for v in self.distance_per_auv),
            turning_per_auv=tuple(float(v) for v in self.turning_per_auv),
        )


def _of_live(values: Array, live: NDArray[np.bool_] | None) -> Array:
    """Per-AUV values (rows) with inf for the AUVs not live (live None: all are)."""
    if live is None:
        return values
    return np.where(live if values.ndim == 1 else live[:, None], values, np.inf)


# --- encirclement -------------------------------------------------------------------


@dataclass(frozen=True)
class EncirclementCriteria:
    """When the target counts as encircled (all our choices; the paper gives no rule).

    The ring: live AUVs whose distance to the target is within radius_tol_m of
    radius_m. The target is encircled when at least min_auvs AUVs are on the
    ring, no angular gap between neighbouring ring AUVs exceeds max_gap_deg
    (so there is no escape corridor) and the target is inside their polygon,
    all held for hold_s. With require_all_live every live AUV must be on the
    ring. The rule looks only at positions, never at what a method planned,
    so every method is judged by the same test.
    """

    radius_m: float = param(
        30.0, min=0.0, unit="m", help="encirclement radius r_h the AUVs should hold (paper 5.2.3)"
    )
    radius_tol_m: float = param(
        12.0,
        min=0.0,
        unit="m",
        help="an AUV is on the ring when |distance to target - radius_m| is at most this",
    )
    max_gap_deg: float = param(
        140.0,
        min=0.0,
        max=360.0,
        unit="deg",
        help="largest allowed angular gap between neighbouring ring AUVs around the target"
        " (140: a triangle may be 20 deg off regular; three AUVs on a five-slot ring leave a"
        " gap of at least 144 deg)",
    )
    hold_s: float = param(
        10.0,
        min=0.0,
        unit="s",
        help="the test must hold this long without a break: a ring that moves with the"
        " target, not the moment a target as fast as the AUVs walks through pursuers that"
        " stopped in its way (at 5 s that counted in 7 of 10 perturbed Table 3 runs)",
    )
    min_auvs: int = param(3, min=1, help="fewest ring AUVs that can form an encirclement")
    require_all_live: bool = param(
        False, help="also require every live AUV to be on the ring (stricter than the default)"
    )


@dataclass(frozen=True, eq=False)
class EncirclementCheck:
    """Outcome of one encirclement test and why.

    radial_errors are signed (distance - radius_m), one per live AUV, in input order.
    """

    ok: bool
    max_gap_rad: float
    radial_errors: Array
    inside_hull: bool
    n_auvs: int


def angular_gaps(target_xy: tuple[float, float], auv_xy: ArrayLike) -> Array:
    """Angles (rad) between angularly consecutive AUVs around the target; sums to 2*pi.

    Fewer than two AUVs leave one gap of 2*pi (or none for zero AUVs).
    """
    p = np.asarray(auv_xy, float).reshape(-1, 2)
    if p.shape[0] == 0:
        return np.zeros(0)
    a = np.sort(np.arctan2(p[:, 1] - target_xy[1], p[:, 0] - target_xy[0]))
    return np.append(np.diff(a), TWO_PI - (a[-1] - a[0]))


def encircled(
    target_xy: tuple[float, float], auv_xy_live: ArrayLike, criteria: EncirclementCriteria
) -> EncirclementCheck:
    """The encirclement test on one snapshot of the live AUVs.

    ok iff at least min_auvs AUVs, each within radius_tol_m of radius_m from
    the target, no angular gap above max_gap_deg, and the target strictly
    inside the AUVs' convex hull. The hull test uses the fact that a point
    is strictly inside the hull of points around it exactly when their
    largest angular gap seen from it is below pi (AUVs sitting on the target
    are left out of that test); with max_gap_deg < 180 it is implied by the
    gap bound, and matters only for looser bounds.
    """
    p = np.asarray(auv_xy_live, float).reshape(-1, 2)
    if p.shape[0] == 0:
        return EncirclementCheck(False, TWO_PI, np.zeros(0), False, 0)
    radial = np.hypot(p[:, 0] - target_xy[0], p[:, 1] - target_xy[1]) - criteria.radius_m
    on_ring = np.abs(radial) <= criteria.radius_tol_m
    all_needed = criteria.require_all_live and not on_ring.all()
    ring = p[:0] if all_needed else p[on_ring]
    n = int(ring.shape[0])
    if n == 0:
        return EncirclementCheck(False, TWO_PI, radial, False, 0)
    dx = ring[:, 0] - target_xy[0]
    dy = ring[:, 1] - target_xy[1]
    dist = np.hypot(dx, dy)
    a = np.sort(np.arctan2(dy, dx))
    max_gap = max(float((a[1:] - a[:-1]).max(initial=0.0)), float(a[0] + TWO_PI - a[-1]))
    off = dist > 0.0
    if off.all():
        inside = bool(n >= 3 and max_gap < np.pi - 1e-12)
    else:
        around = ring[off]
        inside = bool(
            around.shape[0] >= 3 and angular_gaps(target_xy, around).max() < np.pi - 1e-12
        )
    ok = bool(
        n >= criteria.min_auvs and inside and max_gap <= np.deg2rad(criteria.max_gap_deg) + 1e-12
    )
    return EncirclementCheck(ok, max_gap, radial, inside, n)


def distance_to_encirclement(
    target_xy: tuple[float, float], auv_xy_live: ArrayLike, criteria: EncirclementCriteria
) -> float:
    """How far the formation is from the ring: the largest |radial error| (m).

    inf with fewer than min_auvs live AUVs. For status lines; it says nothing
    about the angular gaps (see `encircled` for the full test).
    """
    p = np.asarray(auv_xy_live, float).reshape(-1, 2)
    if p.shape[0] < criteria.min_auvs:
        return float("inf")
    dist = np.hypot(p[:, 0] - target_xy[0], p[:, 1] - target_xy[1])
    return float(np.max(np.abs(dist - criteria.radius_m)))


@dataclass
class EncirclementTracker:
    """Holds the encirclement state over time; latches once formed.

    formed becomes True at the first tick where `encircled` has been ok
    continuously for at least hold_s (ok at every update since ok_since);
    capture_time is that tick's time, i.e. the end of the hold.
    """

    criteria: EncirclementCriteria = field(default_factory=EncirclementCriteria)
    ok_since: float | None = None
    formed: bool = False
    capture_time: float | None = None
    last: EncirclementCheck | None = None

    def update(
        self, t: float, target_xy: tuple[float, float], auv_xy_live: ArrayLike
    ) -> EncirclementCheck:
        check = encircled(target_xy, auv_xy_live, self.criteria)
        self.last = check
        if check.ok:
            if self.ok_since is None:
                self.ok_since = float(t)
            if not self.formed and t - self.ok_since >= self.criteria.hold_s - 1e-9:
                self.formed = True
                self.capture_time = float(t)
        else:
            self.ok_since = None
        return check
