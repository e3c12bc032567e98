"""`swarm experiments --experiments table6-goal`: the paper's Table 6 over the target's goal.

The paper's Table 5 scenario (leader and one random AUV fail, target as fast as
the AUVs) does not give the target's goal point, and whether any method can
encircle a target as fast as the hunters depends on how far away that goal is:
it decides how long the hunters have. configs/table5.toml puts it 235 m along
the target's initial bow. This experiment runs Table 6's two methods on that
scenario with the goal at each of `Grid.goal_distances_m` along the same bow
line (scenario key `target.goal_distance_m`), every other key unchanged, so a
reader can see which readings of the paper let which method succeed. The
target's behaviour is the same for every method and distance.

The campaign machinery is the other experiments' (jobs, runs.jsonl, --resume);
this module gives the jobs' overrides and the report's section.
"""

from __future__ import annotations

import math
from pathlib import Path
from statistics import median
from typing import TYPE_CHECKING, Any

from swarm.lab.stats import rate, spread
from swarm.lab.tables import PAPER_RESULTS, PAPER_TABLES

if TYPE_CHECKING:  # swarm.lab.jobs plans this experiment with the functions here
    from swarm.lab.jobs import Campaign

EXPERIMENT = "table6-goal"
SCENARIO, METHODS = PAPER_TABLES["Table 6"]  # table5; no-consensus, proposed
PARAM = "goal_distance_m"
COLOURS = {"no-consensus": "tab:orange", "proposed": "tab:blue"}


def overrides(distance_m: float) -> dict[str, Any]:
    """The scenario overrides that put the target's goal `distance_m` along its bow."""
    return {"target": {"goal_distance_m": float(distance_m)}}


def _escape_time(rows: list[dict[str, Any]]) -> str:
    """Median simulated time at which the target reached its goal, over the runs it did."""
    ts = [r["sim_time_s"] for r in rows if r["outcome"] == "target_escaped"]
    return f"{median(ts):.0f} s (n={len(ts)})" if ts else "-"


