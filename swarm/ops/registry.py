"""Where running swarms are written down, so `swarm status/kill/restart/netem` can find them.

`swarm launch` writes one JSON file per swarm (its endpoints, the pids of its
processes, the scenario, and the launcher's pid and start time) into the
per-user run directory (checked private: swarm.mission.rundir) and removes it
on exit. Each write goes through a fresh temporary file renamed over the entry
(swarm.mission.files), so a reader never sees half an entry and a planted name
is never written through. An entry whose launcher is gone (a SIGKILLed launcher
cannot clean up) or whose pid now names another process (same pid, other start
time) is stale: readers ignore it, and remove it when no launcher holds the
name. A malformed entry is skipped with a one-line warning naming the file.
"""

from __future__ import annotations

import contextlib
import json
import sys
from pathlib import Path
from typing import Any

from swarm.mission.files import UnreadableFile, read_regular, write_private
from swarm.mission.paths import runtime_dir
from swarm.ops import reservation
from swarm.ops.process import PID_MAX, same_process, start_time
from swarm.ops.process import pid_alive as pid_alive

MAX_ENTRY_BYTES = 1 << 20  # an entry is a few KB even for the largest live swarm


class MalformedEntry(ValueError):
    """An entry file that is not what `swarm launch` writes; str() says what is wrong."""


def path_of(swarm: str) -> Path:
    return runtime_dir() / f"{swarm}.json"


def launcher_identity(pid: int) -> dict[str, Any]:
    """The entry fields that name the launcher process: its pid and start time."""
    return {"launcher_pid": pid, "launcher_start": start_time(pid)}


def write(entry: dict[str, Any]) -> Path:
    """Atomically (re)write a swarm's entry."""
    p = path_of(entry["swarm"])
    write_private(p, json.dumps(entry, indent=1).encode("utf-8"))
    return p


def remove(swarm: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        path_of(swarm).unlink()


def parse_entry(raw: bytes, swarm: str) -> dict[str, Any]:
    """The entry in `raw`, checked for the fields readers rely on; MalformedEntry if not."""
    try:
        entry = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise MalformedEntry("not JSON") from None
    if not isinstance(entry, dict):
        raise MalformedEntry("not a JSON object")
    if entry.get("swarm") != swarm:
        raise MalformedEntry(f"its swarm field is {entry.get('swarm')!r}, not {swarm!r}")
    if "launcher_start" not in entry:
        raise MalformedEntry("launcher_start is missing")
    pid, start = entry.get("launcher_pid"), entry["launcher_start"]
    if type(pid) is not int or not 0 < pid <= PID_MAX:
        raise MalformedEntry(f"launcher_pid is {pid!r}, expected a pid")
    if start is not None and type(start) is not int:
        raise MalformedEntry(f"launcher_start is {start!r}, expected an integer")
    for key in ("endpoints", "pids"):
        if not isinstance(entry.get(key, {}), dict):
            raise MalformedEntry(f"{key} is not an object")
    return entry


def _warn(p: Path, why: object) -> None:
    print(f"swarm: warning: skipping malformed registry entry {p}: {why}", file=sys.stderr)


def _remove_stale(swarm: str, p: Path) -> None:
    """Remove a stale entry unless a launcher holds the name (it may be writing a new one)."""
    held = reservation.try_reserve(swarm)
    if held is None:
        return
    try:
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
    finally:
        held.release()


def read(swarm: str) -> dict[str, Any] | None:
    """The live entry of one swarm, or None (missing, stale or malformed)."""
    p = path_of(swarm)
    try:
        entry = parse_entry(read_regular(p, MAX_ENTRY_BYTES, follow_symlinks=False), swarm)
    except FileNotFoundError:
        return None
    except (MalformedEntry, UnreadableFile) as e:
        _warn(p, e)
        return None
    if not same_process(entry["launcher_pid"], entry["launcher_start"]):
        _remove_stale(swarm, p)
        return None
    return entry


def live_swarms() -> list[dict[str, Any]]:
    out = []
    for p in sorted(runtime_dir().glob("*.json")):
        entry = read(p.stem)
        if entry is not None:
            out.append(entry)
    return out


def find(swarm: str | None) -> dict[str, Any]:
    """The entry to operate on; LookupError says why there is none."""
    if swarm:
        entry = read(swarm)
        if entry is None:
            raise LookupError(f"no running swarm named {swarm!r} (registry: {runtime_dir()})")
        return entry
    running = live_swarms()
    if not running:
        raise LookupError(f"no running swarm (registry: {runtime_dir()}); start one: swarm launch")
    if len(running) > 1:
        names = ", ".join(e["swarm"] for e in running)
        raise LookupError(f"several swarms are running ({names}): pick one with --swarm NAME")
    return running[0]


def endpoints(entry: dict[str, Any]) -> list[str]:
    """Every endpoint of a swarm: the launcher's, the world's and each AUV's."""
    eps = entry.get("endpoints", {})
    out = [eps.get("launcher"), eps.get("world"), *eps.get("auv", {}).values()]
    return [e for e in out if e]
