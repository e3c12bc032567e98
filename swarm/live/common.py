"""What every live node process shares: its options, scenario loading and its lifetime.

A node runs until its mission ends, it is told to stop (SIGTERM, SIGINT), or
its launcher goes away. The launcher hands each child the read end of a pipe
(`--parent-fd`) and never writes to it: when the launcher exits, however it
exits (SIGKILL included), the kernel closes the write end and the child sees
end-of-file on its event loop at once. A parent-pid check backs this up.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import signal
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from swarm.live.options import RAFT_STATE_MODES, NodeOptions
from swarm.mission.scenario import LoadedScenario, load_scenario
from swarm.net.auth import SwarmAuth, parse_key

EXIT_OK = 0
EXIT_VEHICLE_FAILED = 3  # an AUV node whose vehicle failed per the scenario; not a crash


def add_node_options(p: argparse.ArgumentParser, methods: list[str]) -> None:
    """Options shared by `swarm node world`, `swarm node auv` (and passed on by launch)."""
    p.add_argument("scenario", help="scenario file, e.g. configs/table1.toml")
    p.add_argument(
        "--key-file",
        default=None,
        metavar="PATH",
        help="the swarm's 32-byte key (64 hex digits, mode 0600): every message is tagged"
        " and checked with it; `swarm launch` makes one per swarm. Without it, $SWARM_KEY (64 hex"
        " digits) is used; without either, messages are not authenticated (warned at start)",
    )
    p.add_argument(
        "--zenoh-auth",
        action="store_true",
        help="also authenticate Zenoh transports with a user and password derived from the"
        " swarm's key, so sessions without it cannot even join the mesh (the multi-host"
        " layout; every node and the `swarm router` need it); needs the key",
    )
    p.add_argument("--method", choices=methods, default=None, help="hunting method")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    p.add_argument(
        "--speed", type=float, default=1.0, help="sim seconds per wall second (default 1)"
    )
    p.add_argument("--swarm", required=True, help="swarm id: namespaces every key")
    p.add_argument(
        "--listen", action="append", default=[], metavar="EP", help="Zenoh endpoint to listen on"
    )
    p.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="EP",
        help="Zenoh endpoint to connect to (a peer or a `swarm router`); repeatable",
    )
    p.add_argument(
        "--mode",
        choices=["peer", "client"],
        default=None,
        help="Zenoh mode (default: peer when --listen is given, else client: a node that"
        " listens nowhere is reached through the router it connects to)",
    )
    add_fault_options(p)
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. consensus.heartbeat_s=0.05 (TOML value syntax)",
    )
    p.add_argument("--parent-fd", type=int, default=None, help=argparse.SUPPRESS)


def add_fault_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--latency", type=float, default=None, metavar="MS", help="one-way delay (ms)")
    p.add_argument("--jitter", type=float, default=None, metavar="MS", help="delay jitter (ms)")
    p.add_argument("--loss", type=float, default=None, metavar="P", help="loss probability")
    p.add_argument(
        "--partition",
        default=None,
        metavar="GROUPS",
        help='start partitioned, e.g. "1,2|3,4,5"',
    )


def add_raft_state_option(p: argparse.ArgumentParser) -> None:
    """`--raft-state`: how AUV nodes persist Raft's hard state (shared by node, launch, bench)."""
    p.add_argument(
        "--raft-state",
        choices=RAFT_STATE_MODES,
        default="fsync",
        help="fsync (default): AUV nodes write term, vote and task register to their state"
        " file, synced, before sending what depends on them, so a restarted AUV keeps its"
        " vote; off: keep them in memory only, which is unsafe across restarts and is there"
        " to measure what persisting costs",
    )


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """`a.b=1` items -> nested dict for load_scenario(overrides=...)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        node = out
        parts = key.strip().split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def parse_partition(text: str) -> tuple[tuple[int, ...], ...]:
    """'1,2|3,4,5' -> ((1, 2), (3, 4, 5)); ValueError names what is wrong."""
    groups = []
    for chunk in text.split("|"):
        ids = [c.strip() for c in chunk.split(",") if c.strip()]
        if not ids or not all(i.isdigit() for i in ids):
            raise ValueError(f"partition {text!r}: expected groups of AUV ids like '1,2|3,4,5'")
        groups.append(tuple(int(i) for i in ids))
    seen: set[int] = set()
    for g in groups:
        if seen.intersection(g) or len(set(g)) != len(g):
            raise ValueError(f"partition {text!r}: an AUV is in more than one group")
        seen.update(g)
    return tuple(groups)


def load_for_node(opts: NodeOptions) -> LoadedScenario:
    """The node's scenario with its --set overrides applied."""
    return load_scenario(opts.scenario, parse_overrides(list(opts.overrides)) or None)


