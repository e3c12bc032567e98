"""The ablation: the paper's method as printed, the project's, and each departure alone.

Every departure of the project's default from the printed rules is a named set
of keys (`swarm.mission.presets`). The ablation runs the paper's scenarios
with the `paper` preset, with the project's defaults, and with the paper preset
but one departure switched back to the project's rule, so each departure's
contribution is a measured difference against the paper's method.
"""

from __future__ import annotations

from typing import Any

from swarm.mission.presets import PAPER, nest

ABLATION_SCENARIOS = ("table1", "table3", "table5", "table5_2kn", "table7")
ABLATION_METHOD = "proposed"
PAPER_VARIANT = "paper"
PROJECT_VARIANT = "project"


def variant_name(departure: str) -> str:
    return f"paper + project {departure}"


def variants() -> list[tuple[str, dict[str, Any]]]:
    """(name, scenario overrides) of every variant, in report order."""
    out: list[tuple[str, dict[str, Any]]] = [
        (PAPER_VARIANT, nest(PAPER.values)),
        (PROJECT_VARIANT, {}),
    ]
    for d in PAPER.departures:
        out.append((variant_name(d.name), nest(PAPER.without(d.name))))
    return out


def variant_order() -> list[str]:
    return [name for name, _ in variants()]


def departure_lines() -> list[str]:
    """One line per departure: what the project does instead of the printed rule."""
    return [f"- `{d.name}`: {d.project_rule} (paper: {d.paper_rule})" for d in PAPER.departures]
