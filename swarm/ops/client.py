"""Operating a running swarm: `swarm status`, `swarm kill`, `swarm restart`, `swarm netem`.

Each command finds the swarm in the registry (swarm.ops.registry), joins its mesh
as a plain Zenoh peer that listens nowhere and declares no liveliness token,
and either listens (status) or publishes an operator message (restart, netem).
`kill` needs no bus and lives apart (`swarm.ops.kill`), so that it is instant.
`swarm status` asks the launcher's status socket first (swarm.ops.status_socket)
and listens here only when no socket answers.
"""

from __future__ import annotations

import asyncio
import contextlib
import secrets
import time
from pathlib import Path
from typing import Any

from swarm.live.common import parse_partition
from swarm.net.auth import SwarmAuth, SwarmKeyError
from swarm.net.authcodec import make_codec
from swarm.net.bus import Keys
from swarm.net.faults import LinkFaults
from swarm.net.messages import (
    OPERATOR_ID,
    Netem,
    NodeStatus,
    RestartRequest,
    WorldStatus,
    status_key,
    world_status_key,
)
from swarm.net.zenohbus import ZenohBus, open_session
from swarm.ops import registry
from swarm.ops.errors import OpsError
from swarm.ops.status_view import build_status, format_status

__all__ = ["OpsError", "SwarmClient", "format_status", "netem", "restart", "status"]


def find(swarm: str | None) -> dict[str, Any]:
    try:
        return registry.find(swarm)
    except LookupError as e:
        raise OpsError(str(e)) from None


def auth_of(entry: dict[str, Any]) -> SwarmAuth | None:
    """The swarm's key from the file its launcher wrote (None: an unauthenticated swarm)."""
    path = entry.get("key_file")
    if not path:
        return None
    try:
        return SwarmAuth.from_file(Path(path))
    except SwarmKeyError as e:
        raise OpsError(str(e)) from None


class SwarmClient:
    """A short-lived listener/publisher on one swarm's mesh."""

    def __init__(self, entry: dict[str, Any], loop: asyncio.AbstractEventLoop) -> None:
        self.entry = entry
        self.keys = Keys(entry["swarm"])
        self.codec = make_codec(entry["swarm"], auth_of(entry))
        self.session = open_session([], registry.endpoints(entry))
        self.bus = ZenohBus(self.session, OPERATOR_ID, loop, None, keys=self.keys, token=False)
        self.nodes: dict[int, NodeStatus] = {}
        self.heard_at: dict[int, float] = {}
        self.world: WorldStatus | None = None
        self.bus.subscribe(status_key(self.keys, "*"), self._on_node)
        self.bus.subscribe(world_status_key(self.keys), self._on_world)

    def _on_node(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is not None and isinstance(r.msg, NodeStatus) and key.endswith(f"/{r.sender}"):
            self.nodes[r.sender] = r.msg
            self.heard_at[r.sender] = time.monotonic()

    def _on_world(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is not None and isinstance(r.msg, WorldStatus):
            self.world = r.msg

    async def wait_connected(self, timeout: float = 3.0) -> bool:
        """Until some node's liveliness token is seen (the mesh answers)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.bus.peers:
                return True
            await asyncio.sleep(0.02)
        return False

    def publish(self, key: str, msg: Any) -> None:
        self.bus.publish(key, self.codec.encode(msg, OPERATOR_ID, 0))

    def close(self) -> None:
        self.bus.close()
        with contextlib.suppress(Exception):
            self.session.close()


def snapshot(client: SwarmClient) -> dict[str, Any]:
    """The `swarm status --json` object, from what this listener heard."""
    return build_status(client.entry, client.nodes, client.world, client.bus.peers)


async def _status(swarm: str | None, listen_s: float) -> dict[str, Any]:
    entry = find(swarm)
    client = SwarmClient(entry, asyncio.get_running_loop())
    try:
        await client.wait_connected()
        deadline = time.monotonic() + listen_s
        ids = {int(i) for i in entry.get("ids", [])}
        while time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        # a node that is alive but has not spoken yet: give it a little longer
        extra = time.monotonic() + 1.0
        while time.monotonic() < extra and any(
            a in client.bus.peers and a not in client.nodes for a in ids
        ):
            await asyncio.sleep(0.05)
        return snapshot(client)
    finally:
        client.close()


def status(swarm: str | None, listen_s: float = 1.0) -> dict[str, Any]:
    """The status heard by listening to the swarm's mesh itself (slow: a Zenoh session and
    `listen_s` of listening); the fallback when the launcher's status socket does not answer."""
    return asyncio.run(_status(swarm, listen_s))


# --- restart ---------------------------------------------------------------------------
async def _restart(swarm: str | None, auv: int, timeout: float) -> int:
    entry = find(swarm)
    if auv not in [int(i) for i in entry.get("ids", [])]:
        raise OpsError(f"swarm {entry['swarm']} has no AUV {auv} (ids {entry.get('ids')})")
    old = entry.get("pids", {}).get("auv", {}).get(str(auv))
    client = SwarmClient(entry, asyncio.get_running_loop())
    try:
        await client.wait_connected()
        msg = RestartRequest(secrets.randbits(48), auv)
        deadline = time.monotonic() + timeout
        sends = 0
        while time.monotonic() < deadline:
            if sends < 3:
                client.publish(client.keys.control("restart"), msg)
                sends += 1
            st = client.nodes.get(auv)
            if st is not None and st.pid != old and auv in client.bus.peers:
                return st.pid
            await asyncio.sleep(0.1)
        raise OpsError(f"AUV{auv} did not come back within {timeout:g} s")
    finally:
        client.close()


def restart(swarm: str | None, auv: int, timeout: float = 20.0) -> int:
    """Ask the launcher to respawn an AUV; returns the new pid once it reports."""
    return asyncio.run(_restart(swarm, auv, timeout))


# --- netem -----------------------------------------------------------------------------
def build_netem(
    loss: float | None,
    latency_ms: float | None,
    jitter_ms: float | None,
    partition: str | None,
    heal: bool,
) -> Netem:
    lat = latency_ms / 1000.0 if latency_ms is not None else None
    jit = jitter_ms / 1000.0 if jitter_ms is not None else None
    try:
        LinkFaults(
            latency_s=lat if lat is not None else 0.0,
            jitter_s=jit if jit is not None else 0.0,
            loss=loss if loss is not None else 0.0,
        )
        groups = parse_partition(partition) if partition else ()
    except ValueError as e:
        raise OpsError(str(e)) from None
    if loss is None and lat is None and jit is None and not groups and not heal:
        raise OpsError("nothing to change: give --loss, --latency, --jitter, --partition or --heal")
    return Netem(
        secrets.randbits(48), loss=loss, latency_s=lat, jitter_s=jit, partition=groups, heal=heal
    )


async def _netem(swarm: str | None, msg: Netem) -> str:
    entry = find(swarm)
    client = SwarmClient(entry, asyncio.get_running_loop())
    try:
        if not await client.wait_connected():
            raise OpsError(f"cannot reach swarm {entry['swarm']}")
        await asyncio.sleep(0.2)  # let the mesh learn our subscriptions and we theirs
        for _ in range(3):  # nodes apply a nonce once; repeats cover a late joiner
            client.publish(client.keys.control("netem"), msg)
            await asyncio.sleep(0.1)
        return entry["swarm"]
    finally:
        client.close()


def netem(swarm: str | None, msg: Netem) -> str:
    return asyncio.run(_netem(swarm, msg))
