"""`swarm experiments --experiments acoustic-scale`: larger swarms through the water.

Table 1 scaled to more AUVs (`swarm.lab.scaling`), on the ideal links and on the
`unet-1024` modem with the frame protocol under TDMA. A TDMA cycle has one slot per
node, so it grows with the swarm: every AUV speaks once per cycle, the plan crosses
in the leader's frames only, and every timing of consensus is counted in cycles. The
section shows what that does: the cycle's length, the age of the plan and of the
neighbours' states the agents act on, and the hunt's outcome beside the ideal links
on the same seeds. Safety is checked on every run: no collision, and never two
leaders in one term. The largest sizes are slow to simulate (a 50-AUV run takes
minutes), so each size has its own number of seeds (`Grid.acoustic_scale`).
"""

from __future__ import annotations

from statistics import median
from typing import TYPE_CHECKING, Any

from swarm.lab import acoustic_study

if TYPE_CHECKING:
    from swarm.lab.jobs import Campaign

EXPERIMENT = "acoustic-scale"
SCENARIO = "table1"
METHOD = "proposed"
IDEAL = ("ideal", "none", "messages")
CHANNEL = ("unet-1024", "tdma", "frames")
CHANNELS = (IDEAL, CHANNEL)
# The success goal against the ideal links' rate, by swarm size (issue 31).
GOALS = {10: 0.8}


def overrides(channel: tuple[str, str, str]) -> dict[str, Any]:
    """The scenario overrides of a (modem, MAC, protocol) channel: the acoustic study's."""
    return acoustic_study.overrides(*channel)


def param(auvs: int, channel: tuple[str, str, str]) -> dict[str, Any]:
    modem, mac, protocol = channel
    return {"auvs": auvs, "modem": modem, "mac": mac, "protocol": protocol}


def leader_conflicts(result: dict[str, Any]) -> int:
    """Terms in which the run saw more than one leader (Raft's election safety)."""
    by_term: dict[int, set[int]] = {}
    for e in result.get("leaders", []):
        if e.get("leader") is not None:
            by_term.setdefault(int(e["term"]), set()).add(int(e["leader"]))
    return sum(1 for ids in by_term.values() if len(ids) > 1)


def _median(vals: list[float]) -> str:
    return f"{median(vals):.1f}" if vals else "-"


def _age(rows: list[dict[str, Any]], key: str) -> list[float]:
    out = []
    for r in rows:
        v = r.get("comms", {}).get("age", {}).get(key)
        if isinstance(v, (int, float)):
            out.append(float(v))
    return out


def section(camp: Campaign) -> tuple[str, list]:
    """The report's section (empty when the campaign has none)."""
    from swarm.lab.report import groups, table

    g = groups(camp, EXPERIMENT)
    if not g:
        return "", []
    by: dict[tuple[int, tuple[str, str, str]], list[dict[str, Any]]] = {}
    for (_, _, p), rows in g.items():
        d = dict(p)
        by[(int(d["auvs"]), (d["modem"], d["mac"], d["protocol"]))] = rows
    cells = []
    for n in sorted({k[0] for k in by}):
        ideal = {r["seed"]: r for r in by.get((n, IDEAL), [])}
        for channel in CHANNELS:
            rows = by.get((n, channel))
            if not rows:
                continue
            ok = sum(bool(r["success"]) for r in rows)
            paired = [r for r in rows if r["seed"] in ideal]
            ok_ideal = sum(bool(ideal[r["seed"]]["success"]) for r in paired)
            if channel == IDEAL or not paired:
                versus, goal = "-", "-"
            else:
                ratio = sum(bool(r["success"]) for r in paired) / ok_ideal if ok_ideal else None
                versus = "-" if ratio is None else f"{100 * ratio:.0f}%"
                g_n = GOALS.get(n)
                goal = (
                    "-"
                    if g_n is None
                    else f">= {100 * g_n:.0f}%"
                    + (" met" if ratio is not None and ratio >= g_n else " not met")
                )
            cycle = [float(r["comms"]["cycle_s"]) for r in rows if "cycle_s" in r.get("comms", {})]
            caps = [float(r["capture_time_s"]) for r in rows if r.get("capture_time_s")]
            cells.append(
                [
                    str(n),
                    channel[0] if channel == IDEAL else "/".join(channel),
                    f"{ok}/{len(rows)}",
                    f"{ok_ideal}/{len(paired)}" if channel != IDEAL else "-",
                    versus,
                    goal,
                    _median(caps),
                    str(sum(int(r.get("collisions", 0)) for r in rows)),
                    str(sum(leader_conflicts(r) for r in rows)),
                    _median(cycle),
                    _median(_age(rows, "neighbour_mean_s")),
                    _median(_age(rows, "plan_mean_s")),
                    _median(_age(rows, "target_mean_s")),
                ]
            )
    header = [
        "AUVs",
        "channel",
        "success",
        "ideal, same seeds",
        "of the ideal rate",
        "goal",
        "capture time, median (s)",
        "collisions",
        "terms with two leaders",
        "TDMA cycle (s)",
        "neighbour age, median of means (s)",
        "plan age (s)",
        "target age (s)",
    ]
    text = "\n\n".join(
        [
            "## Larger swarms through the water (acoustic-scale)",
            f"`{SCENARIO}` scaled to each size, with `{METHOD}`, on the ideal links and on"
            f" {'/'.join(CHANNEL)}: one slot per node, so the cycle grows with the swarm and"
            " with it every age the agents act on. 'terms with two leaders' counts terms in"
            " which two AUVs led (Raft's election safety: always 0).",
            table(header, cells),
        ]
    )
    return text, []
