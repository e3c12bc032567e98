"""The hunting methods compared in the paper, by name.

A method is a combination of a strategy (where each AUV wants to go: the
name of an `agents.hunting.strategy` object, which the agent builds), a
planner preset (improved or traditional DWA) and whether the swarm re-elects
a leader after a failure. Choosing one is a config value or `--method NAME`;
all share the same agent code.
"""

from __future__ import annotations

from dataclasses import dataclass

from agents.hunting.names import STRATEGY_NAMES

PLANNERS = ("improved", "traditional")


@dataclass(frozen=True)
class Method:
    name: str
    strategy: str  # "tracking"/"pursuit": steer at the target; "cpppea": the leader's points
    planner: str  # "improved" | "traditional"
    reelect: bool  # elect a new leader after the leader fails
    help: str

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGY_NAMES:
            raise ValueError(
                f"method {self.name!r}: unknown strategy {self.strategy!r}; "
                f"choose from {', '.join(STRATEGY_NAMES)}"
            )
        if self.planner not in PLANNERS:
            raise ValueError(
                f"method {self.name!r}: unknown planner {self.planner!r}; "
                f"choose from {', '.join(PLANNERS)}"
            )


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "proposed",
            "cpppea",
            "improved",
            True,
            "the paper's method: CPPPEA hunting (prediction, base point, polygon potential"
            " points) planned by an elected leader, improved DWA with SAGRRT/DAGRRT and the"
            " avoid-right rule",
        ),
        Method(
            "tracking",
            "tracking",
            "improved",
            True,
            "tracking hunting with station-keeping: every AUV steers at the target's current"
            " position until agent.standoff_m away, then holds there (improved DWA; stronger"
            " than the paper's baseline)",
        ),
        Method(
            "tracking-pursuit",
            "pursuit",
            "improved",
            True,
            "the paper's tracking hunting (Figures 12a/13a): every AUV pursues the target's"
            " current position at speed and keeps pursuing, no standoff (improved DWA)",
        ),
        Method(
            "dwa-tracking",
            "tracking",
            "traditional",
            True,
            "tracking hunting with the traditional DWA (one-cycle window, no sampling window,"
            " no RRT guidance, no avoid-right rule): the Table 8 baseline",
        ),
        Method(
            "no-consensus",
            "cpppea",
            "improved",
            False,
            "CPPPEA without the consistency algorithm: after the leader fails no new leader is"
            " elected and followers keep the assignment they had (the Table 6 baseline)",
        ),
    )
}


def get_method(name: str) -> Method:
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; choose from {', '.join(METHODS)}") from None
