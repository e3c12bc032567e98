"""One AUV's acoustic frame: its state, its target contact and its Raft messages, in bytes.

Each AUV sends one frame per TDMA cycle, and a frame is 32 to 256 bytes, so the
layout is fixed binary (`struct`, big-endian) at the coarsest resolution that
still serves the hunt:

    header  5 B   layout version (2 bits), role (2 bits), has-target (1 bit),
                  3 reserved zero bits; sender u8; stamp u24
    state  10 B   x u16, y u16, phi u16, v u8, term u16, leader u8
    target  7 B   x u16, y u16, vx i8, vy i8, age u8 (only with the has-target bit)
    items         each a type byte (type in the high 4 bits, flags or the chunk
                  index in the low 4) and its fields
    tag     4 B   HMAC-SHA256 over b"auv-frame-1" and everything before it, truncated

Fields, resolution and range:

    stamp        10 ms, 0..167772.15 s, FLOORED: a stamp is never later than the
                 true time, so a lease dated by it can only end early
    x, y         0.1 m, 0..6553.5 m, rounded to nearest (own and target positions)
    phi          2*pi/65536 rad, any angle (taken mod 2*pi); decodes into [0, 2*pi)
    v            0.02 m/s, 0..5.1 m/s (faster is clamped)
    vx, vy       0.05 m/s, -6.35..6.35 m/s (clamped)
    age          0.1 s, 0..25.5 s (clamped): the target's t sent as stamp - t
    term, task_term, task_version, prevote_term, plan_len, plan_changed,
    plan_digest  u16, 0..65535
    sent_at      an ack's echo of the heartbeat's send time: 10 ms, floored, modulo
                 655.36 s; decoded as the latest time <= the frame's stamp with
                 those ticks. A sent_at later than the stamp (the leader's clock
                 ahead) is sent as the stamp, earlier, so the leader's lease only
                 shortens; one more than 655.36 s before the stamp raises.
    ids          u8, 0..254 (sender, to, leader); leader -1 (none) is 255

Items and their sizes: heartbeat 9, ack 6, pre-vote request 5, pre-vote response
4, vote request 5, vote response 2, plan chunk 1 + len(data), obstacle 9 (a moving
obstacle the sender's sonar sees: x, y u16, vx, vy i8 as the target's, radius u8 at
0.1 m, 0..25.5 m, rounded up, age u8 as the target's). A chunk's length
is not on the wire: it follows from the plan_len of the frame's heartbeat item
(`plan_codec.chunk_bounds`), so a chunk must come after the frame's one
heartbeat item. Values that cannot be clamped meaningfully (a position off the
chart, a term above 65535, a negative or too late stamp, an id above 254) raise
ValueError("<field>: ...") on encode.

The tag is checked, in constant time, before anything else is read. At 4 bytes
a forger's odds are 2**-32 per frame tried; with one frame per cycle per AUV
they would need years of air time for an even chance. The tag does not stop a
replay of a genuine frame: `ReplayGuard` does.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import struct
from dataclasses import dataclass

from agents.comms.plan_codec import chunk_bounds, floor_ticks, n_chunks

LAYOUT_VERSION = 1
TAG_BYTES = 4
HEADER_BYTES = 5
STATE_BYTES = 10
TARGET_BYTES = 7
TAG_DOMAIN = b"auv-frame-1"
MIN_FRAME_BYTES = HEADER_BYTES + STATE_BYTES + TAG_BYTES

ROLES = ("follower", "candidate", "leader")
NO_LEADER = 255
MAX_ID = 254
U16 = 0xFFFF

TIME_SCALE = 100  # 10 ms
STAMP_MAX_TICKS = 0xFFFFFF  # 167772.15 s
SENT_AT_WRAP = 1 << 16  # ticks: 655.36 s
POS_SCALE = 10  # 0.1 m
POS_MAX = U16 / POS_SCALE
TAU = 2.0 * math.pi
ANGLE_STEPS = 1 << 16
SPEED_SCALE = 50  # 0.02 m/s
VEL_SCALE = 20  # 0.05 m/s
VEL_MAX_STEPS = 127
AGE_SCALE = 10  # 0.1 s

_STATE = struct.Struct(">HHHBHB")
_TARGET = struct.Struct(">HHbbB")

T_HEARTBEAT, T_ACK, T_PREVOTE, T_PREVOTE_RESP, T_VOTE, T_VOTE_RESP, T_CHUNK, T_OBSTACLE = range(
    1, 9
)
RADIUS_SCALE = 10  # 0.1 m
# the fields after the type byte, by type (a chunk's are its data)
_ITEM_FIELDS = {
    T_HEARTBEAT: struct.Struct(">HHHH"),  # task_version, plan_len, plan_changed, plan_digest
    T_ACK: struct.Struct(">BHH"),  # to, task_version, sent_at ticks mod 2**16
    T_PREVOTE: struct.Struct(">HH"),  # task_term, task_version
    T_PREVOTE_RESP: struct.Struct(">BH"),  # to, prevote_term
    T_VOTE: struct.Struct(">HH"),  # task_term, task_version
    T_VOTE_RESP: struct.Struct(">B"),  # to
    T_OBSTACLE: struct.Struct(">HHbbBB"),  # x, y, vx, vy, radius, age
}


@dataclass(frozen=True, slots=True)
class StateField:
    """The sender's own navigation state and its Raft view."""

    x: float
    y: float
    phi: float
    v: float
    term: int
    leader: int  # -1: none known
    role: str  # one of ROLES


