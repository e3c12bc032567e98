"""What `swarm status` says, from what was heard on the bus: one JSON-able object, and its text.

The launcher's monitor (served on its status socket) and a short-lived Zenoh
listener (the fallback) build the same object from the same messages, so the
answer does not depend on the path it took. Pure and light: no Zenoh, no
numpy, so `swarm status` on the fast path imports almost nothing.

With an acoustic modem each AUV's `comms` joins what its own modem counted
(frames sent, queue overflow, deferred, bytes offered and sent) with what the
world's medium counted of its receptions (delivered, lost by cause), and the
swarm's `comms` holds the protocol ("frames" or "messages"), the medium's counts,
the channel's utilisation and the totals. With the frame protocol an AUV's
counters also hold its frames composed and heard, and the frames it refused
(forged, replayed, stale) are among its drops. Rates are over the mission's sim
time so far.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Collection, Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from swarm.net.messages import NodeStatus, WorldStatus


def _node(st: NodeStatus, alive: bool) -> dict[str, Any]:
    return {
        "pid": st.pid,
        "role": st.role,
        "term": st.term,
        "leader": st.leader if st.leader >= 0 else None,
        "alive": alive,
        "pose": list(st.pose) if st.pose is not None else None,
        "has_quorum": st.has_quorum,
        "mode": st.mode,
        "peers": list(st.peers),
        "dropped": {c.name: c.n for c in st.dropped},
        "restarted": st.restarted,
    }


LOSS_CAUSES = ("half_duplex", "collision", "noise", "range")  # as swarm.mission.comms_meter
_NODE_COUNTS = (
    "offered_messages",
    "offered_bytes",
    "frames_sent",
    "payload_bytes_sent",
    "bytes_on_air",
    "queue_overflow_messages",
    "queue_overflow_frames",
    "deferred_frames",
    "unplaceable_frames",
    "queued_frames_now",
    "frames_received",
    "messages_received",
    "messages_incomplete",
)


def _rates(row: Mapping[str, int], span: float) -> dict[str, Any]:
    out: dict[str, Any] = dict(row)
    out["offered_bps"] = round(row.get("offered_bytes", 0) * 8 / span, 1)
    out["carried_bps"] = round(row.get("payload_bytes_sent", 0) * 8 / span, 1)
    return out


def _auv_comms(st: NodeStatus | None, rx: Mapping[str, int], span: float) -> dict[str, Any]:
    """One AUV's counters: its modem's (from its status) and its receptions (the world's)."""
    mine = {c.name: c.n for c in st.comms} if st is not None else {}
    row = {k: mine.get(k, 0) for k in _NODE_COUNTS}
    row.update({k: v for k, v in mine.items() if k not in row})  # liveliness_ignored, ...
    row["frames_delivered"] = rx.get("frames_delivered", 0)
    for cause in LOSS_CAUSES:
        row[f"frames_lost_{cause}"] = rx.get(f"lost_{cause}", 0)
    return _rates(row, span)


def _comms(
    ids: list[int], nodes: Mapping[int, NodeStatus], world: WorldStatus
) -> tuple[dict[str, Any], dict[int, dict[str, Any]]]:
    """(the swarm's comms object, each AUV's) for an acoustic swarm."""
    span = max(world.t, 1e-9)
    rx = {c.auv: {k.name: k.n for k in c.counts} for c in world.comms_rx}
    per = {aid: _auv_comms(nodes.get(aid), rx.get(aid, {}), span) for aid in ids}
    total: Counter[str] = Counter()
    for row in per.values():
        total.update({k: v for k, v in row.items() if not k.endswith("_bps")})
    swarm = {
        "modem": world.comms_modem,
        "mac": world.comms_mac,
        "protocol": world.comms_protocol or None,
        "utilisation": round(world.comms_busy_s / span, 4),
        "medium": {c.name: c.n for c in world.comms_medium},
        "total": _rates(dict(sorted(total.items())), span),
    }
    return swarm, per


def build_status(
    entry: Mapping[str, Any],
    nodes: Mapping[int, NodeStatus],
    world: WorldStatus | None,
    peers: Collection[int],
) -> dict[str, Any]:
    """The `swarm status --json` object: the registry entry, the last statuses, who is live."""
    ids = [int(i) for i in entry.get("ids", [])]
    pids = entry.get("pids", {}).get("auv", {})
    out_nodes: dict[str, Any] = {}
    for aid in ids:
        st = nodes.get(aid)
        alive = aid in peers
        if st is None:
            out_nodes[str(aid)] = {
                "pid": pids.get(str(aid)),
                "role": None,
                "term": None,
                "leader": None,
                "alive": alive,
                "pose": None,
                "dropped": {},
            }
        else:
            out_nodes[str(aid)] = _node(st, alive)
    leaders = [(st.term, aid) for aid, st in nodes.items() if st.role == "leader" and aid in peers]
    lead = max(leaders) if leaders else None
    terms = [st.term for aid, st in nodes.items() if aid in peers]
    out: dict[str, Any] = {
        "swarm": entry["swarm"],
        "scenario": entry.get("scenario"),
        "leader": lead[1] if lead else None,
        "term": lead[0] if lead else (max(terms) if terms else None),
        "t": world.t if world is not None else None,
        "nodes": out_nodes,
        "world": None,
    }
    if world is not None:
        out["world"] = {
            "pid": world.pid,
            "alive": 0 in peers,
            "t": world.t,
            "started": world.started,
            "done": world.done,
            "outcome": world.outcome or None,
            "target": list(world.target),
            "encirclement_error_m": world.encirclement_error_m,
            "behind_s": world.behind_s,
            "dropped": {c.name: c.n for c in world.dropped},
        }
        if world.comms_modem:
            out["comms"], per = _comms(ids, nodes, world)
            for aid, row in per.items():
                out_nodes[str(aid)]["comms"] = row
    return out


def format_status(s: Mapping[str, Any]) -> str:
    """The status object as the lines `swarm status` prints."""
    lead = f"AUV{s['leader']}" if s["leader"] is not None else "none"
    t = f"{s['t']:.1f} s" if s["t"] is not None else "-"
    lines = [f"swarm {s['swarm']}  t {t}  leader {lead}  term {s['term']}"]
    w = s.get("world")
    if w is not None:
        err = w["encirclement_error_m"]
        enc = f"{err:.1f} m" if err is not None else "-"
        wdrops = ", ".join(f"{k} {v}" for k, v in w.get("dropped", {}).items()) or "-"
        lines.append(
            f"  world   pid {w['pid']:<7} {'alive' if w['alive'] else 'DOWN ':<6} "
            f"encirclement {enc}{'  done: ' + w['outcome'] if w['done'] else ''}"
            f"  dropped {wdrops}"
        )
    c = s.get("comms")
    if c is not None:
        lines.append(f"  comms   {_comms_line(c)}")
    for aid, n in s["nodes"].items():
        pose = n["pose"]
        p = f"({pose[0]:6.1f}, {pose[1]:6.1f})" if pose else "-"
        drops = ", ".join(f"{k} {v}" for k, v in n["dropped"].items()) or "-"
        lines.append(
            f"  AUV{aid:<4} pid {n['pid'] or '-':<7} {'alive' if n['alive'] else 'DOWN ':<6} "
            f"{(n['role'] or '-'):<9} term {n['term'] if n['term'] is not None else '-':<3} "
            f"pose {p}  dropped {drops}"
        )
        if "comms" in n:
            lines.append(f"          {_auv_line(n['comms'])}")
    return "\n".join(lines)


def _lost(row: Mapping[str, Any]) -> str:
    short = {"half_duplex": "hd", "collision": "coll", "noise": "noise", "range": "range"}
    return " ".join(f"{short[k]} {row.get(f'frames_lost_{k}', 0)}" for k in LOSS_CAUSES)


def _auv_line(row: Mapping[str, Any]) -> str:
    """One AUV's counters on one line: sent, overflow, deferred, received, lost by cause,
    and with the frame protocol the frames composed and heard (what passed its checks)."""
    framed = (
        f"  frames composed {row['frames_composed']}, heard {row.get('frames_heard', 0)}"
        if "frames_composed" in row
        else ""
    )
    return (
        f"tx {row['frames_sent']} frames (overflow {row['queue_overflow_frames']}, deferred"
        f" {row['deferred_frames']}, queued {row['queued_frames_now']})  rx"
        f" {row['frames_delivered']}, lost {_lost(row)}  {row['offered_bps']:g} bps offered,"
        f" {row['carried_bps']:g} carried{framed}"
    )


def _comms_line(c: Mapping[str, Any]) -> str:
    """The channel on one line: modem and MAC, utilisation, the medium's verdicts, totals."""
    t = c["total"]
    medium = ", ".join(f"{k} {v}" for k, v in c["medium"].items()) or "-"
    protocol = f" {c['protocol']}" if c.get("protocol") else ""
    return (
        f"{c['modem']} {c['mac']}{protocol}  utilisation {100 * c['utilisation']:.1f} %"
        f"  medium {medium}"
        f"  {t['offered_bps']:g} bps offered, {t['carried_bps']:g} carried"
    )
