"""One AUV's side of the acoustic frame protocol: its next frame, and what a heard frame says.

Over a shared acoustic channel an AUV speaks once per cycle, in its own slot, in
one frame of a few dozen bytes (`agents.comms.wire`). `FrameLink` sits between the
agent (its state and the consensus node's messages) and that frame:

- Outgoing, the consensus node's messages wait here (`hold`) until the AUV's next
  frame (`compose`): a vote or an acknowledgement rides in the voter's next frame,
  and only the newest of each kind per addressee is kept (an older answer of the
  same kind says nothing the newer does not). A leader's frame is its heartbeat,
  built at compose time from the node's register, with as many chunks of the plan
  as fit (`agents.comms.plan_codec.PlanSender`). Items of a term the node has left
  are dropped: loss is always safe in Raft, and the frame states one term.
- Incoming, a frame is authenticated, checked against replays, and turned back into
  the messages the agent already understands: the sender's `AuvState` and the
  consensus messages for this AUV, with the leader's heartbeat carrying the newest
  plan of its term this AUV has put together (version 0, no task, until one is:
  proof of life only, see `RaftNode._take_task`).

The surface node (`SURFACE_ID`: a buoy with a USBL tracker, in its own slot of the
same channel) sends frames of the same layout whose target field is its fix of the
target; they come out as `TargetFix`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from agents.comms import wire
from agents.comms.plan_codec import PlanAssembler, PlanSender
from agents.consensus import (
    LEADER,
    Heartbeat,
    HeartbeatAck,
    Message,
    PreVoteRequest,
    PreVoteResponse,
    RaftNode,
    VoteRequest,
    VoteResponse,
)
from agents.messages import AuvState

SURFACE_ID = 254  # the surface node's id on the water (AUV ids are 1..253)
OBSTACLE_ITEM_BYTES = 9  # an ObstacleItem with its type byte (agents.comms.wire)
MAX_TARGET_AGE_S = 25.0  # a contact older than this is not worth a frame (the wire holds 25.5 s)


# A moving obstacle another AUV's sonar saw at `t`, heard in its frame: the wire's item
# as it is (the same six fields), so the agent gets what the frame carried.
SharedObstacle = wire.ObstacleItem


@dataclass(frozen=True, slots=True)
class TargetFix:
    """The surface node's fix of the target, heard in its frame."""

    t: float
    x: float
    y: float


# The order items go into a frame when not all fit: answers first (promises the
# askers are waiting on), then requests.
_ANSWER_KINDS = (VoteResponse, PreVoteResponse, HeartbeatAck)
_REQUEST_KINDS = (VoteRequest, PreVoteRequest)


