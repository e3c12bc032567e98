"""Fast clearance lookups into a chart's precomputed distance field.

`GridMap.clearance_at` masks out-of-range cells and allocates fresh arrays on
every call; the planner queries ~10^4 points per cycle, many times a second.
Here the field is padded once with a ring of zeros (outside the map is
obstacle) and indices are clipped into that ring instead of masked. Same cells
(floor of x / resolution), same values as `clearance_at`. Work buffers are kept
per query shape, because allocating fresh ~100 kB arrays every cycle costs more
than the arithmetic on this machine (page faults of fresh mappings).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from world.gridmap import GridMap

Array = NDArray[np.float64]


class ClearanceLookup:
    """Clearance (m) at arbitrary points; 0 outside the map. Not thread-safe (own buffers)."""

    def __init__(self, chart: GridMap) -> None:
        ny, nx = chart.shape
        self._flat = chart.padded_clearance  # one copy per chart, shared by all lookups
        self._res = float(chart.resolution)
        self._nx = float(nx)
        self._ny = float(ny)
        self._stride = float(nx + 2)
        self._bufs: dict[tuple[int, ...], tuple[Array, Array, NDArray[np.intp], Array]] = {}

    def _buffers(self, shape: tuple[int, ...]) -> tuple[Array, Array, NDArray[np.intp], Array]:
        b = self._bufs.get(shape)
        if b is None:
            if len(self._bufs) > 8:  # a handful of shapes recur; do not grow without bound
                self._bufs.clear()
            b = (np.empty(shape), np.empty(shape), np.empty(shape, np.intp), np.empty(shape))
            self._bufs[shape] = b
        return b

    def at_offset(self, x0: float, y0: float, dx: Array, dy: Array) -> Array:
        """Clearance at (x0 + dx, y0 + dy). The result is a reused buffer: copy to keep it."""
        fx, fy, idx, val = self._buffers(dx.shape)
        np.add(dx, np.float64(x0), out=fx)  # float64 loop even for float32 offsets
        np.add(dy, np.float64(y0), out=fy)
        return self._lookup(fx, fy, idx, val)

    def _lookup(self, fx: Array, fy: Array, idx: NDArray[np.intp], val: Array) -> Array:
        # Padded cell index = floor(x / res) + 1, clipped into the zero ring [0, n + 1].
        # After the clip the values are >= 0, so truncation (the cast) is the floor.
        np.divide(fx, self._res, out=fx)
        np.divide(fy, self._res, out=fy)
        fx += 1.0
        fy += 1.0
        np.clip(fx, 0.0, self._nx + 1.0, out=fx)
        np.clip(fy, 0.0, self._ny + 1.0, out=fy)
        np.floor(fy, out=fy)
        fy *= self._stride
        fy += fx  # fx's fraction is dropped by the cast: the sum's floor is the index
        np.copyto(idx, fy, casting="unsafe")
        return np.take(self._flat, idx, out=val)

    def point(self, x: float, y: float) -> float:
        """Clearance at one point, in plain floats."""
        ix = min(max(math.floor(x / self._res) + 1, 0), int(self._nx) + 1)
        iy = min(max(math.floor(y / self._res) + 1, 0), int(self._ny) + 1)
        return float(self._flat[iy * int(self._stride) + ix])

    def __call__(self, x: ArrayLike, y: ArrayLike) -> Array:
        """Clearance at points of any shape (fresh array)."""
        xa, ya = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        fx = np.array(xa, dtype=float, copy=True)
        fy = np.array(ya, dtype=float, copy=True)
        idx = np.empty(fx.shape, np.intp)
        val = np.empty(fx.shape)
        return self._lookup(fx, fy, idx, val)
