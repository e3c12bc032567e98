"""Improved DWA planner (paper sections 3 and 4): pure, vectorised, sans-IO.

Public API: `Planner`, `PlannerConfig`, `traditional_dwa_config`, and the input and
output types `ObstacleTrack`, `NeighbourTrack`, `Plan`, `PlanInfo`. The DWA's
scoring terms are critics (`agents.planner.critics`), chosen and ordered by
`PlannerConfig.critics`.
"""

from agents.planner.config import PlannerConfig, traditional_dwa_config
from agents.planner.planner import Planner
from agents.planner.types import NeighbourTrack, ObstacleTrack, Plan, PlanInfo

__all__ = [
    "NeighbourTrack",
    "ObstacleTrack",
    "Plan",
    "PlanInfo",
    "Planner",
    "PlannerConfig",
    "traditional_dwa_config",
]