class FrameLink:
    """Composes this AUV's frames and reads the frames it hears."""

    def __init__(
        self,
        auv_id: int,
        members: tuple[int, ...],
        key: bytes,
        max_payload_bytes: int,
        max_age_s: float,
    ) -> None:
        floor = wire.HEADER_BYTES + wire.STATE_BYTES + wire.TAG_BYTES
        if max_payload_bytes < floor:
            raise ValueError(
                f"max_payload_bytes: a frame needs at least {floor} B (header, state, tag),"
                f" got {max_payload_bytes}"
            )
        self.id = auv_id
        self.members = frozenset(members)
        self.key = key
        self.max_payload_bytes = max_payload_bytes
        self.replay = wire.ReplayGuard(max_age_s)
        self.plan_out = PlanSender()
        self.plan_in = PlanAssembler()
        self._held: dict[tuple[type, int | None], Message] = {}
        self.stats: Counter[str] = Counter()
        # (kind, bytes) of each frame sent, for the report: "heartbeat" (a leader's),
        # "election" (with (pre)vote requests or answers), "state" (the rest)
        self.sizes: Counter[tuple[str, int]] = Counter()

    # --- outgoing -----------------------------------------------------------------
    def hold(self, msg: Message, to: int | None) -> None:
        """A consensus message for the next frame; heartbeats are rebuilt at compose time."""
        if isinstance(msg, Heartbeat):
            return
        addressee = to if isinstance(msg, _ANSWER_KINDS) else None  # requests: one for all
        self._held[(type(msg), addressee)] = msg

    def compose(
        self,
        now: float,
        state: AuvState,
        raft: RaftNode,
        obstacles: Sequence[SharedObstacle] = (),
    ) -> bytes:
        """This AUV's frame for the slot at hand: state, consensus, plan, target, and as
        many of `obstacles` (the moving ones its sonar sees, most urgent first) as fit."""
        term = raft.term
        items: list[wire.Item] = []
        if raft.role == LEADER:
            self.plan_out.update(term, raft.task_version, raft.task)
            plan_len, changed, digest = self.plan_out.heartbeat_fields()
            items.append(wire.HeartbeatItem(raft.task_version, plan_len, changed, digest))
        held = self._consensus_items(term)
        budget = self.max_payload_bytes - (wire.HEADER_BYTES + wire.STATE_BYTES + wire.TAG_BYTES)
        chosen: list[wire.Item] = []
        for key, item in [(None, i) for i in items] + held:
            size = wire.item_bytes(item)
            if size <= budget:
                chosen.append(item)
                budget -= size
                if key is not None:
                    del self._held[key]  # on its way
            else:
                self.stats["items_deferred"] += 1
        target = self._target_field(state)
        if raft.role == LEADER and chosen and isinstance(chosen[0], wire.HeartbeatItem):
            # The plan before the leader's own contact: the others' frames and the
            # surface node's carry the target too, only the leader's carry the plan.
            for index, data in self.plan_out.take_chunks(budget):
                chosen.append(wire.PlanChunkItem(index, data))
                budget -= 1 + len(data)
        if target is not None and budget >= wire.TARGET_BYTES:
            budget -= wire.TARGET_BYTES
        elif target is not None:
            target = None
            self.stats["target_deferred"] += 1
        for ob in obstacles:  # what is left: the sender's view of fast movers
            if not now - MAX_TARGET_AGE_S <= ob.t <= now:
                continue
            if budget < OBSTACLE_ITEM_BYTES:
                self.stats["obstacles_deferred"] += 1
                continue
            chosen.append(ob)
            budget -= OBSTACLE_ITEM_BYTES
        frame = wire.AcousticFrame(
            sender=self.id,
            stamp=now,
            state=wire.StateField(
                state.x,
                state.y,
                state.phi,
                state.v,
                term,
                state.leader,
                raft.role,
            ),
            target=target,
            items=tuple(chosen),
        )
        data = wire.encode_frame(frame, self.key)
        self.stats["frames_composed"] += 1
        self.sizes[(_kind(chosen), len(data))] += 1
        return data

    def _consensus_items(self, term: int) -> list[tuple[tuple[type, int | None], wire.Item]]:
        """The held messages still of this term, answers first, as wire items with their
        keys in the hold; those of a term the node has left are dropped."""
        out = []
        for kinds in (_ANSWER_KINDS, _REQUEST_KINDS):
            for key in sorted(self._held, key=lambda k: (k[0].__name__, k[1] or 0)):
                kind, to = key
                if kind not in kinds:
                    continue
                msg = self._held[key]
                wanted = term + 1 if isinstance(msg, PreVoteRequest) else term
                if msg.term != wanted:
                    del self._held[key]
                    self.stats["items_stale"] += 1
                    continue
                out.append((key, _to_item(msg, to)))
        return out

    @staticmethod
    def _target_field(state: AuvState) -> wire.TargetField | None:
        if state.target is None:
            return None
        t, x, y, vx, vy = state.target
        if not state.t - MAX_TARGET_AGE_S <= t <= state.t:
            return None
        return wire.TargetField(t, x, y, vx, vy)

    # --- incoming -----------------------------------------------------------------
    def receive(
        self, data: bytes, now: float
    ) -> tuple[int, list[AuvState | TargetFix | SharedObstacle | Message]] | None:
        """The sender and what its frame says to this AUV, or None (counted) if it is not
        a frame of a member or the surface node, or a replay."""
        try:
            frame = wire.decode_frame(data, self.key)
        except wire.FrameError as e:
            self.stats[f"frame_{e.reason}"] += 1
            return None
        sender = frame.sender
        if sender == self.id or (sender not in self.members and sender != SURFACE_ID):
            self.stats["frame_not_member"] += 1
            return None
        why = self.replay.check(sender, frame.stamp, now)
        if why is not None:
            self.stats[f"frame_{why}"] += 1
            return None
        self.stats["frames_heard"] += 1
        if sender == SURFACE_ID:
            if frame.target is None:
                return sender, []
            tf = frame.target
            return sender, [TargetFix(tf.t, tf.x, tf.y)]
        shared = [i for i in frame.items if isinstance(i, SharedObstacle)]
        return sender, [self._state_of(frame), *shared, *self._messages_of(frame)]

    @staticmethod
    def _state_of(frame: wire.AcousticFrame) -> AuvState:
        s, tf = frame.state, frame.target
        return AuvState(
            t=frame.stamp,
            x=s.x,
            y=s.y,
            phi=s.phi,
            v=s.v,
            role=s.role,
            term=s.term,
            leader=s.leader,
            target=None if tf is None else (tf.t, tf.x, tf.y, tf.vx, tf.vy),
        )

    def _messages_of(self, frame: wire.AcousticFrame) -> list[Message]:
        sender, term, me = frame.sender, frame.state.term, self.id
        out: list[Message] = []
        heartbeat: wire.HeartbeatItem | None = None
        for item in frame.items:
            if isinstance(item, wire.HeartbeatItem):
                heartbeat = item
                self.plan_in.on_heartbeat(
                    term, item.task_version, item.plan_len, item.plan_changed, item.plan_digest
                )
            elif isinstance(item, wire.PlanChunkItem):
                if heartbeat is not None:
                    self.plan_in.on_chunk(term, heartbeat.task_version, item.index, item.data)
            elif isinstance(item, wire.PreVoteRequestItem):
                out.append(PreVoteRequest(term + 1, sender, item.task_term, item.task_version))
            elif isinstance(item, wire.VoteRequestItem):
                out.append(VoteRequest(term, sender, item.task_term, item.task_version))
            elif isinstance(item, wire.ObstacleItem):
                continue  # read by receive()
            elif item.to != me:  # an answer for another AUV
                continue
            elif isinstance(item, wire.AckItem):
                out.append(HeartbeatAck(term, sender, item.ok, item.task_version, item.sent_at))
            elif isinstance(item, wire.PreVoteResponseItem):
                out.append(PreVoteResponse(term, sender, item.granted, item.prevote_term))
            elif isinstance(item, wire.VoteResponseItem):
                out.append(VoteResponse(term, sender, item.granted))
        if heartbeat is not None:
            newest = self.plan_in.newest(term)
            version, task = newest if newest is not None else (0, None)
            out.insert(0, Heartbeat(term, sender, sender, term, version, task, frame.stamp))
        return out


