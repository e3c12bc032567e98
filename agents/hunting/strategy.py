"""Hunting strategies: where each AUV wants to be, one object per method's strategy.

A method (`agents.methods`) names its strategy; `build_strategy` makes the
object. Each cycle the agent hands it a `Situation` (time, own position, the
target estimate if fresh enough, the replicated plan) and gets a `Goal` for
the planner, or None to hold still. `plans_ring` tells the agent whether its
leader runs the hunt planner (`agents.hunting.leader.HuntPlanner`).

- "tracking" (a stronger baseline than the paper's, `TrackingStrategy`): steer
  at the target's current position; near it, close to the standoff range and hold.
- "pursuit" (the paper's baseline as its Figures 12a/13a show it,
  `PursuitStrategy`): steer at the target's current position at speed, always,
  with no standoff: an AUV that reaches the target passes it and turns back.
- "cpppea" (the paper's method, `CpppeaStrategy`): head for the potential
  point the leader assigned (`agents.hunting.follower.goal_for`); with no
  plan, hold still for `await_plan_s`, then track instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, NamedTuple

from agents.hunting.follower import goal_for
from agents.hunting.formation import HuntingConfig
from agents.hunting.names import CPPPEA, PURSUIT, STRATEGY_NAMES, TRACKING
from agents.task import TaskState

if TYPE_CHECKING:
    from agents.target_track import TargetEstimate


class Goal(NamedTuple):
    """A goal for the planner: where, whether to stop there, and how it moves (m/s)."""

    xy: tuple[float, float]
    final: bool  # stop at it (False: pass through at speed, or match `velocity`)
    velocity: tuple[float, float] | None = None  # set for a goal that moves (a ring slot)


@dataclass(frozen=True)
class Situation:
    """What a strategy decides from, this cycle."""

    now: float
    x: float  # own position (m)
    y: float
    target: TargetEstimate | None  # the target estimate, None if unknown or too old to chase
    task: TaskState | None  # the replicated hunt plan, if any


class Strategy:
    """Where this AUV wants to be: `goal` each planning cycle."""

    name: ClassVar[str]
    plans_ring: ClassVar[bool] = False  # the leader runs the hunt planner for this strategy

    def goal(self, s: Situation) -> Goal | None:
        """The goal for the planner now, or None to hold still."""
        raise NotImplementedError


class TrackingStrategy(Strategy):
    """Tracking hunting (the paper's baseline): steer at the target's current position.

    At full speed; within the standoff band, close to the standoff range on the
    current bearing instead of running into the target; inside it, hold station.
    A tracker steers at the target and never runs from it: a target that comes
    closer passes it, and then it is a pursuer behind (which is why tracking
    fails at equal speed).
    """

    name = TRACKING

    def __init__(self, standoff_m: float, standoff_band_m: float) -> None:
        self.standoff_m = standoff_m
        self.standoff_band_m = standoff_band_m

    def goal(self, s: Situation) -> Goal | None:
        if s.target is None:
            return None
        tx, ty = s.target.at(s.now)
        dx, dy = s.x - tx, s.y - ty
        d = math.hypot(dx, dy)
        if d > self.standoff_m + self.standoff_band_m:
            return Goal((tx, ty), False)
        if d <= 1e-6:
            return Goal((tx, ty), True)
        r = self.standoff_m
        if d < r:
            return Goal((s.x, s.y), True)
        return Goal((tx + dx / d * r, ty + dy / d * r), True)


class PursuitStrategy(Strategy):
    """Pure pursuit (the paper's tracking hunting, Figures 12a/13a): the target's position now.

    No station-keeping: the goal is always the target itself, passed through at
    speed, so an AUV that comes up to the target overshoots, turns and pursues
    again for as long as the mission lasts. The planner's own clearances keep it
    off the target's hull.
    """

    name = PURSUIT

    def goal(self, s: Situation) -> Goal | None:
        if s.target is None:
            return None
        tx, ty = s.target.at(s.now)
        return Goal((tx, ty), False)


class CpppeaStrategy(Strategy):
    """CPPPEA (paper 5.2): the potential point the leader's plan assigns, round the target.

    Without a point in the plan the AUV holds still until `await_plan_s` (the
    leader's first plan is on its way), then falls back on `fallback`.
    """

    name = CPPPEA
    plans_ring = True

    def __init__(
        self, auv_id: int, hunting: HuntingConfig, await_plan_s: float, fallback: Strategy
    ) -> None:
        self.auv_id = auv_id
        self.hunting = hunting
        self.await_plan_s = await_plan_s
        self.fallback = fallback

    def goal(self, s: Situation) -> Goal | None:
        task = s.task
        if task is not None and task.point_for(self.auv_id) is not None:
            est = s.target.as_tuple() if s.target else None
            g = goal_for(task, self.auv_id, est, (s.x, s.y), s.now, self.hunting)
            if g.moving:
                return Goal((float(g.x), float(g.y)), False, (g.vx, g.vy))
            return Goal((float(g.x), float(g.y)), True)
        if s.now < self.await_plan_s:
            return None  # hold still until the leader's first plan
        return self.fallback.goal(s)


def build_strategy(
    name: str,
    *,
    auv_id: int,
    hunting: HuntingConfig,
    standoff_m: float,
    standoff_band_m: float,
    await_plan_s: float,
) -> Strategy:
    """The strategy called `name` (one of STRATEGY_NAMES) for one AUV."""
    tracking = TrackingStrategy(standoff_m, standoff_band_m)
    if name == TrackingStrategy.name:
        return tracking
    if name == PursuitStrategy.name:
        return PursuitStrategy()
    if name == CpppeaStrategy.name:
        return CpppeaStrategy(auv_id, hunting, await_plan_s, fallback=tracking)
    raise ValueError(f"unknown hunting strategy {name!r}; choose from {', '.join(STRATEGY_NAMES)}")
