"""`swarm experiments --experiments acoustic`: the swarm's protocols through the water.

The paper's Tables 1, 3, 5 (2 kn) and 7, with the proposed method, over every
shipped modem (`world.modems.PROFILES`), beside the `ideal` links, with two
protocols. The baseline ('messages', every MAC) is today's LAN protocol unchanged:
about 100 kbps offered for five AUVs, where a modem carries 80 to 5,000 bps. The
acoustic protocol ('frames', TDMA and ALOHA; `agents.comms.link`) sends one small
frame per AUV per cycle. The report sets each channel against the ideal links on
the same seeds (`GOALS`: the success the frame protocol must keep).

The campaign machinery is the other experiments' (jobs, runs.jsonl, --resume);
this module gives the jobs' overrides and the report's section.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from statistics import mean
from typing import TYPE_CHECKING, Any

from agents.comms import MAC_NAMES
from swarm.lab.stats import rate
from world.modems import PROFILES

if TYPE_CHECKING:  # swarm.lab.jobs plans this experiment with the functions here
    from swarm.lab.jobs import Campaign

EXPERIMENT = "acoustic"
SCENARIOS = ("table1", "table3", "table5_2kn", "table7")
METHOD = "proposed"
IDEAL = "ideal"
MAC_COLOURS = {"none": "tab:red", "aloha": "tab:orange", "tdma": "tab:blue"}
FRAME_COLOURS = {"tdma": "tab:purple", "aloha": "tab:brown"}


FRAME_MACS = ("tdma", "aloha")  # the frame protocol paces one frame a cycle; no MAC collides


def channels(
    chosen: tuple[tuple[str, str, str], ...] | None = None,
) -> list[tuple[str, str, str]]:
    """(modem, MAC, protocol): the ideal links once, every profile under every MAC with
    today's messages (the channel's baseline), then with the frame protocol."""
    if chosen is not None:
        return list(chosen)
    return [
        (IDEAL, "none", "messages"),
        *((m, mac, "messages") for m in PROFILES for mac in MAC_NAMES),
        *((m, mac, "frames") for m in PROFILES for mac in FRAME_MACS),
    ]


def overrides(modem: str, mac: str, protocol: str = "messages") -> dict[str, Any]:
    if modem == IDEAL:
        return {}
    return {"comms": {"modem": modem, "mac": mac, "protocol": protocol}}


def bit_rate(modem: str) -> float | None:
    return None if modem == IDEAL else PROFILES[modem].bit_rate_bps


def _mean_of(rows: list[dict[str, Any]], *path: str) -> float | None:
    vals = []
    for r in rows:
        v: Any = r.get("comms")
        for p in path:
            v = v.get(p) if isinstance(v, dict) else None
        if isinstance(v, (int, float)):
            vals.append(float(v))
    return mean(vals) if vals else None


def _fmt(v: float | None, digits: int = 1, scale: float = 1.0) -> str:
    return "-" if v is None else f"{v * scale:.{digits}f}"


def _losses(rows: list[dict[str, Any]]) -> str:
    """Frames lost at addressed receivers, by cause, and messages dropped at full queues."""
    causes = ("collision", "half_duplex", "noise", "range")
    totals = {c: 0 for c in causes}
    overflow = 0
    delivered = 0
    for r in rows:
        t = r.get("comms", {}).get("total", {})
        for c in causes:
            totals[c] += t.get(f"frames_lost_{c}", 0)
        overflow += t.get("queue_overflow_messages", 0)
        delivered += t.get("frames_delivered", 0)
    lost = ", ".join(f"{c} {totals[c]}" for c in causes if totals[c])
    n = max(len(rows), 1)
    return f"{delivered / n:.0f} ok; {lost or 'none'}; overflow {overflow / n:.0f} msgs"


def _key(p: dict[str, Any]) -> tuple[str, str, str]:
    return p["modem"], p["mac"], p.get("protocol", "messages")


def section(camp: Campaign) -> tuple[str, list[Path]]:
    """The report's section for this experiment (empty when the campaign has none)."""
    from swarm.lab.report import METRIC_HEADER, _metric_cells, groups, table

    g = groups(camp, EXPERIMENT)
    if not g:
        return "", []
    by: dict[tuple[str, str, str, str], list[dict[str, Any]]] = {}
    for (scenario, _, param), rows in g.items():
        by[(scenario, *_key(dict(param)))] = rows
    present = sorted({k[1:] for k in by}, key=lambda c: (c[0] != IDEAL, c[2], c[0], c[1]))
    cells = []
    for scenario in SCENARIOS:
        for modem, mac, proto in present:
            rows = by.get((scenario, modem, mac, proto))
            if not rows:
                continue
            cells.append(
                [
                    scenario,
                    modem,
                    "-" if modem == IDEAL else f"{bit_rate(modem):g}",
                    "-" if modem == IDEAL else mac,
                    "-" if modem == IDEAL else proto,
                    *_metric_cells(rows),
                    _fmt(_mean_of(rows, "total", "offered_bps"), 2, 1e-3),
                    _fmt(_mean_of(rows, "total", "carried_bps"), 2, 1e-3),
                    _fmt(_mean_of(rows, "utilisation"), 0, 100.0),
                    _losses(rows) if modem != IDEAL else "-",
                    _fmt(_mean_of(rows, "age", "neighbour_mean_s"), 2),
                    _fmt(_mean_of(rows, "age", "plan_mean_s"), 1),
                    _fmt(_mean_of(rows, "age", "target_mean_s"), 1),
                ]
            )
    header = [
        "scenario",
        "modem",
        "bit/s",
        "MAC",
        "protocol",
        *METRIC_HEADER,
        "offered kbps",
        "carried kbps",
        "utilisation %",
        "frames per run at addressed receivers",
        "neighbour age (s)",
        "plan age (s)",
        "target age (s)",
    ]
    parts = [
        "## The swarm through the water (acoustic channel)",
        "The proposed method over each modem profile (`comms.modem`) and MAC (`comms.mac`),"
        " beside the ideal links, with two protocols (`comms.protocol`): 'messages' is"
        " today's LAN protocol unchanged (10 Hz heartbeats carrying the whole plan, 2 Hz"
        " states), each message cut into the modem's frames, the channel's baseline;"
        " 'frames' is the acoustic protocol (one authenticated binary frame per AUV per"
        " cycle, consensus timed in cycles, the target fix from a surface node in its own"
        " slot). 'offered' is what the agents hand their modems, 'carried' the payload that"
        " left them; 'utilisation' the share of time the water carried at least one frame."
        " Frames lost are counted at the receivers they were addressed to, by cause;"
        " 'overflow' is messages dropped whole at a full transmit queue. Ages are the mean"
        " age of the neighbour states, the plan and the target estimate the live agents act"
        " on (sampled every 0.7 s).",
        table(header, cells),
        *_goals(by, present),
        *_failovers(by, present),
    ]
    figs = _figures(camp, by)
    parts += [f"![{alt}]({p.name})" for alt, p in figs]
    return "\n\n".join(parts), [p for _, p in figs]