def section(camp: Campaign) -> tuple[str, list[Path]]:
    """The report's section for this experiment (empty when the campaign has none)."""
    from swarm.lab.plots import Panel, Series, plot_panels
    from swarm.lab.report import METRIC_HEADER, _metric_cells, groups, table
    from swarm.mission.scenario import load_scenario

    g = groups(camp, EXPERIMENT)
    if not g:
        return "", []
    by_d: dict[float, dict[str, list[dict[str, Any]]]] = {}
    for (_, method, param), rows in g.items():
        by_d.setdefault(float(dict(param)[PARAM]), {})[method] = rows
    path = camp.entries[0].job.path.parent / f"{SCENARIO}.toml"
    base = load_scenario(path).config.target
    cells: list[list[str]] = []
    for d in sorted(by_d):
        goal = load_scenario(path, overrides(d)).config.target.goal
        for m in METHODS:
            if m in by_d[d]:
                runs = by_d[d][m]
                cells.append(
                    [
                        f"{d:g} m",
                        f"{goal[0]:.0f}, {goal[1]:.0f}",
                        m,
                        *_metric_cells(runs),
                        _escape_time(runs),
                    ]
                )
    chosen = math.hypot(base.goal[0] - base.x, base.goal[1] - base.y)
    edge = _edge_distance(base.x, base.y, base.heading, load_scenario(path).chart)
    paper = ", ".join(
        f"{m} {'yes' if PAPER_RESULTS[(SCENARIO, m)][0] else 'no'} "
        f"{PAPER_RESULTS[(SCENARIO, m)][1]:.1f} m {PAPER_RESULTS[(SCENARIO, m)][2]:.1f} rad"
        for m in METHODS
    )
    parts = [
        f"## Table 6 over the target's goal ({SCENARIO}, target at {base.max_speed:g} m/s)",
        "The paper does not give the target's goal. Here it lies at each distance along "
        f"the target's initial bow from ({base.x:g}, {base.y:g}), heading {base.heading:g} rad "
        f"(scenario key `target.goal_distance_m`; the map edge is {edge:.1f} m away; "
        f"configs/{SCENARIO}.toml uses {chosen:.0f} m)."
        " Everything else is the scenario's, for both methods. 'target at goal' is the "
        "median time at which the target reached its goal in the runs it did. "
        f"The paper (one run): {paper}.",
        table(["goal distance", "goal (x, y)", "method", *METRIC_HEADER, "target at goal"], cells),
    ]
    series = []
    for m in METHODS:
        pts = [(d, by_d[d][m]) for d in sorted(by_d) if m in by_d[d]]
        rs = [rate([r["success"] for r in rows]) for _, rows in pts]
        series.append(
            Series(
                m,
                [d for d, _ in pts],
                [100 * r.p for r in rs],
                [100 * r.lo for r in rs],
                [100 * r.hi for r in rs],
                COLOURS.get(m, "tab:gray"),
            )
        )
    dist = []
    for m in METHODS:
        pts = [(d, spread([r["travel_distance_m"] for r in by_d[d][m]])) for d in sorted(by_d)]
        pts = [(d, s) for d, s in pts if s.n]
        dist.append(
            Series(
                m,
                [d for d, _ in pts],
                [s.mean for _, s in pts],
                [s.mean - s.std for _, s in pts],
                [s.mean + s.std for _, s in pts],
                COLOURS.get(m, "tab:gray"),
            )
        )
    name = "table6_goal.png"
    fig = plot_panels(
        [
            Panel("target's goal distance (m)", "success rate (%)", series, "success", (0, 105)),
            Panel("target's goal distance (m)", "travel distance (m)", dist, "travel distance"),
        ],
        camp.out_dir / name,
        f"{SCENARIO}: Table 6's methods against the target's goal distance",
    )
    parts.append(f"![Table 6 over the goal distance]({name})")
    parts.append(_paper_distance_note(by_d))
    return "\n\n".join(parts), [fig]


def goal_for_distance(points: list[tuple[float, float]], want: float) -> float | None:
    """The goal distance at which the mean travel distance is `want`, by linear
    interpolation between neighbouring (goal distance, mean travel) points; None
    outside their range."""
    for (d0, m0), (d1, m1) in zip(points, points[1:], strict=False):
        if min(m0, m1) <= want <= max(m0, m1) and m0 != m1:
            return d0 + (d1 - d0) * (want - m0) / (m1 - m0)
    return None


def _paper_distance_note(by_d: dict[float, dict[str, list[dict[str, Any]]]]) -> str:
    """Where each method's mean travel distance equals the paper's Table 6 figure."""
    said = []
    for m in METHODS:
        pts = [
            (d, spread([r["travel_distance_m"] for r in by_d[d][m]]).mean)
            for d in sorted(by_d)
            if m in by_d[d]
        ]
        want = PAPER_RESULTS[(SCENARIO, m)][1]
        d = goal_for_distance(pts, want)
        if d is not None:
            said.append(
                f"{m}'s mean travel distance equals the paper's {want:.1f} m at a goal "
                f"{d:.0f} m along the bow"
            )
        elif pts:
            lo, hi = min(p[1] for p in pts), max(p[1] for p in pts)
            said.append(
                f"{m}'s mean travel distance ({lo:.0f}-{hi:.0f} m over these goals) "
                f"never reaches the paper's {want:.1f} m"
            )
    return (
        "Against the paper's distances (linear interpolation of the means): "
        + "; ".join(said)
        + "."
    )


def _edge_distance(x: float, y: float, heading: float, chart: Any) -> float:
    """How far along `heading` from (x, y) the map ends (to 0.1 m)."""
    d = 0.0
    while bool(chart.inside(x + (d + 0.1) * math.cos(heading), y + (d + 0.1) * math.sin(heading))):
        d += 0.1
    return d
