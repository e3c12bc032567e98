"""Forward-looking sonar: range/opening edges, occlusion, noise."""

from __future__ import annotations

import numpy as np
import pytest

from world.gridmap import GridMap
from world.sonar import SonarConfig, beam_angles, observe, scan, static_returns, visible

CFG = SonarConfig(occlusion=False)


def _one(ox, oy, phi, px, py, cfg=CFG, chart=None) -> bool:
    return bool(visible([ox], [oy], [phi], [px], [py], cfg, chart)[0, 0])


@pytest.mark.parametrize("phi", [0.0, 1.0, -2.5, np.pi, -np.pi + 1e-9, 3.0])
def test_edges_exact_at_range_and_half_angle(phi: float) -> None:
    ox, oy = 123.4, 56.7
    half = np.deg2rad(60.0)
    for off in (0.0, half, -half):
        a = phi + off
        # exactly at range, on the bow line and on both edges of the opening
        assert _one(ox, oy, phi, ox + 100 * np.cos(a), oy + 100 * np.sin(a))
        # just outside the range
        assert not _one(ox, oy, phi, ox + 100.01 * np.cos(a), oy + 100.01 * np.sin(a))
    for off in (half + 1e-6, -half - 1e-6, np.pi, np.pi / 2, -np.pi / 2):
        a = phi + off
        assert not _one(ox, oy, phi, ox + 50 * np.cos(a), oy + 50 * np.sin(a))


def test_axis_aligned_exact_range_and_behind() -> None:
    assert _one(0.0, 0.0, 0.0, 100.0, 0.0)
    assert not _one(0.0, 0.0, 0.0, 100.0 + 1e-6, 0.0)
    assert not _one(0.0, 0.0, 0.0, -10.0, 0.0)  # behind
    assert not _one(0.0, 0.0, 0.0, 0.0, 10.0)  # abeam: 90 deg > 60 deg


def test_own_position_excluded_and_matrix_shape() -> None:
    xs = np.array([0.0, 50.0, 10.0])
    ys = np.array([0.0, 0.0, 80.0])
    phi = np.array([0.0, np.pi, 0.0])
    m = visible(xs, ys, phi, xs, ys, CFG)
    assert m.shape == (3, 3)
    assert not m.diagonal().any()
    assert m[0, 1] and m[1, 0]  # facing each other, 50 m apart
    assert not m[0, 2]  # bearing atan2(80, 10) = 82.9 deg, outside +-60 deg
    assert not m[2, 0]  # AUV 2 faces east, AUV 0 is behind it


def test_bearing_outside_opening_is_hidden() -> None:
    # atan2(80, 10) ~ 82.9 deg is outside a 120 deg opening, inside a 180 deg one.
    assert not _one(0.0, 0.0, 0.0, 10.0, 80.0)
    assert _one(0.0, 0.0, 0.0, 10.0, 80.0, SonarConfig(fov_deg=180.0, occlusion=False))
    # 360 deg opening sees behind too
    assert _one(0.0, 0.0, 0.0, -10.0, 0.0, SonarConfig(fov_deg=360.0, occlusion=False))


def test_occlusion_by_wall() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[40:60, 50:52] = True  # wall at x in [50, 52), y in [40, 60)
    chart = GridMap(occ, 1.0)
    on = SonarConfig(occlusion=True)
    assert not _one(20.0, 50.0, 0.0, 80.0, 50.0, on, chart)
    assert _one(20.0, 50.0, 0.0, 80.0, 50.0, on, None)  # no chart: no occlusion
    assert _one(20.0, 50.0, 0.0, 80.0, 50.0, CFG, chart)  # occlusion off
    assert _one(20.0, 80.0, 0.0, 80.0, 80.0, on, chart)  # line passes above the wall


def test_observe_noise_and_nan() -> None:
    cfg = SonarConfig(occlusion=False, position_noise_m=2.0)
    c1 = observe(
        [0.0], [0.0], [0.0], [50.0, -50.0], [0.0, 0.0], cfg, None, np.random.default_rng(3)
    )
    c2 = observe(
        [0.0], [0.0], [0.0], [50.0, -50.0], [0.0, 0.0], cfg, None, np.random.default_rng(3)
    )
    assert c1.visible.tolist() == [[True, False]]
    assert np.isnan(c1.x[0, 1]) and np.isnan(c1.y[0, 1])
    assert c1.x[0, 0] != 50.0 and abs(c1.x[0, 0] - 50.0) < 10.0
    assert np.array_equal(c1.x, c2.x, equal_nan=True)
    exact = observe([0.0], [0.0], [0.0], [50.0], [0.0], CFG, None)
    assert exact.x[0, 0] == 50.0
    with pytest.raises(ValueError):
        observe([0.0], [0.0], [0.0], [50.0], [0.0], cfg, None, None)


