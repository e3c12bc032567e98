"""Live swarm: `swarm status` answers at once from the launcher, falls back to the bus, watches."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from swarm.ops import registry
from tests.live_swarm import REPO, LiveSwarm, wait_for

pytestmark = pytest.mark.live


def _status(sw: LiveSwarm, *extra: str) -> tuple[dict | None, float]:
    t = time.monotonic()
    r = sw.cli("status", "--json", *extra, timeout=30)
    took = time.monotonic() - t
    return (json.loads(r.stdout) if r.returncode == 0 else None), took


def _complete(s: dict | None, ids: list[int]) -> bool:
    if s is None or s["leader"] is None or s["world"] is None or not s["world"]["alive"]:
        return False
    return all(s["nodes"][str(a)]["alive"] and s["nodes"][str(a)]["role"] for a in ids)


def test_status_answers_with_every_node_and_watch_stops_cleanly_on_sigint(tmp_path, monkeypatch):
    monkeypatch.setenv("SWARM_RUNTIME_DIR", str(tmp_path))
    with LiveSwarm(tmp_path, "--keep-running", "--duration", "100000") as sw:
        assert sw.wait_agreed(sw.ids, 30) is not None
        assert "status_socket" in sw.entry
        # From the launcher's socket: every node, without listening (--listen would take 5 s).
        s = wait_for(lambda: (got := _status(sw, "--listen", "5")[0]) and _complete(got, sw.ids)
                     and got, 10)  # fmt: skip
        assert s, "status never named every node alive with a role"
        assert s["swarm"] == sw.name and s["leader"] in sw.ids
        _, took = _status(sw, "--listen", "5")
        assert took < 3.0, f"status took {took:.1f} s: not from the launcher's socket"

        watch = subprocess.Popen(
            [sys.executable, "-m", "swarm.cli", "status", "--watch", "0.2", "--swarm", sw.name],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=sw.env, cwd=REPO,
        )  # fmt: skip
        try:
            time.sleep(2.0)
        finally:
            watch.send_signal(signal.SIGINT)
            out, err = watch.communicate(timeout=15)
        assert watch.returncode == 0, err
        assert "Traceback" not in err and "interrupted" not in err
        assert out.count(f"swarm {sw.name}") >= 2, out  # it refreshed
        assert "Ctrl-C stops" in out

        # An entry without a socket (an older launcher): the same answer, heard on the bus.
        entry = registry.read(sw.name)
        assert entry is not None
        del entry["status_socket"]
        registry.write(entry)
        s2, took2 = _status(sw, "--listen", "1")
        assert _complete(s2, sw.ids), s2
        assert took2 >= 1.0  # it did listen
    assert not (tmp_path / sw.name / "status.sock").exists()  # removed on exit
