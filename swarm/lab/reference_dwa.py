"""A plain DWA, one sample at a time: the yardstick `swarm bench planner` measures against.

Textbook DWA code loops over the velocity window, simulates each set-point
step by step, checks it against every obstacle and scores it term by term.
This module does exactly that for the inputs `DwaCore.evaluate` takes, with
the same window, the same admissibility rules (static clearance with the
squeezed-start floor, the straight-stop braking probe, dynamic obstacles and
neighbours on constant-velocity predictions over the horizon and over the stop after
it, the same keep-outs) and the same
critics, weights and normalisation (`agents.planner.critics`), in plain Python
floats. It is not used by any agent: it exists so the vectorised planner's
speed is quoted against a loop measured in the same run, and so a test can
check that both pick the same command.

Only the default clearance term ("closest_capped") is written out here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from agents.planner.config import PlannerConfig
from agents.planner.dwa import STOP_POINTS, MovingSet
from agents.planner.field import ClearanceLookup
from world.kinematics import VehicleLimits, step_one


@dataclass(frozen=True)
class LoopResult:
    """The loop's pick: sample index k = i * n_w + j (-1 if none admissible) and totals."""

    best: int
    total: list[float]  # -inf where inadmissible
    admissible: list[bool]


def _abs_wrapped(a: float) -> float:
    return abs(math.pi - (math.pi - a) % (2.0 * math.pi))


def _clip01(a: float) -> float:
    return min(max(a, 0.0), 1.0)


def reference_evaluate(
    cfg: PlannerConfig,
    limits: VehicleLimits,
    lookup: ClearanceLookup,
    resolution: float,
    x: float,
    y: float,
    phi: float,
    v: float,
    w: float,
    v_axis: list[float],
    w_axis: list[float],
    goal: tuple[float, float],
    v_desired: float,
    obstacles: MovingSet,
    neighbours: MovingSet,
    avoid_direction: float | None,
) -> LoopResult:
    """Score every (v, w) of the window one by one, as `DwaCore.evaluate` does in bulk."""
    if cfg.clearance_term != "closest_capped":
        raise ValueError("the reference DWA writes out the default clearance term only")
    steps = max(1, int(round(cfg.horizon_s / cfg.dt)))
    static_min = cfg.body_radius_m + cfg.static_margin_m
    cell_diag = math.sqrt(2.0) * resolution
    here = lookup.point(x, y)
    floor = static_min
    if here < static_min + cell_diag:
        floor = max(min(floor, here - cell_diag), cfg.body_radius_m)
    probe_step = 0.5 * resolution
    n_probe = max(1, math.ceil(float(limits.braking_distance(limits.v_max)) / probe_step))
    reach = max(v, float(v_axis[-1])) * cfg.horizon_s
    # The movers the stop after the horizon is checked against (mover_stop_check) are
    # looked for as far as the longest stop reaches too.
    stop_kinds = {"all": ("obstacle", "neighbour"), "obstacles": ("obstacle",)}.get(
        cfg.mover_stop_check, ()
    )
    stop_time = limits.v_max / limits.a_max
    stop_reach = float(limits.braking_distance(limits.v_max))

    def near(kind: str, s: MovingSet, cap: float) -> MovingSet:
        if kind in stop_kinds:
            return s.near(x, y, reach + stop_reach, cfg.horizon_s + stop_time, cap)
        return s.near(x, y, reach, cfg.horizon_s, cap)

    obstacles = near("obstacle", obstacles, cfg.dynamic_margin_m + cfg.dynamic_cap_m)
    neighbours = near("neighbour", neighbours, cfg.neighbour_margin_m + cfg.neighbour_cap_m)
    movers = [
        (kind, float(s.x[k]), float(s.y[k]), float(s.vx[k]), float(s.vy[k]), float(s.keep_out[k]))
        for kind, s in (("obstacle", obstacles), ("neighbour", neighbours))
        for k in range(s.size)
    ]
    samples = []  # per sample: end state and the raw quantities the critics score
    for v_cmd in v_axis:
        for w_cmd in w_axis:
            sx, sy, sphi, sv, sw = x, y, phi, v, w
            clear = math.inf
            dyn_gap = nbr_gap = math.inf
            for n in range(1, steps + 1):
                sx, sy, sphi, sv, sw = step_one(sx, sy, sphi, sv, sw, v_cmd, w_cmd, limits, cfg.dt)
                clear = min(clear, lookup.point(sx, sy))
                t = n * cfg.dt
                for kind, mx, my, mvx, mvy, keep in movers:
                    gap = math.hypot(sx - (mx + mvx * t), sy - (my + mvy * t)) - keep
                    if kind == "obstacle":
                        dyn_gap = min(dyn_gap, gap)
                    else:
                        nbr_gap = min(nbr_gap, gap)
            for kind, mx, my, mvx, mvy, keep in movers:
                if kind not in stop_kinds or math.hypot(mvx, mvy) > limits.v_max:
                    continue
                for frac in STOP_POINTS:  # the straight stop from the end pose
                    tau = float(frac) * sv / limits.a_max
                    run = sv * tau - 0.5 * limits.a_max * tau * tau
                    t = cfg.horizon_s + tau
                    px, py = sx + run * math.cos(sphi), sy + run * math.sin(sphi)
                    gap = math.hypot(px - (mx + mvx * t), py - (my + mvy * t)) - keep
                    if kind == "obstacle":
                        dyn_gap = min(dyn_gap, gap)
                    else:
                        nbr_gap = min(nbr_gap, gap)
            ok = clear >= floor and _can_brake(
                sx, sy, sphi, sv, lookup, limits, static_min, cell_diag, probe_step, n_probe
            )
            if obstacles.size:
                ok = ok and dyn_gap >= cfg.dynamic_margin_m
            nbr_gap -= cfg.neighbour_margin_m
            if neighbours.size:
                ok = ok and nbr_gap >= 0.0
            samples.append((ok, sx, sy, sphi, sv, clear, dyn_gap, nbr_gap))
    admissible = [s[0] for s in samples]
    if not any(admissible):
        return LoopResult(-1, [-math.inf] * len(samples), admissible)
    terms = _critic_terms(cfg, limits, goal, v_desired, avoid_direction, obstacles, neighbours)
    total = [0.0] * len(samples)
    for weight, score in terms:
        raw = [score(s) for s in samples]
        norm = sum(r for r, ok in zip(raw, admissible, strict=True) if ok)
        scale = weight / norm if norm > 0.0 else 0.0
        for k, r in enumerate(raw):
            total[k] += r * scale
    best, best_total = -1, -math.inf
    for k, (t, ok) in enumerate(zip(total, admissible, strict=True)):
        if ok and t > best_total:
            best, best_total = k, t
    return LoopResult(
        best, [t if ok else -math.inf for t, ok in zip(total, admissible, strict=True)], admissible
    )


