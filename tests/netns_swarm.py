"""Test harness for swarms across hosts: each node in its own network namespace.

`NetnsSwarm` makes the hosts (`swarm.netns`), issues every host a certificate and
the swarm a key, and starts the router(s), the AUVs and the world, each in its own
namespace with mutual TLS and transport authentication, connected only to the
routers' addresses on the switch. In each AUV's namespace a recorder
(`swarm.netns.recorder`) listens to that AUV's node alone, so the statuses of a
host that is cut off are still recorded. `close()` removes everything.
"""

from __future__ import annotations

import json
import os
import secrets
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import pytest

from swarm.netns import harness
from swarm.netns.topology import make_topology, new_tag
from swarm.ops.certs import make_certs
from tests.live_swarm import REPO, SCENARIO, swarm_pids

# The marks of every test that runs a swarm of hosts: skipped, with the reason, where the
# machine cannot make namespaces.
WHY = harness.unavailable()
NETNS_SWARM_MARKS = [
    pytest.mark.netns,
    pytest.mark.live,
    pytest.mark.skipif(WHY is not None, reason=f"no network namespaces: {WHY}"),
]
ROUTER_PORT = 7447
NODE_PORT = 7448
CLI = [sys.executable, "-m", "swarm.cli"]


def recorded(path: Path) -> list[dict[str, Any]]:
    """The rows a recorder (`swarm.netns.recorder`) has written to `path` so far."""
    rows = []
    for line in path.read_text().splitlines() if path.exists() else []:
        try:
            rows.append(json.loads(line))
        except ValueError:
            continue  # a line still being written
    return rows


