"""A swarm across hosts: every node in its own network namespace, talking only through a
router's address on the namespaces' switch, with mutual TLS and transport authentication."""

from __future__ import annotations

import json
import os
import secrets
import sys
import time
from pathlib import Path

import pytest

from swarm.netns import harness
from swarm.netns.topology import make_topology, new_tag
from swarm.ops.certs import make_certs
from tests.live_swarm import REPO, SCENARIO, swarm_pids

WHY = harness.unavailable()
pytestmark = [
    pytest.mark.netns,
    pytest.mark.live,
    pytest.mark.skipif(WHY is not None, reason=f"no network namespaces: {WHY}"),
]
AUVS = 5
PORT = 7447
SPEED = 4.0


def _key_file(folder: Path) -> Path:
    key = folder / "swarm.key"
    key.write_text(secrets.token_hex(32) + "\n")
    key.chmod(0o600)
    return key


def test_a_swarm_of_hosts_hunts_to_encirclement_over_tls_and_authenticated_transports(
    tmp_path: Path,
) -> None:
    topo = make_topology(new_tag(), routers=1, auvs=AUVS)
    names = topo.names()
    make_certs(tmp_path / "certs", names, extra_sans=[h.address for h in topo.hosts])
    key = _key_file(tmp_path)
    router = topo.host("router1")
    ep = f"tls/{router.address}:{PORT}"
    swarm = f"netns-{topo.tag}"
    result = tmp_path / "result.json"
    cli = [sys.executable, "-m", "swarm.cli"]
    secure = ["--zenoh-auth", "--key-file", str(key)]

    def tls(host: str) -> list[str]:
        return ["--tls", str(tmp_path / "certs" / host)]

    def node(host: str) -> list[str]:
        # Each node listens on its own address, as on its own machine, and knows only the
        # router's endpoint; peers learn each other through it.
        address = topo.host(host).address
        return ["--swarm", swarm, "--connect", ep, "--listen", f"tls/{address}:{PORT + 1}"]

    env = {**os.environ, "PYTHONPATH": str(REPO)}
    logs = {n: open(tmp_path / f"{n}.log", "wb") for n in names}  # noqa: SIM115
    started = time.monotonic()
    try:
        with harness.Hosts(topo) as hosts:
            hosts.spawn(
                "router1",
                [*cli, "router", "--listen", ep, *tls("router1"), *secure],
                logs["router1"],
                env,
            )
            time.sleep(1.0)
            for i in range(1, AUVS + 1):
                host = f"auv{i}"
                argv = [*cli, "node", "auv", SCENARIO, "--id", str(i), *node(host), *tls(host)]
                argv += [*secure, "--speed", str(SPEED), "--raft-state", "off"]
                hosts.spawn(host, argv, logs[host], env)
            world = hosts.spawn(
                "world",
                [*cli, "node", "world", SCENARIO, *node("world"), *tls("world"), *secure]
                + ["--speed", str(SPEED), "--result-file", str(result)],
                logs["world"],
                env,
            )
            world.wait(timeout=420)
            wall_s = time.monotonic() - started
            out = json.loads(result.read_text())
            capture = out["capture_time_s"]
            print(f"hunt across hosts: {out['outcome']} at {capture} s in {wall_s:.0f} s")
            assert out["outcome"] == "encircled", (out["outcome"], _tail(tmp_path / "world.log"))
            assert out["leaders"], "no leader was elected across the hosts"
    finally:
        for f in logs.values():
            f.close()
    assert not swarm_pids(swarm), "a node outlived the hosts"
    assert not [n for n in harness.namespaces() if topo.tag in n]


def _tail(path: Path, lines: int = 20) -> str:
    return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