def _can_brake(
    ex: float,
    ey: float,
    ephi: float,
    ev: float,
    lookup: ClearanceLookup,
    limits: VehicleLimits,
    static_min: float,
    cell_diag: float,
    probe_step: float,
    n_probe: int,
) -> bool:
    """The straight stop from the end pose stays clear of static obstacles."""
    need = float(limits.braking_distance(ev))
    if lookup.point(ex, ey) >= need + static_min + cell_diag:
        return True
    c, s = math.cos(ephi), math.sin(ephi)
    for n in range(1, n_probe + 1):
        d = n * probe_step
        if d > need + probe_step:
            break
        if lookup.point(ex + c * d, ey + s * d) < static_min:
            return False
    return True


def _critic_terms(
    cfg: PlannerConfig,
    limits: VehicleLimits,
    goal: tuple[float, float],
    v_desired: float,
    avoid_direction: float | None,
    obstacles: MovingSet,
    neighbours: MovingSet,
) -> list[tuple[float, Callable[[tuple], float]]]:
    """(weight, score of one sample) for each critic that has something to judge, in order."""
    gx, gy = goal
    static_min = cfg.body_radius_m + cfg.static_margin_m

    def heading(s: tuple) -> float:
        return 1.0 - _abs_wrapped(math.atan2(gy - s[2], gx - s[1]) - s[3]) / math.pi

    def clearance(s: tuple) -> float:
        return _clip01((s[5] - static_min) / cfg.clearance_cap_m)

    def speed(s: tuple) -> float:
        return 1.0 - min(abs(s[4] - v_desired) / limits.v_max, 1.0)

    def dynamic(s: tuple) -> float:
        return _clip01((s[6] - cfg.dynamic_margin_m) / cfg.dynamic_cap_m)

    def neighbours_score(s: tuple) -> float:
        return _clip01(s[7] / cfg.neighbour_cap_m)

    def rule(s: tuple) -> float:
        assert avoid_direction is not None
        return 1.0 - _abs_wrapped(s[3] - avoid_direction) / math.pi

    table = {
        "heading": (cfg.w_heading, heading, True),
        "clearance": (cfg.w_clearance, clearance, True),
        "speed": (cfg.w_speed, speed, True),
        "dynamic": (cfg.w_dynamic, dynamic, obstacles.size > 0),
        "neighbours": (cfg.w_neighbours, neighbours_score, neighbours.size > 0),
        "rule": (cfg.w_rule, rule, avoid_direction is not None),
    }
    return [(w, f) for w, f, on in (table[name] for name in cfg.critics) if on]
