"""Writing a campaign of `swarm experiments`: report.md and the PNG figures.

The report's numbers are computed here from the lines of runs.jsonl (which
the campaign writes as runs finish), grouped in the plan's order and sorted
by seed, so they do not depend on the order the runs finished in. Runs that
failed with an error are left out of the statistics and listed at the end.
Every file is written atomically. Formats (the tests parse them back):

    success   "k/n (p%; 95% CI lo-hi%)"            Wilson score interval
    cost      "mean ± std (median m, IQR q1-q3)"   over all runs
    capture   "mean ± std (n=k)"                    over the runs that encircled
    collisions "k/n runs, e events (kind n, ...)"  runs with any collision; events by kind
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from swarm.lab.ablation import departure_lines, variant_order
from swarm.lab.atomic import atomic_write
from swarm.lab.jobs import Campaign, Entry
from swarm.lab.plots import Bar, Panel, Series, plot_grouped_bars, plot_panels, plot_trajectories
from swarm.lab.stats import Rate, Spread, rate, spread
from swarm.lab.tables import PAPER_RESULTS, PAPER_TABLES, PERTURB, TABLE_NOTES

Row = list[dict[str, Any]]
REPORT_FILE = "report.md"


# --- formatting ---------------------------------------------------------------------
def fmt_rate(r: Rate) -> str:
    if not r.n:
        return "-"
    return f"{r.k}/{r.n} ({100 * r.p:.0f}%; 95% CI {100 * r.lo:.0f}-{100 * r.hi:.0f}%)"


def fmt_spread(s: Spread, digits: int = 1) -> str:
    if not s.n:
        return "-"
    d = digits
    return (
        f"{s.mean:.{d}f} ± {s.std:.{d}f} (median {s.median:.{d}f}, IQR {s.q1:.{d}f}-{s.q3:.{d}f})"
    )


def fmt_capture(s: Spread) -> str:
    return "-" if not s.n else f"{s.mean:.1f} ± {s.std:.1f} (n={s.n})"


def fmt_collisions(rows: Row) -> str:
    """Runs with any collision (map, AUV-AUV, dynamic obstacle, target) and all events."""
    if not rows:
        return "-"
    hit = sum(1 for r in rows if r["collisions"])
    events = sum(int(r["collisions"]) for r in rows)
    kinds: dict[str, int] = {}
    for r in rows:
        for c in r["collision_events"]:
            kinds[c["kind"]] = kinds.get(c["kind"], 0) + 1
    by_kind = ", ".join(f"{k} {n}" for k, n in sorted(kinds.items()))
    return f"{hit}/{len(rows)} runs, {events} events" + (f" ({by_kind})" if by_kind else "")


def capture_times(rows: Row) -> list[float]:
    return [r["capture_time_s"] for r in rows if r["success"] and r["capture_time_s"] is not None]


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _metric_cells(rows: Row) -> list[str]:
    return [
        fmt_rate(rate([r["success"] for r in rows])),
        fmt_spread(spread([r["travel_distance_m"] for r in rows])),
        fmt_spread(spread([r["turning_cost_rad"] for r in rows])),
        fmt_capture(spread(capture_times(rows))),
        fmt_collisions(rows),
    ]


METRIC_HEADER = [
    "success",
    "travel distance (m)",
    "turning cost (rad)",
    "capture time (s)",
    "collisions",
]


# --- grouping -----------------------------------------------------------------------
def groups(camp: Campaign, experiment: str) -> dict[tuple[Any, ...], Row]:
    """(scenario file, method, param) -> that group's completed run dicts, in seed order."""
    out: dict[tuple[Any, ...], Row] = {}
    for e in camp.entries:
        if e.experiment == experiment and not camp.failed(e):
            out.setdefault((e.job.scenario, e.job.method, e.param), []).append(camp.result(e))
    for rows in out.values():
        rows.sort(key=lambda r: r["seed"])
    return out


def _first_trace_entry(camp: Campaign, scenario: str, method: str) -> Entry | None:
    for e in camp.entries:
        if (
            e.experiment == "paper"
            and e.job.scenario == scenario
            and e.job.method == method
            and camp.trace(e) is not None
        ):
            return e
    return None


