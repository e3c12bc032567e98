"""Scaled scenarios: a paper scenario with N AUVs instead of five, for scale experiments.

The paper's five AUVs (Table 1) sit on an arc of radius ~205 m round the centre
of the area, spread over ~190 degrees of it and facing inwards. `scaled_overrides`
keeps that picture for any N: the AUVs are spread evenly on the same arc (more
concentric arcs, 30 m further in each, once one arc cannot keep them
`min_separation_m` apart), each nudged to free water, ids 1..N, bows at the
centre. The target, map and everything else stay the table's.

When N AUVs do not fit round the table's area (about 90 do on the 500 m maps), or
their encirclement ring (below) is wider than the area (past 66 AUVs on them),
`scaled_overrides` takes the same picture k times larger instead (`world.map_scale
= k`, the smallest k that holds both; 2 for 100 AUVs, 3 for 200): the map drawn k
times larger and every position of the file (AUVs, target, goal, dynamic obstacles)
multiplied by k, then the AUVs placed as above on the scaled arc (radius ~205 k m,
nudged up to k times as far to free water).
Rocks, distances and the target's path are all k times larger; speeds, sensing and
the formation are not. Swarms that fit at k = 1 get exactly the table's area.

The encirclement must hold N AUVs. The paper's capacity
m = floor(2 pi (r_p + r_d + beta2 d_s) / (2 r_p + beta1 d_s)) gives 8 for the
defaults, i.e. a ring of r_h = 30 m with about 2 pi r_h / 8 = 23.6 m of arc per AUV.
For N above it (`formation_overrides`) we keep that arc per AUV: r_h grows to
ceil(N * 23.6 m / 2 pi), success.radius_m follows r_h, and beta2 is set so the
formula's minimal circle r_p + r_d + beta2 d_s is the new ring, which makes the
capacity floor(2 pi r_h / (2 r_p + beta1 d_s)) >= N and `validate_formation` pass.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.hunting.formation import HuntingConfig, capacity, validate_formation
from swarm.mission.scenario import LoadedScenario, Scenario, load_scenario
from world.geometry import wrap_angle
from world.gridmap import GridMap

ROW_STEP_M = 30.0  # distance between concentric arcs when one arc is too crowded
MIN_CLEARANCE_M = 8.0  # an AUV starts at least this far from any obstacle cell
NUDGE_STEP_M = 4.0  # free-water search step round a nominal position
NUDGE_MAX_M = 24.0  # ...and its reach
MAX_MAP_SCALE = 4  # the largest world.map_scale (a 500 m map becomes 2000 m)


class AreaTooSmall(ValueError):
    """The AUVs do not fit on arcs round the area's centre."""


def table_arc(s: Scenario, chart: GridMap) -> tuple[tuple[float, float], float, float, float]:
    """(centre, radius, start angle, span) of the arc the scenario's AUVs sit on.

    The centre is the area's; the radius is the AUVs' mean distance from it; the
    arc runs counter-clockwise from the first AUV's angle over the smallest span
    covering all of them.
    """
    cx, cy = chart.width / 2.0, chart.height / 2.0
    xy = np.array([(a.x, a.y) for a in s.auvs], float)
    ang = np.sort(np.mod(np.arctan2(xy[:, 1] - cy, xy[:, 0] - cx), 2 * math.pi))
    radius = float(np.hypot(xy[:, 0] - cx, xy[:, 1] - cy).mean())
    if len(ang) < 2:
        return (cx, cy), radius, float(ang[0]), 0.0
    gaps = np.append(np.diff(ang), ang[0] + 2 * math.pi - ang[-1])
    k = int(np.argmax(gaps))  # the arc starts after the largest empty gap
    start = float(ang[(k + 1) % len(ang)])
    return (cx, cy), radius, start, float(2 * math.pi - gaps[k])


