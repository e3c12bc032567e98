"""Named sets of scenario keys: `paper` runs each rule as the paper prints it.

The project's default method departs from the paper in several places (see
the README, "Where the hunting goes beyond the paper"). Each departure is a
scenario key whose help gives the paper's value; a preset is the set of those
values under one name, so a researcher reproduces the paper with one setting
(`swarm sim --preset paper`, `preset = "paper"` in a scenario file) and
switches a single departure back with `--set KEY=VALUE`.

Precedence, lowest first: the keys' defaults, the preset, the scenario file's
own keys, `--set`. A preset names keys of every section but never the
scenario's geometry, seed or method.

`departures` lists, in NOTES form, the rules a preset still cannot run as
printed and why; `swarm config --preset NAME` prints both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Departure:
    """One place where the project's default departs from the printed rule, as keys."""

    name: str  # short id, e.g. "base-point"
    paper_rule: str  # what the paper prints
    project_rule: str  # what the project does by default, and why
    paper_values: dict[str, Any]  # the keys (dotted) and values that run the printed rule


@dataclass(frozen=True)
class Preset:
    """One named set of key values, with the rules it still cannot run as printed."""

    name: str
    summary: str
    departures: tuple[Departure, ...] = ()  # each switched to the paper's values
    not_as_printed: tuple[str, ...] = ()  # NOTES form: what no key can make as printed

    @property
    def values(self) -> dict[str, Any]:
        """Every key the preset sets (dotted) and its value."""
        out: dict[str, Any] = {}
        for d in self.departures:
            out.update(d.paper_values)
        return out

    def without(self, departure: str) -> dict[str, Any]:
        """The preset's values with one departure switched back to the project's default."""
        names = [d.name for d in self.departures]
        if departure not in names:
            raise KeyError(f"no departure {departure!r} in preset {self.name}; expected {names}")
        out: dict[str, Any] = {}
        for d in self.departures:
            if d.name != departure:
                out.update(d.paper_values)
        return out

    def nested(self) -> dict[str, Any]:
        """The values as the nested tables a scenario file has."""
        return nest(self.values)


def nest(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted keys -> the nested tables of a scenario file."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        node = out
        *parents, last = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    return out


PROJECT = Preset(
    "project",
    "the project's method: every key at its default (the paper's rules plus the"
    " refinements the README lists)",
)

DEPARTURES = (
    Departure(
        "base-point",
        "P_h is the slowest AUV's earliest encounter point on the predicted track, no"
        " margin, the potential points where the polygon puts them (5.2.2)",
        "the earliest track point where every AUV reaches its own potential point 10 s"
        " before the target (slots), points moved to open water, kept across replans",
        {
            "hunting.base_point": "paper",
            "hunting.arrival_margin_s": 0.0,
            "hunting.slot_clearance_m": 0.0,
            "hunting.keep_base_point": False,
        },
    ),
    Departure(
        "ring-membership",
        "every live AUV takes a potential point",
        "AUVs that cannot reach the ring in time are left out (while three can close it)"
        " and track the target",
        {"hunting.drop_late_auvs": False},
    ),
    Departure(
        "matching",
        "AUVs and potential points matched by polar angle about the base point, the first"
        " AUV to T_1",
        "the best phase of the polar matching, and a bottleneck assignment when an AUV"
        " would be late",
        {"hunting.polar_best_shift": False, "hunting.bottleneck_if_late": False},
    ),
    Departure(
        "prediction",
        "the polynomial degree is raised while the fit error falls, and the polynomial is"
        " followed over the whole prediction",
        "degree capped at 2, a higher one only for a 50 % lower held-out error over three"
        " windows, the polynomial trusted some 15 s ahead, then constant velocity",
        {
            "hunting.prediction.max_degree": 10,
            "hunting.prediction.degree_search": "raise_while_falling",
            "hunting.prediction.degree_tolerance": 0.0,
            "hunting.prediction.window_fractions": [1.0],
            "hunting.prediction.guard_extrapolation": False,
        },
    ),
    Departure(
        "sagrrt-trigger",
        "SAGRRT searches for a guidance point whenever the obstacle sampling window flags a"
        " trap (F_a = 1)",
        "SAGRRT on a trap or a stall, and only while the straight line to the goal is"
        " blocked; guidance dropped once the goal is in sight",
        {"planner.sagrrt_trigger": "trap"},
    ),
    Departure(
        "clearance",
        "the DWA's obstacle term is the distance to collision along the trajectory, less"
        " the braking distance (Algorithm 1)",
        "the closest approach to a static obstacle along the rollout, capped at clearance_cap_m",
        {"planner.clearance_term": "distance_to_collision"},
    ),
    Departure(
        "target-fix",
        "the AUVs know the target from their own sonar and the states they share"
        " (Assumptions 2 and 4)",
        "an external fix of the target every second, as from a mothership tracker",
        {"sensing.target_fix_period_s": 0.0},
    ),
)

PAPER = Preset(
    "paper",
    "each rule as the paper prints it, where it can be run as printed",
    departures=DEPARTURES,
    not_as_printed=(
        "the degree is chosen on held-out error, not on the training error the text"
        " implies (which always falls with the degree; NOTES.md asks for the held-out"
        " check); the degree is bounded by 10 (DEGREE_GUARD) and by the samples",
        "the leader replans every hunting.period_s and when the target deviates"
        " (hunting.deviation_m, hysteresis); the paper gives no replanning rule",
        "once the target reaches the ring's centre the ring moves with it"
        " (hunting.close_in_m, goal_lead_s); the paper does not say what the ring does then",
        "before the first plan an AUV tracks the target (agent.await_plan_s); the paper"
        " starts from a plan",
        "static obstacles are known from the chart, also behind walls:"
        " sensing.static_map = 'sonar' plans on each AUV's own sonar returns instead, as"
        " the paper's AUVs would, but is not in this preset (a run costs about 3.5 times the"
        " chart's wall time); Table 8 is reported both ways",
        "admissibility keeps the project's straight-stop check, not Algorithm 1's"
        " dist > breakDist alone",
        "the target's goal is the project's choice (the paper gives none; see the Table 6 study)",
        "timings the paper does not give (agent.neighbour_stale_s, agent.target_stale_s,"
        " failures[].speed_decay_per_s, the 2 s freshness of shared sonar contacts) keep"
        " the project's values",
    ),
)

PRESETS: dict[str, Preset] = {p.name: p for p in (PROJECT, PAPER)}


def preset_named(name: str) -> Preset:
    """The preset called `name`; KeyError naming the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}") from None
