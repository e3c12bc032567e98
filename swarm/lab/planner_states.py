"""Planner inputs for benches: a state near rocks with every mover close (the full path)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from agents.planner import NeighbourTrack, ObstacleTrack
from world.gridmap import GridMap


class ClutteredState(NamedTuple):
    """One planning call's inputs: pose, goal, one crossing obstacle and four AUVs near."""

    x: float
    y: float
    phi: float
    goal: tuple[float, float]
    obstacles: list[ObstacleTrack]
    neighbours: list[NeighbourTrack]


def rock_band(chart: GridMap) -> np.ndarray:
    """Cells 4 to 8 m from rock: no open-water shortcut applies there."""
    return np.argwhere((chart.clearance >= 4.0) & (chart.clearance <= 8.0))


def cluttered_state(chart: GridMap, band: np.ndarray, rng: np.random.Generator) -> ClutteredState:
    """A random pose in the rock band, four AUVs 8-15 m round it, an obstacle 12 m ahead."""
    iy, ix = band[rng.integers(len(band))]
    x, y = float(ix) + 0.5, float(iy) + 0.5
    phi = float(rng.uniform(-math.pi, math.pi))
    nbrs = [
        NeighbourTrack(
            k + 1,
            x + r * math.cos(a),
            y + r * math.sin(a),
            float(rng.uniform(-math.pi, math.pi)),
            1.5,
        )
        for k, (r, a) in enumerate(
            zip(rng.uniform(8, 15, 4), rng.uniform(-math.pi, math.pi, 4), strict=True)
        )
    ]
    obs = [
        ObstacleTrack(
            x + 12 * math.cos(phi + 0.5),
            y + 12 * math.sin(phi + 0.5),
            -0.5 * math.cos(phi),
            -0.5 * math.sin(phi),
            2.0,
        )
    ]
    goal = (
        float(np.clip(x + 100 * math.cos(phi), 5, chart.width - 5)),
        float(np.clip(y + 100 * math.sin(phi), 5, chart.height - 5)),
    )
    return ClutteredState(x, y, phi, goal, obs, nbrs)