# --- the outputs ------------------------------------------------------------------
def write_outputs(camp: Campaign) -> list[Path]:
    """Write the figures and report.md into camp.out_dir; returns the files (runs.jsonl first)."""
    out = camp.out_dir
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "runs.jsonl"]
    from swarm.lab import (  # helpers
        acoustic_scale,
        acoustic_study,
        draw_study,
        goal_study,
        target_study,
    )

    sections: list[str] = [_header(camp)]
    sections_of = (
        _paper_section,
        draw_study.section,
        goal_study.section,
        target_study.section,
        _loss_latency_section,
        _scale_section,
        _assignment_section,
        _ablation_section,
        _sensed_map_section,
        acoustic_study.section,
        acoustic_scale.section,
    )
    for fn in sections_of:
        text, figs = fn(camp)
        if text:
            sections.append(text)
            files += figs
    failed = _failed_section(camp)
    if failed:
        sections.append(failed)
    files.append(atomic_write(out / REPORT_FILE, "\n\n".join(sections) + "\n"))
    camp.files = files
    return files


def _failed_entries(camp: Campaign) -> list[Entry]:
    return [e for e in camp.entries if camp.failed(e)]


def _failed_section(camp: Campaign) -> str:
    failed = _failed_entries(camp)
    if not failed:
        return ""
    rows = []
    for e in failed:
        err = camp.result(e)["error"]
        param = ", ".join(f"{k}={v}" for k, v in e.param) or "-"
        message = " ".join(err["message"].split()).replace("|", "\\|")
        rows.append(
            [
                e.experiment,
                e.job.scenario,
                e.job.method,
                str(e.job.seed),
                param,
                f"{err['type']}: {message}",
            ]
        )
    return "\n\n".join(
        [
            f"## Failed runs ({len(rows)})",
            "These runs raised an error and are left out of the statistics above; "
            "`swarm experiments --resume DIR` runs them again.",
            table(["experiment", "scenario", "method", "seed", "param", "error"], rows),
        ]
    )


def _header(camp: Campaign) -> str:

    p = PERTURB["perturb"]
    n_runs = camp.distinct_runs
    failed = {
        (e.job.scenario, e.job.method, e.job.seed, e.job.overrides, e.job.auvs)
        for e in _failed_entries(camp)
    }
    failed_line = (
        [
            f"- {len(failed)} of the {n_runs} runs failed with an error: they are left out of the "
            "statistics and listed under 'Failed runs'."
        ]
        if failed
        else []
    )
    return "\n".join(
        [
            "# Experiments: the paper's comparisons with Monte-Carlo statistics",
            "",
            f"- {camp.runs} runs per configuration, seeds {_seeds(camp)}; "
            f"{'quick' if camp.quick else 'full'} grid; {n_runs} distinct runs on "
            f"{camp.workers} worker processes in {camp.wall_s:.0f} s.",
            f"- Scenario preset `{camp.preset}` for every run but the ablation's"
            + (
                " (each rule as the paper prints it: `swarm config --preset paper`)."
                if camp.preset == "paper"
                else " (the project's method)."
            ),
            "- Each seed drives the sensor noise (target fixes, sonar), the target's and the "
            "dynamic obstacles' noise and the election timeouts, and perturbs the initial "
            f"states: every AUV's and the target's position by N(0, {p['initial_position_m']:g} m) "
            f"per axis and every bow angle by N(0, {p['initial_heading_rad']:g} rad) "
            "(scenario key `perturb`).",
            "- Success: the AUVs hold an encirclement of the target (`success` criteria of the "
            "scenario) before it reaches its goal and before the time limit. Success rates come "
            "with the Wilson score 95% interval; costs are mean ± sample standard deviation with "
            "median and inter-quartile range over all runs; capture time is over the runs that "
            "encircled. Travel distance and turning cost are summed over all AUVs, as in the "
            "paper.",
            "- The paper reports one run per method; its numbers are given beside ours.",
            "- Every run's JSON is in `runs.jsonl` (one line per experiment that uses it).",
            *failed_line,
        ]
    )


def _seeds(camp: Campaign) -> str:
    seeds = sorted({e.job.seed for e in camp.entries})
    return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])


def _paper_cell(scenario: str, method: str) -> str:

    got = PAPER_RESULTS.get((scenario, method))
    if got is None:
        return "-"
    ok, dist, turn = got
    return f"{'yes' if ok else 'no'}, {dist:.1f} m, {turn:.1f} rad"


def _ratio_cell(scenario: str, method: str, runs: Row) -> str:
    """The runs' mean distance and turning as multiples of the paper's single run."""
    got = PAPER_RESULTS.get((scenario, method))
    if got is None or not runs:
        return "-"
    _, dist, turn = got
    d = spread([r["travel_distance_m"] for r in runs]).mean
    t = spread([r["turning_cost_rad"] for r in runs]).mean
    return f"{d / dist:.2f}, {t / turn:.2f}"