def _failovers(
    by: dict[tuple[str, str, str, str], list[dict[str, Any]]],
    present: list[tuple[str, str, str]],
) -> list[str]:
    from swarm.lab.acoustic_failover import HEADER, failover_rows
    from swarm.lab.report import table

    cells = failover_rows(by, present, SCENARIOS)
    if not cells:
        return []
    return [
        "### Leader failover in the hunts",
        "Where the scenario fails the leader (Table 5's, at 20 s), the time from the failure"
        " to the next leader's election, per channel; over the frame protocol also in TDMA"
        " cycles, against the election timeout plus two cycles.",
        table(HEADER, cells),
    ]


# The success goal of each modem's frame protocol against the ideal links' rate.
GOALS = {"unet-1024": 0.9, "nano-640": 0.8}


def _goals(
    by: dict[tuple[str, str, str, str], list[dict[str, Any]]],
    present: list[tuple[str, str, str]],
) -> list[str]:
    """Each channel against the ideal links on the same seeds: success, collisions the
    ideal links do not have, frame sizes and the carried rate against the channel's share."""
    from swarm.lab.report import table

    ideal = {
        (sc, r["seed"]): r for sc in SCENARIOS for r in by.get((sc, IDEAL, "none", "messages"), [])
    }
    if not ideal:
        return []
    cells = []
    for modem, mac, proto in present:
        if modem == IDEAL:
            continue
        rows = [(sc, r) for sc in SCENARIOS for r in by.get((sc, modem, mac, proto), [])]
        paired = [(sc, r) for sc, r in rows if (sc, r["seed"]) in ideal]
        if not paired:
            continue
        ok = sum(bool(r["success"]) for _, r in paired)
        ok_ideal = sum(bool(ideal[(sc, r["seed"])]["success"]) for sc, r in paired)
        ratio = ok / ok_ideal if ok_ideal else None
        goal = GOALS.get(modem) if proto == "frames" else None
        new = [
            r
            for sc, r in paired
            if r.get("collisions", 0) and not ideal[(sc, r["seed"])].get("collisions", 0)
        ]
        share = _share_bps(modem, paired)
        cells.append(
            [
                modem,
                mac,
                proto,
                f"{ok}/{len(paired)}",
                f"{ok_ideal}/{len(paired)}",
                "-" if ratio is None else f"{100 * ratio:.0f}%",
                "-"
                if goal is None
                else f">= {100 * goal:.0f}%"
                + (" met" if ratio is not None and ratio >= goal else " not met"),
                _new_collisions(new),
                _frame_sizes([r for _, r in paired]),
                share,
            ]
        )
    if not cells:
        return []
    header = [
        "modem",
        "MAC",
        "protocol",
        "success",
        "ideal, same seeds",
        "of the ideal rate",
        "goal",
        "runs with a collision the ideal run lacks",
        "frame bytes by kind: median (max)",
        "carried bit/s per AUV, max / its share",
    ]
    return [
        "### Against the ideal links, seed by seed",
        "Each channel's hunts against the ideal links' on the same scenarios and seeds. A"
        " collision counts when the channel's run has one and the ideal run of that seed"
        " has none; in brackets, its collisions by what was struck. An AUV's share of the"
        " channel is the modem's bit rate over the nodes in the cycle (the AUVs and the"
        " surface node).",
        table(header, cells),
    ]


