"""Figures (matplotlib, written to PNG): trajectories of a run like the paper's Figures
12-15, and the bar and line charts of `swarm experiments`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swarm.lab.atomic import atomic_path  # noqa: E402
from swarm.mission.trace import Trace  # noqa: E402
from world.gridmap import GridMap  # noqa: E402

AUV_COLOURS = [
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
    "tab:gray",
    "navy",
    "teal",
    "maroon",
]


def draw_chart(ax: plt.Axes, chart: GridMap) -> None:
    ax.imshow(
        chart.occupied,
        origin="lower",
        cmap="Greys",
        vmin=0,
        vmax=1.4,
        extent=(0, chart.width, 0, chart.height),
        interpolation="nearest",
    )


def plot_trajectories(
    trace: Trace,
    chart: GridMap,
    path: str | Path,
    title: str,
    target_goal: tuple[float, float] | None = None,
    radius: float | None = None,
    subtitle: str = "",
) -> Path:
    """Map, obstacles, AUV paths, target path and the final formation; saved as PNG."""
    a = trace.arrays()
    fig, ax = plt.subplots(figsize=(7.2, 7.2), dpi=110)
    draw_chart(ax, chart)
    xy, alive, txy = a["auv_xy"], a["alive"], a["target_xy"]
    for i, aid in enumerate(trace.ids):
        c = AUV_COLOURS[i % len(AUV_COLOURS)]
        ax.plot(xy[:, i, 0], xy[:, i, 1], "-", color=c, lw=1.4, label=f"AUV{aid}")
        ax.plot(xy[0, i, 0], xy[0, i, 1], "o", color=c, ms=5)
        dead = np.flatnonzero(~alive[:, i])
        if dead.size:
            k = dead[0]
            ax.plot(xy[k, i, 0], xy[k, i, 1], "x", color="red", ms=10, mew=2)
        ax.plot(xy[-1, i, 0], xy[-1, i, 1], "^", color=c, ms=7, mec="k")
    ax.plot(txy[:, 0], txy[:, 1], "--", color="crimson", lw=1.6, label="target")
    ax.plot(*txy[0], "*", color="crimson", ms=12)
    ax.plot(*txy[-1], "*", color="crimson", ms=14, mec="k")
    if trace.obstacle_xy and len(trace.obstacle_xy[0]):
        ob = np.array(trace.obstacle_xy)
        for k in range(ob.shape[1]):
            ax.plot(
                ob[:, k, 0],
                ob[:, k, 1],
                ":",
                color="k",
                lw=1.2,
                label="dynamic obstacle" if k == 0 else None,
            )
    if target_goal is not None:
        ax.plot(*target_goal, "X", color="crimson", ms=11, label="target goal")
    live_last = alive[-1]
    if live_last.sum() >= 2:
        p = xy[-1][live_last]
        ang = np.arctan2(p[:, 1] - txy[-1, 1], p[:, 0] - txy[-1, 0])
        poly = p[np.argsort(ang)]
        poly = np.vstack([poly, poly[:1]])
        ax.plot(poly[:, 0], poly[:, 1], "-", color="k", lw=0.8, alpha=0.7, label="final formation")
    if radius:
        circ = plt.Circle(txy[-1], radius, fill=False, ls=":", color="crimson", alpha=0.6)
        ax.add_patch(circ)
    # Marker keys (no data): what the start, end and failure symbols mean.
    ax.plot([], [], "o", color="0.4", ms=5, label="start")
    ax.plot([], [], "^", color="0.4", ms=7, mec="k", label="end")
    if (~alive).any():
        ax.plot([], [], "x", color="red", ms=8, mew=2, label="AUV failure")
    ax.set_xlim(0, chart.width)
    ax.set_ylim(0, chart.height)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title(title + (f"\n{subtitle}" if subtitle else ""), fontsize=10)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    ax.grid(alpha=0.2)
    fig.tight_layout()
    return _save(fig, path)


# (trace, chart, title, target goal or None, target waypoints)
Point = tuple[float, float]
TrajectoryRun = tuple[Trace, GridMap, str, Point | None, Sequence[Point]]


def plot_trajectory_grid(runs: Sequence[TrajectoryRun], path: str | Path, title: str) -> Path:
    """Several runs side by side, each a small map with the AUVs' and the target's paths.

    Each run is (trace, chart, title, target goal or None, target waypoints).
    """
    ncols = min(2, len(runs))
    nrows = -(-len(runs) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 5.2 * nrows), dpi=100)
    axes = np.atleast_1d(axes).ravel()
    for ax in axes[len(runs) :]:
        ax.set_visible(False)
    for ax, (trace, chart, sub, goal, waypoints) in zip(axes, runs, strict=False):
        a = trace.arrays()
        draw_chart(ax, chart)
        xy, txy = a["auv_xy"], a["target_xy"]
        for i, aid in enumerate(trace.ids):
            c = AUV_COLOURS[i % len(AUV_COLOURS)]
            ax.plot(xy[:, i, 0], xy[:, i, 1], "-", color=c, lw=1.0, label=f"AUV{aid}")
            ax.plot(xy[-1, i, 0], xy[-1, i, 1], "^", color=c, ms=5, mec="k")
        ax.plot(txy[:, 0], txy[:, 1], "--", color="crimson", lw=1.5, label="target")
        ax.plot(*txy[0], "*", color="crimson", ms=10)
        ax.plot(*txy[-1], "*", color="crimson", ms=12, mec="k")
        if waypoints:
            w = np.asarray(waypoints, float)
            ax.plot(w[:, 0], w[:, 1], "+", color="crimson", ms=11, mew=2, label="waypoints")
        if goal is not None:
            ax.plot(*goal, "X", color="crimson", ms=9, label="target goal")
        ax.set_xlim(0, chart.width)
        ax.set_ylim(0, chart.height)
        ax.set_aspect("equal")
        ax.set_title(sub, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.2)
    axes[0].legend(loc="upper left", fontsize=6, framealpha=0.85)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


# --- experiment summaries -------------------------------------------------------------
METHOD_COLOURS = {
    "proposed": "tab:blue",
    "tracking": "tab:orange",
    "tracking-pursuit": "tab:brown",
    "dwa-tracking": "tab:red",
    "no-consensus": "tab:purple",
    "polar": "tab:blue",
    "optimal": "tab:green",
}


@dataclass(frozen=True)
class Bar:
    """One bar: a value with an optional interval (lo, hi) and a label above it."""

    value: float
    lo: float | None = None
    hi: float | None = None
    note: str = ""


def plot_grouped_bars(
    groups: Sequence[str],
    series: Sequence[str],
    bars: Mapping[tuple[str, str], Bar],
    path: str | Path,
    title: str,
    ylabel: str,
    xlabel: str = "",
    ylim: tuple[float, float] | None = None,
    legend_title: str = "method",
) -> Path:
    """Bars grouped by `groups` (x), one colour per series, interval whiskers and notes.

    Each group shows only the series it has, centred on its tick.
    """
    fig, ax = plt.subplots(figsize=(max(6.0, 1.9 * len(groups) + 2.0), 4.6), dpi=110)
    per_group = [[s for s in series if (g, s) in bars] for g in groups]
    width = 0.8 / max(1, max((len(p) for p in per_group), default=1))
    x0 = np.arange(len(groups), dtype=float)
    for k, name in enumerate(series):
        xs, vals, err_lo, err_hi, notes = [], [], [], [], []
        for g_i, g in enumerate(groups):
            b = bars.get((g, name))
            if b is None:
                continue
            here = per_group[g_i]
            xs.append(x0[g_i] + (here.index(name) - (len(here) - 1) / 2) * width)
            vals.append(b.value)
            # Clipped at 0: an interval bound may miss its value by a rounding error.
            err_lo.append(max(0.0, b.value - b.lo) if b.lo is not None else 0.0)
            err_hi.append(max(0.0, b.hi - b.value) if b.hi is not None else 0.0)
            notes.append(b.note)
        if not xs:
            continue
        colour = METHOD_COLOURS.get(name, AUV_COLOURS[k % len(AUV_COLOURS)])
        ax.bar(xs, vals, width * 0.92, color=colour, label=name, alpha=0.85)
        ax.errorbar(xs, vals, yerr=[err_lo, err_hi], fmt="none", ecolor="k", capsize=4, lw=1)
        for x, v, hi, note in zip(xs, vals, err_hi, notes, strict=True):
            if note:
                ax.annotate(
                    note,
                    (x, v + hi),
                    textcoords="offset points",
                    xytext=(0, 6),
                    ha="center",
                    fontsize=8,
                )
    ax.set_xticks(x0)
    ax.set_xticklabels(groups, fontsize=9)
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    lo, hi = ax.get_ylim() if ylim is None else ylim
    if ylim is not None:
        ax.set_yticks(np.linspace(lo, hi, 6))
    ax.set_ylim(lo, hi + 0.32 * (hi - lo))  # headroom for the notes and the legend row
    ax.legend(
        title=legend_title,
        fontsize=8,
        title_fontsize=8,
        loc="upper center",
        ncol=max(1, len(series)),
        framealpha=0.9,
    )
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


@dataclass(frozen=True)
class Series:
    """One line of a panel: y against x with an optional band (lo, hi) per point."""

    label: str
    x: Sequence[float]
    y: Sequence[float]
    lo: Sequence[float] | None = None
    hi: Sequence[float] | None = None
    colour: str = "tab:blue"
    style: str = "-"  # matplotlib line style


@dataclass(frozen=True)
class Panel:
    xlabel: str
    ylabel: str
    series: Sequence[Series]
    title: str = ""
    ylim: tuple[float, float] | None = None
    xticks: Sequence[float] | None = None
    xscale: str = "linear"  # or "log" (matplotlib's names)
    yscale: str = "linear"


def plot_panels(panels: Sequence[Panel], path: str | Path, title: str, ncols: int = 2) -> Path:
    """Line charts with error bars on a grid of panels (one figure), e.g. success against a
    sweep; unused grid cells are hidden."""
    ncols = max(1, min(ncols, len(panels)))
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.0 * ncols, 3.9 * nrows), dpi=110)
    axes = np.atleast_1d(axes).ravel()
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    for ax, p in zip(axes, panels, strict=False):
        for s in p.series:
            x = np.asarray(s.x, float)
            y = np.asarray(s.y, float)
            if s.lo is not None and s.hi is not None:
                lo = np.maximum(y - np.asarray(s.lo, float), 0.0)
                hi = np.maximum(np.asarray(s.hi, float) - y, 0.0)
                fmt = "o" + s.style
                ax.errorbar(
                    x, y, yerr=[lo, hi], fmt=fmt, color=s.colour, capsize=4, lw=1.4, label=s.label
                )
            else:
                ax.plot(x, y, "o" + s.style, color=s.colour, lw=1.4, label=s.label)
        ax.set_xlabel(p.xlabel)
        ax.set_ylabel(p.ylabel)
        ax.set_xscale(p.xscale)
        ax.set_yscale(p.yscale)
        if p.ylim is not None:
            ax.set_ylim(*p.ylim)
        if p.xticks is not None:
            ax.set_xticks(list(p.xticks), [f"{t:g}" for t in p.xticks])
            ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        if p.title:
            ax.set_title(p.title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, framealpha=0.85)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


@dataclass(frozen=True)
class Histogram:
    """One panel of `plot_histograms`: values, bin edges and the lines to mark on them."""

    title: str
    xlabel: str
    values: Sequence[float]
    bins: Sequence[float]
    marks: Sequence[tuple[float, str]] = ()  # (x, label) drawn as vertical lines


def plot_histograms(panels: Sequence[Histogram], path: str | Path, title: str) -> Path:
    """Histograms side by side (one figure), each with its marked values, e.g. a
    distribution of minimum distances beside the collision radius."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.4 * len(panels), 3.6), dpi=110)
    colours = ("tab:red", "tab:orange", "tab:purple")
    for ax, h in zip(np.atleast_1d(axes), panels, strict=True):
        vals = np.asarray([v for v in h.values if np.isfinite(v)], float)
        ax.hist(np.clip(vals, h.bins[0], h.bins[-1]), bins=list(h.bins), color="tab:blue")
        for (x, label), colour in zip(h.marks, colours, strict=False):
            ax.axvline(x, color=colour, ls="--", lw=1.2, label=label)
        ax.set_title(f"{h.title} ({len(vals)} runs)", fontsize=10)
        ax.set_xlabel(h.xlabel)
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
        if h.marks:
            ax.legend(fontsize=8, framealpha=0.85)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


def _save(fig: plt.Figure, path: str | Path) -> Path:
    """Save atomically: a figure rewritten by a resume is the old one or the new one."""
    out = Path(path)
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp)
    finally:
        plt.close(fig)
    return out
