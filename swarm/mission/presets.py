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

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Preset:
    """One named set of key values, with the rules it still cannot run as printed."""

    name: str
    summary: str
    values: dict[str, Any] = field(default_factory=dict)  # dotted key -> value
    departures: tuple[str, ...] = ()

    def nested(self) -> dict[str, Any]:
        """The values as the nested tables a scenario file has."""
        out: dict[str, Any] = {}
        for key, value in self.values.items():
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

PAPER = Preset(
    "paper",
    "each rule as the paper prints it, where it can be run as printed",
    values={
        "hunting.base_point": "paper",
        "hunting.keep_base_point": False,
        "sensing.target_fix_period_s": 0.0,
    },
    departures=(),
)

PRESETS: dict[str, Preset] = {p.name: p for p in (PROJECT, PAPER)}


def preset_named(name: str) -> Preset:
    """The preset called `name`; KeyError naming the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}") from None
