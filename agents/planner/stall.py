"""Stagnation detector: too little progress towards the goal over a time window.

Plain DWA stops or circles in front of concave obstacles; this is how the
planner (and a test) notices. Progress is the drop in distance to the goal
between the start of the window and now; a goal that jumps restarts the window.
"""

from __future__ import annotations

import math
from collections import deque


class StallDetector:
    """Fed (now, distance to goal, goal) every cycle; says whether progress stalled."""

    def __init__(self, window_s: float, progress_m: float, goal_jump_m: float) -> None:
        self.window_s = window_s
        self.progress_m = progress_m
        self.goal_jump_m = goal_jump_m
        self._hist: deque[tuple[float, float]] = deque()
        self._goal: tuple[float, float] | None = None
        self.stalled = False

    def reset(self) -> None:
        """Forget the history (e.g. after a new guidance plan)."""
        self._hist.clear()
        self.stalled = False

    def update(self, now: float, dist: float, goal: tuple[float, float]) -> bool:
        """Record one cycle; returns True while stalled."""
        if self._goal is not None and math.dist(goal, self._goal) > self.goal_jump_m:
            self._hist.clear()
        self._goal = goal
        self._hist.append((now, dist))
        horizon = now - self.window_s
        while len(self._hist) >= 2 and self._hist[1][0] <= horizon:
            self._hist.popleft()
        t0, d0 = self._hist[0]
        self.stalled = (now - t0 >= self.window_s) and (d0 - dist < self.progress_m)
        return self.stalled
