"""`swarm experiments --experiments targets`: the hunt against every target behaviour.

The paper's target heads straight for one goal, which a polynomial fit of its
track predicts well. An enemy AUV need not. This experiment runs Tables 1 and 3
(the paper's open-water scenarios) with the target under each behaviour of
`target.behaviour.kind`, the proposed method against tracking, over the seeds,
and measures the leader's prediction on the live track (`swarm.sim.probe`):
every 5 s the observations the current leader holds are fitted by the
polynomial predictor the leader uses, by constant velocity, and by the adaptive
choice between them (`hunting.prediction.predictor = "adaptive"`), and each
prediction 5-60 s ahead is scored against where the target then truly was.
The hunt itself always runs with the leader's default (polynomial) predictor;
the other two are scored on the same observations.

Each behaviour keeps its defaults (zigzag 30 deg / 60 s, evasive 100 m /
120 deg / gain 2, random-walk 20 s legs of 45 deg std). The waypoints are a
dog-leg from the target's start to its goal: the points a third and two
thirds of the way along, pushed `DOGLEG_M` to either side (less if that lands
near rock), then the goal, where the target stops as it would at its goal.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from world.target_behaviours import BEHAVIOURS

if TYPE_CHECKING:  # swarm.lab.jobs plans this experiment with the functions here
    from swarm.lab.jobs import Campaign

EXPERIMENT = "targets"
SCENARIOS = ("table1", "table3")
METHODS = ("proposed", "tracking")
KINDS = BEHAVIOURS
PARAM = "behaviour"
DOGLEG_M = 60.0
REPORT_HORIZONS_S = (10.0, 30.0, 60.0)
PREDICTOR_LABELS = {
    "polynomial": "polynomial (the leader's)",
    "constant_velocity": "constant velocity",
    "adaptive": "adaptive",
}
PREDICTOR_COLOURS = {
    "polynomial": "tab:blue",
    "constant_velocity": "tab:orange",
    "adaptive": "tab:green",
}


@cache
def dogleg(scenario: str) -> tuple[tuple[float, float], ...]:
    """The waypoints of `scenario`'s target: a dog-leg from its start to its goal."""
    loaded = load_scenario(CONFIGS / f"{scenario}.toml")
    t, chart = loaded.config.target, loaded.chart
    (x0, y0), (x1, y1) = (t.x, t.y), t.goal
    d = math.hypot(x1 - x0, y1 - y0)
    nx, ny = -(y1 - y0) / d, (x1 - x0) / d
    points = []
    for frac, side in ((1 / 3, 1.0), (2 / 3, -1.0)):
        bx, by = x0 + frac * (x1 - x0), y0 + frac * (y1 - y0)
        for off in (DOGLEG_M, 0.75 * DOGLEG_M, 0.5 * DOGLEG_M, 0.25 * DOGLEG_M, 0.0):
            px, py = bx + side * off * nx, by + side * off * ny
            if bool(chart.inside(px, py)) and float(chart.clearance_at(px, py)) >= 10.0:
                break
        points.append((round(px, 1), round(py, 1)))
    points.append((float(x1), float(y1)))
    return tuple(points)


def overrides(scenario: str, kind: str) -> dict[str, Any]:
    """The scenario overrides of one behaviour (`goal` is the scenario as it is)."""
    if kind == "goal":
        return {}
    behaviour: dict[str, Any] = {"kind": kind}
    if kind == "waypoints":
        behaviour["waypoints"] = {"points": [list(p) for p in dogleg(scenario)]}
    return {"target": {"behaviour": behaviour}}


def _pooled(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Per predictor, the RMSE at each horizon over all the runs' predictions."""
    preds = [r["prediction"] for r in rows if r.get("prediction")]
    if not preds:
        return None
    horizons = preds[0]["horizons_s"]
    n = [sum(p["n"][k] for p in preds) for k in range(len(horizons))]
    rmse = {
        name: [
            math.sqrt(sum(p["sse"][name][k] for p in preds) / n[k]) if n[k] else None
            for k in range(len(horizons))
        ]
        for name in preds[0]["sse"]
    }
    chose = {
        c: sum(p["adaptive_chose"].get(c, 0) for p in preds)
        for c in ("polynomial", "constant_velocity")
    }
    return {"horizons_s": horizons, "n": n, "rmse": rmse, "chose": chose}


def _at(pooled: dict[str, Any], name: str, h: float) -> float | None:
    k = pooled["horizons_s"].index(h)
    return pooled["rmse"][name][k]


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.1f}"


