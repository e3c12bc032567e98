"""Scenarios nobody wrote by hand: one seeded draw of map, swarm, target, movers and failures.

`draw(seed, index)` is pure and deterministic: the same (seed, index) always gives
the same scenario, whatever else was drawn before it, so a fuzz campaign of N
scenarios holds the first N of any longer one and a single scenario can be
drawn again alone. A draw is a `Drawn`: the map's shapes rasterised to a chart
and the scenario's keys as the TOML file will hold them (`swarm.lab.fuzz.files`
writes both; nothing here touches a disk).

Feasibility is built in, not hoped for. Every start point, the target's goal
and its waypoints lie in one connected piece of the water that keeps
`ROUTE_CLEARANCE_M` from rock (a chart's clearance field, labelled with
scipy), so the target has a route to its goal and every AUV a way to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from agents.hunting.formation import HuntingConfig
from swarm.lab.scaling import formation_overrides
from world.gridmap import GridMap
from world.mapgen import Blob, Rect, Shape, UShape, build_map
from world.metrics import EncirclementCriteria
from world.target_behaviours import BEHAVIOURS

AREA_M = 500.0
MAP_KINDS = ("rocks", "traps", "walls", "mix")
CHANNELS = ("ideal", "acoustic")
FAILURE_KINDS = ("none", "leader", "some")
ACOUSTIC = {"modem": "unet-1024", "mac": "tdma", "protocol": "frames"}

AUV_SPEED = 2.0  # the default vehicle's v_max (m/s): targets and movers go up to it
ROUTE_CLEARANCE_M = 6.0  # every point of a route keeps this from rock (an AUV's turning room)
START_CLEARANCE_M = 10.0  # a start point keeps this from rock
AUV_SPACING_M = 20.0  # AUVs start at least this far apart
MARGIN_M = 25.0  # starts and goals keep this far inside the area's edge
MAX_TRIES = 4000  # draws of a point before the map is given up as too cluttered


class DrawError(RuntimeError):
    """The map left no room for the points (never expected; the message says which)."""


@dataclass(frozen=True, eq=False)
class Drawn:
    """One fuzzed scenario: its chart, the scenario's keys, and what was drawn, in words."""

    index: int
    name: str
    chart: GridMap
    keys: dict[str, Any]  # the TOML file's content, but for world.map
    summary: dict[str, Any]  # map kind, channel, sizes: for the report's columns


