"""The names of the hunting strategies, apart from the strategies (and numpy).

`agents.methods` checks its methods against them, and the command line lists
the methods in every parser it builds, so naming a strategy must cost nothing.
"""

from __future__ import annotations

TRACKING = "tracking"
PURSUIT = "pursuit"
CPPPEA = "cpppea"
STRATEGY_NAMES: tuple[str, ...] = (TRACKING, PURSUIT, CPPPEA)
