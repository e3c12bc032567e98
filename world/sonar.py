"""Forward-looking sonar of paper section 2.2: what each vehicle can see.

A point is detected when it lies within range R and within half the
horizontal opening alpha of the bow (the paper's |y_t|/sqrt(x_t^2+y_t^2) <=
sin(alpha/2), sqrt(x_t^2+y_t^2) <= R, read in the hull frame where x is ahead;
written here as |bearing - heading| <= alpha/2, which also covers points
behind the bow that the sine form would let through). Both bounds are
inclusive, with a tolerance of a few ulps so that a point placed exactly on
the edge is seen whatever the rounding of atan2 and hypot. The map can block
the line of sight (our choice, on by default: a sonar does not see through
rock). Everything is vectorised over observers and points: one call per tick
covers the whole swarm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from world.geometry import TWO_PI
from world.gridmap import GridMap
from world.params import param

Array = NDArray[np.float64]

# Edge tolerances: points exactly at range or at the half-angle count as seen.
_RANGE_EPS = 1e-9  # m
_ANGLE_EPS = 1e-12  # rad


@dataclass(frozen=True)
class SonarConfig:
    """Forward-looking sonar of each AUV (paper 2.2)."""

    range_m: float = param(100.0, min=0.0, unit="m", help="detection radius R (paper 2.2)")
    fov_deg: float = param(
        120.0, min=0.0, max=360.0, unit="deg", help="horizontal opening alpha (paper 2.2)"
    )
    occlusion: bool = param(
        True,
        help="static map blocks the line of sight (our choice; the paper does not say)",
    )
    position_noise_m: float = param(
        0.0,
        min=0.0,
        unit="m",
        help="std of Gaussian noise on each reported contact position, per axis (our choice)",
    )
    static_beams: int = param(
        241,
        min=1,
        max=4096,
        help="beams across the opening whose first return off the static map is reported "
        "when sensing.static_map = 'sonar' (our choice: 0.5 degree apart, 0.87 m at 100 m, "
        "under a 1 m cell)",
    )


@dataclass(frozen=True, eq=False)
class SonarContacts:
    """What every observer sees of every point at one instant.

    `visible[i, j]` says whether observer i detects point j; `x`, `y` hold the
    measured positions (true position plus noise) and are NaN where not seen.
    """

    visible: NDArray[np.bool_]
    x: Array
    y: Array


def visible(
    obs_x: ArrayLike,
    obs_y: ArrayLike,
    obs_phi: ArrayLike,
    pts_x: ArrayLike,
    pts_y: ArrayLike,
    config: SonarConfig,
    chart: GridMap | None = None,
) -> NDArray[np.bool_]:
    """Detection matrix of shape (n_observers, n_points).

    A point at the observer's own position (distance 0, e.g. the observer
    itself in a list of all AUVs) is never seen. With `config.occlusion` and a
    chart, the straight segment between them must be free of obstacle cells;
    only pairs that pass the range and angle test are ray-marched.
    """
    ox = np.asarray(obs_x, float).reshape(-1)
    oy = np.asarray(obs_y, float).reshape(-1)
    oph = np.asarray(obs_phi, float).reshape(-1, 1)
    px = np.asarray(pts_x, float).reshape(-1)
    py = np.asarray(pts_y, float).reshape(-1)
    dx = px - ox[:, None]
    dy = py - oy[:, None]
    dist = np.hypot(dx, dy)
    off = np.abs(np.mod(np.arctan2(dy, dx) - oph + np.pi, TWO_PI) - np.pi)
    half = 0.5 * np.deg2rad(config.fov_deg)
    seen = (dist > 0.0) & (dist <= config.range_m + _RANGE_EPS) & (off <= half + _ANGLE_EPS)
    if config.occlusion and chart is not None and seen.any():
        i, j = np.nonzero(seen)
        # A segment whose ends both have more clearance than half its length (plus the
        # grid's rounding) cannot touch an obstacle cell: only the others are ray-marched.
        c = chart.clearance_at(np.concatenate([ox, px]), np.concatenate([oy, py]))
        sure = np.minimum(c[i], c[ox.shape[0] + j]) > 0.5 * dist[i, j] + 1.5 * chart.resolution
        if not sure.all():
            k = ~sure
            seen[i[k], j[k]] = chart.segments_free(ox[i[k]], oy[i[k]], px[j[k]], py[j[k]])
    return seen


def observe(
    obs_x: ArrayLike,
    obs_y: ArrayLike,
    obs_phi: ArrayLike,
    pts_x: ArrayLike,
    pts_y: ArrayLike,
    config: SonarConfig,
    chart: GridMap | None,
    rng: np.random.Generator | None = None,
) -> SonarContacts:
    """Detections plus measured contact positions (noisy if configured).

    Noise is drawn for every (observer, point) pair, seen or not, so the
    random stream does not depend on who happened to see what; `rng` is needed
    only when `config.position_noise_m > 0`.
    """
    seen = visible(obs_x, obs_y, obs_phi, pts_x, pts_y, config, chart)
    px = np.asarray(pts_x, float).reshape(1, -1)
    py = np.asarray(pts_y, float).reshape(1, -1)
    if config.position_noise_m > 0.0:
        if rng is None:
            raise ValueError("position_noise_m > 0 needs an rng")
        noise = rng.normal(0.0, config.position_noise_m, size=(2, *seen.shape))
        px = px + noise[0]
        py = py + noise[1]
    return SonarContacts(seen, np.where(seen, px, np.nan), np.where(seen, py, np.nan))


def beam_angles(obs_phi: ArrayLike, config: SonarConfig, n_beams: int) -> Array:
    """Bearings of `n_beams` beams spread evenly across the opening, (n_obs, n_beams)."""
    half = 0.5 * np.deg2rad(config.fov_deg)
    offsets = np.linspace(-half, half, n_beams) if n_beams > 1 else np.zeros(1)
    return np.atleast_1d(np.asarray(obs_phi, float))[:, None] + offsets[None, :]


def scan(
    obs_x: ArrayLike,
    obs_y: ArrayLike,
    obs_phi: ArrayLike,
    config: SonarConfig,
    chart: GridMap,
    n_beams: int,
) -> tuple[Array, Array]:
    """Range to the static map along each beam: (angles, ranges), both (n_obs, n_beams).

    This is the sonar's picture of the static obstacles (capped at range_m),
    for planners that should only know what the sonar has shown them.
    """
    ang = beam_angles(obs_phi, config, n_beams)
    ox = np.atleast_1d(np.asarray(obs_x, float))[:, None]
    oy = np.atleast_1d(np.asarray(obs_y, float))[:, None]
    return ang, chart.raycast(ox, oy, ang, config.range_m)


def static_returns(
    obs_x: ArrayLike, obs_y: ArrayLike, obs_phi: ArrayLike, config: SonarConfig, chart: GridMap
) -> list[tuple[tuple[float, float], ...]]:
    """Per observer, the points where its `config.static_beams` beams first meet the map.

    A beam that meets nothing within range_m returns nothing. Each point is the
    first sample of the beam (every half cell, as `GridMap.raycast`) inside an
    obstacle cell or outside the map, so it lies in the cell it hit.
    """
    ang, ranges = scan(obs_x, obs_y, obs_phi, config, chart, config.static_beams)
    ox = np.atleast_1d(np.asarray(obs_x, float))[:, None]
    oy = np.atleast_1d(np.asarray(obs_y, float))[:, None]
    hx = ox + np.cos(ang) * ranges
    hy = oy + np.sin(ang) * ranges
    hit = ranges < config.range_m
    return [
        tuple(zip(hx[i, hit[i]].tolist(), hy[i, hit[i]].tolist(), strict=True))
        for i in range(hit.shape[0])
    ]
