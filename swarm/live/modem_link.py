"""A live AUV node's acoustic modem: its peer traffic goes to the world's water, not to Zenoh.

With an acoustic modem (`comms.modem` other than "ideal") what the host publishes
to other AUVs (its `state` and `raft` keys) is offered to the node's own
`agents.comms.ModemTx`, whose MAC places each frame in time on the node's clock,
as the AUV's software would. When a frame's start comes the node hands it to the
world (`Keys.ocean_tx`), which is the ocean: it judges the frame from the true
positions and delivers it, if the medium lets it through, to each receiver at its
arrival time (`swarm.live.ocean`). Frames delivered here (`Keys.ocean_rx`) are put
back together (`agents.comms.Reassembler`) and each whole message goes to the
host's peer handlers, as if it had come over the bus; the node applies the
`network.*` faults on top (`swarm.net.faults`), between the message's sender and
this node, as the memory hub does.

The world keeps getting its own copy of `state` and broadcast `raft` messages
straight over Zenoh, as in-process: it is the viewers' and the supervisor's
plumbing, not the AUVs' channel, and no AUV listens to those keys over Zenoh.

With the acoustic frame protocol (`frames`: `swarm.mission.frame_host`) the one key
that crosses the water is the node's `frame` key: one small frame per cycle, to
every other AUV. Its states and heartbeats still reach the world straight, which
is the host's own doing (it publishes them on keys no AUV listens to). A frame
that is still waiting when the next one is offered (its slot was missed: the
node's timer fired late) is superseded by it: the newer frame says all the older
one did, newer, and a frame a cycle late would make every later one late too.

No Zenoh here: the node passes in its clock, a scheduler and the two ends
(hand a frame to the world, hand a message to the host), so this is testable
without a bus.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from typing import Protocol

from agents.comms import Frame, ModemTx, Reassembler
from swarm.net.bus import Keys

FRAME_LEAD_WALL_S = 0.05  # wall seconds: a frame is composed this long before its slot


def frame_lead_s(dt: float, speed: float) -> float:
    """How long before its slot (sim s) a frame is composed and handed to the modem: a
    world tick, as in-process, or FRAME_LEAD_WALL_S of wall time if that is longer, so
    that a timer firing a little late still puts the frame on the modem before the slot
    opens (at `--speed` 20 a tick is 5 ms of wall time)."""
    return max(dt, FRAME_LEAD_WALL_S * speed)


class Cancellable(Protocol):
    def cancel(self) -> None: ...


# schedule(t, fn): call fn when the node's clock reaches sim time t
Schedule = Callable[[float, Callable[[], None]], Cancellable]
SendFrame = Callable[[Frame, float], None]  # (frame, its planned start on the node's clock)
Deliver = Callable[[int, str, bytes], None]  # (sender, key, whole message)


class ModemLink:
    """The node's modem between its host and the ocean: offer, place, send; receive, reassemble."""

    def __init__(
        self,
        node_id: int,
        auv_ids: Sequence[int],
        keys: Keys,
        modem: ModemTx,
        clock: Callable[[], float],
        schedule: Schedule,
        send_frame: SendFrame,
        deliver: Deliver,
        frames: bool = False,
    ) -> None:
        """`auv_ids`: the swarm's AUVs (what a message may be addressed to); `frames`: the
        node speaks the frame protocol, so only its `frame` key goes by water."""
        self.id = node_id
        self.frames = frames
        self.others = tuple(a for a in sorted(auv_ids) if a != node_id)
        self.keys = keys
        self.modem = modem
        self.clock = clock
        self.schedule = schedule
        self.send_frame = send_frame
        self.deliver = deliver
        self.rx = Reassembler()
        self.stats: Counter[str] = Counter()
        self._state_key = keys.state(node_id)
        self._broadcast_key = keys.raft("all", node_id)
        self._raft_prefix = f"{keys.root}/raft/"
        self._raft_suffix = f"/{node_id}"
        self._frame_key = keys.frame(node_id)
        self._pending: Cancellable | None = None
        self._closed = False

    # --- transmit side ------------------------------------------------------------------
    def carries(self, key: str) -> bool:
        """Whether a key this node publishes goes to other AUVs (through the water)."""
        if self.frames:
            return key == self._frame_key
        return key == self._state_key or (
            key.startswith(self._raft_prefix) and key.endswith(self._raft_suffix)
        )

    def world_copy(self, key: str) -> bool:
        """Whether the world also gets this key straight (its viewers' and scores' copy)."""
        return not self.frames and (key == self._state_key or key == self._broadcast_key)

    def dsts(self, key: str) -> tuple[int, ...]:
        """The AUVs a message on `key` is addressed to: every other one, or the one named."""
        if key in (self._state_key, self._broadcast_key, self._frame_key):
            return self.others
        to = key[len(self._raft_prefix) :].split("/", 1)[0]
        return (int(to),) if to.isdigit() and int(to) in self.others else ()

    def offer(self, key: str, payload: bytes) -> None:
        """The host published `payload` on `key` for other AUVs: it goes to the modem."""
        if self._closed:
            return
        dsts = self.dsts(key)
        if not dsts:
            self.stats["no_destination"] += 1
            return
        if self.frames and len(self.modem):  # the last frame missed its slot: this one wins
            self.stats["frames_superseded"] += len(self.modem)
            self.modem.clear()
            if self._pending is not None:
                self._pending.cancel()
                self._pending = None
        self.modem.offer(key, payload, dsts)
        self._plan(self.clock())

    def _plan(self, now: float) -> None:
        if self._pending is not None or self._closed:
            return
        t = self.modem.next_start(now)
        if t is not None:
            self._pending = self.schedule(t, lambda: self._start(t))

    def _start(self, t: float) -> None:
        """The head frame's planned start: it leaves for the world, and the next is placed."""
        self._pending = None
        if self._closed:
            return
        frame, _, _ = self.modem.start(t)
        self.send_frame(frame, t)
        self._plan(self.modem.free_at)

    # --- receive side -------------------------------------------------------------------
    def receive(self, frame: Frame) -> None:
        """A frame the world's medium delivered here: the message, once it is whole."""
        if self._closed:
            return
        self.stats["frames_received"] += 1
        payload = self.rx.add(frame)
        if payload is not None:
            self.deliver(frame.src, frame.key, payload)

    # --- reading and closing --------------------------------------------------------------
    def counters(self) -> dict[str, int]:
        """Everything this node's modem counted: queue and MAC, receptions, reassembly."""
        tx = self.modem.stats
        out = {
            "offered_messages": tx["offered_messages"],
            "offered_bytes": tx["offered_bytes"],
            "frames_sent": tx["frames_sent"],
            "payload_bytes_sent": tx["payload_bytes_sent"],
            "bytes_on_air": tx["bytes_on_air"],
            "queue_overflow_messages": tx["queue_overflow_messages"],
            "queue_overflow_frames": tx["queue_overflow_frames"],
            "deferred_frames": tx["deferred_frames"],
            "unplaceable_frames": tx["unplaceable_frames"],
            "queued_frames_now": len(self.modem),
            "frames_received": self.stats["frames_received"],
            "messages_received": self.rx.stats["message_delivered"],
            # begun and never completed; a message whose every frame was lost is not seen here
            "messages_incomplete": self.rx.stats["message_lost"],
        }
        for k, v in self.stats.items():
            out.setdefault(k, v)
        return out

    def close(self) -> None:
        """Nothing more leaves or arrives (the node is stopping)."""
        self._closed = True
        if self._pending is not None:
            self._pending.cancel()
            self._pending = None
