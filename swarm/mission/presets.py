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
        "P_h is the slowest AUV's earliest encounter point on the predicted track (5.2.2)",
        "the earliest track point where every AUV reaches its own potential point in time"
        " (slots), kept across replans while the track passes near it",
        {"hunting.base_point": "paper", "hunting.keep_base_point": False},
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
)

PRESETS: dict[str, Preset] = {p.name: p for p in (PROJECT, PAPER)}


def preset_named(name: str) -> Preset:
    """The preset called `name`; KeyError naming the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}") from None