def _new_collisions(rows: list[dict[str, Any]]) -> str:
    """How many runs, and their collisions by what the AUV struck: '7 (obstacle 6, auv 1)'."""
    if not rows:
        return "0"
    kinds = Counter(c.get("kind", "?") for r in rows for c in r.get("collision_events", []))
    return f"{len(rows)} (" + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())) + ")"


def _frame_sizes(rows: list[dict[str, Any]]) -> str:
    sizes: dict[str, list[int]] = {}
    for r in rows:
        kinds = r.get("comms", {}).get("frames", {}).get("bytes_by_kind", {})
        for kind, d in kinds.items():
            sizes.setdefault(kind, []).extend([d["median"]])
            sizes.setdefault(kind + "_max", []).append(d["max"])
    parts = []
    for kind in ("state", "heartbeat", "election"):
        if kind in sizes:
            med = sorted(sizes[kind])[len(sizes[kind]) // 2]
            parts.append(f"{kind} {med} ({max(sizes[kind + '_max'])})")
    return ", ".join(parts) or "-"


def _share_bps(modem: str, rows: list[tuple[str, dict[str, Any]]]) -> str:
    worst = 0.0
    share = None
    for _, r in rows:
        c = r.get("comms", {})
        nodes = c.get("cycle_nodes")
        if nodes:
            share = PROFILES[modem].bit_rate_bps / nodes
        for per in c.get("per_auv", {}).values():
            worst = max(worst, float(per.get("on_air_bps", 0.0)))
    return f"{worst:.0f} / {share:.0f}" if share else f"{worst:.0f} / -"


# (panel, label suffix, path into the comms object, line style) of each mean drawn
MEAN_LINES = (
    ("traffic", "offered", ("total", "offered_bps"), "--"),
    ("traffic", "carried", ("total", "carried_bps"), "-"),
    ("age", "neighbours", ("age", "neighbour_mean_s"), "-"),
    ("age", "plan", ("age", "plan_mean_s"), "--"),
)


def _figures(camp: Campaign, by: dict[tuple[str, str, str, str], list[dict[str, Any]]]) -> list:
    """Success against bit rate, offered against carried, and the age of information."""
    from swarm.lab.plots import Panel, Series, plot_panels

    success: list[Series] = []
    means: dict[str, list[Series]] = {"traffic": [], "age": []}
    for proto, mac in [("messages", m) for m in MAC_NAMES] + [("frames", m) for m in FRAME_MACS]:
        pts = []
        for modem in PROFILES:
            rows = [r for s in SCENARIOS for r in by.get((s, modem, mac, proto), [])]
            if rows:
                pts.append((bit_rate(modem), rows))
        if not pts:
            continue
        pts.sort(key=lambda p: p[0])
        xs = [x for x, _ in pts]
        rs = [rate([r["success"] for r in rows]) for _, rows in pts]
        colour = MAC_COLOURS[mac] if proto == "messages" else FRAME_COLOURS[mac]
        label = f"{mac}, messages" if proto == "messages" else f"{mac}, frames"
        success.append(
            Series(
                label,
                xs,
                [100 * r.p for r in rs],
                [100 * r.lo for r in rs],
                [100 * r.hi for r in rs],
                colour,
            )
        )
        for panel, what, path, style in MEAN_LINES:
            ys = [_mean_of(rows, *path) or 0.0 for _, rows in pts]
            means[panel].append(Series(f"{label} {what}", xs, ys, colour=colour, style=style))
    if not success:
        return []
    ideal = [r for s in SCENARIOS for r in by.get((s, IDEAL, "none", "messages"), [])]
    if ideal:  # the LAN's rate, as a level across the modems' range (it has no bit rate)
        span = [min(min(s.x) for s in success), max(max(s.x) for s in success)]
        level = 100 * rate([r["success"] for r in ideal]).p
        success.append(Series("ideal links", span, [level, level], colour="tab:green", style="--"))
    rate_axis = "modem bit rate (bit/s)"
    p1 = plot_panels(
        [
            Panel(rate_axis, "success rate (%)", success, "hunt success", (0, 105), xscale="log"),
            Panel(
                rate_axis,
                "bit/s (all AUVs)",
                means["traffic"],
                "offered and carried",
                xscale="log",
                yscale="log",
            ),
        ],
        camp.out_dir / "acoustic_success.png",
        "The proposed method through each modem, with today's messages and with the frame"
        " protocol (tables 1, 3, 5 at 2 kn, 7)",
    )
    p2 = plot_panels(
        [
            Panel(
                rate_axis,
                "mean age (s)",
                means["age"],
                "age of the information acted on",
                xscale="log",
                yscale="log",
            )
        ],
        camp.out_dir / "acoustic_age.png",
        "Age of neighbour states and of the plan, against the modem's bit rate",
        ncols=1,
    )
    return [("success against bit rate", p1), ("age of information", p2)]
