"""`python -m swarm.lab.mapgen`: write the maps of `world.mapgen` as text files, with previews.

The maps themselves are pure descriptions in `world.mapgen`; this module is
only the file writing and the PNG previews (start points, target tracks,
dynamic obstacles), so the world package never touches a disk.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from world.mapgen import MAP_COMMENTS, MAP_OF_SCENARIO, MAPS, SCENARIO_POINTS, map_text


def write_maps(out: Path) -> list[Path]:
    """Every map as configs/maps/NAME.txt (or under `out`)."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in MAPS:
        path = out / f"{name}.txt"
        path.write_text(map_text(name))
        written.append(path)
    return written


def write_previews(out: Path) -> list[Path]:
    """One PNG per map with the scenarios designed around it drawn on top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for map_name, builder in MAPS.items():
        chart = builder()
        fig, ax = plt.subplots(figsize=(8, 8))
        ax.imshow(
            chart.occupied, origin="lower", cmap="Greys", extent=(0, chart.width, 0, chart.height)
        )
        colours = iter(["tab:blue", "tab:orange", "tab:green"])
        for scen, pts in SCENARIO_POINTS.items():
            if MAP_OF_SCENARIO[scen] != map_name or scen == "table3":
                continue
            col = next(colours)
            for k, (ax_, ay_, bow) in enumerate(pts.auvs):
                ax.plot(ax_, ay_, "o", color=col)
                ax.arrow(ax_, ay_, 15 * np.cos(bow), 15 * np.sin(bow), color=col, width=0.8)
                ax.annotate(f"{k + 1}", (ax_ + 4, ay_ + 4), color=col)
                ax.add_patch(plt.Circle((ax_, ay_), 25, fill=False, color=col, ls=":"))
            tx, ty, _ = pts.target
            ax.plot(tx, ty, "*", color=col, ms=14, label=f"{scen} target -> goal")
            ax.plot([tx, pts.goal[0]], [ty, pts.goal[1]], "--", color=col)
            ax.plot(*pts.goal, "X", color=col, ms=12)
            for ox, oy, ob in pts.obstacles:
                ax.add_patch(plt.Circle((ox, oy), 5, color="tab:red"))
                ax.arrow(ox, oy, 30 * np.cos(ob), 30 * np.sin(ob), color="tab:red", width=0.8)
        ax.set_xlim(0, chart.width)
        ax.set_ylim(0, chart.height)
        ax.set_title(f"{map_name}: {MAP_COMMENTS[map_name]}")
        ax.legend(loc="upper left")
        ax.grid(alpha=0.3)
        path = out / f"{map_name}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m swarm.lab.mapgen",
        description="Write the scenario maps (text grids) and, optionally, PNG previews.",
    )
    ap.add_argument("--out", default="configs/maps", help="directory for the .txt maps")
    ap.add_argument("--preview", default="", help="directory for PNG previews (none if empty)")
    args = ap.parse_args(argv)
    for path in write_maps(Path(args.out)):
        print(f"wrote {path}")
    if args.preview:
        for path in write_previews(Path(args.preview)):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
