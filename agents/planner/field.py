"""Fast clearance lookups into a chart's precomputed distance field.

`GridMap.clearance_at` masks out-of-range cells and allocates fresh arrays on
every call; the planner queries ~10^4 points per cycle, many times a second.
Here the field is padded once with a ring of zeros (outside the map is
obstacle) and indices are clipped into that ring instead of masked. Same cells
(floor of x / resolution), same values as `clearance_at`. Work buffers are kept
per query shape, because allocating fresh ~100 kB arrays every cycle costs more
than the arithmetic on this machine (page faults of fresh mappings), and shared
by all the lookups of a thread (`agents.planner.scratch`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from agents.planner import scratch
from world.gridmap import GridMap

Array = NDArray[np.float64]


class ClearanceLookup:
    """Clearance (m) at arbitrary points; 0 outside the map.

    A result held in a work buffer (`at_offset`) is valid until the next lookup of
    that shape by any lookup of the thread.
    """

    def __init__(self, chart: GridMap) -> None:
        ny, nx = chart.shape
        self._flat = chart.padded_clearance  # one copy per chart, shared by all lookups
        self._res = float(chart.resolution)
        self._nx = float(nx)
        self._ny = float(ny)
        self._stride = float(nx + 2)
        self._hi = np.array([nx + 1.0, ny + 1.0])  # upper clip bounds of x then y

    def _buffers(self, shape: tuple[int, ...]) -> tuple[Array, NDArray[np.intp]]:
        """(2, *shape) float64 for x then y, and (*shape) cell indices."""
        points = scratch.shared("lookup points", dict)  # keyed by the buffer's own shape
        return _reused(points, (2, *shape), np.float64), self._index_buffer(shape)

    def _index_buffer(self, shape: tuple[int, ...]) -> NDArray[np.intp]:
        return _reused(scratch.shared("lookup indices", dict), shape, np.intp)

    def at_offset(self, x0: float, y0: float, dx: Array, dy: Array) -> Array:
        """Clearance at (x0 + dx, y0 + dy). The result is a reused buffer: copy to keep it."""
        f, idx = self._buffers(dx.shape)
        np.add(dx, np.float64(x0), out=f[0])  # float64 loop even for float32 offsets
        np.add(dy, np.float64(y0), out=f[1])
        return self._lookup(f, idx)

    def at_points(self, xy: Array, inside: bool = False) -> Array:
        """Clearance at the points xy = (x, y), (2, ...) float64, which this overwrites.

        For points computed just for the lookup: no copy of them is made. The result
        is a view into xy. `inside`: the caller knows every point lies in the map
        (`holds`), so the clip into the zero ring, which would change nothing, is skipped.
        """
        return self._lookup(xy, self._index_buffer(xy.shape[1:]), inside)

    def holds(self, x: float, y: float, r: float) -> bool:
        """Whether the square of half-width r round (x, y) lies in the map, a cell to spare."""
        hi_x, hi_y = (self._nx - 1.0) * self._res, (self._ny - 1.0) * self._res
        return self._res <= x - r and x + r <= hi_x and self._res <= y - r and y + r <= hi_y

    def _lookup(self, f: Array, idx: NDArray[np.intp], inside: bool = False) -> Array:
        """Clearance at the points f = (x, y), (2, ...) float64, which this overwrites."""
        # Padded cell index = floor(x / res) + 1, clipped into the zero ring [0, n + 1].
        # After the clip the values are >= 0, so truncation (the cast) is the floor.
        if self._res != 1.0:  # x / 1.0 is x, bit for bit
            np.divide(f, self._res, out=f)
        f += 1.0
        if not inside:  # inside the map, x / res + 1 is in [1, n] already
            f.clip(0.0, self._hi.reshape((2,) + (1,) * (f.ndim - 1)), out=f)
        fx, fy = f
        np.floor(fy, out=fy)
        fy *= self._stride
        fy += fx  # fx's fraction is dropped by the cast: the sum's floor is the index
        np.copyto(idx, fy, casting="unsafe")
        # The indices are in range: mode "clip" reads the same cells, and unlike the
        # default "raise" it does not gather into a temporary first.
        return self._flat.take(idx, out=fx, mode="clip")

    def point(self, x: float, y: float) -> float:
        """Clearance at one point, in plain floats."""
        ix = min(max(math.floor(x / self._res) + 1, 0), int(self._nx) + 1)
        iy = min(max(math.floor(y / self._res) + 1, 0), int(self._ny) + 1)
        return float(self._flat[iy * int(self._stride) + ix])

    def __call__(self, x: ArrayLike, y: ArrayLike) -> Array:
        """Clearance at points of any shape (fresh array)."""
        xa, ya = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        f = np.stack([xa, ya])  # a fresh copy
        return self._lookup(f, np.empty(xa.shape, np.intp))


def _reused(buffers: dict[tuple[int, ...], Any], shape: tuple[int, ...], dtype: type) -> Any:
    """An empty array of `shape` kept in `buffers` for the next call of that shape.

    A handful of shapes recur; the store is emptied past 8 so it does not grow without bound.
    """
    buf = buffers.get(shape)
    if buf is None:
        if len(buffers) > 8:
            buffers.clear()
        buf = buffers[shape] = np.empty(shape, dtype)
    return buf
