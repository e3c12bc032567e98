"""What `swarm status` says, from what was heard on the bus: one JSON-able object, and its text.

The launcher's monitor (served on its status socket) and a short-lived Zenoh
listener (the fallback) build the same object from the same messages, so the
answer does not depend on the path it took. Pure and light: no Zenoh, no
numpy, so `swarm status` on the fast path imports almost nothing.
"""

from __future__ import annotations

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
    for aid, n in s["nodes"].items():
        pose = n["pose"]
        p = f"({pose[0]:6.1f}, {pose[1]:6.1f})" if pose else "-"
        drops = ", ".join(f"{k} {v}" for k, v in n["dropped"].items()) or "-"
        lines.append(
            f"  AUV{aid:<4} pid {n['pid'] or '-':<7} {'alive' if n['alive'] else 'DOWN ':<6} "
            f"{(n['role'] or '-'):<9} term {n['term'] if n['term'] is not None else '-':<3} "
            f"pose {p}  dropped {drops}"
        )
    return "\n".join(lines)