@dataclass(frozen=True, slots=True)
class TargetField:
    """The sender's target contact; `t` is absolute, sent as its age below the stamp."""

    t: float
    x: float
    y: float
    vx: float
    vy: float


@dataclass(frozen=True, slots=True)
class HeartbeatItem:
    """The leader's heartbeat: its term and task_term are the frame's term.

    plan_len, plan_changed (bitmap of chunks changed against version - 1) and
    plan_digest name the plan whose chunks this frame and the next ones carry.
    """

    task_version: int
    plan_len: int
    plan_changed: int
    plan_digest: int


@dataclass(frozen=True, slots=True)
class AckItem:
    """A follower's heartbeat acknowledgement, to the leader `to`."""

    to: int
    ok: bool
    task_version: int
    sent_at: float


@dataclass(frozen=True, slots=True)
class PreVoteRequestItem:
    """A pre-vote poll; its Raft term is the frame's term + 1."""

    task_term: int
    task_version: int


@dataclass(frozen=True, slots=True)
class PreVoteResponseItem:
    to: int
    granted: bool
    prevote_term: int


@dataclass(frozen=True, slots=True)
class VoteRequestItem:
    """A candidate's vote request at the frame's term."""

    task_term: int
    task_version: int


@dataclass(frozen=True, slots=True)
class VoteResponseItem:
    to: int
    granted: bool


@dataclass(frozen=True, slots=True)
class PlanChunkItem:
    """Chunk `index` (0..15) of the plan named by the frame's HeartbeatItem."""

    index: int
    data: bytes


@dataclass(frozen=True, slots=True)
class ObstacleItem:
    """A moving obstacle the sender's sonar sees; `t` is absolute, sent as its age."""

    t: float
    x: float
    y: float
    vx: float
    vy: float
    radius: float


Item = (
    HeartbeatItem
    | AckItem
    | PreVoteRequestItem
    | PreVoteResponseItem
    | VoteRequestItem
    | VoteResponseItem
    | PlanChunkItem
    | ObstacleItem
)


@dataclass(frozen=True, slots=True)
class AcousticFrame:
    """Everything one AUV says in one TDMA cycle."""

    sender: int
    stamp: float
    state: StateField
    target: TargetField | None
    items: tuple[Item, ...] = ()


class FrameError(ValueError):
    """A frame that cannot be accepted; `reason` is "short", "bad_tag", "version" or "layout"."""

    REASONS = ("short", "bad_tag", "version", "layout")

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


# -- sizes ------------------------------------------------------------------------------


def item_bytes(item: Item) -> int:
    """The encoded length of one item, its type byte included."""
    if isinstance(item, PlanChunkItem):
        return 1 + len(item.data)
    return 1 + _ITEM_FIELDS[_type_of(item)].size


def frame_bytes(frame: AcousticFrame) -> int:
    """The encoded length of `frame`, tag included."""
    target = TARGET_BYTES if frame.target is not None else 0
    return HEADER_BYTES + STATE_BYTES + target + sum(map(item_bytes, frame.items)) + TAG_BYTES


def _type_of(item: Item) -> int:
    match item:
        case HeartbeatItem():
            return T_HEARTBEAT
        case AckItem():
            return T_ACK
        case PreVoteRequestItem():
            return T_PREVOTE
        case PreVoteResponseItem():
            return T_PREVOTE_RESP
        case VoteRequestItem():
            return T_VOTE
        case VoteResponseItem():
            return T_VOTE_RESP
        case PlanChunkItem():
            return T_CHUNK
        case ObstacleItem():
            return T_OBSTACLE
    raise ValueError(f"items: not a frame item: {item!r}")


