"""runs.jsonl as an append-only log, so an interrupted campaign keeps every run it finished.

Each finished job's lines (one per experiment that uses the run) go to the
file in one `write` on a file opened for appending, then are flushed and
fsynced before the next job is noted. A process stopped by a signal therefore
leaves only whole lines; a hard kill or a crash of the machine mid-write can
leave a torn last line, which `read_runs` drops with a warning (the run is
simply run again). Lines come in completion order; readers key them by entry,
so nothing depends on that order.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from swarm.lab.atomic import atomic_write


class RunLogError(ValueError):
    """runs.jsonl is damaged somewhere other than its last line; the message says where."""


class RunLog:
    """Appends records to runs.jsonl, each batch durable before `append` returns."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def append(self, records: Sequence[dict[str, Any]]) -> None:
        data = "".join(json.dumps(r) + "\n" for r in records).encode("utf-8")
        view = memoryview(data)
        while view:  # a regular file takes it in one write; loop for the letter of POSIX
            view = view[os.write(self._fd, view) :]
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> RunLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def read_runs(path: Path) -> list[dict[str, Any]]:
    """The records in runs.jsonl ([] if none); a torn last line is dropped with a warning.

    Any other line that is not a JSON object is damage this program does not
    cause, so it is an error rather than something to guess around.
    """
    try:
        text = path.read_bytes().decode("utf-8", errors="replace")
    except FileNotFoundError:
        return []
    lines = text.split("\n")
    tail = lines.pop()  # "" when the file ends with a newline, as every whole write does
    records: list[dict[str, Any]] = []
    for i, line in enumerate(lines, 1):
        rec = _parse(line)
        if rec is None:
            raise RunLogError(f"{path}: line {i} is not a JSON record")
        records.append(rec)
    if tail:
        msg = f"{path}: ignoring a torn last line (line {len(lines) + 1}, {len(tail)} bytes)"
        print(f"swarm: warning: {msg}", file=sys.stderr)
    return records


def _parse(line: str) -> dict[str, Any] | None:
    try:
        rec = json.loads(line)
    except ValueError:
        return None
    return rec if isinstance(rec, dict) else None


def rewrite_runs(path: Path, records: Sequence[dict[str, Any]]) -> None:
    """Replace runs.jsonl atomically with `records` (a resume keeps only what it will reuse)."""
    atomic_write(path, "".join(json.dumps(r) + "\n" for r in records))
