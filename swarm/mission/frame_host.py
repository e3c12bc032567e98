"""The host of an AUV that talks through an acoustic modem: one frame per cycle, in its slot.

`FramedAuvHost` is `AuvHost` with the acoustic frame protocol between the agent
and the water (`agents.comms.link.FrameLink`). The agent is the same; what
changes is how its words travel:

- consensus messages the agent returns wait in the link and leave in the AUV's
  next frame; answers are handed to the link only once the hard state they promise
  is persisted, as `AuvHost` publishes them (so a frame never carries a promise
  that is not on disk);
- just before each of its slots (`FrameSchedule`), the host composes the frame
  from the agent's state of that moment and publishes it on its `frame` key, which
  only the other AUVs hear, through the water;
- a frame heard is read by the link and its messages go to the agent in order;
- the agent's election timeouts end at its own compose times
  (`RaftNode.align_to_slots`), so a poll is in the frame that follows it.

The world still gets its plain copy of each state and heartbeat (its viewers' and
the supervisor's plumbing, not the AUVs' channel): no AUV listens to those keys.
Both runtimes use this host: the in-process runner calls `on_timer` when
`next_due` comes, a live node schedules the same call on its clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agents.auv import AuvAgent, Outbound
from agents.comms.link import FrameLink
from agents.consensus import Heartbeat
from swarm.mission.hosts import AuvHost, Clock, Persist
from swarm.net.bus import Bus, Keys
from swarm.net.codec import Codec

_EPS = 1e-9


@dataclass(frozen=True)
class FrameSchedule:
    """When one node's slot starts: slot `index` of `n_slots`, each `slot_s` long, from t = 0.

    With TDMA it is the MAC's own slot; with ALOHA or no MAC the same grid only
    paces the frames (one per cycle) and the MAC still decides when each leaves.
    """

    index: int
    n_slots: int
    slot_s: float

    @property
    def cycle_s(self) -> float:
        return self.n_slots * self.slot_s

    def next_at(self, t: float) -> float:
        """The start of this node's first slot at or after t."""
        cycle = self.cycle_s
        start = math.floor(t / cycle + _EPS) * cycle + self.index * self.slot_s
        return start if start >= t - _EPS else start + cycle


class FramedAuvHost(AuvHost):
    """`AuvHost` over the acoustic frame protocol; see the module docstring."""

    def __init__(
        self,
        agent: AuvAgent,
        bus: Bus,
        codec: Codec,
        keys: Keys,
        clock: Clock,
        link: FrameLink,
        schedule: FrameSchedule,
        lead_s: float,
        persist: Persist | None = None,
    ) -> None:
        """`lead_s`: how long before its slot the frame is composed (the host's timer
        granularity: a world tick in-process), so that it is on the modem when the
        slot opens."""
        self.link = link
        self.schedule = schedule
        self.lead_s = lead_s
        # The first slot from the clock's time: 0 in-process, the mission's time for a live
        # node that joins (or rejoins) under way.
        self._next_slot = schedule.next_at(clock())
        # Elections start when a frame is composed, so a poll leaves at once instead of
        # waiting up to a cycle for the slot (the failover bound: timeout + two cycles).
        agent.raft.align_to_slots(schedule.cycle_s, schedule.index * schedule.slot_s - lead_s)
        self.frame_key = keys.frame(agent.id)
        super().__init__(agent, bus, codec, keys, clock, persist)

    def _subscribe_peers(self) -> None:
        """Only frames come from the other AUVs (and the surface node)."""
        self.bus.subscribe(self.keys.frame("*"), self._on_frame)

    @property
    def next_due(self) -> float:
        return min(self.agent.next_timer_at, self._next_slot - self.lead_s)

    def on_timer(self) -> None:
        now = self.clock()
        self.send(self.agent.on_timer(now))
        if now >= self._next_slot - self.lead_s - _EPS and self.agent.obs is not None:
            self._send_frame(now)
        while self._next_slot - self.lead_s <= now + _EPS:
            self._next_slot = self.schedule.next_at(self._next_slot + self.schedule.slot_s)

    def _send_frame(self, now: float) -> None:
        try:
            data = self.link.compose(
                now, self.agent.state_msg(now), self.agent.raft, self.agent.shared_obstacles(now)
            )
        except (ValueError, OverflowError):
            self._error("encode_error", "cannot compose this AUV's frame")
            return
        self.sent["frame"] += 1
        self.sent_bytes["frame"] += len(data)
        self.bus.publish(self.frame_key, data)

    def _on_frame(self, key: str, payload: bytes) -> None:
        now = self.clock()
        got = self.link.receive(payload, now)
        if got is None:
            return
        sender, msgs = got
        if key.rsplit("/", 1)[-1] != str(sender):
            self.drops["mismatched"] += 1
            return
        outs: list[Outbound] = []
        for msg in msgs:
            outs.extend(self.agent.on_message(sender, msg, now))
        if outs or self.persist is not None:
            self.send(outs)

    def _publish(self, outs: list[Outbound]) -> None:
        """Consensus messages go to the link; the world still gets states and heartbeats."""
        plain = []
        for o in outs:
            if o.channel == "raft":
                self.link.hold(o.msg, o.to)
                if o.to is None and isinstance(o.msg, Heartbeat):
                    plain.append(o)  # the world's copy of the plan, for viewers
            else:
                plain.append(o)
        super()._publish(plain)

    @property
    def dropped(self) -> dict[str, int]:
        """`AuvHost.dropped` and the frames the link refused, by reason (frame_bad_tag...)."""
        merged = dict(super().dropped)
        for k, v in self.link.stats.items():
            if k.startswith("frame_"):
                merged[k] = merged.get(k, 0) + v
        return merged