def losses(pooled: dict[str, Any]) -> list[float]:
    """Reported horizons at which the polynomial's RMSE is above constant velocity's."""
    out = []
    for h in REPORT_HORIZONS_S:
        p, c = _at(pooled, "polynomial", h), _at(pooled, "constant_velocity", h)
        if p is not None and c is not None and p > c:
            out.append(h)
    return out


def section(camp: Campaign) -> tuple[str, list[Path]]:
    """The report's section for this experiment (empty when the campaign has none)."""
    from swarm.lab.plots import Panel, Series, plot_panels, plot_trajectory_grid
    from swarm.lab.report import METRIC_HEADER, _metric_cells, groups, table

    g = groups(camp, EXPERIMENT)
    if not g:
        return "", []
    by: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for (scenario, method, param), rows in g.items():
        by[(scenario, dict(param)[PARAM], method)] = rows
    scenarios = [s for s in SCENARIOS if any(k[0] == s for k in by)]
    kinds = [k for k in KINDS if any(key[1] == k for key in by)]
    outcome_rows = []
    for s in scenarios:
        for k in kinds:
            for m in METHODS:
                rows = by.get((s, k, m))
                if rows:
                    esc = sum(1 for r in rows if r["outcome"] == "target_escaped")
                    outcome_rows.append([s, k, m, *_metric_cells(rows), f"{esc}/{len(rows)}"])
    hs = REPORT_HORIZONS_S
    pred_rows = []
    pooled_of: dict[tuple[str, str], dict[str, Any]] = {}
    for k in kinds:
        for m in METHODS:
            rows = [r for s in scenarios for r in by.get((s, k, m), [])]
            pooled = _pooled(rows)
            if pooled is None:
                continue
            pooled_of[(k, m)] = pooled
            cells = [" / ".join(_fmt(_at(pooled, p, h)) for p in PREDICTOR_LABELS) for h in hs]
            n = [pooled["n"][pooled["horizons_s"].index(h)] for h in hs]
            ch = pooled["chose"]
            share = ch["constant_velocity"] / max(1, ch["polynomial"] + ch["constant_velocity"])
            pred_rows.append([k, m, *cells, " / ".join(map(str, n)), f"{100 * share:.0f}%"])
    parts = [
        "## The hunt against each target behaviour (targets)",
        f"`swarm experiments --experiments targets --runs {camp.runs}`: "
        + ", ".join(scenarios)
        + " with the target under each `target.behaviour.kind` ("
        + ", ".join(f"`{k}`" for k in kinds)
        + "), methods "
        + " and ".join(f"`{m}`" for m in METHODS)
        + f", {camp.runs} seed{'s' if camp.runs != 1 else ''} each. Every behaviour keeps "
        "its defaults; the waypoints are a dog-leg from the target's start to its goal "
        "(" + "; ".join(f"{s}: {dogleg(s)}" for s in scenarios) + "). 'target escaped': "
        "runs in which the target reached its goal (or its last waypoint) first; "
        "random-walk has no goal and can only be caught or time out.",
        table(
            ["scenario", "behaviour", "method", *METRIC_HEADER, "target escaped"],
            outcome_rows,
        ),
        "### The leader's prediction on the live track",
        "Every 5 s the observations the current leader holds are fitted by the leader's "
        "polynomial predictor, by constant velocity and by the adaptive choice between them "
        "(fit quality on the last 15 s decides; `hunting.prediction.predictor = "
        '"adaptive"`), and each prediction is scored against the true target position '
        "h seconds later while the run lasts (`swarm.sim.probe`). RMSE in metres, pooled "
        "over both scenarios and all seeds, cells 'polynomial / constant velocity / "
        "adaptive'; n is the number of scored predictions at 10 / 30 / 60 s (fewer at long "
        "horizons: a run that ends early scores no prediction past its end). The hunt "
        "always ran on the polynomial; 'adaptive chose CV' is how often the adaptive "
        "choice would have taken the straight line.",
        table(
            [
                "behaviour",
                "method",
                *(f"RMSE {h:g} s (m)" for h in hs),
                "n",
                "adaptive chose CV",
            ],
            pred_rows,
        ),
    ]
    parts.append(_failures_note(pooled_of))
    files: list[Path] = []
    panels = []
    for k in kinds:
        series = []
        for m in METHODS:
            pooled = pooled_of.get((k, m))
            if pooled is None:
                continue
            for name, label in PREDICTOR_LABELS.items():
                pts = [
                    (h, v)
                    for h, v in zip(pooled["horizons_s"], pooled["rmse"][name], strict=True)
                    if v is not None
                ]
                series.append(
                    Series(
                        f"{m}: {label}",
                        [h for h, _ in pts],
                        [v for _, v in pts],
                        colour=PREDICTOR_COLOURS[name],
                        style="-" if m == METHODS[0] else "--",
                    )
                )
        panels.append(Panel("horizon (s)", "RMSE (m)", series, k))
    name = "targets_prediction_error.png"
    files.append(
        plot_panels(
            panels,
            camp.out_dir / name,
            "The leader's prediction error against horizon, per target behaviour\n"
            "(live track, pooled over scenarios and seeds; solid: proposed, dashed: tracking)",
            ncols=3,
        )
    )
    parts.append(f"![prediction error against horizon]({name})")
    figs = []
    for k in kinds:
        runs = []
        for s in scenarios:
            loaded = load_scenario(CONFIGS / f"{s}.toml", overrides(s, k))
            for m in METHODS:
                e = _first_traced(camp, s, k, m)
                if e is None:
                    continue
                res, tr = camp.result(e), camp.trace(e)
                outcome = "encircled" if res["success"] else res["outcome"].replace("_", " ")
                cap = res["capture_time_s"]
                end = res["sim_time_s"]
                when = f" at {cap:.0f} s" if cap is not None else f" after {end:.0f} s"
                runs.append(
                    (
                        tr,
                        loaded.chart,
                        f"{s}, {m}: seed {res['seed']} {outcome}{when}",
                        loaded.config.target.goal if k != "random-walk" else None,
                        loaded.config.target.behaviour.waypoints.points,
                    )
                )
        if runs:
            name = f"targets_traj_{k}.png"
            files.append(plot_trajectory_grid(runs, camp.out_dir / name, f"Target behaviour '{k}'"))
            figs.append(f"![{k}]({name})")
    if figs:
        parts.append(
            "Trajectories of the first seed, one figure per behaviour (dashed red: the "
            "target; X: its goal; +: waypoints):\n\n" + " ".join(figs)
        )
    return "\n\n".join(parts), files