def _row_counts(n: int, radii: list[float], span: float, min_sep: float) -> list[int]:
    """How many AUVs each arc gets: in proportion to arc length, each within its capacity."""
    caps = [max(1, int(r * span // min_sep) + 1) for r in radii]
    if sum(caps) < n:
        raise ValueError(f"{n} AUVs do not fit on {len(radii)} arcs {min_sep:g} m apart")
    lengths = np.array(radii) * max(span, 1e-9)
    share = n * lengths / lengths.sum()
    counts = np.minimum(np.floor(share).astype(int), caps)
    order = np.argsort(-(share - counts), kind="stable")
    i = 0
    while counts.sum() < n:
        k = order[i % len(order)]
        if counts[k] < caps[k]:
            counts[k] += 1
        i += 1
    return [int(c) for c in counts]


def _free_spot(
    chart: GridMap,
    x: float,
    y: float,
    placed: list[tuple[float, float]],
    min_sep: float,
    avoid: tuple[float, float],
    reach_m: float = NUDGE_MAX_M,
) -> tuple[float, float] | None:
    """The nearest point to (x, y) on a small grid round it in free water, clear of `placed`."""
    offs = np.arange(-reach_m, reach_m + 1e-9, NUDGE_STEP_M)
    dx, dy = np.meshgrid(offs, offs)
    order = np.argsort(np.hypot(dx, dy).ravel(), kind="stable")
    cand_x, cand_y = x + dx.ravel()[order], y + dy.ravel()[order]
    margin = MIN_CLEARANCE_M
    ok = (
        (cand_x > margin)
        & (cand_x < chart.width - margin)
        & (cand_y > margin)
        & (cand_y < chart.height - margin)
    )
    ok &= chart.clearance_at(cand_x, cand_y) >= MIN_CLEARANCE_M
    ok &= np.hypot(cand_x - avoid[0], cand_y - avoid[1]) >= min_sep
    if placed:
        p = np.array(placed)
        d = np.hypot(cand_x[:, None] - p[:, 0], cand_y[:, None] - p[:, 1]).min(axis=1)
        ok &= d >= min_sep
    hit = np.flatnonzero(ok)
    return (float(cand_x[hit[0]]), float(cand_y[hit[0]])) if hit.size else None


def ring_positions(
    s: Scenario,
    chart: GridMap,
    n: int,
    min_separation_m: float = 25.0,
    nudge_max_m: float = NUDGE_MAX_M,
) -> list[tuple[float, float, float]]:
    """(x, y, heading) of n AUVs on the scenario's arc(s), in free water, facing the centre.

    Each is nudged at most `nudge_max_m` per axis off its arc to reach free water.
    """
    if n < 1:
        raise ValueError(f"expected at least one AUV, got {n}")
    (cx, cy), r0, start, span = table_arc(s, chart)
    spacing = 1.2 * min_separation_m  # room for the free-water nudge
    rows = 1
    while True:
        radii = [r0 - ROW_STEP_M * k for k in range(rows)]
        if radii[-1] <= ROW_STEP_M:
            raise AreaTooSmall(f"{n} AUVs do not fit round the area")
        if sum(max(1, int(r * span // spacing) + 1) for r in radii) >= n:
            break
        rows += 1
    counts = _row_counts(n, radii, span, spacing)
    placed: list[tuple[float, float]] = []
    out: list[tuple[float, float, float]] = []
    target = (s.target.x, s.target.y)
    for r, c in zip(radii, counts, strict=True):
        angles = [start + span / 2.0] if c == 1 else start + span * np.arange(c) / (c - 1)
        for a in angles:
            x, y = cx + r * math.cos(a), cy + r * math.sin(a)
            spot = _free_spot(chart, x, y, placed, min_separation_m, target, nudge_max_m)
            if spot is None:
                raise ValueError(f"no free water near ({x:.0f}, {y:.0f}) for an AUV")
            placed.append(spot)
            heading = wrap_angle(math.atan2(cy - spot[1], cx - spot[0]))
            out.append((round(spot[0], 3), round(spot[1], 3), round(float(heading), 4)))
    return out


def formation_overrides(n: int, hunting: HuntingConfig, success_radius_m: float) -> dict[str, Any]:
    """Hunting/success overrides so the encirclement holds n AUVs ({} when it already does).

    Keeps the default arc per AUV (2 pi r_h / capacity); see the module docstring.
    """
    h = hunting
    cap = capacity(h.r_p, h.r_d, h.d_s, h.beta1, h.beta2)
    if n <= cap:
        validate_formation(h, n)
        return {}
    arc_per_auv = 2.0 * math.pi * h.r_h / cap
    r_h = float(max(h.r_h, math.ceil(n * arc_per_auv / (2.0 * math.pi))))
    beta2 = (r_h - h.r_p - h.r_d) / h.d_s - 1e-9  # the formula's minimal circle is the ring
    new = dataclasses.replace(h, r_h=r_h, beta2=beta2)
    validate_formation(new, n)
    scale = r_h / h.r_h
    return {
        "hunting": {"r_h": r_h, "beta2": beta2},
        "success": {"radius_m": success_radius_m * scale},
    }


def area_overrides(s: Scenario, k: int) -> dict[str, Any]:
    """Overrides drawing scenario `s` k times larger: the map and every position in it."""
    t = s.target
    target: dict[str, Any] = {"x": t.x * k, "y": t.y * k}
    if t.goal_distance_m > 0:
        target["goal_distance_m"] = t.goal_distance_m * k
    else:
        target["goal"] = [t.goal[0] * k, t.goal[1] * k]
    return {
        "world": {"map_scale": s.world.map_scale * k},
        "target": target,
        "auvs": [{"id": a.id, "x": a.x * k, "y": a.y * k, "heading": a.heading} for a in s.auvs],
        "obstacles": [{**dataclasses.asdict(o), "x": o.x * k, "y": o.y * k} for o in s.obstacles],
    }


def scaled_overrides(path: str | Path, n: int, min_separation_m: float = 25.0) -> dict[str, Any]:
    """Scenario overrides for `path` with n AUVs (ids 1..n), formation sized to hold them.

    The area grows (`area_overrides`) only when the AUVs do not fit round the table's.
    """
    base = load_scenario(path)
    s = base.config
    ring_r = (
        formation_overrides(n, s.hunting, s.success.radius_m)
        .get("hunting", {})
        .get("r_h", s.hunting.r_h)
    )
    for k in range(1, MAX_MAP_SCALE + 1):
        area = area_overrides(s, k) if k > 1 else {}
        scaled = load_scenario(path, area) if area else base
        if 2.0 * ring_r > min(scaled.chart.width, scaled.chart.height) and k < MAX_MAP_SCALE:
            continue  # the encirclement ring would not fit in the area
        try:
            # Rocks are k times larger too: the nudge to free water reaches k times as far.
            ring = ring_positions(scaled.config, scaled.chart, n, min_separation_m, k * NUDGE_MAX_M)
        except AreaTooSmall:
            if k == MAX_MAP_SCALE:
                raise
            continue
        break
    auvs = [{"id": i + 1, "x": x, "y": y, "heading": h} for i, (x, y, h) in enumerate(ring)]
    out: dict[str, Any] = {**area, "auvs": auvs}
    out.update(formation_overrides(n, s.hunting, s.success.radius_m))
    return out


def merge_overrides(*parts: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge override dicts, later ones winning (tables merge, other values replace)."""
    out: dict[str, Any] = {}
    for p in parts:
        for k, v in p.items():
            if isinstance(v, dict) and isinstance(out.get(k), dict):
                out[k] = merge_overrides(out[k], v)
            else:
                out[k] = v
    return out


def load_scaled(
    path: str | Path, n: int, overrides: dict[str, Any] | None = None
) -> LoadedScenario:
    """The scenario at `path` with n AUVs, named '<name>-<n>auv'; `overrides` go on top."""
    name = load_scenario(path).name
    over = merge_overrides(scaled_overrides(path, n), {"name": f"{name}-{n}auv"}, overrides or {})
    return load_scenario(path, over)
