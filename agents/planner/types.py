"""What the planner is handed and what it hands back.

Inputs are small frozen value types (tracks of what the AUV perceives now).
Outputs carry, beside the command, what the planner considered, so the live
viewer can draw candidates, the chosen trajectory, guidance points and trees.
PlanInfo holds numpy arrays and is meant for local use (viewer, tests), not
for the wire.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _empty(cols: int) -> Array:
    return np.zeros((0, cols), dtype=float)


@dataclass(frozen=True)
class ObstacleTrack:
    """A dynamic obstacle now: position, velocity and inflated radius (half its body length).

    guide_round=False keeps it out of DAGRRT (no danger region is planned round
    it) while the DWA still keeps clear of it: for a mover the AUV must close in
    on, such as the hunted target, whose danger region would contain the goal.
    """

    x: float
    y: float
    vx: float
    vy: float
    radius: float
    guide_round: bool = True


@dataclass(frozen=True)
class NeighbourTrack:
    """Another AUV now, as it reports itself (dead-reckoned from a report `age_s` old)."""

    id: int
    x: float
    y: float
    heading: float
    speed: float
    age_s: float = 0.0


@dataclass(frozen=True, eq=False)
class PlanInfo:
    """What one planning cycle considered and decided."""

    candidates_xy: Array = field(default_factory=lambda: _empty(2))  # (S, 2) end points
    admissible_mask: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))  # (S,)
    chosen_xy: Array = field(default_factory=lambda: _empty(2))  # (H, 2) chosen trajectory
    chosen_v: Array = field(default_factory=lambda: np.zeros(0))  # (H,) speeds along it
    chosen_w: Array = field(default_factory=lambda: np.zeros(0))  # (H,) turn rates along it
    window: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # v_lo, v_hi, w_lo, w_hi
    trap: bool = False  # F_a of the obstacle sampling window
    rays_xy: Array = field(default_factory=lambda: _empty(2))  # (R, 2) sampling-ray end points
    stalled: bool = False  # progress towards the goal below the threshold
    guidance: tuple[tuple[float, float], ...] = ()  # remaining guidance points (static or dynamic)
    local_goal: tuple[float, float] = (0.0, 0.0)  # what the DWA steered to this cycle
    rrt_edges: Array = field(default_factory=lambda: _empty(4))  # (E, 4) x0, y0, x1, y1
    mode: str = "goal"  # goal | sagrrt | dagrrt | stalled | evade | fallback | arrived
    admissible: int = 0  # number of admissible samples
    avoid_direction: float | None = None  # phi_ob of 4.2 when the rule is active
    d_s: float | None = None  # DAGRRT minimum distance for the nearest moving obstacle
    counters: Mapping[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class Plan:
    """The command for the next control period and what led to it.

    (v_cmd, w_cmd) is a set-point held over the period; the world ramps towards it
    at the acceleration limits exactly as the planner's rollout predicted.
    """

    v_cmd: float
    w_cmd: float
    info: PlanInfo
