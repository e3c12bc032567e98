"""The DWA's trajectory critics, after Nav2's dwb_controller.

A critic is one scoring term as a small object: built once from the planner
config (which gives it its `weight`, the existing `w_<name>` key), `prepare`d
once per control cycle with what the cycle is about (goal, desired speed,
avoidance direction, which movers are near) and asked to `score` the whole
batch of sampled trajectories at once (numpy, one value per sample, in
[0, 1], 1 = best; the functions of `agents.planner.scoring`). `prepare`
returns False when the critic has nothing to judge this cycle (no dynamic
obstacle near, no avoidance direction): it then adds nothing.

`DwaCore.evaluate` sums, over the admissible samples and in the configured
order (`PlannerConfig.critics`), weight x normalised score; the order is the
order of floating-point additions, so the default keeps the historical one.

Critics keep per-cycle state between `prepare` and `score` (like DWB's): one
set per `DwaCore`, not shared between planners. The per-cycle inputs are named
tuples: immutable, and built every cycle at a fraction of a frozen dataclass's
cost.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from agents.planner import scoring
from world.kinematics import VehicleLimits

if TYPE_CHECKING:
    from agents.planner.config import PlannerConfig

Array = NDArray[np.float64]


class CycleInputs(NamedTuple):
    """What one control cycle is about: handed to every critic's `prepare`."""

    goal: tuple[float, float]  # the local goal the DWA steers to this cycle
    v_desired: float  # speed wanted at the end of the horizon (m/s)
    avoid_direction: float | None  # phi_ob of the avoid-right rule, None when it does not apply
    obstacles: int  # dynamic obstacles near enough to matter this cycle
    neighbours: int  # other AUVs near enough to matter this cycle


class Trajectories(NamedTuple):
    """The sampled trajectories as a batch: one entry per sample, shape (S,) each.

    Gaps are None when no mover of that kind is near (the matching critic is
    then not prepared).
    """

    end_x: Array
    end_y: Array
    end_phi: Array
    end_v: Array
    static_clear: Array  # smallest static clearance along the trajectory (m)
    dynamic_gap: Array | None = None  # smallest centre distance - keep-out to a dynamic obstacle
    neighbour_gap: Array | None = None  # the same to another AUV, beyond the neighbour margin
    free_distance: Array | None = None  # distance to collision along it (m), if a critic uses it


