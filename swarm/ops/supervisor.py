"""The child processes of a launch: spawn, restart, watch their exits, stop them all.

Each child runs in its own session and process group, with its stderr in its log
file; the world's stdout (e.g. the Rerun web viewer's URL) is shown to the user
as events, and kept in its log too.

Stopping. Every child is handed the read end of a pipe the launcher never
writes to; when the launcher goes, even by SIGKILL, the children read end of
file and exit. On Ctrl-C, SIGTERM, the end of the mission, or a child that
crashes (a non-zero exit, i.e. a traceback), the launcher sends SIGTERM to
each child's process group (SIGCONT too, for a frozen one), waits a grace
period, then SIGKILLs what is left. An AUV killed by a signal (`swarm kill`,
`kill -9`) is not a crash: the swarm is meant to survive it, and the launcher
only reports it. An AUV whose vehicle fails per the scenario exits with status 3.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm.live.common import EXIT_VEHICLE_FAILED
from swarm.mission.paths import child_env
from swarm.ops.plan import ChildPlan

GRACE_S = 3.0  # SIGTERM -> SIGKILL


def signal_name(rc: int) -> str:
    try:
        return signal.Signals(-rc).name
    except ValueError:
        return f"signal {-rc}"


def rc_text(rc: int) -> str:
    return signal_name(rc) if rc < 0 else f"exit status {rc}"


@dataclass
class Child:
    """One node process the launcher owns."""

    name: str  # "world" | "auv3"
    node: int  # 0 for the world
    argv: list[str]
    log: Path
    proc: Any = None  # subprocess.Popen
    state: str = "new"  # running | exited | killed | failed | crashed | stopping
    restarts: int = 0
    stopping: bool = False
    rc: int | None = None

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc is not None else None

    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None


@dataclass(frozen=True)
class Ending:
    """Why the run is over, as the children's exits tell it."""

    reason: str  # the stop reason of the report
    exit_code: int
    crashed: Child | None = None  # whose log tail to show


class Supervisor:
    """Owns the children and the lifetime pipe; tells what happens to them through `on_event`."""

    def __init__(self, plans: Iterable[ChildPlan], on_event: Callable[[str], None]) -> None:
        self.children = {p.name: Child(p.name, p.node, list(p.argv), p.log) for p in plans}
        self.on_event = on_event
        self._pipe_r, self._pipe_w = os.pipe()

    def spawn(self, child: Child, restarted: bool = False) -> None:
        env = child_env()
        argv = [sys.executable, "-m", "swarm.cli", *child.argv, "--parent-fd", str(self._pipe_r)]
        if restarted:
            argv.append("--restarted")
        # The world's stdout (e.g. the Rerun web viewer's URL) is shown to the user;
        # everything else a child says goes to its log file.
        show = child.node == 0
        with open(child.log, "ab") as log:
            child.proc = subprocess.Popen(
                argv,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE if show else log,
                stderr=log,
                pass_fds=(self._pipe_r,),
                start_new_session=True,
                env=env,
            )
        if show:
            fd = child.proc.stdout.fileno()
            os.set_blocking(fd, False)
            asyncio.get_running_loop().add_reader(fd, self._on_child_stdout, child)
        child.state = "running"
        child.stopping = False
        child.rc = None

    def spawn_all(self) -> None:
        for c in self.children.values():
            self.spawn(c)

    def _on_child_stdout(self, child: Child) -> None:
        stream = child.proc.stdout
        try:
            data = os.read(stream.fileno(), 65536)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            asyncio.get_running_loop().remove_reader(stream.fileno())
            return
        with open(child.log, "ab") as log:
            log.write(data)
        for line in data.decode(errors="replace").splitlines():
            if line.strip():
                self.on_event(f"{child.name}: {line.strip()}")

    async def restart(self, name: str) -> Child:
        """Stop the child if it still runs and start it again, as restarted."""
        c = self.children[name]
        if c.running():
            c.stopping = True
            await terminate([c], GRACE_S)
        self.spawn(c, restarted=True)
        c.restarts += 1
        return c

    def check(self, mission_over: bool) -> Ending | None:
        """React to exited children; the ending when the run is over, else None.

        The world's exit ends the run (the mission is over, or it crashed); so does an
        AUV's crash. An AUV killed by a signal, whose vehicle failed, or that exited is
        only reported (not at the mission's end, `mission_over`: AUVs then exit on their own).
        """
        world = self.children["world"]
        for c in self.children.values():
            if c.proc is None or c.state != "running":
                continue
            rc = c.proc.poll()
            if rc is None:
                continue
            c.rc = rc
            if c is world:
                c.state = "exited" if rc == 0 else "crashed"
                if rc == 0:
                    return Ending("mission over", 0)
                return Ending(f"the world process crashed ({rc_text(rc)})", 1, c)
            if c.stopping:
                c.state = "exited"
            elif rc < 0:
                c.state = "killed"
                self.on_event(f"AUV{c.node} process {c.pid} died ({signal_name(rc)})")
            elif rc == EXIT_VEHICLE_FAILED:
                c.state = "failed"
                self.on_event(f"AUV{c.node} vehicle failed (scenario); its process stopped")
            elif rc == 0:
                c.state = "exited"
                if not mission_over:
                    self.on_event(f"AUV{c.node} process exited")
            else:
                c.state = "crashed"
                return Ending(f"AUV{c.node} crashed ({rc_text(rc)})", 1, c)
        return None

    async def stop(self) -> None:
        """Stop every child: the world, then the lifetime pipe, then the AUVs."""
        # The world first: it writes the result while the AUVs still answer, so an
        # interrupted mission does not report every AUV as lost.
        running = [c for c in self.children.values() if c.running()]
        await terminate([c for c in running if c.name == "world"], GRACE_S)
        os.close(self._pipe_w)  # children see end of file and exit on their own
        await terminate([c for c in running if c.name != "world"], GRACE_S)
        world = self.children.get("world")
        if world is not None and world.proc is not None and world.proc.stdout is not None:
            self._on_child_stdout(world)  # the last words
            with contextlib.suppress(Exception):
                asyncio.get_running_loop().remove_reader(world.proc.stdout.fileno())
            world.proc.stdout.close()
        os.close(self._pipe_r)


def _killpg(pid: int, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pid, sig)


async def terminate(children: list[Child], grace: float) -> None:
    """SIGTERM (and SIGCONT) each child's group, wait up to `grace`, then SIGKILL the rest."""
    for c in children:
        c.stopping = True
        if c.proc is None:
            continue
        _killpg(c.proc.pid, signal.SIGTERM)
        _killpg(c.proc.pid, signal.SIGCONT)
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline and any(c.proc.poll() is None for c in children):
        await asyncio.sleep(0.05)
    for c in children:
        if c.proc.poll() is None:
            _killpg(c.proc.pid, signal.SIGKILL)
    for c in children:
        with contextlib.suppress(Exception):
            c.rc = c.proc.wait(timeout=5.0)
        if c.state == "running":
            c.state = "exited"
