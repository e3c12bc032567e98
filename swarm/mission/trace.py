"""A compact record of a run's trajectories, for figures and offline analysis."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from world.simulation import World


@dataclass
class Trace:
    """Positions sampled every `every` ticks: AUVs (T, N), target (T,), obstacles (T, K)."""

    ids: tuple[int, ...]
    every: int = 5
    t: list[float] = field(default_factory=list)
    auv_xy: list[NDArray[np.float64]] = field(default_factory=list)
    alive: list[NDArray[np.bool_]] = field(default_factory=list)
    target_xy: list[tuple[float, float]] = field(default_factory=list)
    obstacle_xy: list[NDArray[np.float64]] = field(default_factory=list)
    goals: dict[int, list[tuple[float, float, float]]] = field(default_factory=dict)

    def sample(self, world: World, force: bool = False) -> None:
        if not force and world.tick % self.every:
            return
        self.t.append(world.t)
        self.auv_xy.append(np.stack([world.x, world.y], axis=1).copy())
        self.alive.append(world.alive.copy())
        self.target_xy.append(world.target_xy)
        ob = world.obstacles
        self.obstacle_xy.append(
            np.stack([ob.x, ob.y], axis=1).copy() if len(ob) else np.zeros((0, 2))
        )

    def arrays(self) -> dict[str, NDArray[np.float64]]:
        return {
            "t": np.array(self.t),
            "auv_xy": np.array(self.auv_xy),  # (T, N, 2)
            "alive": np.array(self.alive),  # (T, N)
            "target_xy": np.array(self.target_xy),  # (T, 2)
        }