def _paper_section(camp: Campaign) -> tuple[str, list[Path]]:
    from swarm.mission.scenario import load_scenario

    g = groups(camp, "paper")
    parts = ["## The paper's comparisons"]
    files: list[Path] = []
    bars: dict[tuple[str, str], Bar] = {}
    labels: list[str] = []
    all_methods: list[str] = []
    for table_name, (scenario, methods) in PAPER_TABLES.items():
        present = [m for m in methods if (scenario, m, ()) in g]
        if not present:
            continue
        loaded = load_scenario(camp.entries[0].job.path.parent / f"{scenario}.toml")
        desc = loaded.config.description
        rows = []
        for m in present:
            runs = g[(scenario, m, ())]
            rows.append(
                [m, *_metric_cells(runs), _paper_cell(scenario, m), _ratio_cell(scenario, m, runs)]
            )
            r = rate([x["success"] for x in runs])
            label = f"{table_name}\n({scenario})"
            bars[(label, m)] = Bar(100 * r.p, 100 * r.lo, 100 * r.hi, f"{r.k}/{r.n}")
            if m not in all_methods:
                all_methods.append(m)
        labels.append(f"{table_name}\n({scenario})")
        parts.append(f"### {table_name}: {scenario} ({desc})")
        parts.append(
            table(
                [
                    "method",
                    *METRIC_HEADER,
                    "paper (success, distance, turning)",
                    "mean / paper (distance, turning)",
                ],
                rows,
            )
        )
        if table_name in TABLE_NOTES:
            parts.append(TABLE_NOTES[table_name])
        figs = []
        for m in present:
            e = _first_trace_entry(camp, scenario, m)
            if e is None:
                continue
            res = camp.result(e)
            tr = camp.trace(e)
            assert tr is not None
            s = loaded.config
            name = f"traj_{scenario}_{m}.png"
            outcome = "encircled" if res["success"] else res["outcome"].replace("_", " ")
            cap = res["capture_time_s"]
            sub = (
                f"seed {res['seed']}: {outcome}"
                + (f" at {cap:.0f} s" if cap is not None else f" after {res['sim_time_s']:.0f} s")
                + f"; distance {res['travel_distance_m']:.0f} m, turning "
                f"{res['turning_cost_rad']:.1f} rad"
            )
            files.append(
                plot_trajectories(
                    tr,
                    loaded.chart,
                    camp.out_dir / name,
                    f"{table_name} scenario ({scenario}), method {m}",
                    target_goal=s.target.goal,
                    radius=s.success.radius_m,
                    subtitle=sub,
                )
            )
            figs.append(f"![{scenario} {m}]({name})")
        if figs:
            parts.append(
                "Trajectories of the first seed (circles: start, triangles: end, star: target, "
                "X: target goal, dotted circle: the encirclement radius round the target's "
                "final position; red x: an AUV's failure):\n\n" + " ".join(figs)
            )
    if bars:
        name = "success_by_method.png"
        files.append(
            plot_grouped_bars(
                labels,
                all_methods,
                bars,
                camp.out_dir / name,
                f"Encirclement success by method\n({camp.runs} seed{'s' if camp.runs != 1 else ''}"
                " each, 95% Wilson intervals)",
                "success rate (%)",
                xlabel="paper table (scenario)",
                ylim=(0, 100),
            )
        )
        parts.append(f"### Success rate by method\n\n![success by method]({name})")
    if len(parts) == 1:
        return "", []
    return "\n\n".join(parts), files


def _sweep_rows(g: dict[tuple[Any, ...], Row], key: str) -> list[tuple[float, Row]]:
    out = [(dict(p)[key], rows) for (_, _, p), rows in g.items()]
    return sorted(out, key=lambda t: t[0])


def _rate_series(
    points: list[tuple[float, Row]], label: str, scale: float = 1.0, colour: str = "tab:blue"
) -> Series:
    rs = [rate([r["success"] for r in rows]) for _, rows in points]
    return Series(
        label,
        [x * scale for x, _ in points],
        [100 * r.p for r in rs],
        [100 * r.lo for r in rs],
        [100 * r.hi for r in rs],
        colour,
    )


def _capture_series(points: list[tuple[float, Row]], label: str, scale: float = 1.0) -> Series:
    xs, ys, lo, hi = [], [], [], []
    for x, rows in points:
        s = spread(capture_times(rows))
        if s.n:
            xs.append(x * scale)
            ys.append(s.mean)
            lo.append(s.mean - s.std)
            hi.append(s.mean + s.std)
    return Series(label, xs, ys, lo, hi, "tab:green")


