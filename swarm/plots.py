"""Figures: trajectories of a run like the paper's Figures 12-15 (matplotlib, written to PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swarm.trace import Trace  # noqa: E402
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
    ax.set_xlim(0, chart.width)
    ax.set_ylim(0, chart.height)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title(title + (f"\n{subtitle}" if subtitle else ""), fontsize=10)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    ax.grid(alpha=0.2)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