class NetnsSwarm:
    """A router or two, the world and N AUVs, each a host; with a recorder per AUV."""

    def __init__(
        self,
        folder: Path,
        auvs: int = 5,
        routers: int = 1,
        speed: float = 2.0,
        scenario: str = SCENARIO,
        world_args: tuple[str, ...] = ("--keep-running", "--duration", "3600"),
        outsider: bool = False,
    ) -> None:
        self.folder = folder
        self.speed = speed
        # An outsider is a host on the same switch with certificates from another CA
        # and no key: folder/"other"/outsider.
        self.topology = make_topology(new_tag(), routers=routers, auvs=auvs, outsider=outsider)
        self.swarm = f"netns-{self.topology.tag}"
        self.hosts = harness.Hosts(self.topology)
        self.n_auvs = auvs
        names = [n for n in self.topology.names() if n != "outsider"]
        make_certs(folder / "certs", names, extra_sans=[h.address for h in self.topology.hosts])
        if outsider:
            make_certs(folder / "other", ["outsider"])
        self.key = folder / "swarm.key"
        self.key.write_text(secrets.token_hex(32) + "\n")
        self.key.chmod(0o600)
        self.routers = [f"tls/{h.address}:{ROUTER_PORT}" for h in self.topology.routers]
        self.env = {**os.environ, "PYTHONPATH": str(REPO)}
        self._logs: list[IO[bytes]] = []
        self.scenario = scenario
        self.world_args = world_args
        self.result = folder / "result.json"
        self.router_procs: dict[int, subprocess.Popen[bytes]] = {}

    # --- starting ---------------------------------------------------------------------------
    def _log(self, name: str) -> IO[bytes]:
        f = open(self.folder / f"{name}.log", "ab")  # noqa: SIM115 (closed in close())
        self._logs.append(f)
        return f

    def secure(self, host: str) -> list[str]:
        tls = ["--tls", str(self.folder / "certs" / host)]
        return [*tls, "--zenoh-auth", "--key-file", str(self.key)]

    def _node(self, host: str) -> list[str]:
        """A node's endpoints: it listens on its own address and connects to every router
        and, as `swarm launch` does, to the nodes before it (the world, then the AUVs in
        order), so that every pair of nodes is linked directly and dialled from one end
        only. Zenoh redials what it dialled, so the mesh is whole from the start and
        heals after a cut. With the routers alone, about one start in five left a node
        that never heard the leader (peers link to each other only by gossip then); and
        with both ends of a pair dialling, a cut longer than the link lease left pairs
        that never heard each other again (zenoh issue 2806)."""
        address = self.topology.host(host).address
        nodes = [
            h.name for h in self.topology.hosts if h.name == "world" or h.name.startswith("auv")
        ]
        before = nodes[: nodes.index(host)]
        peers = [f"tls/{self.topology.host(n).address}:{NODE_PORT}" for n in before]
        connect = [a for ep in [*self.routers, *peers] for a in ("--connect", ep)]
        return ["--swarm", self.swarm, *connect, "--listen", f"tls/{address}:{NODE_PORT}"]

    def start(self) -> NetnsSwarm:
        self.hosts.up()
        for i in range(len(self.topology.routers)):
            self.start_router(i)
        time.sleep(1.0)
        for i in range(1, self.n_auvs + 1):
            self.start_auv(i)
            self.start_recorder(f"auv{i}")
        argv = [*CLI, "node", "world", self.scenario, *self._node("world"), *self.secure("world")]
        argv += ["--speed", str(self.speed), "--result-file", str(self.result), *self.world_args]
        self.world = self.hosts.spawn("world", argv, self._log("world"), self.env)
        self.start_recorder("world")
        return self

    def start_router(self, i: int) -> None:
        """Router i (0-based), listening on its address and dialling the routers before it."""
        r = self.topology.routers[i]
        others = [a for ep in self.routers[:i] for a in ("--connect", ep)]
        argv = [*CLI, "router", "--listen", self.routers[i], *others, *self.secure(r.name)]
        self.router_procs[i] = self.hosts.spawn(r.name, argv, self._log(r.name), self.env)

    def start_auv(self, i: int) -> None:
        host = f"auv{i}"
        argv = [*CLI, "node", "auv", self.scenario, "--id", str(i), *self._node(host)]
        argv += [*self.secure(host), "--speed", str(self.speed)]
        argv += ["--state-file", str(self.folder / f"auv{i}.raft")]
        self.hosts.spawn(host, argv, self._log(host), self.env)

    def start_recorder(self, host: str) -> None:
        """A recorder in the host's namespace, on its node's own endpoint only: the AUV's
        statuses, or for the world's host the world's."""
        own = f"tls/{self.topology.host(host).address}:{NODE_PORT}"
        argv = [sys.executable, "-m", "swarm.netns.recorder", "--swarm", self.swarm]
        argv += ["--connect", own, *self.secure(host), *(["--world"] if host == "world" else [])]
        out = open(self.folder / f"status-{host}.jsonl", "ab")  # noqa: SIM115
        self._logs.append(out)
        self.hosts.spawn(host, argv, out, self.env)

    def kill_router(self, i: int) -> None:
        """SIGKILL router i (0-based), as a machine that loses power."""
        proc = self.router_procs.pop(i)
        proc.kill()
        proc.wait(10)

    # --- watching ---------------------------------------------------------------------------
    def statuses(self, i: int) -> list[dict[str, Any]]:
        """What AUV i's recorder heard from AUV i itself, in order."""
        return [r for r in recorded(self.folder / f"status-auv{i}.jsonl") if r.get("id") == i]

    def poses(self) -> list[dict[str, Any]]:
        """The world's statuses as its host's recorder heard them: {"at", "t", "poses":
        {"3": [x, y, v]}}, in order."""
        return [r for r in recorded(self.folder / "status-world.jsonl") if "poses" in r]

    def latest(self) -> dict[int, dict[str, Any]]:
        """Each AUV's newest status as heard in its own host."""
        out = {}
        for i in range(1, self.n_auvs + 1):
            rows = self.statuses(i)
            if rows:
                out[i] = rows[-1]
        return out

    def leaders(self, among: set[int] | None = None) -> set[tuple[int, int]]:
        """(id, term) of the AUVs whose newest status says they lead."""
        return {
            (i, s["term"])
            for i, s in self.latest().items()
            if s["role"] == "leader" and (among is None or i in among)
        }

    def settled(self) -> set[tuple[int, int]] | None:
        """The one (leader, term) that every AUV's newest status follows, or None."""
        leaders = self.leaders()
        if len(leaders) != 1 or len(self.latest()) < self.n_auvs:
            return None
        ((lead, _),) = leaders
        return leaders if all(s["leader"] == lead for s in self.latest().values()) else None

    def wait(self, pred: Callable[[], Any], timeout: float, what: str) -> Any:
        deadline = time.monotonic() + timeout
        while True:
            v = pred()
            if v:
                return v
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            time.sleep(0.05)

    def terms_led(self) -> dict[int, set[int]]:
        """term -> every AUV that said it led in that term, over every status recorded."""
        led: dict[int, set[int]] = {}
        for i in range(1, self.n_auvs + 1):
            for s in self.statuses(i):
                if s["role"] == "leader":
                    led.setdefault(s["term"], set()).add(i)
        return led

    # --- stopping ---------------------------------------------------------------------------
    def close(self) -> None:
        try:
            self.hosts.down()
        finally:
            for f in self._logs:
                f.close()
        assert not swarm_pids(self.swarm), "a node outlived its hosts"
        assert not [n for n in harness.namespaces() if self.topology.tag in n]

    def __enter__(self) -> NetnsSwarm:
        try:
            return self.start()
        except BaseException:
            self.close()
            raise

    def __exit__(self, *exc: object) -> None:
        self.close()
