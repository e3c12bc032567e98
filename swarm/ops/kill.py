"""`swarm kill`: SIGKILL one AUV's process, exactly like `kill -9 PID`.

Apart from `swarm.ops.client` because it needs no bus, no codec and no scenario:
only the registry, so the command answers at once (a tenth of a second, not the
second that importing the client's Zenoh and numpy stack costs).
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

from swarm.ops import registry
from swarm.ops.errors import OpsError


def _cmdline(pid: int) -> list[str]:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return []
    return [x.decode(errors="replace") for x in raw.split(b"\0") if x]


def kill(swarm: str | None, auv: int, sig: int = signal.SIGKILL) -> int:
    """SIGKILL one AUV's process; returns its pid. Refuses a pid that is no longer that AUV."""
    try:
        entry = registry.find(swarm)
    except LookupError as e:
        raise OpsError(str(e)) from None
    pid = entry.get("pids", {}).get("auv", {}).get(str(auv))
    if pid is None:
        raise OpsError(f"swarm {entry['swarm']} has no AUV {auv} (ids {entry.get('ids')})")
    cmd = _cmdline(int(pid))
    if not registry.pid_alive(int(pid)) or not cmd:
        raise OpsError(f"AUV{auv} (pid {pid}) is not running")
    want = ["--id", str(auv)]
    ok = any(cmd[i : i + 2] == want for i in range(len(cmd))) and entry["swarm"] in cmd
    if not ok:
        raise OpsError(f"pid {pid} is no longer AUV{auv} of swarm {entry['swarm']}; not killing")
    os.kill(int(pid), sig)
    return int(pid)
