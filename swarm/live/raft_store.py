"""An AUV node's Raft hard state on disk, so a killed and restarted process keeps its promises.

Raft is safe across restarts only if a node remembers its term, its vote and
its log (here, the task register) from before it died: a node that forgot
its vote of term T can vote again in T and elect a second leader of T. The
live AUV node therefore writes `RaftNode.hard_state` to its state file
whenever it changes, before it sends any answer the same call returned (a
vote, a pre-vote, an acknowledgement), as etcd's raft requires of its host
with asynchronous storage writes: the responses of a storage write go out
after it. Requests and heartbeats may leave first (`swarm.mission.hosts.AuvHost`).

Each state is one msgpack envelope of the swarm's codec (kind
"raft.hard_state", sender = the AUV id), so it is validated field by field
like a wire message, and a file of another swarm or another AUV is refused.

The file has a header page and two slots, each holding a sequence number,
a length, a CRC-32 and one encoded state. A save writes the slot that does
not hold the newest state, in place, and syncs the data (`fdatasync`): one
sync of one preallocated page, no rename and no directory sync, which is
what makes a vote cheap enough to sit on the failover path (about 4 ms here
against 12 ms for write-rename-fsync-fsync). A crash mid-write tears at most
that slot; its CRC fails and `load` takes the other, which holds the state
before the unfinished save, whose answers were never sent. Creating the
file, and growing it when a state outgrows a slot, is the atomic path: a
temporary file, fsync, rename, fsync of the directory.
"""

from __future__ import annotations

import contextlib
import os
import struct
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

from agents.consensus import HardState
from swarm.net.codec import Codec

STATE_FILE_SUFFIX = ".raft"
MAGIC = b"SWRAFT2\0"
HEADER = struct.Struct("<8sI")  # magic, slot size
SLOT = struct.Struct("<QII")  # sequence, payload length, CRC-32 of sequence+length+payload
PAGE = 4096
MIN_SLOT = 4096


class StateFileError(Exception):
    """The state file exists but cannot be used; the message says why."""


@dataclass
class RaftStore:
    """Loads and saves one AUV's hard state, two slots in place; `fsync=False` skips the syncs.

    Without fsync a crash of the machine (not of the process) can lose the last
    writes; it exists to measure what the syncs cost, not for use.
    """

    path: Path
    swarm: str
    node_id: int
    fsync: bool = True

    def __post_init__(self) -> None:
        self._codec = Codec(self.swarm, [HardState])
        self.saves = 0
        self.save_seconds = 0.0  # total time spent in save(), syncs included
        self._fd: int | None = None  # open for in-place saves once the layout is known
        self._slot_size = 0
        self._seq = 0  # sequence number of the newest state in the file
        self._newest = -1  # which slot holds it

    def load(self) -> HardState | None:
        """The saved hard state; None if there is no file; StateFileError if it is unusable."""
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return None
        except OSError as e:
            raise StateFileError(f"{self.path}: cannot read: {e.strerror or e}") from e
        slot_size, slots = self._read_slots(data)
        if not slots:
            why = ", ".join(sorted(self._codec.dropped)) or "no intact slot"
            self._codec.dropped.clear()
            raise StateFileError(f"{self.path}: not a hard state of swarm {self.swarm!r} ({why})")
        seq, index, sender, state = max(slots, key=lambda s: s[0])
        if sender != self.node_id:
            raise StateFileError(f"{self.path}: written by AUV{sender}, not AUV{self.node_id}")
        self._slot_size, self._seq, self._newest = slot_size, seq, index
        return state

    def save(self, state: HardState) -> None:
        """Make `state` the saved one (durably when `fsync`), never tearing the previous one."""
        start = time.perf_counter()
        data = self._codec.encode(state, self.node_id, 0)
        if len(data) > self._slot_size - SLOT.size:
            self._rewrite(data)  # a new file, or a state that outgrew its slot
        else:
            if self._fd is None:  # the layout came from `load`
                self._fd = os.open(self.path, os.O_WRONLY | os.O_NOFOLLOW)
            index = 1 - self._newest
            seq = self._seq + 1
            os.pwrite(self._fd, _slot_bytes(seq, data), PAGE + index * self._slot_size)
            if self.fsync:
                os.fdatasync(self._fd)
            self._seq, self._newest = seq, index
        self.saves += 1
        self.save_seconds += time.perf_counter() - start

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def remove(self) -> None:
        self.close()
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()

    # --- layout -----------------------------------------------------------------------
    def _read_slots(self, data: bytes) -> tuple[int, list[tuple[int, int, int, HardState]]]:
        """(slot size, [(sequence, slot index, sender, state)] of the intact slots)."""
        if len(data) < HEADER.size or data[:8] != MAGIC:
            self._codec.dropped["not a state file"] += 1
            return 0, []
        _, slot_size = HEADER.unpack_from(data)
        out = []
        for index in (0, 1):
            at = PAGE + index * slot_size
            if slot_size < MIN_SLOT or len(data) < at + SLOT.size:
                continue
            seq, length, crc = SLOT.unpack_from(data, at)
            body = data[at + SLOT.size : at + SLOT.size + length]
            if seq == 0 or length > slot_size - SLOT.size or len(body) != length:
                continue
            if zlib.crc32(body, zlib.crc32(struct.pack("<QI", seq, length))) != crc:
                self._codec.dropped["torn slot"] += 1
                continue
            got = self._codec.decode(body)
            if got is not None and isinstance(got.msg, HardState):
                out.append((seq, index, got.sender, got.msg))
        return slot_size, out

    def _rewrite(self, data: bytes) -> None:
        """Create (or grow) the file atomically with `data` in slot 0, then keep it open."""
        self.close()
        slot_size = max(MIN_SLOT, 1 << (SLOT.size + len(data) - 1).bit_length())
        seq = self._seq + 1
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
        try:
            # Preallocated, so that in-place saves never change the file's size or extents
            # and fdatasync has only the data to flush.
            os.posix_fallocate(fd, 0, PAGE + 2 * slot_size)
            os.pwrite(fd, HEADER.pack(MAGIC, slot_size), 0)
            os.pwrite(fd, _slot_bytes(seq, data), PAGE)
            if self.fsync:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, self.path)
        if self.fsync:
            dfd = os.open(self.path.parent, os.O_RDONLY | os.O_DIRECTORY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_NOFOLLOW)
        self._slot_size, self._seq, self._newest = slot_size, seq, 0


def _slot_bytes(seq: int, payload: bytes) -> bytes:
    crc = zlib.crc32(payload, zlib.crc32(struct.pack("<QI", seq, len(payload))))
    return SLOT.pack(seq, len(payload), crc) + payload


def state_file_path(run_dir: Path, node_id: int) -> Path:
    """Where AUV `node_id` of the swarm whose run directory is `run_dir` keeps its hard state."""
    return run_dir / f"auv{node_id}{STATE_FILE_SUFFIX}"


def clear_state_files(run_dir: Path) -> None:
    """Remove every AUV's state file: a new launch is a new cluster, starting at term 0."""
    for p in run_dir.glob(f"auv*{STATE_FILE_SUFFIX}"):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
