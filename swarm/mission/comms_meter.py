"""What the swarm's communication did over a run: the `comms` object of a result.

Counts come from the hosts (what each agent offered, by channel), and with an
acoustic modem from the modems and the medium (`swarm.net.acoustic`): frames sent,
delivered and lost by cause, bits offered against carried, and the share of time
the water carried at least one frame. The age of information is sampled from
the agents: how old, by the sender's own clock stamp, the neighbour states and
the plan that each live agent would act on at that moment are (every 0.7 s of sim
time: a period off the agents' own, so that every phase of theirs is sampled).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from typing import Any

from agents.auv import AuvAgent
from agents.comms.link import FrameLink
from swarm.net.acoustic import AcousticLayer

AUV_CHANNELS = ("state", "raft")  # what AUVs send each other (cmd and plan go to the world)
LOSS_CAUSES = ("half_duplex", "collision", "noise", "range")


class AgeMeter:
    """Samples the age of the information live agents act on."""

    def __init__(self) -> None:
        self.neighbour_sum = 0.0
        self.neighbour_n = 0
        self.neighbour_max = 0.0
        self.plan_sum = 0.0
        self.plan_n = 0
        self.plan_max = 0.0
        self.target_sum = 0.0
        self.target_n = 0
        self.target_max = 0.0

    def sample(self, agents: Iterable[AuvAgent], now: float) -> None:
        for agent in agents:
            stale = agent.p.neighbour_stale_s
            for state, heard in agent.neighbours.values():
                if now - heard <= stale:  # what the planner still uses
                    age = now - state.t
                    self.neighbour_sum += age
                    self.neighbour_n += 1
                    self.neighbour_max = max(self.neighbour_max, age)
            newest = agent.track.newest_t
            if newest is not None:  # the newest measurement of the target it acts on
                age = now - newest
                self.target_sum += age
                self.target_n += 1
                self.target_max = max(self.target_max, age)
            task = agent.raft.task
            if task is not None:
                age = now - task.t
                self.plan_sum += age
                self.plan_n += 1
                self.plan_max = max(self.plan_max, age)

    def summary(self) -> dict[str, float | None]:
        def mean(total: float, n: int) -> float | None:
            return round(total / n, 3) if n else None

        return {
            "neighbour_mean_s": mean(self.neighbour_sum, self.neighbour_n),
            "neighbour_max_s": round(self.neighbour_max, 3),
            "plan_mean_s": mean(self.plan_sum, self.plan_n),
            "plan_max_s": round(self.plan_max, 3),
            "target_mean_s": mean(self.target_sum, self.target_n),
            "target_max_s": round(self.target_max, 3),
        }


def comms_summary(
    modem: str,
    mac: str,
    duration_s: float,
    offered_bytes: Mapping[int, int],
    ages: AgeMeter,
    layer: AcousticLayer | None = None,
    extra: Mapping[str, Any] | None = None,
    protocol: str = "messages",
    links: Mapping[int, FrameLink] | None = None,
) -> dict[str, Any]:
    """The documented `comms` object (docs/guide.md, "The acoustic channel")."""
    span = max(duration_s, 1e-9)
    per_auv: dict[str, dict[str, Any]] = {}
    total: Counter[str] = Counter()
    for aid in sorted(offered_bytes):
        row: Counter[str] = Counter({"offered_bytes": offered_bytes[aid]})
        if layer is not None:
            tx = layer.modems[aid].stats
            rx = layer.rx_stats.get(aid, Counter())
            reasm = layer.rx[aid].stats
            row["payload_bytes_sent"] = tx["payload_bytes_sent"]
            row["bytes_on_air"] = tx["bytes_on_air"]
            row["frames_sent"] = tx["frames_sent"]
            row["queue_overflow_frames"] = tx["queue_overflow_frames"]
            row["queue_overflow_messages"] = tx["queue_overflow_messages"]
            row["deferred_frames"] = tx["deferred_frames"]
            row["unplaceable_frames"] = tx["unplaceable_frames"]
            row["frames_delivered"] = rx["frames_delivered"]
            for cause in LOSS_CAUSES:
                row[f"frames_lost_{cause}"] = rx[f"lost_{cause}"]
            row["messages_received"] = reasm["message_delivered"]
            row["messages_lost"] = reasm["message_lost"]
        total.update(row)
        per_auv[str(aid)] = _rates(row, span)
    out: dict[str, Any] = {
        "modem": modem,
        "mac": mac if layer is not None else None,
        "protocol": protocol,
        "duration_s": round(duration_s, 3),
        "total": _rates(total, span),
        "per_auv": per_auv,
        "age": ages.summary(),
    }
    if layer is not None:
        out["utilisation"] = round(layer.busy_s / span, 4)
        out["medium"] = dict(sorted(layer.medium.stats.items()))
    if links:
        out["frames"] = frames_summary(links.values())
    if extra:
        out.update(extra)
    return out


def frames_summary(links: Iterable[FrameLink]) -> dict[str, Any]:
    """The frame protocol's own counts, and the sizes of the frames sent, per kind."""
    stats: Counter[str] = Counter()
    plan: Counter[str] = Counter()
    sizes: dict[str, Counter[int]] = {}
    for link in links:
        stats.update(link.stats)
        plan.update(link.plan_in.stats)
        for (kind, size), n in link.sizes.items():
            sizes.setdefault(kind, Counter())[size] += n
    return {
        "counts": dict(sorted(stats.items())),
        "plan": dict(sorted(plan.items())),
        "bytes_by_kind": {k: _distribution(c) for k, c in sorted(sizes.items())},
    }


def _distribution(sizes: Counter[int]) -> dict[str, Any]:
    """n, min, median, max and the histogram of frame sizes (bytes -> frames)."""
    values = sorted(sizes.elements())
    return {
        "n": len(values),
        "min": values[0],
        "median": values[len(values) // 2],
        "max": values[-1],
        "histogram": {str(b): n for b, n in sorted(sizes.items())},
    }


def _rates(row: Counter[str], span: float) -> dict[str, Any]:
    out: dict[str, Any] = dict(sorted(row.items()))
    out["offered_bps"] = round(row["offered_bytes"] * 8 / span, 1)
    if "payload_bytes_sent" in row:
        out["carried_bps"] = round(row["payload_bytes_sent"] * 8 / span, 1)
        out["on_air_bps"] = round(row["bytes_on_air"] * 8 / span, 1)
    return out
