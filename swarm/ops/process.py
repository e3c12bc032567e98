"""Whether a recorded process is still the one that was recorded.

A pid alone names a process only until it exits: the kernel hands the number
to a later process. The start time (field 22 of /proc/PID/stat, clock ticks
since boot) is fixed for a process's life, so pid + start time name one
process; a registry entry records both at launch. Where /proc is missing (not
Linux), `start_time` is None and only the pid is compared.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

PID_MAX = 2**22  # Linux's limit on pid_max (/proc/sys/kernel/pid_max)


def _stat_fields(pid: int) -> list[str] | None:
    """The fields of /proc/PID/stat after the command name (field 3 on), or None."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # The command name (field 2) is in parentheses and may itself hold ") ".
    return text.rsplit(")", 1)[1].split()


def start_time(pid: int) -> int | None:
    """The process's start time in clock ticks since boot, or None where unknown."""
    fields = _stat_fields(pid)
    if fields is None or len(fields) < 20:
        return None
    return int(fields[19])  # field 22 of /proc/PID/stat


def pid_alive(pid: int) -> bool:
    """Whether `pid` is a running process (a zombie has exited: it only waits to be reaped)."""
    if not 0 < pid <= PID_MAX:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    with contextlib.suppress(IndexError):
        fields = _stat_fields(pid)
        if fields is not None and fields[0] == "Z":
            return False
    return True


def same_process(pid: int, start: int | None) -> bool:
    """Whether the process recorded as (pid, start) is still running (not a pid reused since)."""
    if not pid_alive(pid):
        return False
    now = start_time(pid)
    return start is None or now is None or now == start