# -- field encoders (raise ValueError naming the field) ---------------------------------


def _finite(field: str, value: float) -> float:
    if type(value) is bool or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{field}: expected a finite number, got {value!r}")
    return float(value)


def _uint(field: str, value: int, hi: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= hi:
        raise ValueError(f"{field}: expected an integer in 0..{hi}, got {value!r}")
    return value


def _id(field: str, value: int) -> int:
    return _uint(field, value, MAX_ID)


def _pos(field: str, value: float) -> int:
    value = _finite(field, value)
    if not 0.0 <= value <= POS_MAX:
        raise ValueError(f"{field}: {value!r} m outside 0..{POS_MAX:g} m")
    return round(value * POS_SCALE)


def _angle(field: str, value: float) -> int:
    return round((_finite(field, value) % TAU) / TAU * ANGLE_STEPS) % ANGLE_STEPS


def _speed(field: str, value: float) -> int:
    value = _finite(field, value)
    if value < 0.0:
        raise ValueError(f"{field}: a speed cannot be negative, got {value!r}")
    return min(round(value * SPEED_SCALE), 0xFF)


def _vel(field: str, value: float) -> int:
    k = round(_finite(field, value) * VEL_SCALE)
    return min(max(k, -VEL_MAX_STEPS), VEL_MAX_STEPS)


def _age(field: str, t: float, stamp_ticks: int) -> int:
    """`t` as its age below the stamp, in 0.1 s, clamped to 0..25.5 s."""
    age = (stamp_ticks / TIME_SCALE - _finite(field, t)) * AGE_SCALE
    return min(max(round(age), 0), 0xFF)


def _flag(field: str, value: bool) -> int:
    if type(value) is not bool:
        raise ValueError(f"{field}: expected a bool, got {value!r}")
    return int(value)


# -- encode -----------------------------------------------------------------------------


def _sent_at_ticks(sent_at: float, stamp_ticks: int) -> int:
    if _finite("sent_at", sent_at) >= stamp_ticks / TIME_SCALE:
        k = stamp_ticks
    else:
        k = floor_ticks("sent_at", sent_at, STAMP_MAX_TICKS)
    if stamp_ticks - k >= SENT_AT_WRAP:
        raise ValueError(
            f"sent_at: {sent_at!r} s is {SENT_AT_WRAP / TIME_SCALE:g} s or more before the stamp"
        )
    return k % SENT_AT_WRAP


def _encode_item(item: Item, stamp_ticks: int, plan_len: int | None) -> bytes:
    kind = _type_of(item)
    low = 0
    match item:
        case HeartbeatItem(version, length, changed, digest):
            fields = (
                _uint("task_version", version, U16),
                _uint("plan_len", length, U16),
                _uint("plan_changed", changed, U16),
                _uint("plan_digest", digest, U16),
            )
        case AckItem(to, ok, version, sent_at):
            low = _flag("ok", ok)
            fields = (
                _id("to", to),
                _uint("task_version", version, U16),
                _sent_at_ticks(sent_at, stamp_ticks),
            )
        case PreVoteRequestItem(task_term, version) | VoteRequestItem(task_term, version):
            fields = (_uint("task_term", task_term, U16), _uint("task_version", version, U16))
        case PreVoteResponseItem(to, granted, prevote_term):
            low = _flag("granted", granted)
            fields = (_id("to", to), _uint("prevote_term", prevote_term, U16))
        case VoteResponseItem(to, granted):
            low = _flag("granted", granted)
            fields = (_id("to", to),)
        case ObstacleItem(t, x, y, vx, vy, radius):
            radius = _finite("obstacle.radius", radius)
            if radius < 0.0:
                raise ValueError(f"obstacle.radius: cannot be negative, got {radius!r}")
            fields = (
                _pos("obstacle.x", x),
                _pos("obstacle.y", y),
                _vel("obstacle.vx", vx),
                _vel("obstacle.vy", vy),
                min(math.ceil(radius * RADIUS_SCALE - 1e-9), 0xFF),
                _age("obstacle.t", t, stamp_ticks),
            )
        case PlanChunkItem(index, data):
            if plan_len is None:
                raise ValueError("items: a plan chunk must follow the frame's heartbeat item")
            _uint("index", index, n_chunks(plan_len) - 1)
            start, end = chunk_bounds(plan_len, index)
            if not isinstance(data, bytes) or len(data) != end - start:
                raise ValueError(
                    f"data: chunk {index} of a {plan_len} B plan is {end - start} B, "
                    f"got {data!r:.40}"
                )
            return bytes((kind << 4 | index,)) + data
    return bytes((kind << 4 | low,)) + _ITEM_FIELDS[kind].pack(*fields)


def _body(frame: AcousticFrame) -> bytes:
    """Everything of the frame but its tag; raises ValueError naming a bad field."""
    s, tgt = frame.state, frame.target
    if s.role not in ROLES:
        raise ValueError(f"role: expected one of {ROLES}, got {s.role!r}")
    stamp = floor_ticks("stamp", frame.stamp, STAMP_MAX_TICKS)
    flags = LAYOUT_VERSION << 6 | ROLES.index(s.role) << 4 | (tgt is not None) << 3
    leader = NO_LEADER if s.leader == -1 else _id("leader", s.leader)
    out = bytearray((flags, _id("sender", frame.sender)))
    out += stamp.to_bytes(3, "big")
    out += _STATE.pack(
        _pos("x", s.x),
        _pos("y", s.y),
        _angle("phi", s.phi),
        _speed("v", s.v),
        _uint("term", s.term, U16),
        leader,
    )
    if tgt is not None:
        out += _TARGET.pack(
            _pos("target.x", tgt.x),
            _pos("target.y", tgt.y),
            _vel("target.vx", tgt.vx),
            _vel("target.vy", tgt.vy),
            _age("target.t", tgt.t, stamp),
        )
    plan_len: int | None = None
    for item in frame.items:
        if isinstance(item, HeartbeatItem):
            if plan_len is not None:
                raise ValueError("items: at most one heartbeat item per frame")
            plan_len = _uint("plan_len", item.plan_len, U16)
        out += _encode_item(item, stamp, plan_len)
    return bytes(out)


def _tag(body: bytes, key: bytes) -> bytes:
    return hmac.new(key, TAG_DOMAIN + body, hashlib.sha256).digest()[:TAG_BYTES]


def encode_frame(frame: AcousticFrame, key: bytes) -> bytes:
    """The frame's bytes with their tag; ValueError("<field>: ...") for a value out of range."""
    body = _body(frame)
    return body + _tag(body, key)


# -- decode -----------------------------------------------------------------------------


def decode_frame(data: bytes, key: bytes) -> AcousticFrame:
    """The frame in `data`, once its tag proves it was made with `key`; else FrameError."""
    data = bytes(data)
    if len(data) < MIN_FRAME_BYTES:
        raise FrameError("short", f"{len(data)} B, a frame has at least {MIN_FRAME_BYTES}")
    body, tag = data[:-TAG_BYTES], data[-TAG_BYTES:]
    if not hmac.compare_digest(tag, _tag(body, key)):
        raise FrameError("bad_tag")
    return _parse(body)


def _parse(body: bytes) -> AcousticFrame:
    """The frame of an authenticated body (no tag)."""
    flags, sender = body[0], body[1]
    if flags >> 6 != LAYOUT_VERSION:
        raise FrameError("version", f"layout version {flags >> 6}, this is {LAYOUT_VERSION}")
    role, has_target = flags >> 4 & 0b11, flags >> 3 & 1
    if role >= len(ROLES) or flags & 0b111 or sender > MAX_ID:
        raise FrameError("layout", f"header {body[:2].hex()}")
    stamp_ticks = int.from_bytes(body[2:5], "big")
    stamp = stamp_ticks / TIME_SCALE
    at = HEADER_BYTES
    x, y, phi, v, term, leader = _STATE.unpack_from(body, at)
    at += STATE_BYTES
    state = StateField(
        x / POS_SCALE,
        y / POS_SCALE,
        phi * TAU / ANGLE_STEPS,
        v / SPEED_SCALE,
        term,
        -1 if leader == NO_LEADER else leader,
        ROLES[role],
    )
    target = None
    if has_target:
        if len(body) < at + TARGET_BYTES:
            raise FrameError("layout", "the target field is cut short")
        tx, ty, vx, vy, age = _TARGET.unpack_from(body, at)
        at += TARGET_BYTES
        target = TargetField(
            stamp - age / AGE_SCALE, tx / POS_SCALE, ty / POS_SCALE, vx / VEL_SCALE, vy / VEL_SCALE
        )
    items: list[Item] = []
    plan_len: int | None = None
    while at < len(body):
        kind, low = body[at] >> 4, body[at] & 0x0F
        at += 1
        if kind == T_CHUNK:
            if plan_len is None:
                raise FrameError("layout", "a plan chunk without a heartbeat before it")
            if low >= n_chunks(plan_len):
                raise FrameError("layout", f"chunk {low} of a {plan_len} B plan")
            start, end = chunk_bounds(plan_len, low)
            if len(body) < at + end - start:
                raise FrameError("layout", f"chunk {low} cut short")
            items.append(PlanChunkItem(low, body[at : at + end - start]))
            at += end - start
            continue
        fmt = _ITEM_FIELDS.get(kind)
        if fmt is None:
            raise FrameError("layout", f"item type {kind}")
        if len(body) < at + fmt.size:
            raise FrameError("layout", f"item type {kind} cut short")
        fields = fmt.unpack_from(body, at)
        at += fmt.size
        item = _item(kind, low, fields, stamp_ticks)
        if isinstance(item, HeartbeatItem):
            if plan_len is not None:
                raise FrameError("layout", "two heartbeat items")
            plan_len = item.plan_len
        items.append(item)
    return AcousticFrame(sender, stamp, state, target, tuple(items))


def _item(kind: int, low: int, fields: tuple[int, ...], stamp_ticks: int) -> Item:
    flagged = kind in (T_ACK, T_PREVOTE_RESP, T_VOTE_RESP)
    if low > (1 if flagged else 0):
        raise FrameError("layout", f"item type {kind} with low bits {low:#x}")
    if kind in (T_ACK, T_PREVOTE_RESP, T_VOTE_RESP) and fields[0] > MAX_ID:
        raise FrameError("layout", f"item type {kind} addressed to {fields[0]}")
    if kind == T_HEARTBEAT:
        return HeartbeatItem(*fields)
    if kind == T_ACK:
        to, version, sent = fields
        sent_ticks = stamp_ticks - (stamp_ticks - sent) % SENT_AT_WRAP
        if sent_ticks < 0:
            raise FrameError("layout", f"an ack's sent_at before time 0 (stamp {stamp_ticks})")
        return AckItem(to, bool(low), version, sent_ticks / TIME_SCALE)
    if kind == T_PREVOTE:
        return PreVoteRequestItem(*fields)
    if kind == T_PREVOTE_RESP:
        return PreVoteResponseItem(fields[0], bool(low), fields[1])
    if kind == T_VOTE:
        return VoteRequestItem(*fields)
    if kind == T_OBSTACLE:
        x, y, vx, vy, radius, age = fields
        return ObstacleItem(
            stamp_ticks / TIME_SCALE - age / AGE_SCALE,
            x / POS_SCALE,
            y / POS_SCALE,
            vx / VEL_SCALE,
            vy / VEL_SCALE,
            radius / RADIUS_SCALE,
        )
    return VoteResponseItem(fields[0], bool(low))


def quantize(frame: AcousticFrame) -> AcousticFrame:
    """The frame as a receiver decodes it: every field at its wire resolution."""
    return _parse(_body(frame))


# -- replays ----------------------------------------------------------------------------


class ReplayGuard:
    """Refuses authenticated frames heard before: each sender's stamps must rise.

    A sender sends one frame per cycle, so its stamps strictly increase; a frame
    whose stamp is not above the newest accepted one of its sender is a replay.
    The age bound covers a receiver that restarted and forgot those stamps: a
    recorded frame older than `max_age_s` is refused anyway, so after a restart
    only frames of the last `max_age_s` could be replayed, each at most once and
    only before the sender's next genuine frame. `max_skew_s` allows for the
    sender's clock running ahead of the receiver's.
    """

    def __init__(self, max_age_s: float, max_skew_s: float = 1.0) -> None:
        if not max_age_s > 0.0 or not max_skew_s >= 0.0:
            raise ValueError(f"max_age_s > 0 and max_skew_s >= 0, got {max_age_s}, {max_skew_s}")
        self.max_age_s = max_age_s
        self.max_skew_s = max_skew_s
        self._newest: dict[int, float] = {}

    def check(self, sender: int, stamp: float, now: float) -> str | None:
        """None (and the stamp remembered) for a fresh frame, else why not."""
        newest = self._newest.get(sender)
        if newest is not None and stamp <= newest:
            return "replayed"
        if now - stamp > self.max_age_s:
            return "stale"
        if stamp > now + self.max_skew_s:
            return "future"
        self._newest[sender] = stamp
        return None
