"""The follower's goal under the replicated hunt plan (paper 5.2.3, the moving ring ours).

Every AUV, the leader included, reads the plan consensus replicated and heads
for its potential point; once the hunt closes in, it keeps its slot round the
moving target. Stateless: the goal follows from the plan, the target estimate
and the time alone.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from agents.hunting.formation import HuntingConfig
from agents.task import TaskState


class SlotGoal(NamedTuple):
    """Where an AUV should be now, and how that place is moving (m, m/s)."""

    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)

    @property
    def moving(self) -> bool:
        return self.vx != 0.0 or self.vy != 0.0


def goal_for(
    task: TaskState,
    auv_id: int,
    target_estimate: tuple[float, float, float, float, float] | None,
    my_xy: tuple[float, float],
    now: float,
    config: HuntingConfig,
) -> SlotGoal:
    """Where this AUV should head now under the replicated plan.

    Before the target arrives the AUV goes to its assigned potential point
    and waits there: the ring is laid round the base point on the target's
    predicted path. Once the target is within `close_in_m` of the base point,
    or already past it along the planned heading (stateless, so it latches as
    the target moves on), the ring moves with the target: the slot keeps its
    offset from the ring's centre, which is now the target's estimated
    position, and the goal leads it by `goal_lead_s` along the target's
    velocity. `target_estimate` is (t, x, y, vx, vy), extrapolated to `now`
    at constant velocity. An AUV the plan does not include (it was not live
    when planned) heads for the target itself, or the base point if the target
    is unknown (our choice).
    """
    slot = next(
        (j for aid, j in task.assignment if aid == auv_id and 0 <= j < len(task.points)), None
    )
    target: tuple[float, float] | None = None
    vx = vy = 0.0
    if target_estimate is not None:
        t_e, x, y, vx, vy = target_estimate
        dt = max(now - t_e, 0.0)
        target = (x + vx * dt, y + vy * dt)
    if slot is None:
        if target is None:
            return SlotGoal(*task.base_point)
        return SlotGoal(target[0], target[1], vx, vy)
    px, py = task.points[slot]
    if target is not None:
        bx, by = task.base_point
        ux, uy = math.cos(task.target_heading), math.sin(task.target_heading)
        along = (target[0] - bx) * ux + (target[1] - by) * uy
        engaged = math.dist(target, task.base_point) <= config.close_in_m or along >= 0.0
        if config.close_in_auv_m > 0.0 and math.dist(target, my_xy) <= config.close_in_auv_m:
            engaged = True
        if engaged:
            lead = config.goal_lead_s
            gx = target[0] + (px - bx) + vx * lead
            gy = target[1] + (py - by) + vy * lead
            return SlotGoal(gx, gy, vx, vy)
    return SlotGoal(px, py)
