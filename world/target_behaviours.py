"""Where the target wants to head: one small policy per `target.behaviour.kind`.

The paper calls the target an enemy AUV but only says it is driven towards a
goal. A hunting method is easy to test against a target that holds one course
and hard against one that turns, so the target's motion is split in two:

- a behaviour (this module) says, each tick, which heading the target wants and
  how far away the point it heads for is (or that it stops);
- `world.target.TargetController` turns that wish into a command with its
  obstacle-avoiding heading fan and the vehicle's limits, the same for every
  behaviour, so every kind avoids rocks and respects v_max, w_max and alpha.

The kinds:

- `goal`: straight for `target.goal` (the default, the behaviour before kinds).
- `waypoints`: the points in order; at the last it stops (the mission ends as
  if it reached its goal) or, with `loop`, starts again from the first.
- `zigzag`: the goal direction plus amplitude * sin(2 pi t / period).
- `evasive`: the goal direction pushed away from the hunters its own sonar
  detects (range and opening like the AUVs' forward-looking sonar; the map
  blocks the line of sight). It is handed every body in the water and keeps
  only what that sonar sees, so it never knows more than its sensor tells it.
- `random-walk`: holds a heading for `leg_s`, then turns by a Gaussian step
  drawn from the target's own seeded stream.

Everything is deterministic for a seed; only `random-walk` draws numbers, from
a stream of its own (it does not shift the world's noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike

from world.gridmap import GridMap
from world.params import param
from world.sonar import SonarConfig, visible

BEHAVIOURS = ("goal", "waypoints", "zigzag", "evasive", "random-walk")
# The sub-table of each kind's keys (TOML keys cannot be Python names with a dash).
TABLE_OF = {
    "waypoints": "waypoints",
    "zigzag": "zigzag",
    "evasive": "evasive",
    "random-walk": "random_walk",
}
# The target's own random stream: a spawn key no other subsystem uses.
TARGET_STREAM = 0x7A


@dataclass(frozen=True)
class WaypointsConfig:
    """`kind = "waypoints"`: visit points in order."""

    points: tuple[tuple[float, float], ...] = param(
        (), unit="m", help="the points, visited in order (at least one when kind = 'waypoints')"
    )
    loop: bool = param(
        False,
        help="after the last point start again from the first; false: the last point is its "
        "goal, reaching it (within goal_radius_m) ends the mission as 'target escaped'",
    )


@dataclass(frozen=True)
class ZigzagConfig:
    """`kind = "zigzag"`: heading oscillates about the goal direction."""

    amplitude_deg: float = param(
        30.0, min=0.0, max=89.0, unit="deg", help="peak heading offset from the goal direction"
    )
    period_s: float = param(60.0, min=1.0, unit="s", help="period of one full zig and zag")


@dataclass(frozen=True)
class EvasiveConfig:
    """`kind = "evasive"`: heads for its goal, turns away from the hunters it detects."""

    range_m: float = param(
        100.0, min=0.0, unit="m", help="its sonar's detection radius (the AUVs' is 100 m)"
    )
    fov_deg: float = param(
        120.0, min=0.0, max=360.0, unit="deg", help="its sonar's horizontal opening (AUVs: 120)"
    )
    gain: float = param(
        2.0,
        min=0.0,
        help="weight of the turn away: desired = unit(goal) + gain * sum over detected hunters"
        " of unit(away) * (1 - distance / range_m)",
    )


@dataclass(frozen=True)
class RandomWalkConfig:
    """`kind = "random-walk"` (TOML table `random_walk`): seeded random headings."""

    leg_s: float = param(20.0, min=0.5, unit="s", help="time each heading is held")
    turn_std_deg: float = param(
        45.0, min=0.0, max=180.0, unit="deg", help="std of the heading change between legs"
    )


class Aim(NamedTuple):
    """What the target wants this tick: a heading, and how far it is to where it heads
    (inf: nowhere in particular; the look-ahead is cut there)."""

    heading: float
    reach_m: float


class Behaviour(Protocol):
    def aim(
        self,
        t: float,
        x: float,
        y: float,
        phi: float,
        goal_xy: tuple[float, float],
        chart: GridMap | None,
        bodies_xy: ArrayLike | None,
    ) -> Aim | None:
        """The wish for this tick, or None to stop."""
        ...

    def reached(self, x: float, y: float, goal_xy: tuple[float, float]) -> bool:
        """Whether the target is where it wanted to end (the mission then ends)."""
        ...


def _near(x: float, y: float, p: tuple[float, float], radius: float) -> bool:
    return math.hypot(p[0] - x, p[1] - y) <= radius


def _to_goal(
    x: float, y: float, goal_xy: tuple[float, float], radius: float
) -> tuple[float, float, float] | None:
    """(dx, dy, distance) from (x, y) to the goal; None once within `radius` of it."""
    dx, dy = goal_xy[0] - x, goal_xy[1] - y
    d_goal = math.hypot(dx, dy)
    return None if d_goal <= radius else (dx, dy, d_goal)


@dataclass
class GoalBehaviour:
    """Straight for the goal; stops within `radius` of it."""

    radius: float

    def aim(
        self,
        t: float,
        x: float,
        y: float,
        phi: float,
        goal_xy: tuple[float, float],
        chart: GridMap | None,
        bodies_xy: ArrayLike | None,
    ) -> Aim | None:
        to_goal = _to_goal(x, y, goal_xy, self.radius)
        if to_goal is None:
            return None
        dx, dy, d_goal = to_goal
        return Aim(math.atan2(dy, dx), d_goal)

    def reached(self, x: float, y: float, goal_xy: tuple[float, float]) -> bool:
        return _near(x, y, goal_xy, self.radius)


@dataclass
class WaypointsBehaviour:
    """The points in order; the index of the next one is its only state."""

    config: WaypointsConfig
    radius: float
    index: int = 0

    def _advance(self, x: float, y: float) -> None:
        pts = self.config.points
        n = len(pts)
        for _ in range(n):  # at most one lap per tick, even if every point is near
            if self.index >= n or not _near(x, y, pts[self.index % n], self.radius):
                return
            self.index += 1
            if self.config.loop:
                self.index %= n

    def aim(
        self,
        t: float,
        x: float,
        y: float,
        phi: float,
        goal_xy: tuple[float, float],
        chart: GridMap | None,
        bodies_xy: ArrayLike | None,
    ) -> Aim | None:
        self._advance(x, y)
        pts = self.config.points
        if self.index >= len(pts):
            return None
        px, py = pts[self.index]
        return Aim(math.atan2(py - y, px - x), math.hypot(px - x, py - y))

    def reached(self, x: float, y: float, goal_xy: tuple[float, float]) -> bool:
        pts = self.config.points
        if self.config.loop or not pts:
            return False
        last = len(pts) - 1
        return self.index > last or (self.index == last and _near(x, y, pts[last], self.radius))


@dataclass
class ZigzagBehaviour:
    """The goal direction plus a sine of time; stops at the goal like `goal`."""

    config: ZigzagConfig
    radius: float

    def aim(
        self,
        t: float,
        x: float,
        y: float,
        phi: float,
        goal_xy: tuple[float, float],
        chart: GridMap | None,
        bodies_xy: ArrayLike | None,
    ) -> Aim | None:
        to_goal = _to_goal(x, y, goal_xy, self.radius)
        if to_goal is None:
            return None
        dx, dy, d_goal = to_goal
        c = self.config
        offset = math.radians(c.amplitude_deg) * math.sin(2.0 * math.pi * t / c.period_s)
        return Aim(math.atan2(dy, dx) + offset, d_goal)

    def reached(self, x: float, y: float, goal_xy: tuple[float, float]) -> bool:
        return _near(x, y, goal_xy, self.radius)


@dataclass
class EvasiveBehaviour:
    """The goal direction, pushed away from every hunter its own sonar detects."""

    config: EvasiveConfig
    radius: float

    def __post_init__(self) -> None:
        c = self.config
        self.sonar = SonarConfig(range_m=c.range_m, fov_deg=c.fov_deg, occlusion=True)

    def detected(
        self, x: float, y: float, phi: float, bodies_xy: ArrayLike | None, chart: GridMap | None
    ) -> np.ndarray:
        """(k, 2) positions of the bodies its sonar sees from (x, y, phi)."""
        if bodies_xy is None:
            return np.zeros((0, 2))
        b = np.asarray(bodies_xy, float).reshape(-1, 2)
        b = b[np.isfinite(b).all(axis=1)]
        if not b.shape[0]:
            return b
        seen = visible([x], [y], [phi], b[:, 0], b[:, 1], self.sonar, chart)[0]
        return b[seen]

    def aim(
        self,
        t: float,
        x: float,
        y: float,
        phi: float,
        goal_xy: tuple[float, float],
        chart: GridMap | None,
        bodies_xy: ArrayLike | None,
    ) -> Aim | None:
        to_goal = _to_goal(x, y, goal_xy, self.radius)
        if to_goal is None:
            return None
        dx, dy, d_goal = to_goal
        ux, uy = dx / d_goal, dy / d_goal
        seen = self.detected(x, y, phi, bodies_xy, chart)
        if seen.shape[0] and self.config.gain > 0.0:
            dx, dy = x - seen[:, 0], y - seen[:, 1]
            d = np.maximum(np.hypot(dx, dy), 1e-6)
            weight = np.clip(1.0 - d / max(self.config.range_m, 1e-6), 0.0, 1.0)
            ux += self.config.gain * float((dx / d * weight).sum())
            uy += self.config.gain * float((dy / d * weight).sum())
        return Aim(math.atan2(uy, ux), d_goal)

    def reached(self, x: float, y: float, goal_xy: tuple[float, float]) -> bool:
        return _near(x, y, goal_xy, self.radius)


@dataclass
class RandomWalkBehaviour:
    """Holds a heading for a leg, then turns by a seeded Gaussian step; never arrives."""

    config: RandomWalkConfig
    rng: np.random.Generator
    heading: float | None = None
    next_turn_t: float = 0.0

    def aim(
        self,
        t: float,
        x: float,
        y: float,
        phi: float,
        goal_xy: tuple[float, float],
        chart: GridMap | None,
        bodies_xy: ArrayLike | None,
    ) -> Aim | None:
        if self.heading is None:
            self.heading = phi
            self.next_turn_t = t + self.config.leg_s
        elif t >= self.next_turn_t - 1e-9:
            step = float(self.rng.normal(0.0, math.radians(self.config.turn_std_deg)))
            self.heading = (self.heading + step + math.pi) % (2.0 * math.pi) - math.pi
            self.next_turn_t = t + self.config.leg_s
        return Aim(self.heading, math.inf)

    def reached(self, x: float, y: float, goal_xy: tuple[float, float]) -> bool:
        return False


def make_behaviour(
    kind: str,
    radius: float,
    waypoints: WaypointsConfig,
    zigzag: ZigzagConfig,
    evasive: EvasiveConfig,
    random_walk: RandomWalkConfig,
    seed: int = 0,
) -> Behaviour:
    """The policy of one kind; `radius` is the target's goal radius (arrival at a point)."""
    if kind == "goal":
        return GoalBehaviour(radius)
    if kind == "waypoints":
        return WaypointsBehaviour(waypoints, radius)
    if kind == "zigzag":
        return ZigzagBehaviour(zigzag, radius)
    if kind == "evasive":
        return EvasiveBehaviour(evasive, radius)
    if kind == "random-walk":
        rng = np.random.default_rng(np.random.SeedSequence([seed, TARGET_STREAM]))
        return RandomWalkBehaviour(random_walk, rng)
    raise ValueError(f"unknown target behaviour {kind!r}; choose from {', '.join(BEHAVIOURS)}")
