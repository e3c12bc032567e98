"""`swarm experiments --experiments table6-draw`: the paper's Table 6 by failure draw.

The paper fails "the leader AUV and a randomly selected AUV" in one run, so its
Table 6 shows one draw. Which AUV the draw picks decides what is left to hunt
with: in configs/table5.toml (a 4 kn target) only a few AUVs can reach a ring
before the target reaches its goal, and a draw that kills one of them leaves
neither method a ring to close, whatever the consensus does. This experiment
fixes the second failing AUV (scenario key `failures[1].who`, an AUV id instead
of "random") and runs Table 6's two methods for each possible second AUV, at
4 kn (table5) and 2 kn (table5_2kn), beside the random draw of the paper
experiment, which the report also splits by the AUV it drew, and then by the pair
of AUVs that failed (`pair_rows`): whatever draw or leader brought it about, which
two are gone is what leaves a ring within reach or not.

Two things a fixed draw cannot avoid, both counted in the report: in a seed where
the fixed AUV is the leader at the first failure, it fails then and the second
failure finds no one ("draw not possible"; those runs are left out of the draw's
figures); and where it has become the new leader by the second failure, the new
leader fails too (the random draw never picks the leader in office).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarm.lab.tables import PAPER_TABLES
from swarm.mission.paths import CONFIGS

if TYPE_CHECKING:  # swarm.lab.jobs plans this experiment with the functions here
    from swarm.lab.jobs import Campaign

EXPERIMENT = "table6-draw"
PARAM = "second_auv"
METHODS = PAPER_TABLES["Table 6"][1]  # no-consensus, proposed
SCENARIOS = (PAPER_TABLES["Table 6"][0], PAPER_TABLES["Table 6, 2 kn target"][0])
RANDOM = "random"


def _scenario_file(scenario: str) -> dict[str, Any]:
    return tomllib.loads((CONFIGS / f"{scenario}.toml").read_text())


def second_auvs(scenario: str) -> tuple[int, ...]:
    """Every AUV id of the scenario: each one a possible second failure."""
    return tuple(sorted(int(a["id"]) for a in _scenario_file(scenario)["auvs"]))


def overrides(scenario: str, second: int) -> dict[str, Any]:
    """The scenario's failures with the random one fixed to AUV `second`.

    A scenario file's `failures` is one list, which an override replaces whole, so
    the override restates the file's failures with the random one's `who` set.
    """
    failures = [dict(f) for f in _scenario_file(scenario).get("failures", [])]
    randoms = [f for f in failures if f.get("who") == RANDOM]
    if len(randoms) != 1:
        raise ValueError(f"{scenario}: expected one failure with who = 'random'")
    randoms[0]["who"] = str(second)
    return {"failures": failures}


def drew(run: dict[str, Any], second: int) -> bool:
    """Whether the run failed AUV `second` after another AUV (the leader) failed."""
    failed = list(run.get("failed_auvs", []))
    return second in failed[1:]


def _leader_at(run: dict[str, Any], t: float) -> int | None:
    """The leader in office at time t, from the run's leader changes."""
    out = None
    for change in run.get("leaders", []):
        if change["t"] <= t:
            out = change["leader"]
    return out


def second_failure_s(scenario: str) -> float:
    """When the scenario's random failure is due."""
    return next(
        float(f["at_s"]) for f in _scenario_file(scenario)["failures"] if f.get("who") == RANDOM
    )


def _by_victim(runs: list[dict[str, Any]]) -> str:
    """The random draw's runs split by the AUV drawn: 'AUVj k/n' per victim."""
    per: dict[int, list[bool]] = {}
    for r in runs:
        failed = list(r.get("failed_auvs", []))
        if len(failed) >= 2:
            per.setdefault(int(failed[1]), []).append(bool(r["success"]))
    return ", ".join(f"AUV{v} {sum(ok)}/{len(ok)}" for v, ok in sorted(per.items())) or "-"


def pair_rows(runs_by_method: dict[str, list[dict[str, Any]]]) -> list[list[str]]:
    """Success by the pair of AUVs that failed, over every run given (each method's).

    Which two AUVs are gone is what decides whether a ring can still be closed in
    time, whichever draw or leader brought it about; runs with another number of
    failed AUVs (a draw not possible, or a new leader that failed too) are left out.
    """
    per: dict[tuple[int, ...], dict[str, list[bool]]] = {}
    for m, runs in runs_by_method.items():
        for r in runs:
            failed = tuple(sorted(int(a) for a in r.get("failed_auvs", [])))
            if len(failed) == 2:
                per.setdefault(failed, {}).setdefault(m, []).append(bool(r["success"]))
    rows = []
    for pair, by_m in sorted(per.items()):
        cells = []
        for m in runs_by_method:
            ok = by_m.get(m, [])
            cells.append(f"{sum(ok)}/{len(ok)}" if ok else "-")
        rows.append(["AUV" + " + AUV".join(str(a) for a in pair), *cells])
    return rows


def section(camp: Campaign) -> tuple[str, list[Path]]:
    """The report's section for this experiment (empty when the campaign has none)."""
    from swarm.lab.report import METRIC_HEADER, _metric_cells, groups, table

    g = groups(camp, EXPERIMENT)
    if not g:
        return "", []
    paper = groups(camp, "paper")
    parts = [
        "## Table 6 by failure draw",
        "The leader fails at 20 s and a second AUV at 25 s. `random` is the paper"
        " experiment's draw (a random live AUV other than the leader in office), split by"
        " the AUV it drew (successes/runs); `AUVj` fixes the second failure to AUV j"
        " (`failures[1].who = 'j'`). A fixed draw is not possible in a seed where AUV j is"
        " the leader at 20 s (it fails first and the second failure finds no one): those"
        " runs are left out of its figures and counted under 'draw possible'. 'j led at"
        " 25 s' counts the runs where AUV j had been elected the new leader, so that"
        " the new leader failed too.",
    ]
    for scenario in SCENARIOS:
        rows: list[list[str]] = []
        t2 = second_failure_s(scenario) if any(k[0] == scenario for k in g) else 0.0
        for m in METHODS:
            rnd = paper.get((scenario, m, ()))
            if rnd:
                n = len(rnd)
                rows.append([RANDOM, m, *_metric_cells(rnd), f"{n}/{n}", "-", _by_victim(rnd)])
        for j in second_auvs(scenario):
            for m in METHODS:
                runs = g.get((scenario, m, ((PARAM, j),)))
                if not runs:
                    continue
                kept = [x for x in runs if drew(x, j)]
                led = sum(1 for x in kept if _leader_at(x, t2) == j)
                cells = _metric_cells(kept) if kept else ["-"] * len(METRIC_HEADER)
                rows.append([f"AUV{j}", m, *cells, f"{len(kept)}/{len(runs)}", str(led), "-"])
        if rows:
            parts.append(f"### {scenario}")
            parts.append(
                table(
                    [
                        "second AUV",
                        "method",
                        *METRIC_HEADER,
                        "draw possible",
                        "j led at 25 s",
                        "by AUV drawn",
                    ],
                    rows,
                )
            )
            every = {
                m: [r for k, runs in g.items() if k[:2] == (scenario, m) for r in runs]
                + list(paper.get((scenario, m, ()), []))
                for m in METHODS
            }
            parts.append(
                "By the pair that failed (the leader and the second AUV), over every run"
                " above with two AUVs failed: success/runs."
            )
            parts.append(table(["failed", *METHODS], pair_rows(every)))
    return "\n\n".join(parts), []
