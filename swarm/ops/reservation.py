"""A swarm name, reserved by one launcher for its whole life, before it starts anything.

Checking the registry for a name and writing an entry later leaves a gap in
which two `swarm launch --swarm X` both pass the check and then share one log
directory and result file. Instead each launcher holds an exclusive `flock` on
`NAME.lock` in the run directory (opened O_NOFOLLOW, close-on-exec, so children
do not inherit it). The kernel drops the lock when its holder dies, however it
dies, so a dead owner's reservation is reclaimed by the next launch without
a check-then-delete race between two reclaimers, which an O_EXCL file plus a
pid test would have. The file holds the owner's pid and start time, for the
error message. A lock taken on a file that was unlinked meanwhile (its owner
released it) is on a dead name, so the taker retries on the new file.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from dataclasses import dataclass
from pathlib import Path

from swarm.mission.paths import runtime_dir
from swarm.ops.process import start_time


class NameInUse(Exception):
    """The name cannot be reserved (another live launcher holds it); str() says why."""


def lock_path(name: str) -> Path:
    return runtime_dir() / f"{name}.lock"


@dataclass
class Reservation:
    """A held name; `release()` (or the holder's death) frees it."""

    name: str
    path: Path
    fd: int

    def release(self) -> None:
        """Remove the lock file while still holding it, then drop the lock."""
        if self.fd < 0:
            return
        with contextlib.suppress(FileNotFoundError):
            if _same_file(self.fd, self.path):
                os.unlink(self.path)
        os.close(self.fd)
        self.fd = -1


def _same_file(fd: int, path: Path) -> bool:
    st = os.fstat(fd)
    try:
        now = os.lstat(path)
    except FileNotFoundError:
        return False
    return (st.st_dev, st.st_ino) == (now.st_dev, now.st_ino)


def _owner(fd: int) -> str:
    with contextlib.suppress(OSError, ValueError, TypeError, KeyError):
        who = json.loads(os.pread(fd, 4096, 0))
        return f" (launcher pid {int(who['pid'])})"
    return ""


def try_reserve(name: str) -> Reservation | None:
    """The name's reservation, or None if a live process holds it."""
    path = lock_path(name)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
        except OSError as e:  # a symlink (ELOOP) or a directory planted at the name
            raise NameInUse(f"cannot reserve swarm name {name!r}: {path}: {e.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        if _same_file(fd, path):
            break
        os.close(fd)  # released and unlinked between our open and our lock: try the new file
    pid = os.getpid()
    os.ftruncate(fd, 0)
    os.pwrite(fd, json.dumps({"pid": pid, "start": start_time(pid)}).encode(), 0)
    return Reservation(name, path, fd)


def reserve(name: str) -> Reservation:
    """The name's reservation; NameInUse if a live launcher holds it."""
    held = try_reserve(name)
    if held is not None:
        return held
    who = ""
    with contextlib.suppress(OSError):
        fd = os.open(lock_path(name), os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
        try:
            who = _owner(fd)
        finally:
            os.close(fd)
    raise NameInUse(
        f"a swarm named {name!r} is already running{who}: pick another --swarm, "
        "or stop that launch first"
    )