def _loss_latency_section(camp: Campaign) -> tuple[str, list[Path]]:
    loss = _sweep_rows(groups(camp, "loss"), "loss")
    lat = _sweep_rows(groups(camp, "latency"), "latency_s")
    if not loss and not lat:
        return "", []
    parts = [
        "## Beyond the paper: message loss and latency (table1, proposed)",
        "Loss and latency apply to every link between AUVs (state, election and heartbeat "
        "messages), not to the world's sensing and actuation links (scenario key `network`).",
    ]
    panels = []
    if loss:
        parts.append(
            table(
                ["message loss", *METRIC_HEADER],
                [[f"{100 * x:.0f}%", *_metric_cells(rows)] for x, rows in loss],
            )
        )
        panels.append(
            Panel(
                "message loss (%)",
                "success rate (%)",
                [_rate_series(loss, "success (95% CI)", 100.0)],
                "success against message loss",
                (0, 105),
            )
        )
    if lat:
        parts.append(
            table(
                ["latency", *METRIC_HEADER],
                [[f"{x:g} s", *_metric_cells(rows)] for x, rows in lat],
            )
        )
        panels.append(
            Panel(
                "one-way latency (s)",
                "success rate (%)",
                [_rate_series(lat, "success (95% CI)")],
                "success against latency",
                (0, 105),
            )
        )
    for pts, xl, sc in ((loss, "message loss (%)", 100.0), (lat, "one-way latency (s)", 1.0)):
        if pts:
            panels.append(
                Panel(
                    xl,
                    "capture time (s)",
                    [_capture_series(pts, "mean ± std of encircled runs", sc)],
                    "capture time",
                )
            )
    name = "network.png"
    f = plot_panels(panels, camp.out_dir / name, "table1, proposed: inter-AUV network faults")
    parts.append(f"![network faults]({name})")
    return "\n\n".join(parts), [f]


def _scale_section(camp: Campaign) -> tuple[str, list[Path]]:
    from swarm.lab.scaling import formation_overrides
    from swarm.mission.scenario import load_scenario

    pts = _sweep_rows(groups(camp, "scale"), "auvs")
    if not pts:
        return "", []
    base = load_scenario(camp.entries[0].job.path.parent / "table1.toml").config
    rows = []
    for n, runs in pts:
        fo = formation_overrides(int(n), base.hunting, base.success.radius_m)
        r_h = fo.get("hunting", {}).get("r_h", base.hunting.r_h)
        per_auv = spread([r["travel_distance_m"] / n for r in runs])
        sim = sum(r["sim_time_s"] for r in runs)
        wall = sum(r["wall_time_s"] for r in runs)
        speed = f"{sim / wall:.0f}x" if wall > 0 else "-"
        rows.append([f"{int(n)}", f"{r_h:g} m", *_metric_cells(runs), fmt_spread(per_auv), speed])
    parts = [
        "## Beyond the paper: number of AUVs (table1, proposed)",
        "Scaled scenarios (`swarm.lab.scaling`): the N AUVs are spread evenly on the arc the "
        "table's five sit on (radius ~205 m round the centre of the area, ~190 degrees), "
        "nudged into free water and at least 25 m apart, ids 1..N, bows at the centre. The "
        "capacity formula of paper 5.2.3, floor(2 pi (r_p + r_d + beta2 d_s) / (2 r_p + "
        "beta1 d_s)), gives 8 AUVs for the defaults (a ring of r_h = 30 m, ~23.6 m of arc per "
        "AUV). Above 8 we keep that arc per AUV: r_h = ceil(N * 23.6 m / 2 pi), the success "
        "radius follows r_h, and beta2 = (r_h - r_p - r_d) / d_s so that the formula's "
        "minimal circle is the ring and its capacity floor(2 pi r_h / (2 r_p + beta1 d_s)) "
        ">= N.",
        table(
            [
                "AUVs",
                "r_h",
                *METRIC_HEADER,
                "travel distance per AUV (m)",
                "sim speed (x real time, in the pool)",
            ],
            rows,
        ),
    ]
    xs = [int(n) for n, _ in pts]

    def per_auv(key: str, label: str, colour: str) -> Series:
        ss = [spread([r[key] / n for r in runs]) for n, runs in pts]
        return Series(
            label,
            xs,
            [s.mean for s in ss],
            [s.mean - s.std for s in ss],
            [s.mean + s.std for s in ss],
            colour,
        )

    panels = [
        Panel(
            "AUVs", "success rate (%)", [_rate_series(pts, "success (95% CI)")], "", (0, 105), xs
        ),
        Panel(
            "AUVs",
            "capture time (s)",
            [_capture_series(pts, "mean ± std of encircled runs")],
            "",
            None,
            xs,
        ),
        Panel(
            "AUVs",
            "travel distance per AUV (m)",
            [per_auv("travel_distance_m", "mean ± std", "tab:orange")],
            "",
            None,
            xs,
        ),
        Panel(
            "AUVs",
            "turning cost per AUV (rad)",
            [per_auv("turning_cost_rad", "mean ± std", "tab:purple")],
            "",
            None,
            xs,
        ),
    ]
    name = "scale.png"
    f = plot_panels(panels, camp.out_dir / name, "table1, proposed: success and cost against N")
    parts.append(f"![number of AUVs]({name})")
    return "\n\n".join(parts), [f]


