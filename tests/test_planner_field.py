"""The planner's clearance lookup reads the same cells as GridMap.clearance_at, whichever entry."""

from __future__ import annotations

import numpy as np
import pytest

from agents.planner.field import ClearanceLookup
from world.gridmap import GridMap


@pytest.mark.parametrize("resolution", [1.0, 0.5])
def test_every_entry_reads_clearance_at(resolution: float) -> None:
    rng = np.random.default_rng(4)
    chart = GridMap(rng.random((40, 50)) < 0.1, resolution)
    lookup = ClearanceLookup(chart)
    # Offsets round a start near a corner: some points fall outside the map.
    x0, y0 = 3.0 * resolution, 36.0 * resolution
    dxy = (rng.normal(size=(2, 30, 42)) * 8.0 * resolution).astype(np.float32)
    x, y = x0 + dxy[0].astype(float), y0 + dxy[1].astype(float)
    expected = chart.clearance_at(x, y)
    assert np.array_equal(lookup(x, y), expected)
    assert np.array_equal(lookup.at_offset(x0, y0, dxy[0], dxy[1]), expected)
    assert np.array_equal(lookup.at_points(np.stack([x, y])), expected)
    assert lookup.point(float(x[3, 4]), float(y[3, 4])) == expected[3, 4]


@pytest.mark.parametrize("resolution", [1.0, 0.5])
def test_points_in_a_held_square_skip_the_clip_and_read_the_same(resolution: float) -> None:
    rng = np.random.default_rng(6)
    chart = GridMap(rng.random((40, 50)) < 0.1, resolution)
    lookup = ClearanceLookup(chart)
    r = 6.0 * resolution
    assert not lookup.holds(5.0 * resolution, 20.0 * resolution, r)  # too near the edge
    x0, y0 = 25.0 * resolution, 20.0 * resolution
    assert lookup.holds(x0, y0, r)
    xy = np.array([x0, y0])[:, None] + rng.uniform(-r, r, size=(2, 500))
    expected = chart.clearance_at(xy[0], xy[1])
    assert np.array_equal(lookup.at_points(xy.copy(), inside=True), expected)
    assert np.array_equal(lookup.at_points(xy.copy()), expected)
