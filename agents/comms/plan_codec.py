"""The leader's hunting plan (`TaskState`) in a few hundred bytes, and in chunks.

An acoustic frame has room for a few dozen bytes of plan at most, so the plan
travels as up to `MAX_CHUNKS` chunks, one or a few per frame, and each follower
puts it back together (`PlanAssembler`). The layout puts the fields that a
replan rarely changes first and the ones that every replan changes last, so a
replan that keeps the ring changes only the tail chunks; a follower that holds
the previous version needs only those (`PlanSender` marks them in the
heartbeat's `changed` bitmap).

Layout (big-endian; positions are u16 at 0.1 m, 0..6553.5 m, rounded to nearest
and clamped into that range, since a point off the chart is unreachable anyway):

    stable   radius u16 (0.1 m, 0..6553.5 m; raises outside)
             base_point x, y
             target_heading u16 (2*pi/65536 steps; decodes into (-pi, pi])
             n_points u8, then each point x, y
             one owner byte per point: the AUV assigned to it, 255 for none
             n_live u8, then the live ids u8, sorted and unique
    volatile t u24 (10 ms, floored; 0..167772.15 s; raises outside)
             target_xy x, y
             reason u8 (index in REASONS; an unknown reason is sent as "")
             n_track u8, then up to 3 samples of the track (first, middle, last),
             each: time after t u16 (10 ms, rounded, clamped to 0..655.35 s), x, y

Ids are 0..254. `assignment` decodes sorted by AUV id; one point has at most one
owner (a plan with two owners of one point raises).
"""

from __future__ import annotations

import hashlib
import math
import struct
from collections import Counter
from dataclasses import dataclass

from agents.task import TaskState

MAX_CHUNKS = 16
MIN_CHUNK_BYTES = 8
NO_OWNER = 255
MAX_ID = 254
REASONS = ("", "initial", "deviation", "failure", "periodic", "membership", "leader")
MAX_TRACK_SAMPLES = 3

POS_SCALE = 10  # 0.1 m
POS_MAX = 0xFFFF / POS_SCALE
TIME_SCALE = 100  # 10 ms
T_MAX = 0xFFFFFF / TIME_SCALE
TAU = 2.0 * math.pi
ANGLE_STEPS = 1 << 16

_HEAD = struct.Struct(">HHHH")  # radius, base x, base y, heading
_XY = struct.Struct(">HH")
_SAMPLE = struct.Struct(">HHH")  # time after t, x, y


# -- chunks -----------------------------------------------------------------------------


def chunk_size(plan_len: int) -> int:
    """Bytes per chunk: at least 8, and large enough that 16 chunks hold the plan."""
    return max(MIN_CHUNK_BYTES, math.ceil(plan_len / MAX_CHUNKS))


def n_chunks(plan_len: int) -> int:
    """How many chunks a blob of `plan_len` bytes takes (0 for an empty blob)."""
    if plan_len < 0:
        raise ValueError(f"plan_len: expected >= 0, got {plan_len}")
    return math.ceil(plan_len / chunk_size(plan_len))


def chunk_bounds(plan_len: int, index: int) -> tuple[int, int]:
    """[start, end) of chunk `index`: the wire derives a chunk's length from it."""
    if not 0 <= index < n_chunks(plan_len):
        raise ValueError(f"index: chunk {index} outside 0..{n_chunks(plan_len) - 1}")
    size = chunk_size(plan_len)
    start = index * size
    return start, min(plan_len, start + size)


def plan_digest(blob: bytes) -> int:
    """A u16 check of the assembled blob: catches a chunk taken from the wrong version."""
    return int.from_bytes(hashlib.sha256(blob).digest()[:2], "big")


def _chunks(blob: bytes) -> list[bytes]:
    return [blob[a:b] for a, b in (chunk_bounds(len(blob), i) for i in range(n_chunks(len(blob))))]


# -- fields -----------------------------------------------------------------------------


