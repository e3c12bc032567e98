"""Reading and writing files that an untrusted name could point anywhere.

A scenario's map, a scenario file or a registry entry is read only if it is a
regular file (not /dev/zero, a FIFO or a directory) and only up to a stated
size, so a bad path is an error instead of a read until memory runs out.
Files in the run directory are written through a fresh temporary file
(`tempfile.mkstemp`: O_EXCL, mode 0600, so a planted name or symlink is never
opened) renamed over the target (a rename replaces a name, it never follows it).
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path


class UnreadableFile(ValueError):
    """A file is not a regular file or is over its size limit; str() says which."""


def read_regular(path: str | Path, limit: int, *, follow_symlinks: bool = True) -> bytes:
    """The bytes of a regular file of at most `limit` bytes.

    Opened non-blocking so a FIFO cannot hang the open; the type and size are
    checked on the open descriptor, and at most limit + 1 bytes are read in case
    the file grows after the check. FileNotFoundError passes through.
    """
    flags = os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC
    if not follow_symlinks:
        flags |= os.O_NOFOLLOW
    try:
        fd = os.open(path, flags)
    except OSError as e:
        if isinstance(e, FileNotFoundError):
            raise
        raise UnreadableFile(f"cannot open {path}: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise UnreadableFile(f"{path} is not a regular file")
        if st.st_size > limit:
            raise UnreadableFile(f"{path} is {st.st_size} bytes, over the limit of {limit}")
    except BaseException:
        os.close(fd)
        raise
    with os.fdopen(fd, "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise UnreadableFile(f"{path} is over the limit of {limit} bytes")
    return data


def write_private(path: Path, data: bytes) -> None:
    """Atomically replace `path` with `data` (mode 0600) via a fresh file in its directory."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
