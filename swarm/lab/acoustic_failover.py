"""Leader failover in the acoustic campaign's hunts: how long a swarm is without a leader.

A scenario whose `[[failures]]` fail the leader (Table 5's, at 20 s) measures it in
every run: from the failure to the first leader elected after it (the run's `leaders`
list). Over the frame protocol the time is also counted in cycles (`comms.cycle_s`)
against the bound the consensus promises: a new leader within the election timeout
(`comms.election_cycles_max` cycles) plus two cycles, one for the votes to come back
and one for a frame lost on the way.
"""

from __future__ import annotations

from functools import cache
from statistics import median
from typing import Any

from swarm.mission.comms import CommsSection
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario

SPARE_CYCLES = 2.0  # the bound: election timeout + this many cycles


@cache
def leader_failure_s(scenario: str) -> float | None:
    """When `scenario` fails its leader (the first such failure), or None."""
    failures = load_scenario(CONFIGS / f"{scenario}.toml").config.failures
    times = [f.at_s for f in failures if f.who == "leader"]
    return min(times) if times else None


def failover_s(result: dict[str, Any], failed_at: float) -> float | None:
    """Seconds from the leader's failure to the next leader's election; None if none."""
    after = [e["t"] for e in result.get("leaders", []) if e["t"] > failed_at and e["leader"]]
    return min(after) - failed_at if after else None


def _cell(vals: list[float], digits: int = 1) -> str:
    return f"{median(vals):.{digits}f} / {max(vals):.{digits}f}" if vals else "-"


def failover_rows(
    by: dict[tuple[str, str, str, str], list[dict[str, Any]]],
    present: list[tuple[str, str, str]],
    scenarios: tuple[str, ...],
) -> list[list[str]]:
    """One row per (scenario with a leader failure, channel): the runs' failover."""
    cells = []
    for scenario in scenarios:
        at = leader_failure_s(scenario)
        if at is None:
            continue
        for modem, mac, proto in present:
            rows = by.get((scenario, modem, mac, proto))
            if not rows:
                continue
            secs, cycles, within = [], [], 0
            missing = 0
            bound = None
            for r in rows:
                f = failover_s(r, at)
                if f is None:
                    missing += 1
                    continue
                secs.append(f)
                c = r.get("comms", {})
                cycle = c.get("cycle_s")
                if cycle:
                    cycles.append(f / cycle)
                    most = c.get("election_cycles_max", CommsSection().election_cycles_max)
                    bound = float(most) + SPARE_CYCLES
                    within += f / cycle <= bound + 1e-9
            cells.append(
                [
                    scenario,
                    modem,
                    "-" if modem == "ideal" else mac,
                    "-" if modem == "ideal" else proto,
                    str(len(secs)) + (f" ({missing} none)" if missing else ""),
                    _cell(secs),
                    _cell(cycles, 2),
                    "-" if bound is None else f"{within}/{len(cycles)} within {bound:g}",
                ]
            )
    return cells


HEADER = [
    "scenario",
    "modem",
    "MAC",
    "protocol",
    "failovers",
    "failover (s): median / max",
    "in cycles: median / max",
    "within the election timeout + 2 cycles",
]
