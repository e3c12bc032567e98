"""What every live node process shares: its options, scenario loading and its lifetime.

A node runs until its mission ends, it is told to stop (SIGTERM, SIGINT), or
its launcher goes away. The launcher hands each child the read end of a pipe
(`--parent-fd`) and never writes to it: when the launcher exits, however it
exits (SIGKILL included), the kernel closes the write end and the child sees
end-of-file on its event loop at once. A parent-pid check backs this up.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from swarm.live.options import NodeOptions
from swarm.mission.scenario import LoadedScenario, load_scenario
from swarm.net.auth import SwarmAuth, parse_key, read_key
from swarm.net.tls import TlsFiles

EXIT_OK = 0
EXIT_VEHICLE_FAILED = 3  # an AUV node whose vehicle failed per the scenario; not a crash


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


def swarm_key(key_file: str | None) -> bytes | None:
    """The swarm's key from `key_file`, else $SWARM_KEY, else None; a bad key is a
    SwarmKeyError (a ValueError: one line, exit 2)."""
    if key_file is not None:
        return read_key(Path(key_file))
    text = os.environ.get(KEY_ENV, "").strip()
    return parse_key(text, f"${KEY_ENV}") if text else None


def load_auth(opts: NodeOptions, who: str) -> SwarmAuth | None:
    """The swarm's key from --key-file, else $SWARM_KEY; without either, say that nothing
    is checked. A bad key is a ValueError (one line, exit 2)."""
    key = swarm_key(opts.key_file)
    if key is not None:
        return SwarmAuth(key)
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


def tls_files(folder: str | None) -> TlsFiles | None:
    """The TLS files of a --tls directory, checked (a TlsError, one line, if unusable)."""
    return TlsFiles.from_dir(folder) if folder is not None else None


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
