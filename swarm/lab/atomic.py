"""Files that are either the old version or the new one, never half of either.

A campaign's report and figures are rewritten in place by every run and every
resume; a crash or a kill mid-write must not leave a torn file where a reader
(or the next resume) expects a whole one. So every such file is written under
a temporary name in the same directory (same file system, so the rename is
atomic), synced, and renamed over the old one; the directory is synced too, so
the rename itself survives a crash of the machine.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


def fsync_dir(directory: Path) -> None:
    """Make a rename or a creation in `directory` durable."""
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path to write `path`'s new content to; renamed over `path` on success.

    The temporary name keeps `path`'s suffix, so writers that pick a format by
    the suffix (matplotlib's savefig) write the right one. On an exception the
    temporary file is removed and `path` is left as it was.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.stem}.{os.getpid()}.tmp{final.suffix}")
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    fsync_dir(final.parent)


def atomic_write(path: str | Path, data: str | bytes) -> Path:
    """Replace `path`'s content with `data` (text is written as UTF-8) atomically."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with atomic_path(path) as tmp:
        tmp.write_bytes(raw)
    return Path(path)