def _to_item(msg: Message, to: int | None) -> wire.Item:
    if isinstance(msg, VoteResponse):
        return wire.VoteResponseItem(to if to is not None else 0, msg.granted)
    if isinstance(msg, PreVoteResponse):
        return wire.PreVoteResponseItem(to if to is not None else 0, msg.granted, msg.prevote_term)
    if isinstance(msg, HeartbeatAck):
        return wire.AckItem(to if to is not None else 0, msg.ok, msg.task_version, msg.sent_at)
    if isinstance(msg, VoteRequest):
        return wire.VoteRequestItem(msg.task_term, msg.task_version)
    if isinstance(msg, PreVoteRequest):
        return wire.PreVoteRequestItem(msg.task_term, msg.task_version)
    raise TypeError(f"no frame item for {type(msg).__name__}")


_ELECTION_ITEMS = (
    wire.PreVoteRequestItem,
    wire.PreVoteResponseItem,
    wire.VoteRequestItem,
    wire.VoteResponseItem,
)


def _kind(items: list[wire.Item]) -> str:
    """What a frame mostly is, for the size report."""
    if any(isinstance(i, wire.HeartbeatItem) for i in items):
        return "heartbeat"
    if any(isinstance(i, _ELECTION_ITEMS) for i in items):
        return "election"
    return "state"
