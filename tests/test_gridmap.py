"""Grid maps: text format, distance field against brute force, ray casting, line of sight."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world.gridmap import GridMap, MapFormatError


def random_map(seed: int, shape=(40, 50), p=0.08, res=1.0) -> GridMap:
    rng = np.random.default_rng(seed)
    return GridMap(rng.random(shape) < p, res)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_distance_field_matches_brute_force(seed):
    m = random_map(seed, res=0.5)
    ny, nx = m.shape
    occ = np.argwhere(m.occupied)  # (iy, ix)
    # The border counts as obstacle: cells just outside the grid.
    border = [(-1, i) for i in range(-1, nx + 1)] + [(ny, i) for i in range(-1, nx + 1)]
    border += [(j, -1) for j in range(ny)] + [(j, nx) for j in range(ny)]
    obstacles = np.vstack([occ, np.array(border)])
    iy, ix = np.mgrid[0:ny, 0:nx]
    d = np.hypot(iy[..., None] - obstacles[:, 0], ix[..., None] - obstacles[:, 1]).min(axis=-1)
    expected = np.where(m.occupied, 0.0, d * m.resolution)
    np.testing.assert_allclose(m.clearance, expected, atol=1e-9)


def test_clearance_lookup_outside_is_zero_and_occupied():
    m = random_map(0)
    assert m.clearance_at(-1.0, 5.0) == 0.0
    assert m.clearance_at(5.0, 1e6) == 0.0
    assert bool(m.is_occupied(-0.1, 3.0))
    assert m.clearance_at(np.zeros((2, 3)) + 10.5, np.zeros((2, 3)) + 10.5).shape == (2, 3)


def test_scaled_map_is_the_same_picture_k_times_larger():
    m = random_map(3, shape=(20, 30))
    big = m.scaled(3)
    assert (big.width, big.height, big.resolution) == (90.0, 60.0, 1.0)
    x, y = np.random.default_rng(4).uniform(0.0, 30.0, (2, 500)) * np.array([[1.0], [20 / 30]])
    # A point is free in the larger map exactly when the point k times nearer the origin is.
    assert (big.is_occupied(3 * x, 3 * y) == m.is_occupied(x, y)).all()
    assert m.scaled(1) is m
    with pytest.raises(MapFormatError):
        m.scaled(0)


def test_text_round_trip_and_north_up():
    text = "# test\nresolution_m = 0.5\n#...\n....\n...#\n"
    m = GridMap.from_text(text)
    assert m.shape == (3, 4) and m.resolution == 0.5
    assert bool(m.occupied[2, 0])  # first text row is the north edge (largest y)
    assert bool(m.occupied[0, 3])
    assert bool(m.is_occupied(0.1, 1.4)) and not bool(m.is_occupied(0.1, 0.1))
    again = GridMap.from_text(m.to_text("x"))
    np.testing.assert_array_equal(again.occupied, m.occupied)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("....\n", "expected header"),
        ("resolution_m = abc\n..\n", "must be a number"),
        ("resolution_m = 1\n..\n...\n", "expected 2"),
        ("resolution_m = 1\n.x\n", "unexpected characters"),
        ("resolution_m = 1\n", "no grid rows"),
        ("# only a comment\n", "missing header"),
    ],
)
def test_bad_map_text_is_rejected_with_a_reason(text, fragment):
    with pytest.raises(MapFormatError, match=fragment):
        GridMap.from_text(text, source="m.txt")


def wall_map() -> GridMap:
    occ = np.zeros((100, 100), bool)
    occ[:, 60] = True  # a wall at x in [60, 61)
    return GridMap(occ, 1.0)


def test_raycast_hits_wall_at_the_right_distance():
    m = wall_map()
    d = m.raycast(10.0, 50.0, np.array([0.0, math.pi, math.pi / 2]), 200.0)
    assert d[0] == pytest.approx(50.0, abs=0.5)
    assert d[1] == pytest.approx(10.0, abs=0.5)  # the map border behind
    assert d[2] == pytest.approx(50.0, abs=0.5)  # the border north
    far = m.raycast(10.0, 50.0, 0.0, 30.0)
    assert far == 30.0


def test_line_of_sight():
    m = wall_map()
    assert m.line_of_sight(10, 10, 50, 90)
    assert not m.line_of_sight(10, 10, 70, 10)
    free = m.segments_free(np.array([10.0, 10.0]), 10.0, np.array([55.0, 65.0]), 10.0)
    assert free.tolist() == [True, False]
    # margin: a segment passing 3 m from the wall is blocked with a 4 m margin
    assert m.line_of_sight(57, 10, 57, 90)
    assert not m.line_of_sight(57, 10, 57, 90, margin=4.0)