def _finite(field: str, value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{field}: expected a finite number, got {value!r}")
    return float(value)


def _pos(field: str, value: float) -> int:
    """A coordinate at 0.1 m, clamped into the u16 range."""
    k = round(_finite(field, value) * POS_SCALE)
    return min(max(k, 0), 0xFFFF)


def _angle(field: str, value: float) -> int:
    return round((_finite(field, value) % TAU) / TAU * ANGLE_STEPS) % ANGLE_STEPS


def _angle_value(k: int) -> float:
    a = k * TAU / ANGLE_STEPS
    return a - TAU if a > math.pi else a


def floor_ticks(field: str, value: float, limit: int) -> int:
    """The largest k with k / 100 <= value: a decoded time is never later than the true one.

    Corrected against the decoded grid itself, so that floating point cannot put
    k / 100 above `value` (and re-encoding a decoded time gives the same k).
    """
    value = _finite(field, value)
    k = math.floor(value * TIME_SCALE)
    while (k + 1) / TIME_SCALE <= value:
        k += 1
    while k / TIME_SCALE > value:
        k -= 1
    if not 0 <= k <= limit:
        raise ValueError(f"{field}: {value!r} s outside 0..{limit / TIME_SCALE:g} s")
    return k


def _id(field: str, value: int) -> int:
    if type(value) is not int or not 0 <= value <= MAX_ID:
        raise ValueError(f"{field}: expected an id in 0..{MAX_ID}, got {value!r}")
    return value


def _count(field: str, n: int) -> int:
    if n > 0xFF:
        raise ValueError(f"{field}: at most 255 entries, got {n}")
    return n


def _track_samples(
    track: tuple[tuple[float, float, float], ...],
) -> list[tuple[float, float, float]]:
    """First, middle and last sample: enough for a follower to see where the target goes."""
    n = len(track)
    return [track[i] for i in sorted({0, n // 2, n - 1})] if n else []


# -- the plan ---------------------------------------------------------------------------


def encode_plan(task: TaskState | None) -> bytes:
    """The compact blob of `task` (module doc); None is the empty blob."""
    if task is None:
        return b""
    radius = _finite("radius", task.radius)
    if not 0.0 <= radius <= POS_MAX:
        raise ValueError(f"radius: {radius!r} m outside 0..{POS_MAX:g} m")
    n = _count("points", len(task.points))
    owners = [NO_OWNER] * n
    for auv, idx in task.assignment:
        _id("assignment", auv)
        if type(idx) is not int or not 0 <= idx < n:
            raise ValueError(f"assignment: point index {idx!r} outside 0..{n - 1}")
        if owners[idx] != NO_OWNER:
            raise ValueError(f"assignment: point {idx} has two owners, {owners[idx]} and {auv}")
        owners[idx] = auv
    live = sorted({_id("live", i) for i in task.live})
    out = bytearray(
        _HEAD.pack(
            round(radius * POS_SCALE),
            _pos("base_point", task.base_point[0]),
            _pos("base_point", task.base_point[1]),
            _angle("target_heading", task.target_heading),
        )
    )
    out.append(n)
    for x, y in task.points:
        out += _XY.pack(_pos("points", x), _pos("points", y))
    out += bytes(owners)
    out.append(_count("live", len(live)))
    out += bytes(live)
    # the volatile tail
    t_k = floor_ticks("t", task.t, 0xFFFFFF)
    out += t_k.to_bytes(3, "big")
    out += _XY.pack(_pos("target_xy", task.target_xy[0]), _pos("target_xy", task.target_xy[1]))
    out.append(REASONS.index(task.reason) if task.reason in REASONS else 0)
    samples = _track_samples(task.track)
    out.append(len(samples))
    t_q = t_k / TIME_SCALE
    for ts, x, y in samples:
        dk = round((_finite("track", ts) - t_q) * TIME_SCALE)
        out += _SAMPLE.pack(min(max(dk, 0), 0xFFFF), _pos("track", x), _pos("track", y))
    return bytes(out)


class _Reader:
    """Reads the blob front to back; running out is a malformed blob."""

    def __init__(self, blob: bytes) -> None:
        self.blob = blob
        self.at = 0

    def take(self, n: int) -> bytes:
        if self.at + n > len(self.blob):
            raise ValueError(f"plan: truncated at byte {self.at} of {len(self.blob)}")
        part = self.blob[self.at : self.at + n]
        self.at += n
        return part

    def unpack(self, fmt: struct.Struct) -> tuple[int, ...]:
        return fmt.unpack(self.take(fmt.size))

    def byte(self) -> int:
        return self.take(1)[0]


def _xy(r: _Reader) -> tuple[float, float]:
    x, y = r.unpack(_XY)
    return x / POS_SCALE, y / POS_SCALE


def decode_plan(blob: bytes) -> TaskState | None:
    """The TaskState of a blob made by `encode_plan`; ValueError if it is malformed."""
    if not blob:
        return None
    r = _Reader(bytes(blob))
    radius, bx, by, heading = r.unpack(_HEAD)
    points = tuple(_xy(r) for _ in range(r.byte()))
    owners = r.take(len(points))
    assignment = []
    for idx, auv in enumerate(owners):
        if auv == NO_OWNER:
            continue
        if auv > MAX_ID:
            raise ValueError(f"plan: owner byte {auv} of point {idx}")
        assignment.append((auv, idx))
    live = tuple(r.take(r.byte()))
    if any(a >= b for a, b in zip(live, live[1:], strict=False)) or any(i > MAX_ID for i in live):
        raise ValueError(f"plan: live ids {live} not sorted, unique ids")
    t = int.from_bytes(r.take(3), "big") / TIME_SCALE
    target_xy = _xy(r)
    code = r.byte()
    if code >= len(REASONS):
        raise ValueError(f"plan: reason code {code}")
    n_track = r.byte()
    if n_track > MAX_TRACK_SAMPLES:
        raise ValueError(f"plan: {n_track} track samples, at most {MAX_TRACK_SAMPLES}")
    track = []
    for _ in range(n_track):
        dk, x, y = r.unpack(_SAMPLE)
        track.append((t + dk / TIME_SCALE, x / POS_SCALE, y / POS_SCALE))
    if r.at != len(blob):
        raise ValueError(f"plan: {len(blob) - r.at} bytes after the end")
    return TaskState(
        t=t,
        target_xy=target_xy,
        target_heading=_angle_value(heading),
        base_point=(bx / POS_SCALE, by / POS_SCALE),
        radius=radius / POS_SCALE,
        points=points,
        assignment=tuple(sorted(assignment)),
        track=tuple(track),
        live=live,
        reason=REASONS[code],
    )


def canonical(task: TaskState | None) -> TaskState | None:
    """The plan as every follower will decode it; the leader should hold this one too."""
    return decode_plan(encode_plan(task))


# -- the leader's side ------------------------------------------------------------------


class PlanSender:
    """Which chunks of the leader's plan go in its next frames.

    A new (term, version) first sends the chunks that changed against the
    version before it, once each; all chunks then go round robin, so a follower
    that missed some, or joined late, is repaired within a few cycles.
    """

    def __init__(self) -> None:
        self._key: tuple[int, int] | None = None
        self._blob = b""
        self._chunks: list[bytes] = []
        self._changed = 0
        self._digest = plan_digest(b"")
        self._pending: list[int] = []  # changed chunks not yet sent for this version
        self._cursor = 0  # next chunk of the round robin

    def update(self, term: int, version: int, task: TaskState | None) -> None:
        """The leader's register now; a new (term, version) is encoded and diffed once."""
        if (term, version) == self._key:
            return
        blob = encode_plan(task)
        chunks = _chunks(blob)
        if self._key == (term, version - 1) and len(blob) == len(self._blob):
            old = self._chunks
            changed = sum(1 << i for i, c in enumerate(chunks) if c != old[i])
        else:
            changed = (1 << len(chunks)) - 1
        self._key, self._blob, self._chunks = (term, version), blob, chunks
        self._changed, self._digest = changed, plan_digest(blob)
        self._pending = [i for i in range(len(chunks)) if changed >> i & 1]
        self._cursor = 0

    def heartbeat_fields(self) -> tuple[int, int, int]:
        """(plan_len, changed bitmap, digest) of the current version, for the HeartbeatItem."""
        return len(self._blob), self._changed, self._digest

    def take_chunks(self, budget_bytes: int) -> list[tuple[int, bytes]]:
        """(index, data) chunks whose items (1 + len(data) bytes each) fit in `budget_bytes`."""
        out: list[tuple[int, bytes]] = []
        for i in list(self._pending):
            cost = 1 + len(self._chunks[i])
            if cost <= budget_bytes:
                out.append((i, self._chunks[i]))
                budget_bytes -= cost
                self._pending.remove(i)
        taken = {i for i, _ in out}
        n = len(self._chunks)
        start = self._cursor
        for step in range(n):
            i = (start + step) % n
            cost = 1 + len(self._chunks[i])
            if i in taken or cost > budget_bytes:
                continue
            out.append((i, self._chunks[i]))
            budget_bytes -= cost
            self._cursor = (i + 1) % n
        return out


# -- a follower's side ------------------------------------------------------------------


@dataclass(slots=True)
class _Assembly:
    term: int
    version: int
    plan_len: int
    digest: int
    parts: dict[int, bytes]
    based: set[int]  # the parts taken from the previous version, not heard from the leader


@dataclass(frozen=True, slots=True)
class _Complete:
    term: int
    version: int
    blob: bytes
    task: TaskState | None


class PlanAssembler:
    """A follower's copy of the leader's plan, put together from the chunks it hears.

    Holds the newest complete blob and the one being assembled, nothing more.
    `stats` counts what was thrown away: "digest_mismatch" (an assembled blob
    that is not the leader's), "malformed" (one that does not decode),
    "chunk_bad_length", "chunk_ignored" (a chunk of no plan being assembled).
    """

    def __init__(self) -> None:
        self._complete: _Complete | None = None
        self._assembly: _Assembly | None = None
        self.stats: Counter[str] = Counter()

    def on_heartbeat(
        self, term: int, version: int, plan_len: int, changed: int, digest: int
    ) -> None:
        """The leader holds (term, version) now: start assembling it unless held or older."""
        key = (term, version)
        done = self._complete
        if done is not None and key <= (done.term, done.version):
            return
        asm = self._assembly
        if asm is not None:
            if (asm.term, asm.version) > key:
                return
            if (asm.term, asm.version, asm.plan_len, asm.digest) == (*key, plan_len, digest):
                return
        n_chunks(plan_len)  # raises on a negative length
        parts: dict[int, bytes] = {}
        if done is not None and (done.term, done.version + 1) == key and len(done.blob) == plan_len:
            for i, chunk in enumerate(_chunks(done.blob)):
                if not changed >> i & 1:
                    parts[i] = chunk
        self._assembly = _Assembly(term, version, plan_len, digest, parts, set(parts))
        self._finish()

    def on_chunk(self, term: int, version: int, index: int, data: bytes) -> None:
        """One chunk heard; completes the plan when it was the last one missing."""
        asm = self._assembly
        if asm is None or (asm.term, asm.version) != (term, version):
            self.stats["chunk_ignored"] += 1
            return
        if not 0 <= index < n_chunks(asm.plan_len):
            self.stats["chunk_bad_length"] += 1
            return
        start, end = chunk_bounds(asm.plan_len, index)
        if len(data) != end - start:
            self.stats["chunk_bad_length"] += 1
            return
        asm.parts[index] = bytes(data)
        asm.based.discard(index)
        self._finish()

    def newest(self, term: int) -> tuple[int, TaskState | None] | None:
        """(version, task) of the newest complete plan of `term`, or None."""
        done = self._complete
        if done is None or done.term != term:
            return None
        return done.version, done.task

    def _finish(self) -> None:
        asm = self._assembly
        if asm is None or len(asm.parts) < n_chunks(asm.plan_len):
            return
        blob = b"".join(asm.parts[i] for i in range(len(asm.parts)))
        if plan_digest(blob) != asm.digest:
            self.stats["digest_mismatch"] += 1
            self._forget(asm)
            return
        try:
            task = decode_plan(blob)
        except ValueError:
            self.stats["malformed"] += 1
            self._forget(asm)
            return
        self._complete = _Complete(asm.term, asm.version, blob, task)
        self._assembly = None
        self.stats["complete"] += 1

    @staticmethod
    def _forget(asm: _Assembly) -> None:
        """After a bad blob: drop the parts taken from the previous version, or all of them."""
        drop = asm.based or set(asm.parts)
        asm.parts = {i: c for i, c in asm.parts.items() if i not in drop}
        asm.based = set()