def draw(seed: int, index: int, channels: tuple[str, ...] = CHANNELS) -> Drawn:
    """Scenario `index` of the fuzz campaign `seed`, on one of `channels`."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index, 0xF022]))
    map_kind = str(rng.choice(MAP_KINDS))
    shapes = _shapes(rng, map_kind)
    chart = build_map(shapes, AREA_M, AREA_M)
    water = _water(chart)
    pick = _Picker(rng, chart, water)

    tx, ty = pick.point()
    goal = pick.point(near=(tx, ty), dist=(200.0, 400.0))
    n_auvs = int(rng.integers(3, 11))
    auvs = []
    for i in range(n_auvs):
        x, y = pick.point(near=(tx, ty), dist=(120.0, 380.0), apart=AUV_SPACING_M)
        bow = math.atan2(ty - y, tx - x) + rng.normal(0.0, 0.6)
        auvs.append({"id": i + 1, "x": x, "y": y, "heading": _angle(bow)})
    behaviour = str(rng.choice(BEHAVIOURS))
    target_speed = round(float(rng.uniform(0.5, AUV_SPEED)), 3)
    target: dict[str, Any] = {
        "x": tx,
        "y": ty,
        "heading": _angle(math.atan2(goal[1] - ty, goal[0] - tx)),
        "max_speed": target_speed,
        "goal": [goal[0], goal[1]],
        "behaviour": _behaviour(rng, behaviour, pick, goal),
    }
    obstacles = [_mover(rng, pick, (tx, ty), auvs) for _ in range(int(rng.integers(0, 5)))]
    failure_kind = str(rng.choice(FAILURE_KINDS))
    failures = _failures(rng, failure_kind, n_auvs)
    channel = str(rng.choice(channels))

    route_m = math.hypot(goal[0] - tx, goal[1] - ty)
    duration = min(600.0, round(2.0 * route_m / target_speed + 60.0))
    name = f"fuzz-{seed}-{index:04d}"
    keys: dict[str, Any] = {
        "name": name,
        "description": (
            f"fuzzed: {map_kind}, {n_auvs} AUVs, {behaviour} target at {target_speed:g} m/s, "
            f"{len(obstacles)} movers, failures {failure_kind}, {channel} channel"
        ),
        "seed": int(rng.integers(1, 2**31)),
        "method": "proposed",
        "world": {"dt_s": 0.1, "duration_s": float(duration)},
        "vehicle": {"v_max": AUV_SPEED},
        "target": target,
        "auvs": auvs,
    }
    if obstacles:
        keys["obstacles"] = obstacles
    if failures:
        keys["failures"] = failures
    if channel == "acoustic":
        keys["comms"] = dict(ACOUSTIC)
    # A ring of the default size holds 8 AUVs; for more it grows as the scaled scenarios' does.
    keys.update(formation_overrides(n_auvs, HuntingConfig(), EncirclementCriteria().radius_m))
    summary = {
        "map": map_kind,
        "channel": channel,
        "auvs": n_auvs,
        "behaviour": behaviour,
        "target_speed": target_speed,
        "movers": len(obstacles),
        "failures": failure_kind,
    }
    return Drawn(index, name, chart, keys, summary)


# --- the map --------------------------------------------------------------------------


def _shapes(rng: np.random.Generator, kind: str) -> list[Shape]:
    if kind == "rocks":
        return _rocks(rng, int(rng.integers(5, 26)))
    if kind == "traps":
        return _traps(rng, int(rng.integers(1, 5))) + _rocks(rng, int(rng.integers(0, 6)))
    if kind == "walls":
        return _walls(rng, int(rng.integers(1, 4)))
    return (
        _rocks(rng, int(rng.integers(3, 12)))
        + _traps(rng, int(rng.integers(1, 3)))
        + _walls(rng, int(rng.integers(0, 2)))
    )


def _rocks(rng: np.random.Generator, n: int) -> list[Shape]:
    """Irregular rocks of 8 to 50 m across anywhere in the area."""
    return [
        Blob(
            float(rng.uniform(20, AREA_M - 20)),
            float(rng.uniform(20, AREA_M - 20)),
            float(rng.uniform(4.0, 25.0)),
            seed=int(rng.integers(0, 2**31)),
        )
        for _ in range(n)
    ]


def _traps(rng: np.random.Generator, n: int) -> list[Shape]:
    """U-shaped traps opening in random directions (the trap of paper 3.2)."""
    return [
        UShape(
            float(rng.uniform(70, AREA_M - 70)),
            float(rng.uniform(70, AREA_M - 70)),
            width=float(rng.uniform(25.0, 60.0)),
            depth=float(rng.uniform(20.0, 50.0)),
            thickness=float(rng.uniform(4.0, 8.0)),
            mouth_heading=float(rng.uniform(-math.pi, math.pi)),
        )
        for _ in range(n)
    ]


def _walls(rng: np.random.Generator, n: int) -> list[Shape]:
    """Straight walls across the area with one or two gaps to pass through."""
    out: list[Shape] = []
    for _ in range(n):
        cx, cy = rng.uniform(120, AREA_M - 120, 2)
        angle = float(rng.uniform(-math.pi, math.pi))
        length = float(rng.uniform(150.0, 400.0))
        half_t = 0.5 * float(rng.uniform(4.0, 8.0))
        gaps = sorted(rng.uniform(-0.4, 0.4, int(rng.integers(1, 3))) * length)
        widths = rng.uniform(25.0, 60.0, len(gaps))
        # The wall's pieces along its axis: [-L/2, gap0 - w0/2], [gap0 + w0/2, ...], ...
        edges = [-0.5 * length]
        for g, w in zip(gaps, widths, strict=True):
            edges += [g - 0.5 * w, g + 0.5 * w]
        edges.append(0.5 * length)
        u = np.array([math.cos(angle), math.sin(angle)])
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            if b - a < 2.0:
                continue
            mid = np.array([cx, cy]) + u * 0.5 * (a + b)
            out.append(Rect(float(mid[0]), float(mid[1]), 0.5 * (b - a), half_t, angle))
    return out


def _water(chart: GridMap) -> np.ndarray:
    """The cells of the largest connected water that keeps ROUTE_CLEARANCE_M from rock."""
    open_water = chart.clearance >= ROUTE_CLEARANCE_M
    labels, n = ndimage.label(open_water)
    if n == 0:
        raise DrawError("no water keeps the route clearance from rock")
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


class _Picker:
    """Draws points in the route water, each with START_CLEARANCE_M and an optional spacing."""

    def __init__(self, rng: np.random.Generator, chart: GridMap, water: np.ndarray) -> None:
        self.rng, self.chart, self.water = rng, chart, water
        self.taken: list[tuple[float, float]] = []

    def point(
        self,
        near: tuple[float, float] | None = None,
        dist: tuple[float, float] = (0.0, math.inf),
        apart: float = 0.0,
        clearance: float = START_CLEARANCE_M,
    ) -> tuple[float, float]:
        lo, hi = MARGIN_M, AREA_M - MARGIN_M
        res = self.chart.resolution
        for _ in range(MAX_TRIES):
            x, y = (round(float(v), 1) for v in self.rng.uniform(lo, hi, 2))
            ix, iy = int(x / res), int(y / res)
            if not self.water[iy, ix] or float(self.chart.clearance[iy, ix]) < clearance:
                continue
            if near is not None and not dist[0] <= math.hypot(x - near[0], y - near[1]) <= dist[1]:
                continue
            if any(math.hypot(x - px, y - py) < apart for px, py in self.taken):
                continue
            self.taken.append((x, y))
            return x, y
        raise DrawError(f"no free point after {MAX_TRIES} tries (near {near}, {dist} m)")


# --- the target, the movers, the failures ----------------------------------------------


def _behaviour(
    rng: np.random.Generator, kind: str, pick: _Picker, goal: tuple[float, float]
) -> dict[str, Any]:
    """The target behaviour's table; waypoints end at the goal, all in the route water."""
    if kind == "waypoints":
        points = [list(pick.point(clearance=ROUTE_CLEARANCE_M)) for _ in range(rng.integers(1, 4))]
        return {"kind": kind, "waypoints": {"points": [*points, [goal[0], goal[1]]]}}
    if kind == "zigzag":
        return {
            "kind": kind,
            "zigzag": {
                "amplitude_deg": round(float(rng.uniform(15.0, 60.0)), 1),
                "period_s": round(float(rng.uniform(20.0, 90.0)), 1),
            },
        }
    if kind == "random-walk":
        return {"kind": kind, "random_walk": {"leg_s": round(float(rng.uniform(5.0, 40.0)), 1)}}
    return {"kind": kind}


