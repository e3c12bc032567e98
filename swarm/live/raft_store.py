"""An AUV node's Raft hard state on disk, so a killed and restarted process keeps its promises.

Raft is safe across restarts only if a node remembers its term, its vote and
its log (here, the task register) from before it died: a node that forgot
its vote of term T can vote again in T and elect a second leader of T. The
live AUV node therefore writes `RaftNode.hard_state` to its state file
whenever it changes, before it sends anything the same call returned, as
etcd's raft requires of its host (HardState is persisted before the messages
of a `Ready` go out).

The file holds one msgpack envelope of the swarm's codec (kind
"raft.hard_state", sender = the AUV id), so it is validated field by field
like a wire message, and a file of another swarm or another AUV is refused.
Writes are atomic: a temporary file in the same directory, fsync, rename over
the old file, fsync of the directory. A crash at any point leaves either the
old state or the new one, never a torn file.
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass
from pathlib import Path

from agents.consensus import HardState
from swarm.net.codec import Codec

STATE_FILE_SUFFIX = ".raft"


class StateFileError(Exception):
    """The state file exists but cannot be used; the message says why."""


@dataclass
class RaftStore:
    """Loads and atomically saves one AUV's hard state; `fsync=False` skips the syncs.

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

    def load(self) -> HardState | None:
        """The saved hard state; None if there is no file; StateFileError if it is unusable."""
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return None
        except OSError as e:
            raise StateFileError(f"{self.path}: cannot read: {e.strerror or e}") from e
        got = self._codec.decode(data)
        if got is None:
            why = ", ".join(sorted(self._codec.dropped)) or "unreadable"
            self._codec.dropped.clear()
            raise StateFileError(f"{self.path}: not a hard state of swarm {self.swarm!r} ({why})")
        if got.sender != self.node_id or not isinstance(got.msg, HardState):
            raise StateFileError(f"{self.path}: written by AUV{got.sender}, not AUV{self.node_id}")
        return got.msg

    def save(self, state: HardState) -> None:
        """Replace the file with `state` atomically (and durably when `fsync`)."""
        start = time.perf_counter()
        data = self._codec.encode(state, self.node_id, 0)
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view) :]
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
        self.saves += 1
        self.save_seconds += time.perf_counter() - start

    def remove(self) -> None:
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()


def state_file_path(run_dir: Path, node_id: int) -> Path:
    """Where AUV `node_id` of the swarm whose run directory is `run_dir` keeps its hard state."""
    return run_dir / f"auv{node_id}{STATE_FILE_SUFFIX}"


def clear_state_files(run_dir: Path) -> None:
    """Remove every AUV's state file: a new launch is a new cluster, starting at term 0."""
    for p in run_dir.glob(f"auv*{STATE_FILE_SUFFIX}"):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
