"""Test harness for the live tests: a real launched swarm, watched over Zenoh, always cleaned up.

Each `LiveSwarm` gets a unique swarm id and its own registry directory
(SWARM_RUNTIME_DIR), so tests never see each other's swarms. `close()` stops
the launcher and then SIGKILLs anything of that swarm still alive (found by
its id in /proc/*/cmdline), so a failing test leaves nothing behind.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import secrets
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SCENARIO = str(REPO / "configs" / "table1.toml")


def swarm_pids(name: str) -> list[int]:
    """Live (non-zombie) processes whose command line names this swarm."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
            stat = (d / "stat").read_text()
        except OSError:
            continue
        if stat.rsplit(")", 1)[1].split()[0] == "Z":
            continue
        if b"swarm.cli" in b" ".join(cmd) and name.encode() in cmd:
            out.append(int(d.name))
    return out


def wait_for(pred: Callable[[], Any], timeout: float, step: float = 0.05) -> Any:
    """Poll until pred() is truthy; returns its value, or None on timeout."""
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() >= deadline:
            return None
        time.sleep(step)


class Watcher:
    """A SwarmClient on its own event-loop thread, readable from the test thread."""

    def __init__(self, entry: dict[str, Any]) -> None:
        from swarm.ops.client import SwarmClient

        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()

        async def make() -> SwarmClient:
            return SwarmClient(entry, asyncio.get_running_loop())

        self.client = asyncio.run_coroutine_threadsafe(make(), self.loop).result(15)
        self._lock = threading.Lock()
        self._claims: dict[int, set[int]] = {}  # term -> AUVs whose status said "leader"
        # (term, AUV) -> the node's clock (sim s) in its first status as leader of that
        # term: a node publishes its status at once when its role changes, so this is when
        # it won
        self._claimed_at: dict[tuple[int, int], float] = {}

        async def watch_claims() -> None:
            from swarm.net.authcodec import make_codec
            from swarm.net.messages import NodeStatus, status_key
            from swarm.ops.client import auth_of

            # A codec of its own: the client's would refuse each status it decoded first as
            # a replay (one replay window per codec), and the other way round.
            codec = make_codec(entry["swarm"], auth_of(entry))

            def on_status(key: str, payload: bytes) -> None:
                r = codec.decode(payload)
                if r is not None and isinstance(r.msg, NodeStatus) and r.msg.role == "leader":
                    with self._lock:
                        self._claims.setdefault(r.msg.term, set()).add(r.sender)
                        self._claimed_at.setdefault((r.msg.term, r.sender), r.msg.t)

            self.client.bus.subscribe(status_key(self.client.keys, "*"), on_status)

        asyncio.run_coroutine_threadsafe(watch_claims(), self.loop).result(15)

    def leader_claims(self) -> dict[int, set[int]]:
        """Every (term -> AUVs) that a node status ever named as leader of that term."""
        with self._lock:
            return {t: set(a) for t, a in self._claims.items()}

    def claimed_at(self) -> dict[tuple[int, int], float]:
        """(term, AUV) -> the sim time of that AUV's first status as leader of that term."""
        with self._lock:
            return dict(self._claimed_at)

    def clock_at(self, aid: int, when: float, speed: float) -> float | None:
        """AUV `aid`'s clock (sim s) at monotonic time `when`, from its last status heard:
        its stamp, run on at `speed`; None if none was heard."""
        st, at = self.client.nodes.get(aid), self.client.heard_at.get(aid)
        return None if st is None or at is None else st.t + (when - at) * speed

    def nodes(self) -> dict[int, Any]:
        return dict(self.client.nodes)

    def peers(self) -> set[int]:
        return set(self.client.bus.peers)

    def agreed(self, members: list[int]) -> tuple[int, int] | None:
        """(leader, term) when every member is alive and follows the same live leader."""
        nodes, peers = self.nodes(), self.peers()
        views = set()
        for a in members:
            st = nodes.get(a)
            if st is None or a not in peers or st.leader < 0:
                return None
            views.add((st.leader, st.term))
        if len(views) != 1:
            return None
        lead, term = views.pop()
        st = nodes.get(lead)
        if lead not in members or st is None or st.role != "leader" or st.term != term:
            return None
        return lead, term

    def close(self) -> None:
        async def shut() -> None:
            self.client.close()

        with contextlib.suppress(Exception):
            asyncio.run_coroutine_threadsafe(shut(), self.loop).result(10)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(10)
        self.loop.close()


class LiveSwarm:
    """`swarm launch` in a subprocess, with a watcher; use as a context manager."""

    def __init__(self, runtime_dir: Path, *extra: str, speed: float = 2.0) -> None:
        self.name = f"t{os.getpid()}-{secrets.token_hex(3)}"
        self.env = dict(os.environ)
        self.env["SWARM_RUNTIME_DIR"] = str(runtime_dir)
        self.env["PYTHONPATH"] = os.pathsep.join(
            [str(REPO), *filter(None, [self.env.get("PYTHONPATH")])]
        )
        self.out = runtime_dir / f"{self.name}.out"
        self.err = runtime_dir / f"{self.name}.err"
        self.argv = [
            sys.executable, "-m", "swarm.cli", "launch", SCENARIO, "--rerun", "off",
            "--swarm", self.name, "--speed", str(speed), "--quiet", "--json", *extra,
        ]  # fmt: skip
        self.proc: subprocess.Popen[bytes] | None = None
        self.watcher: Watcher | None = None
        self.entry: dict[str, Any] = {}
        self.ids: list[int] = []

    def __enter__(self) -> LiveSwarm:
        with open(self.out, "wb") as out, open(self.err, "wb") as err:
            self.proc = subprocess.Popen(
                self.argv, stdout=out, stderr=err, env=self.env, cwd=REPO, start_new_session=True
            )
        path = Path(self.env["SWARM_RUNTIME_DIR"]) / f"{self.name}.json"
        ok = wait_for(lambda: path.exists() or self.proc.poll() is not None, 30)
        assert ok and path.exists(), f"launcher did not start: {self.err.read_text()[-2000:]}"
        self.entry = json.loads(path.read_text())
        self.ids = [int(i) for i in self.entry["ids"]]
        self.watcher = Watcher(self.entry)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- helpers ---------------------------------------------------------------------
    def cli(self, *args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "swarm.cli", *args, "--swarm", self.name],
            capture_output=True, text=True, env=self.env, cwd=REPO, timeout=timeout,
        )  # fmt: skip

    def wait_agreed(
        self, members: list[int], timeout: float, pred: Callable[[int, int], bool] | None = None
    ) -> tuple[int, int] | None:
        assert self.watcher is not None

        def ok() -> tuple[int, int] | None:
            got = self.watcher.agreed(members)
            return got if got is not None and (pred is None or pred(*got)) else None

        return wait_for(ok, timeout)

    def node_pids(self) -> list[int]:
        pids = self.entry["pids"]
        return [int(pids["world"]), *(int(p) for p in pids["auv"].values())]

    def stop_launcher(self, sig: int = signal.SIGTERM, timeout: float = 20) -> int | None:
        assert self.proc is not None
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def close(self) -> None:
        if self.watcher is not None:
            self.watcher.close()
            self.watcher = None
        if self.proc is not None and self.proc.poll() is None:
            self.stop_launcher(signal.SIGTERM, 15)
            if self.proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        for pid in swarm_pids(self.name):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGCONT)
                os.kill(pid, signal.SIGKILL)
