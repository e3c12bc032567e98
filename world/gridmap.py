"""Occupancy-grid maps, their distance field, ray casting and line of sight.

A map is a boolean grid `occupied[iy, ix]`; cell (ix, iy) covers
[ix*res, (ix+1)*res) x [iy*res, (iy+1)*res) in metres, origin at (0, 0).
The clearance field (metres from each cell centre to the nearest obstacle cell
centre, computed once with scipy's exact Euclidean distance transform) makes
every clearance query an array lookup. Everything outside the map counts as
obstacle, so the mission area's border is a wall.

The text format (``configs/maps/*.txt``) is meant to be edited and looked at:

    # comment lines come before the header
    resolution_m = 1.0
    ....##....
    ....##....

`#` is an obstacle, `.` free water; the first grid row is the northern edge
(largest y), as it looks on a chart.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt

Array = NDArray[np.float64]

# At most 4,000,000 cells (2000 x 2000, 16 times the paper's 500 x 500 maps): the
# clearance field is 8 bytes a cell, and parsing goes through Python strings, so a
# bigger grid costs seconds and hundreds of MB before the first tick.
MAX_CELLS = 4_000_000


class MapFormatError(ValueError):
    """The map text is not a valid grid (message says where and why)."""


@dataclass(frozen=True, eq=False)
class GridMap:
    """An occupancy grid with its precomputed clearance field."""

    occupied: NDArray[np.bool_]
    resolution: float
    clearance: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied, dtype=bool)
        if occ.ndim != 2 or occ.size == 0:
            raise MapFormatError("map grid must be a non-empty 2-D array")
        if not self.resolution > 0:
            raise MapFormatError("resolution must be > 0")
        object.__setattr__(self, "occupied", occ)
        # Pad with one ring of obstacle so the border is a wall, then crop.
        padded = np.pad(~occ, 1, constant_values=False)
        edt = distance_transform_edt(padded)[1:-1, 1:-1] * self.resolution
        object.__setattr__(self, "clearance", edt.astype(float))

    # --- geometry of the grid ---------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape  # (ny, nx)

    @property
    def width(self) -> float:
        return self.occupied.shape[1] * self.resolution

    @property
    def height(self) -> float:
        return self.occupied.shape[0] * self.resolution

    def cell_of(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Cell indices (ix, iy) of points; may be out of range."""
        ix = np.floor(np.asarray(x, float) / self.resolution).astype(np.int64)
        iy = np.floor(np.asarray(y, float) / self.resolution).astype(np.int64)
        return ix, iy

    def inside(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.bool_]:
        ix, iy = self.cell_of(x, y)
        ny, nx = self.occupied.shape
        return (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)

    # --- queries -------------------------------------------------------------
    @cached_property
    def padded_clearance(self) -> Array:
        """The clearance field with a ring of zeros round it, flattened (read-only).

        Cell (ix, iy) is at (iy + 1) * (nx + 2) + ix + 1; indices clipped into the
        ring read 0, as outside the map should. Shared by every lookup on this map.
        """
        flat = np.ascontiguousarray(np.pad(self.clearance, 1)).ravel()
        flat.flags.writeable = False
        return flat

    def clearance_at(self, x: ArrayLike, y: ArrayLike) -> Array:
        """Clearance (m) at points of any shape; 0 outside the map."""
        ix, iy = self.cell_of(x, y)
        ny, nx = self.occupied.shape
        # Clipping into the zero ring reads what masking cells outside the map would
        # (NaN and infinities cast to the most negative int64, so they clip into it too).
        ix = np.minimum(np.maximum(ix + 1, 0), nx + 1)
        iy = np.minimum(np.maximum(iy + 1, 0), ny + 1)
        return np.asarray(self.padded_clearance[iy * (nx + 2) + ix])

    def is_occupied(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.bool_]:
        """True on obstacle cells and outside the map."""
        ix, iy = self.cell_of(x, y)
        ny, nx = self.occupied.shape
        ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        out = np.ones(np.shape(ix), dtype=bool)
        out[ok] = self.occupied[iy[ok], ix[ok]]
        return out

    def raycast(self, x0: ArrayLike, y0: ArrayLike, angles: ArrayLike, max_range: float) -> Array:
        """Distance along each ray to the first obstacle, capped at max_range.

        Origins broadcast against angles. Rays are sampled every half cell,
        all at once, so the answer is exact to half a cell.
        """
        angles = np.asarray(angles, float)
        x0b, y0b, ang = np.broadcast_arrays(np.asarray(x0, float), np.asarray(y0, float), angles)
        step = 0.5 * self.resolution
        s = np.arange(1, int(np.ceil(max_range / step)) + 1, dtype=float) * step
        s = np.minimum(s, max_range)
        px = x0b[..., None] + np.cos(ang)[..., None] * s
        py = y0b[..., None] + np.sin(ang)[..., None] * s
        hit = self.is_occupied(px, py)
        any_hit = hit.any(axis=-1)
        first = np.argmax(hit, axis=-1)
        return np.where(any_hit, s[first], max_range)

    def segments_free(
        self,
        x0: ArrayLike,
        y0: ArrayLike,
        x1: ArrayLike,
        y1: ArrayLike,
        margin: float = 0.0,
    ) -> NDArray[np.bool_]:
        """Line of sight for many segments: True where every point keeps > margin clearance."""
        x0, y0, x1, y1 = np.broadcast_arrays(*(np.asarray(a, float) for a in (x0, y0, x1, y1)))
        length = np.hypot(x1 - x0, y1 - y0)
        step = 0.5 * self.resolution
        n = int(np.ceil(np.max(length, initial=0.0) / step)) + 1
        t = np.linspace(0.0, 1.0, max(n, 2))
        px = x0[..., None] + (x1 - x0)[..., None] * t
        py = y0[..., None] + (y1 - y0)[..., None] * t
        clr = self.clearance_at(px, py)
        if margin >= 0.0:
            # Obstacle cells and points outside the map have clearance exactly 0, so the
            # clearance test already covers occupancy (one lookup instead of two).
            return ~(clr <= margin).any(axis=-1)
        occ = self.is_occupied(px, py)
        return ~(occ | (clr <= margin)).any(axis=-1)

    def line_of_sight(
        self, x0: float, y0: float, x1: float, y1: float, margin: float = 0.0
    ) -> bool:
        return bool(self.segments_free(x0, y0, x1, y1, margin))

    # --- text format ---------------------------------------------------------
    @classmethod
    def from_text(cls, text: str, source: str = "<map>") -> GridMap:
        """Parse the text format described in the module docstring."""
        resolution: float | None = None
        rows: list[str] = []
        for lineno, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if resolution is None:
                # Header part: comments and the resolution line.
                if not line or line.startswith("#"):
                    continue
                key, eq, value = (p.strip() for p in line.partition("="))
                if not eq or key != "resolution_m":
                    raise MapFormatError(
                        f"{source}:{lineno}: expected header 'resolution_m = <metres per cell>'"
                    )
                try:
                    resolution = float(value)
                except ValueError:
                    resolution = float("nan")
                if not (resolution > 0 and np.isfinite(resolution)):
                    raise MapFormatError(
                        f"{source}:{lineno}: resolution_m must be a number > 0, got {value!r}"
                    )
                continue
            if not line:
                continue
            bad = set(line) - {"#", "."}
            if bad:
                raise MapFormatError(
                    f"{source}:{lineno}: unexpected characters {''.join(sorted(bad))!r};"
                    " use '#' for obstacle and '.' for water"
                )
            if rows and len(line) != len(rows[0]):
                raise MapFormatError(
                    f"{source}:{lineno}: row has {len(line)} cells, expected {len(rows[0])}"
                )
            rows.append(line)
            if len(rows) * len(line) > MAX_CELLS:
                raise MapFormatError(f"{source}:{lineno}: more than {MAX_CELLS:,} cells")
        if resolution is None:
            raise MapFormatError(
                f"{source}: missing header line 'resolution_m = <metres per cell>'"
            )
        if not rows:
            raise MapFormatError(f"{source}: no grid rows")
        grid = np.array([[c == "#" for c in r] for r in rows], dtype=bool)[::-1]
        return cls(grid, resolution)

    def scaled(self, k: int) -> GridMap:
        """The same picture k times larger: each cell becomes k x k cells of the same size.

        A point p is in free water here exactly when p / k is in the original.
        """
        if k < 1:
            raise MapFormatError(f"scale must be a whole number >= 1, got {k}")
        if k == 1:
            return self
        ny, nx = self.shape
        if ny * nx * k * k > MAX_CELLS:
            raise MapFormatError(f"{nx * k} x {ny * k} cells is more than {MAX_CELLS:,}")
        grid = np.repeat(np.repeat(self.occupied, k, axis=0), k, axis=1)
        return GridMap(grid, self.resolution)

    def to_text(self, comment: str = "") -> str:
        lines = [f"# {c}" for c in comment.splitlines()] if comment else []
        lines.append(f"resolution_m = {self.resolution:g}")
        for row in self.occupied[::-1]:
            lines.append("".join("#" if c else "." for c in row))
        return "\n".join(lines) + "\n"
