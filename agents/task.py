"""The swarm's task state: what the leader decides and replicates.

Consensus treats it as an opaque payload stamped with (term, version); the
hunting code fills it in. Plain tuples of floats and ints only, so the wire
codec can encode and validate it like every other message.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskState:
    """The leader's hunting plan at one moment."""

    t: float = 0.0  # sim time the plan was made (s)
    target_xy: tuple[float, float] = (0.0, 0.0)  # target estimate when planned (m)
    target_heading: float = 0.0  # target heading at the base point (rad)
    base_point: tuple[float, float] = (0.0, 0.0)  # intercept base point P_h (m)
    radius: float = 0.0  # encirclement radius r_h (m)
    points: tuple[tuple[float, float], ...] = ()  # potential points T_i (m)
    assignment: tuple[tuple[int, int], ...] = ()  # (auv_id, index into points)
    track: tuple[tuple[float, float, float], ...] = ()  # predicted target (t, x, y)
    live: tuple[int, ...] = ()  # AUV ids the plan counted as alive
    reason: str = ""  # why this plan was made: initial, deviation, failure, periodic

    def point_for(self, auv_id: int) -> tuple[float, float] | None:
        """The potential point assigned to `auv_id`, if any."""
        for aid, idx in self.assignment:
            if aid == auv_id and 0 <= idx < len(self.points):
                return self.points[idx]
        return None