def _failures_note(pooled_of: dict[tuple[str, str], dict[str, Any]]) -> str:
    """Where the polynomial predicts worse than a straight line, said in words."""
    lost = []
    for (k, m), pooled in pooled_of.items():
        hs = losses(pooled)
        if hs:
            worst = max(
                hs,
                key=lambda h: (
                    (_at(pooled, "polynomial", h) or 0) - (_at(pooled, "constant_velocity", h) or 0)
                ),
            )
            p, c = _at(pooled, "polynomial", worst), _at(pooled, "constant_velocity", worst)
            lost.append(
                f"`{k}` with {m} at {', '.join(f'{h:g}' for h in hs)} s "
                f"(worst at {worst:g} s: {p:.1f} m against {c:.1f} m)"
            )
    horizons = ", ".join(f"{h:g}" for h in REPORT_HORIZONS_S)
    if not lost:
        return (
            "**Where prediction fails.** The polynomial is at least as good as constant "
            f"velocity on every behaviour at {horizons} s here."
        )
    return (
        "**Where prediction fails.** At the reported horizons the leader's polynomial "
        "predicts worse than constant velocity on: " + "; ".join(lost) + ". A target that "
        "turns bends its recent track, and a curved fit carries that bend on into a future "
        "in which the target may turn the other way; a straight line is wrong too, but can "
        "be wrong by less. The adaptive column shows how much of the gap choosing by fit "
        "quality recovers; the figure gives every horizon from 5 to 60 s."
    )


def _first_traced(camp: Campaign, scenario: str, kind: str, method: str) -> Any:
    for e in camp.entries:
        if (
            e.experiment == EXPERIMENT
            and e.job.scenario == scenario
            and e.job.method == method
            and dict(e.param).get(PARAM) == kind
            and not camp.failed(e)
            and camp.trace(e) is not None
        ):
            return e
    return None
