"""Scenario maps: committed files match the generator, start points and goals are free."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from world.gridmap import GridMap
from world.mapgen import (
    MAP_OF_SCENARIO,
    MAPS,
    SCENARIO_POINTS,
    Blob,
    Circle,
    Polygon,
    Rect,
    UShape,
    build_map,
    concave_shapes,
    map_text,
)

MAP_DIR = Path(__file__).resolve().parents[1] / "configs" / "maps"


@pytest.fixture(scope="module")
def charts() -> dict[str, GridMap]:
    return {name: GridMap.from_text((MAP_DIR / f"{name}.txt").read_text(), name) for name in MAPS}


def test_committed_files_are_the_generated_maps() -> None:
    for name in MAPS:
        assert (MAP_DIR / f"{name}.txt").read_text() == map_text(name), (
            f"configs/maps/{name}.txt is stale: run python -m swarm.lab.mapgen"
        )


def test_size_and_resolution(charts: dict[str, GridMap]) -> None:
    for chart in charts.values():
        assert chart.resolution <= 1.0
        assert chart.width == 500.0 and chart.height == 500.0
        assert 0.005 < chart.occupied.mean() < 0.1  # obstacles, but mostly water


@pytest.mark.parametrize("scen", sorted(SCENARIO_POINTS))
def test_start_points_clear_and_goal_free(charts: dict[str, GridMap], scen: str) -> None:
    pts = SCENARIO_POINTS[scen]
    chart = charts[MAP_OF_SCENARIO[scen]]
    starts = np.array([p[:2] for p in (*pts.auvs, pts.target, *pts.obstacles)], float)
    assert chart.clearance_at(starts[:, 0], starts[:, 1]).min() >= 25.0
    gx, gy = pts.goal
    assert chart.clearance_at(gx, gy) >= 20.0  # the whole goal circle is water
    assert 30.0 <= gx <= 470.0 and 30.0 <= gy <= 470.0
    # the goal lies on the target's initial bow line
    tx, ty, bow = pts.target
    assert abs(np.arctan2(gy - ty, gx - tx) - bow) < 0.01


def test_obstacle_sizes_in_scattered_map(charts: dict[str, GridMap]) -> None:
    from scipy.ndimage import label

    lab, n = label(charts["scattered"].occupied)
    assert 10 <= n <= 16
    for k in range(1, n + 1):
        iy, ix = np.nonzero(lab == k)
        across = max(np.ptp(ix), np.ptp(iy)) + 1
        assert 10 <= across <= 40


def test_concave_map_traps_face_auvs() -> None:
    chart = MAPS["concave"]()
    traps = [s for s in concave_shapes() if isinstance(s, UShape)]
    assert len(traps) == 3
    for u in traps:
        c, s = np.cos(u.mouth_heading), np.sin(u.mouth_heading)
        # cavity centre is water, the back wall behind it is rock, the mouth is open
        assert not chart.is_occupied(u.cx, u.cy)
        back = 0.5 * u.depth + 0.5 * u.thickness
        assert chart.is_occupied(u.cx - back * c, u.cy - back * s)
        mouth = 0.5 * u.depth + 5.0
        assert not chart.is_occupied(u.cx + mouth * c, u.cy + mouth * s)
        # a straight line from the cavity out through the mouth is free; out through the
        # back wall it is not
        assert chart.line_of_sight(u.cx, u.cy, u.cx + 60 * c, u.cy + 60 * s)
        assert not chart.line_of_sight(u.cx, u.cy, u.cx - 60 * c, u.cy - 60 * s)
    # AUV1's and AUV4's straight lines towards the early target run into a cavity
    for ax, ay, bx, by in ((30, 250, 118, 286), (410, 110, 395, 194)):
        ang = np.arctan2(by - ay, bx - ax)
        hit = chart.raycast(ax, ay, ang, 200.0)
        assert hit > np.hypot(bx - ax, by - ay)  # reaches the cavity centre unobstructed
        assert hit < 200.0  # and then meets the back wall


def test_shapes_rasterise_as_expected() -> None:
    m = build_map(
        [
            Circle(50, 50, 10),
            Rect(20, 80, 5, 2, angle=np.pi / 2),
            Polygon(((70, 10), (90, 10), (80, 30))),
        ],
        100,
        100,
    )
    assert m.is_occupied(50, 50) and m.is_occupied(59, 50) and not m.is_occupied(61, 50)
    assert m.is_occupied(20, 84) and not m.is_occupied(24, 80)  # rotated: long along y
    assert m.is_occupied(80, 15) and not m.is_occupied(72, 28)
    assert np.isclose(m.occupied[40:61, 40:61].sum(), np.pi * 100, rtol=0.05)
    b1 = build_map([Blob(50, 50, 15, seed=3)], 100, 100)
    b2 = build_map([Blob(50, 50, 15, seed=3)], 100, 100)
    b3 = build_map([Blob(50, 50, 15, seed=4)], 100, 100)
    assert np.array_equal(b1.occupied, b2.occupied)
    assert not np.array_equal(b1.occupied, b3.occupied)
