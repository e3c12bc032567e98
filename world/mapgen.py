"""Scenario maps built from short shape descriptions (pure, deterministic).

The paper's maps exist only in its missing figures, so we design maps that
pose the same problems (NOTES.md): scattered irregular obstacles for Tables
1/3/5, concave U-shaped traps plus scattered obstacles for Table 7. A map is
a tuple of shapes rasterised onto a GridMap (cell centres inside a shape are
obstacle); irregular blobs draw their outline from a seeded generator, so
the same description always gives the same grid.

The committed text maps in configs/maps/ are generated from here:

    python -m swarm.lab.mapgen [--out configs/maps] [--preview DIR]

which writes them (and PNG previews); everything here is pure.

`SCENARIO_POINTS` records the start points and the target goals the maps were
designed around (the scenario files hold the authoritative copies). The
target's goal is ours (the paper gives none): a point on its initial bow line
near the far side of the area, at least 30 m inside the border.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from world.gridmap import GridMap

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

AREA_M = 500.0
RESOLUTION_M = 1.0


# --- shapes --------------------------------------------------------------------------


@dataclass(frozen=True)
class Circle:
    cx: float
    cy: float
    r: float

    def mask(self, x: Array, y: Array) -> Mask:
        return (x - self.cx) ** 2 + (y - self.cy) ** 2 <= self.r**2


@dataclass(frozen=True)
class Rect:
    """A rectangle of half-sizes (hu, hv) centred at (cx, cy), its u axis at `angle`."""

    cx: float
    cy: float
    hu: float
    hv: float
    angle: float = 0.0

    def mask(self, x: Array, y: Array) -> Mask:
        c, s = np.cos(self.angle), np.sin(self.angle)
        dx, dy = x - self.cx, y - self.cy
        u = c * dx + s * dy
        v = -s * dx + c * dy
        return (np.abs(u) <= self.hu) & (np.abs(v) <= self.hv)


@dataclass(frozen=True)
class Polygon:
    """A simple polygon (even-odd rule), vertices as ((x, y), ...)."""

    vertices: tuple[tuple[float, float], ...]

    def mask(self, x: Array, y: Array) -> Mask:
        vx = np.array([p[0] for p in self.vertices], float)
        vy = np.array([p[1] for p in self.vertices], float)
        inside = np.zeros(np.shape(x), dtype=bool)
        for x0, y0, x1, y1 in zip(vx, vy, np.roll(vx, -1), np.roll(vy, -1), strict=True):
            if y0 == y1:
                continue
            crosses = (y0 > y) != (y1 > y)
            xi = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
            inside ^= crosses & (x < xi)
        return inside


@dataclass(frozen=True)
class Blob:
    """An irregular rock: a star-shaped polygon of mean radius r around (cx, cy).

    Vertex radii vary by +-irregularity*r, drawn from `seed`, so the outline
    is irregular but reproducible.
    """

    cx: float
    cy: float
    r: float
    seed: int
    irregularity: float = 0.35
    n_vertices: int = 11

    def polygon(self) -> Polygon:
        rng = np.random.default_rng(self.seed)
        # Evenly spread vertex angles with some jitter: irregular, but never a sliver.
        k = np.arange(self.n_vertices)
        ang = (k + 0.35 * rng.uniform(-1.0, 1.0, self.n_vertices)) * (2 * np.pi / self.n_vertices)
        rad = self.r * (1.0 + self.irregularity * rng.uniform(-1.0, 1.0, self.n_vertices))
        pts = tuple(
            (float(self.cx + q * np.cos(a)), float(self.cy + q * np.sin(a)))
            for a, q in zip(ang, rad, strict=True)
        )
        return Polygon(pts)

    def mask(self, x: Array, y: Array) -> Mask:
        return self.polygon().mask(x, y)


@dataclass(frozen=True)
class UShape:
    """A concave trap: three walls round a cavity whose mouth faces `mouth_heading`.

    (cx, cy) is the centre of the cavity, `width` its inner width across the
    mouth, `depth` its inner depth from mouth to back wall, `thickness` the
    wall thickness. A vehicle coming from the mouth side and heading for the
    back wall finds walls ahead and on both sides: the trap.
    """

    cx: float
    cy: float
    width: float
    depth: float
    thickness: float
    mouth_heading: float

    def parts(self) -> tuple[Rect, Rect, Rect]:
        a = self.mouth_heading
        u = np.array([np.cos(a), np.sin(a)])  # towards the mouth
        v = np.array([-np.sin(a), np.cos(a)])  # across
        c = np.array([self.cx, self.cy])
        hd, hw, t = 0.5 * self.depth, 0.5 * self.width, self.thickness
        back_c = c - u * (hd + 0.5 * t)
        back = Rect(float(back_c[0]), float(back_c[1]), 0.5 * t, hw + t, a)
        arms = []
        for side in (1.0, -1.0):
            ac = c + v * side * (hw + 0.5 * t) - u * 0.5 * t
            arms.append(Rect(float(ac[0]), float(ac[1]), hd + 0.5 * t, 0.5 * t, a))
        return back, arms[0], arms[1]

    def mask(self, x: Array, y: Array) -> Mask:
        b, a1, a2 = self.parts()
        return b.mask(x, y) | a1.mask(x, y) | a2.mask(x, y)

    def cavity(self) -> Rect:
        return Rect(self.cx, self.cy, 0.5 * self.depth, 0.5 * self.width, self.mouth_heading)


Shape = Circle | Rect | Polygon | Blob | UShape


def _bbox(shape: Shape) -> tuple[float, float, float, float]:
    """A bounding box (x0, y0, x1, y1) of a shape, generous for rotated rectangles."""
    if isinstance(shape, Circle):
        return shape.cx - shape.r, shape.cy - shape.r, shape.cx + shape.r, shape.cy + shape.r
    if isinstance(shape, Rect):
        h = float(np.hypot(shape.hu, shape.hv))
        return shape.cx - h, shape.cy - h, shape.cx + h, shape.cy + h
    if isinstance(shape, Blob):
        shape = shape.polygon()
    if isinstance(shape, Polygon):
        xs = [p[0] for p in shape.vertices]
        ys = [p[1] for p in shape.vertices]
        return min(xs), min(ys), max(xs), max(ys)
    boxes = [_bbox(p) for p in shape.parts()]
    return (
        min(b[0] for b in boxes),
        min(b[1] for b in boxes),
        max(b[2] for b in boxes),
        max(b[3] for b in boxes),
    )


def build_map(
    shapes: Sequence[Shape],
    width_m: float = AREA_M,
    height_m: float = AREA_M,
    resolution: float = RESOLUTION_M,
) -> GridMap:
    """Rasterise shapes: a cell is obstacle when its centre lies in any shape."""
    nx = int(round(width_m / resolution))
    ny = int(round(height_m / resolution))
    occ = np.zeros((ny, nx), dtype=bool)
    for shape in shapes:
        x0, y0, x1, y1 = _bbox(shape)
        ix0 = max(int(np.floor(x0 / resolution)) - 1, 0)
        iy0 = max(int(np.floor(y0 / resolution)) - 1, 0)
        ix1 = min(int(np.ceil(x1 / resolution)) + 1, nx)
        iy1 = min(int(np.ceil(y1 / resolution)) + 1, ny)
        if ix0 >= ix1 or iy0 >= iy1:
            continue
        xs = (np.arange(ix0, ix1) + 0.5) * resolution
        ys = (np.arange(iy0, iy1) + 0.5) * resolution
        gx, gy = np.meshgrid(xs, ys)
        occ[iy0:iy1, ix0:ix1] |= shape.mask(gx, gy)
    return GridMap(occ, resolution)


# --- the scenario maps -------------------------------------------------------------------


@dataclass(frozen=True)
class ScenarioPoints:
    """Start points and target goal a map was designed around."""

    auvs: tuple[tuple[float, float, float], ...]  # (x, y, bow)
    target: tuple[float, float, float]  # (x, y, bow)
    goal: tuple[float, float]
    obstacles: tuple[tuple[float, float, float], ...] = ()  # dynamic: (x, y, bow)


def goal_along_bow(x: float, y: float, bow: float, distance: float) -> tuple[float, float]:
    """The point `distance` metres along the bow line, rounded to the metre."""
    return (round(x + distance * np.cos(bow)), round(y + distance * np.sin(bow)))


_T1_AUVS = ((50, 250, -0.1), (110, 90, 0.7), (250, 50, 1.5), (410, 110, 2.4), (450, 290, -2.8))
_T5_AUVS = ((50, 230, 0.0), (170, 50, 1.1), (290, 50, 1.7), (430, 70, 2.4), (450, 290, -2.8))
_T7_AUVS = ((30, 250, -0.1), (70, 70, 0.7), (250, 70, 1.4), (410, 110, 2.4), (450, 310, -2.7))

SCENARIO_POINTS: dict[str, ScenarioPoints] = {
    # Tables 1 and 3 share the start; 375 m along bow -2.5 from (450, 390).
    "table1": ScenarioPoints(_T1_AUVS, (450, 390, -2.5), goal_along_bow(450, 390, -2.5, 375)),
    "table3": ScenarioPoints(_T1_AUVS, (450, 390, -2.5), goal_along_bow(450, 390, -2.5, 375)),
    # Table 5: the bow line reaches the southern margin after ~245 m; 235 m along it.
    "table5": ScenarioPoints(_T5_AUVS, (410, 230, -2.2), goal_along_bow(410, 230, -2.2, 235)),
    # Table 7: 400 m along bow -2.2 from (390, 430); dynamic obstacle of Table 7.
    "table7": ScenarioPoints(
        _T7_AUVS,
        (390, 430, -2.2),
        goal_along_bow(390, 430, -2.2, 400),
        obstacles=((210, 230, -2.3),),
    ),
}

MAP_OF_SCENARIO = {
    "table1": "scattered",
    "table3": "scattered",
    "table5": "scattered",
    "table7": "concave",
}


def scattered_shapes() -> tuple[Shape, ...]:
    """A dozen irregular rocks, 10-40 m across, over the middle of the area.

    Placed between the AUVs' start points (south and west) and the targets'
    starts (east) so that every AUV meets at least one rock on its way in,
    and two of them (at ~(200,200) and ~(270,258)) lie on the straight line of
    the Table 1/3 target to its goal, which it therefore has to go round.
    Every start point of Tables 1, 3 and 5 keeps >= 25 m of clearance.
    """
    rocks = (
        (150, 300, 14),
        (200, 200, 13),
        (262, 322, 15),
        (322, 232, 15),
        (185, 125, 10),
        (302, 140, 13),
        (362, 335, 10),
        (228, 402, 13),
        (118, 188, 8),
        (352, 178, 8),
        (270, 258, 10),
        (100, 362, 12),
        (385, 425, 8),
    )
    return tuple(Blob(cx, cy, r, seed=100 + i) for i, (cx, cy, r) in enumerate(rocks))


def concave_shapes() -> tuple[Shape, ...]:
    """Three U-shaped traps plus scattered rocks (Table 7).

    Each U's mouth faces one AUV's direct line towards the target's area,
    so an AUV that steers straight at the target drives into the cavity:
    - U1 at (118, 286), on AUV1's (30, 250) bearing 0.4 rad to the early target;
    - U2 at (395, 194), on AUV4's (410, 110) bearing 1.75 rad;
    - U3 at (278, 145), on AUV3's (250, 70) bearing 1.22 rad.
    (Those are the bearings of "steer at the target's current position"
    during the first minute, when the AUVs reach the traps.) The target's own
    line from (390, 430) to its goal passes > 40 m outside every trap, and
    the dynamic obstacle starts in open water at (210, 230), its south-west
    course crossing AUV2's line towards the target.
    """
    traps = (
        UShape(118, 286, width=46, depth=40, thickness=6, mouth_heading=0.4 - np.pi),
        UShape(395, 194, width=50, depth=40, thickness=6, mouth_heading=1.75 - np.pi),
        UShape(278, 145, width=46, depth=40, thickness=6, mouth_heading=1.22 - np.pi),
    )
    rocks = (
        (200, 335, 12),
        (305, 335, 10),
        (142, 390, 12),
        (325, 262, 10),
        (80, 165, 10),
        (452, 205, 10),
        (300, 410, 9),
        (180, 60, 8),
    )
    return traps + tuple(Blob(cx, cy, r, seed=200 + i) for i, (cx, cy, r) in enumerate(rocks))


def scattered_map() -> GridMap:
    return build_map(scattered_shapes())


def concave_map() -> GridMap:
    return build_map(concave_shapes())


MAPS: dict[str, Callable[[], GridMap]] = {"scattered": scattered_map, "concave": concave_map}

MAP_COMMENTS = {
    "scattered": "Scattered irregular rocks, 10-40 m across (Tables 1, 3 and 5).",
    "concave": "Three concave U-shaped traps plus scattered rocks (Table 7).",
}


def map_text(name: str) -> str:
    """The committed text of map `name`, header comment included."""
    comment = (
        f"{name}: {MAP_COMMENTS[name]}\n"
        f"{AREA_M:g} m x {AREA_M:g} m at {RESOLUTION_M:g} m/cell; first row = north edge.\n"
        "Generated by world/mapgen.py; regenerate with: python -m swarm.lab.mapgen"
    )
    return MAPS[name]().to_text(comment)