class Critic:
    """One scoring term: `weight`, `prepare` once per cycle, `score` per batch."""

    name: ClassVar[str]
    weight_key: ClassVar[str]  # the PlannerConfig field that holds the weight

    def __init__(self, config: PlannerConfig, limits: VehicleLimits) -> None:
        self.weight: float = getattr(config, self.weight_key)

    def prepare(self, cycle: CycleInputs) -> bool:
        """Take what this cycle needs; False when the critic has nothing to score."""
        return True

    def score(self, batch: Trajectories) -> Array:
        """Per-sample score in [0, 1] (1 = best), before normalisation and weight: a fresh
        array, which the sum normalises and weighs in place (`scoring.normalise`)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}(weight={self.weight})"


class HeadingCritic(Critic):
    """Ends pointing at the goal: 1 straight at it, 0 pointing away."""

    name = "heading"
    weight_key = "w_heading"

    def __init__(self, config: PlannerConfig, limits: VehicleLimits) -> None:
        super().__init__(config, limits)
        self._gx = self._gy = 0.0

    def prepare(self, cycle: CycleInputs) -> bool:
        self._gx, self._gy = cycle.goal
        return True

    def score(self, batch: Trajectories) -> Array:
        return scoring.heading_score(batch.end_x, batch.end_y, batch.end_phi, self._gx, self._gy)


class ClearanceCritic(Critic):
    """The static obstacle term, after `PlannerConfig.clearance_term`:

    - 'closest_capped' (our choice): distance kept from static obstacles beyond
      the minimum, saturating at clearance_cap_m;
    - 'distance_to_collision' (paper Algorithm 1): (dist - breakDist) /
      (d_max - breakDist), dist the free distance along the trajectory
      (`agents.planner.free_distance`), breakDist the stop from its end speed,
      d_max = clearance_cap_m.
    """

    name = "clearance"
    weight_key = "w_clearance"

    def __init__(self, config: PlannerConfig, limits: VehicleLimits) -> None:
        super().__init__(config, limits)
        self._min = config.body_radius_m + config.static_margin_m
        self._cap = config.clearance_cap_m
        self._paper = config.clearance_term == "distance_to_collision"
        self._limits = limits

    def score(self, batch: Trajectories) -> Array:
        if self._paper:
            assert batch.free_distance is not None
            brake = np.asarray(self._limits.braking_distance(batch.end_v), float)
            return scoring.distance_to_collision_score(batch.free_distance, brake, self._cap)
        return scoring.clearance_score(batch.static_clear - self._min, self._cap)


class SpeedCritic(Critic):
    """End speed close to the desired one (cruise, or what a stop at a final goal allows)."""

    name = "speed"
    weight_key = "w_speed"

    def __init__(self, config: PlannerConfig, limits: VehicleLimits) -> None:
        super().__init__(config, limits)
        self._v_max = limits.v_max
        self._v_desired = 0.0

    def prepare(self, cycle: CycleInputs) -> bool:
        self._v_desired = cycle.v_desired
        return True

    def score(self, batch: Trajectories) -> Array:
        return scoring.speed_score(batch.end_v, self._v_desired, self._v_max)


class DynamicCritic(Critic):
    """Gap kept from dynamic obstacles beyond their margin, saturating at dynamic_cap_m."""

    name = "dynamic"
    weight_key = "w_dynamic"

    def __init__(self, config: PlannerConfig, limits: VehicleLimits) -> None:
        super().__init__(config, limits)
        self._margin = config.dynamic_margin_m
        self._cap = config.dynamic_cap_m

    def prepare(self, cycle: CycleInputs) -> bool:
        return cycle.obstacles > 0

    def score(self, batch: Trajectories) -> Array:
        assert batch.dynamic_gap is not None
        return scoring.clearance_score(batch.dynamic_gap - self._margin, self._cap)


class NeighboursCritic(Critic):
    """Gap kept from the other AUVs' predicted paths beyond R_d, saturating at neighbour_cap_m."""

    name = "neighbours"
    weight_key = "w_neighbours"

    def __init__(self, config: PlannerConfig, limits: VehicleLimits) -> None:
        super().__init__(config, limits)
        self._cap = config.neighbour_cap_m

    def prepare(self, cycle: CycleInputs) -> bool:
        return cycle.neighbours > 0

    def score(self, batch: Trajectories) -> Array:
        assert batch.neighbour_gap is not None
        return scoring.clearance_score(batch.neighbour_gap, self._cap)


class RuleCritic(Critic):
    """Paper 4.2: final heading close to the avoid-to-the-right direction phi_ob."""

    name = "rule"
    weight_key = "w_rule"

    def __init__(self, config: PlannerConfig, limits: VehicleLimits) -> None:
        super().__init__(config, limits)
        self._direction = 0.0

    def prepare(self, cycle: CycleInputs) -> bool:
        if cycle.avoid_direction is None:
            return False
        self._direction = cycle.avoid_direction
        return True

    def score(self, batch: Trajectories) -> Array:
        return scoring.rule_score(batch.end_phi, self._direction)


# In the historical order of the sum: the default `PlannerConfig.critics`.
CRITICS: dict[str, type[Critic]] = {
    c.name: c
    for c in (
        HeadingCritic,
        ClearanceCritic,
        SpeedCritic,
        DynamicCritic,
        NeighboursCritic,
        RuleCritic,
    )
}
CRITIC_NAMES: tuple[str, ...] = tuple(CRITICS)


def make_critics(config: PlannerConfig, limits: VehicleLimits) -> tuple[Critic, ...]:
    """The critics `config.critics` names, in that order, each with its weight."""
    try:
        return tuple(CRITICS[name](config, limits) for name in config.critics)
    except KeyError as e:  # PlannerConfig validates; this guards a config built around it
        raise ValueError(
            f"unknown planner critic {e.args[0]!r}; choose from {', '.join(CRITIC_NAMES)}"
        ) from None
