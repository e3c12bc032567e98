"""Multi-host layout over mutual TLS: a whole swarm through a `swarm router --tls`.

Every process has its own host directory from `swarm tls`, as on separate
machines, and talks only `tls/` through the router. The swarm elects a leader
and hunts; an eavesdropper with a certificate from another CA is refused as a
client, and as a peer it opens but hears nothing; a plain `tcp/` client is
refused too.
"""

from __future__ import annotations

import json
import secrets
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from swarm.net.tls import TlsFiles
from swarm.net.zenohbus import SessionError, open_session
from swarm.ops.certs import make_certs
from swarm.ops.launcher import free_ports
from tests.live_swarm import REPO, SCENARIO, swarm_pids

pytestmark = pytest.mark.live
AUVS = 5


def test_a_swarm_hunts_over_mutual_tls_and_outsiders_hear_nothing(tmp_path: Path) -> None:
    certs = tmp_path / "certs"
    make_certs(certs, ["router", "world", *(f"auv{i}" for i in range(1, AUVS + 1))])
    make_certs(tmp_path / "other", ["spy"])
    (port,) = free_ports(1)
    ep = f"tls/127.0.0.1:{port}"
    name = f"tls-{secrets.token_hex(4)}"
    result = tmp_path / "result.json"
    cli = [sys.executable, "-m", "swarm.cli"]
    node = ["--swarm", name, "--connect", ep, "--speed", "4"]
    procs: list[subprocess.Popen[str]] = []
    sessions: list[zenoh.Session] = []
    try:
        router = subprocess.Popen(
            [*cli, "router", "--tls", str(certs / "router"), "--listen", ep],
            stderr=subprocess.PIPE,
            text=True,
            cwd=REPO,
        )
        procs.append(router)
        assert router.stderr is not None
        line = router.stderr.readline()
        assert "mutual TLS" in line, line
        heard: list[str] = []
        spy = open_session([], [ep], mode="peer", tls=TlsFiles.from_dir(tmp_path / "other/spy"))
        sessions.append(spy)
        spy.declare_subscriber("**", lambda s: heard.append(str(s.key_expr)))
        for i in range(1, AUVS + 1):
            procs.append(
                subprocess.Popen(
                    [*cli, "node", "auv", SCENARIO, "--id", str(i), *node]
                    + ["--tls", str(certs / f"auv{i}"), "--raft-state", "off"],
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    cwd=REPO,
                )
            )
        world = subprocess.Popen(
            [*cli, "node", "world", SCENARIO, *node, "--tls", str(certs / "world")]
            + ["--duration", "20", "--result-file", str(result), "--keep-running"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            cwd=REPO,
        )
        procs.append(world)
        _, err = world.communicate(timeout=120)
        assert world.returncode == 0, err
        out = json.loads(result.read_text())
        assert out["leaders"], "no leader was elected over TLS"
        assert out["sim_time_s"] >= 19.0
        assert out["travel_distance_m"] > 10.0, "the AUVs' commands did not reach the world"
        spy_files = TlsFiles.from_dir(tmp_path / "other/spy")
        with pytest.raises(SessionError, match="Unable to connect"):
            open_session([], [ep], mode="client", tls=spy_files)  # another CA's certificate
        with pytest.raises(SessionError, match="Unable to connect"):
            open_session([], [ep.replace("tls/", "tcp/")], mode="client")  # no TLS at all
        assert heard == [], f"an outsider heard {heard[:3]}"
    finally:
        for s in sessions:
            s.close()
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        time.sleep(0.2)
        assert not swarm_pids(name), "a node outlived the test"