KEY_ENV = "SWARM_KEY"  # the swarm's key as 64 hex digits, for containers (an env file)


def load_auth(opts: NodeOptions, who: str) -> SwarmAuth | None:
    """The swarm's key from --key-file, else $SWARM_KEY; without either, say that nothing
    is checked. A bad key is a ValueError (one line, exit 2)."""
    if opts.key_file is not None:
        return SwarmAuth.from_file(Path(opts.key_file))
    text = os.environ.get(KEY_ENV, "").strip()
    if text:
        return SwarmAuth(parse_key(text, f"${KEY_ENV}"))
    print(
        f"{who}: no --key-file and no ${KEY_ENV}: messages are neither tagged nor checked",
        file=sys.stderr,
    )
    return None


def transport_key(opts: NodeOptions, auth: SwarmAuth | None) -> bytes | None:
    """The key Zenoh's transport authentication derives from, if --zenoh-auth asks for it."""
    if not opts.zenoh_auth:
        return None
    if auth is None:
        raise ValueError(f"--zenoh-auth needs the swarm's key: --key-file or ${KEY_ENV}")
    return auth.key


def node_seed(seed: int, node: int, salt: int) -> int:
    """A per-node seed for the node's own random streams (fault model), from the run seed."""
    return int(np.random.SeedSequence([seed, salt, node]).generate_state(1)[0])


class Lifetime:
    """Stops a node on SIGTERM/SIGINT, on end-of-file of the launcher's pipe, or orphaning."""

    def __init__(self, loop: asyncio.AbstractEventLoop, parent_fd: int | None) -> None:
        self.loop = loop
        self.stopped = asyncio.Event()
        self.reason = ""
        self.exit_code = EXIT_OK
        self._parent_fd = parent_fd
        self._ppid = os.getppid()
        self._watch: asyncio.Task[None] | None = None
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, self.stop, f"signal {sig.name}")
        if parent_fd is not None:
            os.set_blocking(parent_fd, False)
            loop.add_reader(parent_fd, self._on_parent_fd)
            self._watch = loop.create_task(self._watch_parent())

    def stop(self, reason: str, code: int = EXIT_OK) -> None:
        if not self.stopped.is_set():
            self.reason = reason
            self.exit_code = code
            self.stopped.set()

    def _on_parent_fd(self) -> None:
        try:
            data = os.read(self._parent_fd, 64)  # type: ignore[arg-type]
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self.loop.remove_reader(self._parent_fd)  # type: ignore[arg-type]
            self.stop("launcher gone")

    async def _watch_parent(self) -> None:
        while not self.stopped.is_set():
            await asyncio.sleep(0.5)
            if os.getppid() != self._ppid:
                self.stop("launcher gone")

    async def wait(self) -> None:
        await self.stopped.wait()

    def close(self) -> None:
        if self._watch is not None:
            self._watch.cancel()
        for sig in (signal.SIGTERM, signal.SIGINT):
            with contextlib.suppress(Exception):
                self.loop.remove_signal_handler(sig)


def run_node(make: Any, opts: NodeOptions) -> int:
    """Run one node (`make(opts, loop)` -> object with async run(lifetime) and close()).

    The node lives in its own event loop until its lifetime ends (mission over, a
    signal, or the launcher's pipe closing), and always closes its Zenoh session.
    """

    async def main() -> int:
        loop = asyncio.get_running_loop()
        lifetime = Lifetime(loop, opts.parent_fd)
        node = make(opts, loop)
        try:
            return await node.run(lifetime)
        finally:
            node.close()
            lifetime.close()

    return asyncio.run(main())
