"""A mission's result as a person reads it: the table `swarm sim` and `swarm launch` print."""

from __future__ import annotations

import math
from typing import Any


def _fmt(v: Any, unit: str = "", digits: int = 1) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        return f"{v:.{digits}f}{unit}"
    return f"{v}{unit}"


def format_result_table(r: dict[str, Any]) -> str:
    """A small human-readable table of one run."""
    rows = [
        ("scenario", r["scenario"]),
        ("method", r["method"]),
        ("seed", str(r["seed"])),
        ("success", "yes" if r["success"] else f"no ({r['outcome'].replace('_', ' ')})"),
        ("capture time", _fmt(r["capture_time_s"], " s")),
        ("travel distance", _fmt(r["travel_distance_m"], " m")),
        ("turning cost", _fmt(r["turning_cost_rad"], " rad")),
        ("min separation", _fmt(r["min_separation_m"], " m")),
        ("collisions", str(r["collisions"])),
        ("failed AUVs", ", ".join(f"AUV{a}" for a in r["failed_auvs"]) or "-"),
        (
            "leaders",
            " -> ".join(f"AUV{x['leader']}(t{x['term']})@{x['t']:.1f}s" for x in r["leaders"])
            or "-",
        ),
        ("sim time", _fmt(r["sim_time_s"], " s")),
        ("wall time", _fmt(r["wall_time_s"], " s", 2)),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"  {k:<{width}}  {v}" for k, v in rows]
    for c in r["collision_events"][:5]:
        lines.append(f"  {'':<{width}}  {c['kind']} collision at {c['t']:.1f} s: {c['ids']}")
    return "\n".join(lines)
