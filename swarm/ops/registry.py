"""Where running swarms are written down, so `swarm status/kill/restart/netem` can find them.

`swarm launch` writes one JSON file per swarm (its endpoints, the pids of its
processes, the scenario and the launcher's pid) into a per-user runtime
directory and removes it on exit. A file whose launcher is gone (a SIGKILLed
launcher cannot clean up) is stale and is ignored and removed by readers.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
from typing import Any

from swarm.mission.paths import runtime_dir


def path_of(swarm: str) -> Path:
    return runtime_dir() / f"{swarm}.json"


def write(entry: dict[str, Any]) -> Path:
    """Atomically (re)write a swarm's entry."""
    p = path_of(entry["swarm"])
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(entry, indent=1), encoding="utf-8")
    os.replace(tmp, p)
    return p


def remove(swarm: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        path_of(swarm).unlink()


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    # A zombie has exited; it only waits for its parent to reap it.
    with contextlib.suppress(OSError):
        stat = Path(f"/proc/{pid}/stat").read_text()
        if stat.rsplit(")", 1)[1].split()[0] == "Z":
            return False
    return True


def read(swarm: str) -> dict[str, Any] | None:
    """The live entry of one swarm, or None (missing or stale; stale files are removed)."""
    p = path_of(swarm)
    try:
        entry = json.loads(p.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    if not isinstance(entry, dict) or not pid_alive(int(entry.get("launcher_pid", -1))):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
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
