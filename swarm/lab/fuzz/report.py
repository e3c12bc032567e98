"""What a fuzz campaign found: contacts by cause, the worst scenarios, the closest approaches.

Every contact of a run carries its cause (`cause` of each collision event,
swarm.sim.runner): what touched what, who closed on whom, and whether the AUV
knew the other body was there. The report sorts each contact into one class:

- `AUV-caused`: the AUV was moving towards the other body at contact and knew
  of it (sonar, messages, the chart): the planner's failure, the goal is none;
- `avoidable target contact`: the target touched an AUV that was alive, had
  the target's estimate and a free direction away from it;
- `not caused`: any other contact with rock, an AUV, a hull or a mover;
- `target contact`: the target touched an AUV that could not have moved away.

Scenarios are ranked by their worst contact (in that order, then by the
relative speed of the contact), each with the command that replays it.
`summary.json` holds the same counts for scripts.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from swarm.lab.atomic import atomic_write

WHATS = ("auv-rock", "auv-auv", "auv-hull", "auv-obstacle", "target-auv")
CLASSES = ("AUV-caused", "avoidable target contact", "not caused", "target contact")
SEVERITY = {c: len(CLASSES) - i for i, c in enumerate(CLASSES)}  # AUV-caused is worst
WORST_LISTED = 20
R_D_M = 4.0  # planner.r_d_m's default: two AUVs closer than R_d have collided (paper 4.1)
BODY_M = 1.0  # the metrics' auv_radius_m and target_radius_m: hulls touch at 2 m
# (run key, label, axis, the distances marked on its histogram)
DISTANCES = (
    (
        "min_separation_m",
        "AUV to AUV",
        "centre to centre (m)",
        ((2 * BODY_M, "hulls touch"), (R_D_M, "R_d: a collision")),
    ),
    (
        "min_obstacle_distance_m",
        "AUV to mover",
        "centre to the mover's edge (m)",
        ((BODY_M, "contact"),),
    ),
    ("min_target_distance_m", "AUV to target", "centre to centre (m)", ((2 * BODY_M, "contact"),)),
    ("min_rock_clearance_m", "AUV to rock", "centre to rock (m)", ((BODY_M, "contact"),)),
)


def contact_class(cause: dict[str, Any]) -> str:
    """The class of one contact (see the module's docstring)."""
    if cause["what"] == "target-auv":
        return "avoidable target contact" if cause.get("avoidable") else "target contact"
    return "AUV-caused" if cause.get("auv_caused") else "not caused"


def contacts(record: dict[str, Any]) -> list[dict[str, Any]]:
    """A run's contacts, each its event's time and ids with the cause and its class."""
    out = []
    for ev in record.get("collision_events", []):
        cause = ev.get("cause")
        if cause is None:
            continue
        out.append({"t": ev["t"], "kind": ev["kind"], **cause, "class": contact_class(cause)})
    return out


def worst_contact(record: dict[str, Any]) -> dict[str, Any] | None:
    """The run's worst contact: the most severe class, then the fastest."""
    found = contacts(record)
    if not found:
        return None
    return max(found, key=_rank_key)


def summarise(records: Sequence[dict[str, Any]], out: Path) -> dict[str, Any]:
    """The counts of a campaign (what summary.json holds)."""
    ok = [r for r in records if r.get("status") == "ok"]
    by_what: dict[str, Counter[str]] = {w: Counter() for w in WHATS}
    scenarios_with: Counter[str] = Counter()
    for r in ok:
        seen = set()
        for c in contacts(r):
            by_what[c["what"]][c["class"]] += 1
            by_what[c["what"]]["total"] += 1
            by_what[c["what"]]["auv_moving"] += bool(c.get("auv_moving"))
            seen.add(c["class"])
        scenarios_with.update(seen)
    worst = [(r, c) for r in ok if (c := worst_contact(r)) is not None]
    ranked = sorted(worst, key=lambda rc: _rank_key(rc[1]), reverse=True)
    outcomes = Counter(r["outcome"] for r in ok)
    return {
        "runs": len(records),
        "ok": len(ok),
        "failed": len(records) - len(ok),
        "outcomes": dict(outcomes),
        "encircled_by_channel": _rate_by(ok, "channel"),
        "encircled_by_map": _rate_by(ok, "map"),
        "contacts": {w: dict(c) for w, c in by_what.items()},
        "contacts_by_class": {k: sum(c[k] for c in by_what.values()) for k in CLASSES},
        "scenarios_by_class": {k: scenarios_with[k] for k in CLASSES},
        "min_distances": {key: _quantiles(ok, key, marks[-1][0]) for key, _, _, marks in DISTANCES},
        "worst": [_worst_row(r, c, out) for r, c in ranked[:WORST_LISTED]],
    }


def _rank_key(c: dict[str, Any]) -> tuple[int, float]:
    return SEVERITY[c["class"]], c.get("rel_speed_mps") or 0.0


def _rate_by(records: Sequence[dict[str, Any]], key: str) -> dict[str, list[int]]:
    """{value: [encircled, runs]} over the records' `key`."""
    out: dict[str, list[int]] = {}
    for r in records:
        row = out.setdefault(str(r[key]), [0, 0])
        row[0] += bool(r["success"])
        row[1] += 1
    return dict(sorted(out.items()))


def _quantiles(
    records: Sequence[dict[str, Any]], key: str, floor: float
) -> dict[str, float | int] | None:
    vals = np.asarray([r[key] for r in records if r.get(key) is not None], float)
    if not len(vals):
        return None
    q = np.quantile(vals, [0.0, 0.01, 0.05, 0.5])
    return {
        "runs": int(len(vals)),
        "min": round(float(q[0]), 3),
        "p1": round(float(q[1]), 3),
        "p5": round(float(q[2]), 3),
        "median": round(float(q[3]), 3),
        "below": int((vals < floor).sum()),
    }


def _worst_row(r: dict[str, Any], c: dict[str, Any], out: Path) -> dict[str, Any]:
    from swarm.lab.fuzz.campaign import replay_command

    return {
        "name": r["name"],
        "class": c["class"],
        "what": c["what"],
        "t": c["t"],
        "auv": c.get("auv"),
        "other": c.get("other"),
        "rel_speed_mps": c.get("rel_speed_mps"),
        "closer": c.get("closer"),
        "ttc_1s_before_s": c.get("ttc_1s_before_s"),
        "in_sonar_before": c.get("in_sonar_before"),
        "known_by": c.get("known_by"),
        "draw": f"{r['map']}, {r['auvs']} AUVs, {r['behaviour']}, {r['movers']} movers, "
        f"failures {r['failures']}, {r['channel']}",
        "replay": replay_command(out, r),
    }


def report_text(summary: dict[str, Any], seed: int) -> str:
    """report.md: what a person reads."""
    s = summary
    lines = [
        f"# Fuzz campaign: seed {seed}, {s['runs']} scenarios",
        "",
        f"{s['ok']} runs finished, {s['failed']} raised. Outcomes: "
        + ", ".join(f"{k} {v}" for k, v in sorted(s["outcomes"].items()))
        + ".",
        "",
        "## Contacts by cause",
        "",
        "An AUV caused a contact when it moved towards the other body at contact and knew"
        " of it (sonar, messages, chart); a target contact was avoidable when the AUV was"
        " alive, had the target's estimate and a free direction away from it.",
        "",
        "| contact | total | AUV moving | AUV-caused / avoidable | not caused / unavoidable |",
        "|---|---|---|---|---|",
    ]
    for what in WHATS:
        c = s["contacts"][what]
        bad = c.get("avoidable target contact" if what == "target-auv" else "AUV-caused", 0)
        good = c.get("target contact" if what == "target-auv" else "not caused", 0)
        lines.append(
            f"| {what} | {c.get('total', 0)} | {c.get('auv_moving', 0)} | {bad} | {good} |"
        )
    by = s["scenarios_by_class"]
    lines += [
        "",
        "Scenarios with at least one: " + ", ".join(f"{k} {by[k]}" for k in CLASSES) + ".",
        "",
        "## Encircled, by channel and by map",
        "",
        "| channel | encircled | | map | encircled |",
        "|---|---|---|---|---|",
    ]
    chans = list(s["encircled_by_channel"].items())
    maps = list(s["encircled_by_map"].items())
    for i in range(max(len(chans), len(maps))):
        a = f"{chans[i][0]} | {chans[i][1][0]}/{chans[i][1][1]}" if i < len(chans) else " | "
        b = f"{maps[i][0]} | {maps[i][1][0]}/{maps[i][1][1]}" if i < len(maps) else " | "
        lines.append(f"| {a} | | {b} |")
    lines += [
        "",
        "## Closest approaches",
        "",
        f"Each run's minimum over its live AUVs (`min_distances.png`). Two AUVs closer than"
        f" R_d = {R_D_M:g} m have collided (paper 4.1; their hulls touch at"
        f" {2 * BODY_M:g} m), and the planner keeps R_d plus a margin. The last column counts"
        " the runs below R_d for AUV to AUV, and below contact for the others.",
        "",
        "| distance | runs | min | 1 % | 5 % | median | runs below |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, label, *_ in DISTANCES:
        q = s["min_distances"][key]
        if q is None:
            lines.append(f"| {label} | 0 | | | | | |")
            continue
        lines.append(
            f"| {label} | {q['runs']} | {q['min']:.2f} | {q['p1']:.2f} | {q['p5']:.2f} |"
            f" {q['median']:.2f} | {q['below']} |"
        )
    lines += ["", "## The worst scenarios", ""]
    if not s["worst"]:
        lines.append("No contact in any run.")
    for i, w in enumerate(s["worst"], 1):
        ttc = w["ttc_1s_before_s"]
        lines += [
            f"{i}. **{w['name']}** ({w['draw']}): {w['class']}, {w['what']} at"
            f" t = {w['t']:.1f} s, AUV {w['auv']} and {w['other']}, relative speed"
            f" {w['rel_speed_mps']} m/s, closing: {w['closer']}, time to contact 1 s before:"
            f" {'-' if ttc is None else f'{ttc:.2f} s'}, in sonar 1 s before:"
            f" {w['in_sonar_before']}, known by: {', '.join(w['known_by'] or []) or 'nothing'}",
            f"   `{w['replay']}`",
        ]
    return "\n".join(lines) + "\n"


def write_report(out: Path, spec: Any, records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """summary.json, report.md and min_distances.png in `out`; the summary."""
    from swarm.lab.plots import Histogram, plot_histograms

    summary = summarise(records, out)
    atomic_write(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    atomic_write(out / "report.md", report_text(summary, spec.seed))
    ok = [r for r in records if r.get("status") == "ok"]
    bins = list(np.arange(0.0, 30.5, 1.0))
    plot_histograms(
        [
            Histogram(label, axis, [r[key] for r in ok if r.get(key) is not None], bins, marks)
            for key, label, axis, marks in DISTANCES
        ],
        out / "min_distances.png",
        f"Closest approach per run, fuzz seed {spec.seed} (values past 30 m in the last bin)",
    )
    return summary
