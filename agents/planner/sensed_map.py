"""An AUV's own static map, built from its sonar returns (`sensing.static_map = "sonar"`).

The grid has the chart's extent and resolution (the mission area is known, its
border is a wall as on the chart) but starts with no obstacle: unknown water
counts as free for planning, as the paper's local planner only knows what its
sonar has shown it. Each sonar return marks its cell occupied, for good (the
obstacles it maps are static). It is a `GridMap`, so every planner consumer
(trap detector, clearance, SAGRRT, DAGRRT) reads it as it would read the chart.

The clearance field is recomputed whole (scipy's exact distance transform) when
a return marks a new cell, in place, so the planner's `ClearanceLookup`, which
holds the padded field, sees the update.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt

from world.gridmap import GridMap

Array = NDArray[np.float64]


class SensedMap(GridMap):
    """A GridMap that grows as obstacle cells are sensed."""

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "occupied", np.array(self.occupied, dtype=bool, copy=True))
        self.__dict__["padded_clearance"] = np.ascontiguousarray(np.pad(self.clearance, 1)).ravel()

    @classmethod
    def unknown(cls, chart: GridMap) -> SensedMap:
        """Nothing sensed yet: the chart's extent and resolution, no obstacle."""
        return cls(np.zeros(chart.shape, dtype=bool), chart.resolution)

    @property
    def known_cells(self) -> int:
        return int(self.occupied.sum())

    def mark(self, x: ArrayLike, y: ArrayLike) -> int:
        """Mark the cells of sonar returns at (x, y) occupied; returns how many were new.

        Returns outside the map (the border, a wall already) are ignored.
        """
        ix, iy = self.cell_of(x, y)
        ny, nx = self.shape
        ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        ix, iy = ix[ok], iy[ok]
        new = ~self.occupied[iy, ix]
        if not new.any():
            return 0
        before = self.known_cells
        self.occupied[iy[new], ix[new]] = True
        self._refresh()
        return self.known_cells - before

    def _refresh(self) -> None:
        padded = np.pad(~self.occupied, 1, constant_values=False)
        self.clearance[...] = distance_transform_edt(padded)[1:-1, 1:-1] * self.resolution
        flat = self.padded_clearance
        ny, nx = self.shape
        flat.reshape(ny + 2, nx + 2)[1:-1, 1:-1] = self.clearance