def _mover(
    rng: np.random.Generator,
    pick: _Picker,
    target: tuple[float, float],
    auvs: list[dict[str, Any]],
) -> dict[str, Any]:
    """A dynamic obstacle that crosses the hunt: from a free point, heading across the
    line between the swarm's centre and the target, at up to the AUVs' speed."""
    cx = float(np.mean([a["x"] for a in auvs]))
    cy = float(np.mean([a["y"] for a in auvs]))
    x, y = pick.point(apart=30.0, clearance=ROUTE_CLEARANCE_M + 4.0)
    s = float(rng.uniform(0.2, 0.8))
    aim_x = cx + s * (target[0] - cx) + rng.normal(0.0, 40.0)
    aim_y = cy + s * (target[1] - cy) + rng.normal(0.0, 40.0)
    speed = round(float(rng.uniform(0.3, AUV_SPEED)), 3)
    return {
        "x": x,
        "y": y,
        "heading": _angle(math.atan2(aim_y - y, aim_x - x)),
        "speed": speed,
        "max_speed": speed,
        "diameter_m": round(float(rng.uniform(4.0, 12.0)), 1),
    }


def _failures(rng: np.random.Generator, kind: str, n_auvs: int) -> list[dict[str, Any]]:
    """None, the leader, or some AUVs: one to all but three (one where there are three or
    four, which leaves too few to encircle: the hunt may fail, the swarm must stay safe)."""
    if kind == "none":
        return []
    if kind == "leader":
        return [{"at_s": round(float(rng.uniform(10.0, 60.0)), 1), "who": "leader"}]
    n = int(rng.integers(1, max(1, n_auvs - 3) + 1))
    times = np.sort(rng.uniform(10.0, 120.0, n))
    return [
        {"at_s": round(float(t), 1), "who": str(rng.choice(["leader", "random"]))} for t in times
    ]


def _angle(a: float) -> float:
    """An angle in (-pi, pi], to 3 decimals (what the file holds is what runs)."""
    return round(math.atan2(math.sin(a), math.cos(a)), 3)
