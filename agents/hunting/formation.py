"""The encirclement: potential points on a circle round the base point (paper 5.2.3).

Also home of `HuntingConfig`, every tunable of the hunting layer, and of the
safety conditions of 5.2.3 (checked with errors that name the parameter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from agents.hunting.prediction import PredictionConfig
from world.params import param

Array = NDArray[np.float64]


class FormationConfigError(ValueError):
    """A hunting configuration breaks a safety condition of paper 5.2.3."""


@dataclass(frozen=True)
class HuntingConfig:
    """Encirclement geometry, assignment and replanning of the hunt."""

    r_h: float = param(
        30.0,
        min=0.0,
        unit="m",
        help="Encirclement radius r_h round the base point / target. Must agree with the "
        "success criterion's encirclement radius (30 m by default).",
    )
    r_p: float = param(
        2.5, min=0.0, unit="m", help="Radius r_p of a potential point's area (paper 5.2.3)."
    )
    r_d: float = param(
        2.5, min=0.0, unit="m", help="Radius r_d of the hunted target's body (paper 5.2.3)."
    )
    d_s: float = param(
        5.0,
        min=0.0,
        unit="m",
        help="Safety distance d_s between AUVs; must exceed r_p and r_d (paper 5.2.3).",
    )
    beta1: float = param(
        1.2, min=0.0, help="Safety factor beta1 >= 1 on d_s along the arc (paper 5.2.3)."
    )
    beta2: float = param(
        2.0, min=0.0, help="Safety factor beta2 >= 1 on d_s along the radius (paper 5.2.3)."
    )
    assignment: str = param(
        "polar",
        choices=("polar", "optimal"),
        help="'polar': the paper's polar-angle order; 'optimal': minimise the latest arrival "
        "(bottleneck assignment, our addition). Paper: 'polar'.",
    )
    bottleneck_if_late: bool = param(
        True,
        help="If the configured assignment leaves an AUV unable to reach its point "
        "arrival_margin_s before the target reaches the base point, take the bottleneck "
        "assignment instead when it brings the latest arrival forward (our addition; "
        "base_point 'slots' only, whose ring promises every member a point in time). "
        "Paper: false (polar matching only).",
    )
    polar_best_shift: bool = param(
        True,
        help="Polar order: rotate the order-preserving matching to the cyclic shift with the "
        "least angular travel (our choice). Paper: false (the fixed phase, first AUV -> T_1).",
    )
    deviation_m: float = param(
        10.0,
        min=0.0,
        unit="m",
        help="Replan when the target is this far from its predicted track (our choice).",
    )
    period_s: float = param(
        10.0, min=0.1, unit="s", help="Replan at least this often (our choice)."
    )
    min_replan_interval_s: float = param(
        1.0,
        min=0.0,
        unit="s",
        help="Deviation replans no more often than this, so noise cannot replan every tick "
        "(initial and membership replans are immediate; our choice).",
    )
    hysteresis: float = param(
        0.1,
        min=0.0,
        max=1.0,
        help="Keep the previous assignment unless the new one lowers the latest arrival time "
        "by more than this fraction (our choice).",
    )
    close_in_m: float = param(
        0.0,
        min=0.0,
        unit="m",
        help="Once the target is within this distance of the base point (or past it along the "
        "planned heading) the potential points move with the target, so the ring that waited "
        "at the base point closes round it and keeps it (our choice).",
    )
    close_in_auv_m: float = param(
        0.0,
        min=0.0,
        unit="m",
        help="An AUV within this distance of the target keeps its slot round the moving "
        "target instead of the planned point; 0 = off (our choice: off, since it makes AUVs "
        "chase the target before the ring is ready).",
    )
    base_point: str = param(
        "slots",
        choices=("slots", "paper"),
        help="'paper': the slowest AUV's earliest encounter point P_h (5.2.2); 'slots': the "
        "earliest track point where every AUV can reach its own potential point in time "
        "(agents.hunting.ring; our refinement, the default). Either rule is refined by "
        "arrival_margin_s, drop_late_auvs, slot_clearance_m and keep_base_point; 'paper' is "
        "the printed rule exactly when those are at their paper values. Paper: 'paper'.",
    )
    min_track_s: float = param(
        12.0,
        min=0.0,
        unit="s",
        help="The leader makes its first plan once the target's track spans this long, so the "
        "first ring is not laid on a guess from a few noisy fixes (our choice).",
    )
    planning_speed_factor: float = param(
        0.85,
        min=0.1,
        max=1.0,
        help="bottleneck_if_late judges arrivals with reach times at this fraction of the "
        "cruise speed: straight-line times are optimistic (our choice; no effect when "
        "bottleneck_if_late is false).",
    )
    arrival_margin_s: float = param(
        10.0,
        min=0.0,
        unit="s",
        help="Each AUV must be able to reach the base point this long before the target does. "
        "The paper's earliest encounter point leaves no slack, yet an AUV has to reach a slot "
        "r_h away from it and settle there before the target arrives (our addition). "
        "Paper: 0.",
    )
    drop_late_auvs: bool = param(
        True,
        help="Leave AUVs that cannot reach the predicted track (or, for 'slots', a potential "
        "point) in time out of the ring while at least min_ring_auvs others can close it; "
        "an AUV left out tracks the target instead (agents.hunting.strategy). Our "
        "addition: a slot it would never fill leaves a gap. Paper: false (every live AUV "
        "is in the ring).",
    )
    min_ring_auvs: int = param(
        3,
        min=1,
        help="Fewest AUVs a ring may be planned with when drop_late_auvs leaves late AUVs "
        "out of it (our addition; no effect when drop_late_auvs is false).",
    )
    slot_clearance_m: float = param(
        5.0,
        min=0.0,
        unit="m",
        help="Potential points must have at least this clearance from static obstacles; the "
        "base point moves on down the predicted track until they do; 0 = off (our addition). "
        "Paper: 0.",
    )
    keep_tolerance_m: float = param(
        15.0,
        min=0.0,
        unit="m",
        help="A replan keeps the base point while the new predicted track passes within this "
        "distance of it, ahead of the target (our choice: r_h / 2).",
    )
    keep_base_point: bool = param(
        True,
        help="On replans after the first keep the previous base point while the new predicted "
        "track still passes near it, ahead of the target, so the ring is not dragged along by "
        "prediction noise ('paper': periodic and deviation replans, within deviation_m; "
        "'slots': any replan, within keep_tolerance_m). Paper: true (P_h is defined once and "
        "the paper prints no rule for re-placing it every period_s; the strictest reading is "
        "hold_base_point).",
    )
    hold_base_point: bool = param(
        False,
        help="With keep_base_point, hold P_h on every periodic and deviation replan whatever "
        "the new predicted track, until the target reaches it; it is placed anew only after a "
        "failure, a change of membership or of leader, or once the target is past it. The "
        "strictest reading of the paper's P_h, defined once (the paper prints no rule for "
        "replacing it). Off in both presets: under 'paper' it failed Table 4 in 5 of 5 "
        "perturbed seeds, since a first plan from 12 s of track misses a 4 kn target's "
        "path by up to 30 m, too far to make up sideways (issue 28).",
    )
    late_base_point: str = param(
        "least-late",
        choices=("least-late", "interceptors"),
        help="With base_point = 'paper', when some AUV can reach no predicted point in time "
        "(the encounter constraint has no solution for it): 'interceptors' (the paper "
        "preset's reading) takes P_h as the slowest of the encounter points that exist, the "
        "set the paper takes it from, every live AUV still getting a point (least-late when "
        "none can intercept); 'least-late' (the key's default) gives that AUV its least-late "
        "point, whose time, its own arrival, can then make it the slowest AUV and so place "
        "P_h. What a late AUV does is not printed either way.",
    )
    slide_m: float = param(
        3.0,
        min=0.0,
        unit="m",
        help="A replan that keeps the ring slides it sideways onto the new predicted track "
        "where that misses the base point by more than this, if the target is at least "
        "slide_speed_fraction as fast as the AUVs (0 = off; our addition: 3 m, 1.5 times the "
        "target fix noise, so the ring does not chase noise; on Table 3 it took success over "
        "40 perturbed seeds from 32 to 38).",
    )
    slide_speed_fraction: float = param(
        0.8,
        min=0.0,
        help="The ring slides only for a target at least this fraction of the AUVs' top speed: "
        "a slower one the moving ring catches wherever it passes (our choice).",
    )
    goal_lead_s: float = param(
        2.0,
        min=0.0,
        unit="s",
        help="When the points move with the target, aim this far ahead of the slot along the "
        "target's velocity (our choice).",
    )
    min_heading_speed: float = param(
        0.05,
        min=0.0,
        unit="m/s",
        help="Below this estimated target speed its heading is taken from the plan, not "
        "from its velocity (our choice).",
    )
    track_dt: float = param(
        1.0,
        min=0.05,
        unit="s",
        help="Spacing tau of the predicted target points P_i. The paper spaces them by the "
        "AUV's motion cycle; the project's motion (DWA) cycle is agent.plan_period_s, 0.5 s, "
        "so 1 s is not as printed (our choice: half the points to search).",
    )
    horizon_s: float = param(
        300.0, min=1.0, unit="s", help="How far ahead the target track is predicted."
    )
    track_points: int = param(
        40, min=2, help="Predicted (t, x, y) samples kept in the replicated task state."
    )
    target_max_speed: float = param(
        0.0,
        min=0.0,
        unit="m/s",
        help="Known max speed of the target bounding its extrapolation; 0 = unknown, use "
        "prediction.max_speed_factor (our choice).",
    )
    prediction: PredictionConfig = field(default_factory=PredictionConfig)


def capacity(r_p: float, r_d: float, d_s: float, beta1: float, beta2: float) -> int:
    """Most AUVs the smallest safe circle holds (paper 5.2.3).

    m = floor(2 pi (r_p + r_d + beta2 d_s) / (2 r_p + beta1 d_s)): the minimal
    radius r_p + r_d + beta2 d_s divided into arcs of 2 r_p + beta1 d_s.
    """
    return int(math.floor(2.0 * math.pi * (r_p + r_d + beta2 * d_s) / (2.0 * r_p + beta1 * d_s)))


def validate_formation(config: HuntingConfig, n_auvs: int) -> None:
    """Raise FormationConfigError, naming the parameter, if the formation is unsafe for n_auvs."""
    c = config
    if n_auvs < 1:
        raise FormationConfigError(f"the formation needs at least one AUV, got n_auvs={n_auvs}")
    if c.d_s <= c.r_p:
        raise FormationConfigError(f"d_s={c.d_s} must exceed r_p={c.r_p} (paper 5.2.3)")
    if c.d_s <= c.r_d:
        raise FormationConfigError(f"d_s={c.d_s} must exceed r_d={c.r_d} (paper 5.2.3)")
    for name in ("beta1", "beta2"):
        if getattr(c, name) < 1.0:
            raise FormationConfigError(f"{name}={getattr(c, name)} must be >= 1 (paper 5.2.3)")
    l_p = 2.0 * math.pi * c.r_h / n_auvs
    if 2.0 * c.r_p + c.beta1 * c.d_s > l_p:
        raise FormationConfigError(
            f"2*r_p + beta1*d_s = {2 * c.r_p + c.beta1 * c.d_s:.3g} m exceeds the arc "
            f"l_p = 2*pi*r_h/m = {l_p:.3g} m between {n_auvs} points: raise r_h={c.r_h} or "
            "lower r_p, beta1, d_s"
        )
    if c.r_d + c.r_p + c.beta2 * c.d_s > c.r_h:
        raise FormationConfigError(
            f"r_d + r_p + beta2*d_s = {c.r_d + c.r_p + c.beta2 * c.d_s:.3g} m exceeds "
            f"r_h={c.r_h} m: raise r_h or lower r_d, r_p, beta2, d_s"
        )
    cap = capacity(c.r_p, c.r_d, c.d_s, c.beta1, c.beta2)
    if cap < n_auvs:
        raise FormationConfigError(
            f"capacity m = {cap} < {n_auvs} AUVs: lower r_p, beta1 or d_s, or raise r_d or "
            "beta2 (paper 5.2.3)"
        )


def slot_angles(heading: float, m: int) -> Array:
    """Angles (rad, CCW) of the m slots: phi_d + (i - 1) 2 pi / m, i = 1..m."""
    return heading + 2.0 * np.pi * np.arange(m) / m


def potential_points(base_xy: tuple[float, float], heading: float, r_h: float, m: int) -> Array:
    """T_1..T_m, shape (m, 2): on the circle of radius r_h round P_h, T_1 at the heading phi_d."""
    ang = slot_angles(heading, m)
    return np.column_stack((base_xy[0] + r_h * np.cos(ang), base_xy[1] + r_h * np.sin(ang)))