def _assignment_section(camp: Campaign) -> tuple[str, list[Path]]:
    g = groups(camp, "assignment")
    if not g:
        return "", []
    rows = []
    bars: dict[tuple[str, str], Bar] = {}
    caps: dict[tuple[str, str], Bar] = {}
    scen: list[str] = []
    for (scenario, _, p), runs in sorted(
        g.items(), key=lambda kv: (kv[0][0], dict(kv[0][2])["assignment"] != "polar")
    ):
        a = dict(p)["assignment"]
        rows.append([scenario, a, *_metric_cells(runs)])
        r = rate([x["success"] for x in runs])
        bars[(scenario, a)] = Bar(100 * r.p, 100 * r.lo, 100 * r.hi, f"{r.k}/{r.n}")
        c = spread(capture_times(runs))
        if c.n:
            caps[(scenario, a)] = Bar(c.mean, c.mean - c.std, c.mean + c.std, f"n={c.n}")
        if scenario not in scen:
            scen.append(scenario)
    parts = [
        "## Beyond the paper: polar-angle against optimal assignment (proposed)",
        "`polar`: the paper's order of the AUVs by polar angle round the base point, matched "
        "to the potential points in order; `optimal`: the assignment minimising the latest "
        "arrival (scenario key `hunting.assignment`).",
        table(["scenario", "assignment", *METRIC_HEADER], rows),
    ]
    name = "assignment.png"
    f = plot_grouped_bars(
        scen,
        ["polar", "optimal"],
        bars,
        camp.out_dir / name,
        "Polar-angle vs optimal assignment\nencirclement success (95% Wilson intervals)",
        "success rate (%)",
        xlabel="scenario",
        ylim=(0, 100),
        legend_title="assignment",
    )
    files = [f]
    parts.append(f"![assignment]({name})")
    if caps:
        name2 = "assignment_capture.png"
        files.append(
            plot_grouped_bars(
                scen,
                ["polar", "optimal"],
                caps,
                camp.out_dir / name2,
                "Polar-angle vs optimal assignment\ncapture time (mean ± std, encircled runs)",
                "capture time (s)",
                xlabel="scenario",
                legend_title="assignment",
            )
        )
        parts.append(f"![assignment capture time]({name2})")
    return "\n\n".join(parts), files


def _ablation_section(camp: Campaign) -> tuple[str, list[Path]]:
    g = groups(camp, "ablation")
    if not g:
        return "", []
    order = {name: i for i, name in enumerate(variant_order())}
    rows = []
    for (scenario, _, p), runs in sorted(
        g.items(), key=lambda kv: (kv[0][0], order.get(dict(kv[0][2])["variant"], len(order)))
    ):
        rows.append([scenario, dict(p)["variant"], *_metric_cells(runs)])
    parts = [
        "## Ablation: the paper's method as printed, the project's, and each departure",
        "`paper`: the `paper` preset (each rule as printed where it can be; `swarm config"
        " --preset paper`); `project`: every key at its default; `paper + project X`: the"
        " paper preset with departure X switched back to the project's rule. Method"
        " `proposed` throughout. The departures:",
        "\n".join(departure_lines()),
        table(["scenario", "variant", *METRIC_HEADER], rows),
    ]
    return "\n\n".join(parts), []


def _sensed_map_section(camp: Campaign) -> tuple[str, list[Path]]:
    g = groups(camp, "sensed-map")
    if not g:
        return "", []
    rows = []
    for (scenario, _, p), runs in sorted(
        g.items(), key=lambda kv: dict(kv[0][2])["static_map"] != "chart"
    ):
        rows.append([scenario, dict(p)["static_map"], *_metric_cells(runs)])
    parts = [
        "## Table 8's traps from the chart or from the sonar (proposed)",
        "`chart`: every AUV plans on the whole map, behind walls included (the default);"
        " `sonar`: each AUV plans on the grid its own sonar returns have shown it, unknown"
        " water free (`sensing.static_map`), so a trap is known only once seen.",
        table(["scenario", "static map", *METRIC_HEADER], rows),
    ]
    return "\n\n".join(parts), []
