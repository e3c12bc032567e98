"""An AUV's own static map, built from its sonar returns (`sensing.static_map = "sonar"`).

The grid has the chart's extent and resolution (the mission area is known, its
border is a wall as on the chart) but starts with no obstacle: unknown water
counts as free for planning, as the paper's local planner only knows what its
sonar has shown it. Each sonar return marks its cell occupied, for good (the
obstacles it maps are static). It is a `GridMap`, so every planner consumer
(trap detector, clearance, SAGRRT, DAGRRT) reads it as it would read the chart.

The clearance field is updated in place when a return marks a new cell, so
the planner's `ClearanceLookup`, which holds the padded field, sees it. Without
a cap the whole field is recomputed (scipy's exact distance transform). With
`cap_m` (`clearance_needed`: above every clearance the planner compares
against) the field is kept as min(clearance, cap_m), which only changes near
the new cells: new = min(old, distance to the new cells), and the distance
transform runs on the box of the new cells grown by cap_m alone. The same
distance transform gives the same values, so the capped field equals the
whole recompute capped (tests/test_planner_sensed_map.py), and a run plans
the same with and without the cap.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt

from agents.planner.config import PlannerConfig
from world.gridmap import GridMap
from world.kinematics import VehicleLimits

Array = NDArray[np.float64]


class SensedMap(GridMap):
    """A GridMap that grows as obstacle cells are sensed."""

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "occupied", np.array(self.occupied, dtype=bool, copy=True))
        self.__dict__["cap_m"] = math.inf
        self.__dict__["padded_clearance"] = np.ascontiguousarray(np.pad(self.clearance, 1)).ravel()

    @classmethod
    def unknown(cls, chart: GridMap, cap_m: float = math.inf) -> SensedMap:
        """Nothing sensed yet: the chart's extent and resolution, no obstacle.

        `cap_m`: keep the clearance exact only up to this (see the module doc).
        """
        m = cls(np.zeros(chart.shape, dtype=bool), chart.resolution)
        if math.isfinite(cap_m):
            m.__dict__["cap_m"] = float(cap_m)
            np.minimum(m.clearance, cap_m, out=m.clearance)
            m._copy_to_padded(0, m.shape[0], 0, m.shape[1])
        return m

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
        if math.isfinite(self.cap_m):
            self._refresh_near(iy[new], ix[new])
        else:
            self._refresh()
        return self.known_cells - before

    def _refresh(self) -> None:
        padded = np.pad(~self.occupied, 1, constant_values=False)
        self.clearance[...] = distance_transform_edt(padded)[1:-1, 1:-1] * self.resolution
        self._copy_to_padded(0, self.shape[0], 0, self.shape[1])

    def _refresh_near(self, iy: NDArray[np.intp], ix: NDArray[np.intp]) -> None:
        """min(field, distance to the new cells) on their box grown by the cap; capped."""
        ny, nx = self.shape
        r = int(math.ceil(self.cap_m / self.resolution)) + 1
        y0, y1 = max(int(iy.min()) - r, 0), min(int(iy.max()) + r + 1, ny)
        x0, x1 = max(int(ix.min()) - r, 0), min(int(ix.max()) + r + 1, nx)
        free = np.ones((y1 - y0, x1 - x0), dtype=bool)
        free[iy - y0, ix - x0] = False
        near = distance_transform_edt(free) * self.resolution
        box = self.clearance[y0:y1, x0:x1]
        np.minimum(box, near, out=box)
        np.minimum(box, self.cap_m, out=box)
        self._copy_to_padded(y0, y1, x0, x1)

    def _copy_to_padded(self, y0: int, y1: int, x0: int, x1: int) -> None:
        ny, nx = self.shape
        grid = self.padded_clearance.reshape(ny + 2, nx + 2)
        grid[y0 + 1 : y1 + 1, x0 + 1 : x1 + 1] = self.clearance[y0:y1, x0:x1]


def clearance_needed(cfg: PlannerConfig, limits: VehicleLimits, resolution: float) -> float:
    """A clearance above every one the planner compares against, for `SensedMap`'s cap.

    The largest are the DWA's open-water test (the farthest a sample reaches,
    plus the minimum, a cell diagonal and what the clearance term and a stop
    can use: agents.planner.dwa) and the sampling window's far test (rho_m plus
    a cell diagonal); RRT edges, sight lines, braking probes and the free
    distance compare against margins of a few metres. Two cells of slack.
    """
    diag = math.sqrt(2.0) * resolution
    static_min = cfg.body_radius_m + cfg.static_margin_m
    stop = float(limits.braking_distance(limits.v_max)) + 0.5 * resolution
    dwa = limits.v_max * cfg.horizon_s + static_min + diag + max(cfg.clearance_cap_m, stop)
    return max(dwa, cfg.rho_m + diag, cfg.rrt_margin_m, cfg.dynamic_cap_m) + 2.0 * resolution
