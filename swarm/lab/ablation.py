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


# Choices neither preset's rule decides, each measured against the paper preset: the
# alternative to P_h over the interceptors, a late AUV's least-late point placing it
# (swarm config --preset paper, "not as printed"). And the strictest reading of "P_h
# defined once" (hunting.hold_base_point).
ALTERNATIVES: dict[str, dict[str, Any]] = {
    "P_h least-late": {"hunting.late_base_point": "least-late"},
    "P_h held": {"hunting.hold_base_point": True},
}


def variant_name(departure: str) -> str:
    return f"paper + project {departure}"


def stricter_name(assumption: str) -> str:
    return f"paper + {assumption}"


def alternative_name(choice: str) -> str:
    return f"paper, {choice}"


def variants() -> list[tuple[str, dict[str, Any]]]:
    """(name, scenario overrides) of every variant, in report order."""
    out: list[tuple[str, dict[str, Any]]] = [
        (PAPER_VARIANT, nest(PAPER.values)),
        (PROJECT_VARIANT, {}),
    ]
    for d in PAPER.departures:
        out.append((variant_name(d.name), nest(PAPER.without(d.name))))
    for a in PAPER.stricter:
        out.append((stricter_name(a.name), nest(PAPER.with_stricter(a.name))))
    for name, values in ALTERNATIVES.items():
        out.append((alternative_name(name), nest({**PAPER.values, **values})))
    return out


def variant_order() -> list[str]:
    return [name for name, _ in variants()]


def departure_lines() -> list[str]:
    """One line per departure: what the project does instead of the printed rule."""
    out = [f"- `{d.name}`: {d.project_rule} (paper: {d.paper_rule})" for d in PAPER.departures]
    out += [
        f"- `{a.name}` (stricter than the paper, off in both presets): {a.stricter_rule}"
        f" (paper: {a.paper_reading})"
        for a in PAPER.stricter
    ]
    out += [
        f"- `{alternative_name(n)}`: the paper preset with"
        f" {', '.join(f'{k} = {v!r}' for k, v in vals.items())}"
        for n, vals in ALTERNATIVES.items()
    ]
    return out