def test_scan_ranges() -> None:
    occ = np.zeros((200, 200), dtype=bool)
    occ[:, 150:] = True  # wall from x = 150
    chart = GridMap(occ, 1.0)
    ang, rng_ = scan([100.0], [100.0], [0.0], SonarConfig(), chart, 5)
    assert ang.shape == rng_.shape == (1, 5)
    assert np.allclose(ang[0, [0, -1]], np.deg2rad([-60.0, 60.0]))
    assert abs(rng_[0, 2] - 50.0) <= 0.5
    assert np.all(rng_ <= 100.0)
    assert beam_angles([0.3], SonarConfig(), 1).tolist() == [[0.3]]


def test_occlusion_agrees_with_line_of_sight_on_a_real_map() -> None:
    """The pre-filter in `visible` never changes a clear-cut answer.

    Ray marching samples every half cell, so a segment that grazes a cell corner may go
    either way; segments well clear of rock must be seen, segments crossing >= 2 m of
    rock must not.
    """
    from world.mapgen import scattered_map

    chart = scattered_map()
    rng = np.random.default_rng(2)
    ox, oy = rng.uniform(0, 500, 40), rng.uniform(0, 500, 40)
    phi = rng.uniform(-np.pi, np.pi, 40)
    px, py = rng.uniform(0, 500, 50), rng.uniform(0, 500, 50)
    on = SonarConfig(occlusion=True, fov_deg=360.0, range_m=300.0)
    got = visible(ox, oy, phi, px, py, on, chart)
    geom = visible(ox, oy, phi, px, py, SonarConfig(occlusion=False, fov_deg=360.0, range_m=300.0))
    i, j = np.nonzero(geom)
    clear = chart.segments_free(ox[i], oy[i], px[j], py[j], margin=2.0)
    t = np.linspace(0.0, 1.0, 3001)  # 0.1 m or finer along every segment
    sx = ox[i, None] + (px[j] - ox[i])[:, None] * t
    sy = oy[i, None] + (py[j] - oy[i])[:, None] * t
    rock_m = chart.is_occupied(sx, sy).sum(axis=1) * (
        np.hypot(px[j] - ox[i], py[j] - oy[i]) / (t.size - 1)
    )
    blocked = rock_m >= 2.0
    assert got[i[clear], j[clear]].all()
    assert not got[i[blocked], j[blocked]].any()
    assert clear.sum() > 100 and blocked.sum() > 100
    assert (clear | blocked).mean() > 0.85  # few are in the grazing band
    assert not (got & ~geom).any()


def test_static_returns_stop_at_the_first_wall_and_stay_in_the_opening() -> None:
    occ = np.zeros((200, 200), dtype=bool)
    occ[90:111, 60:62] = True  # a wall 10 m ahead of the observer at (50, 100), facing east
    occ[98:103, 80:85] = True  # a rock behind it
    occ[150:155, 48:53] = True  # a rock north of the observer, outside the 120-degree opening
    chart = GridMap(occ, 1.0)
    cfg = SonarConfig()
    (hits,) = static_returns(50.0, 100.0, 0.0, cfg, chart)
    xy = np.asarray(hits)
    assert len(hits) <= cfg.static_beams
    inside = chart.inside(xy[:, 0], xy[:, 1])
    assert chart.is_occupied(xy[:, 0], xy[:, 1]).all()  # each return lies in what it hit
    ix, iy = chart.cell_of(xy[inside, 0], xy[inside, 1])
    assert set(ix.tolist()) <= {60, 61}  # the wall only: not the rock behind it
    assert not ((iy >= 150) & (ix >= 48) & (ix < 53)).any()  # nor the one out of the opening
    assert np.all(np.hypot(xy[:, 0] - 50.0, xy[:, 1] - 100.0) < cfg.range_m)
