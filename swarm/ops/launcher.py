"""`swarm launch`: a whole live swarm on this machine with one command, and no orphans.

The launcher checks what it is asked for, picks free loopback TCP ports, plans
the world and one process per AUV (swarm.ops.plan), starts and supervises them
(swarm.ops.supervisor), listens to the swarm on the bus (swarm.ops.monitor) and
tells the user what happens and how it ended (swarm.ops.console). Its loop
polls the children, acts on restart requests and refreshes the status line
until the mission is over, a child crashes, it is told to stop, or the process
that started it exits (swarm.ops.parent_watch): a launcher never outlives its
parent, so its swarm is never orphaned.

A registry file (see swarm.ops.registry) names the swarm's endpoints and pids for
the operating commands, and the monitor's latest view is served on a status
socket in the run directory (swarm.ops.status_socket) for `swarm status`; both
are removed on exit.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import secrets
import signal
import socket
import sys
import time
from typing import Any

from swarm.live.common import parse_overrides, parse_partition
from swarm.live.raft_store import clear_state_files
from swarm.mission.paths import resolve_scenario, runtime_dir
from swarm.mission.rundir import ensure_private_dir
from swarm.mission.scenario import load_scenario
from swarm.net.auth import SwarmAuth, generate_key, write_key
from swarm.net.bus import Keys
from swarm.ops import registry, reservation
from swarm.ops.console import Console
from swarm.ops.limits import check_live_auvs
from swarm.ops.monitor import Monitor, View
from swarm.ops.options import LaunchOptions
from swarm.ops.parent_watch import ParentWatch
from swarm.ops.plan import endpoint, key_file_path, plan_launch
from swarm.ops.status_socket import StatusServer, socket_path
from swarm.ops.status_view import build_status
from swarm.ops.supervisor import Supervisor

__all__ = ["LaunchError", "Launcher", "View", "endpoint", "free_ports", "run_launch"]

POLL_S = 0.1


class LaunchError(Exception):
    """A problem the user can fix (bad scenario path, name in use)."""


def free_ports(n: int) -> list[int]:
    """n distinct free loopback TCP ports (held open together while choosing)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def display_available() -> bool:
    if sys.platform == "darwin" or os.name == "nt":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rerun_mode(mode: str) -> str:
    """The viewer mode to run: `spawn` falls back to `off` (and says so) without a display."""
    if mode == "spawn" and not display_available():
        print(
            "swarm: no display (DISPLAY/WAYLAND_DISPLAY unset): not spawning the Rerun viewer; "
            "use --rerun web or --rerun save:PATH to watch",
            file=sys.stderr,
        )
        return "off"
    return mode


class Launcher:
    """One launch: the plan, the supervisor of its children, the monitor, the console."""

    def __init__(self, opts: LaunchOptions, parent: int | None = None) -> None:
        self.parent_watch = ParentWatch(self._on_parent_gone, parent)
        self._stop: asyncio.Event | None = None
        self.opts = opts
        self.scenario = resolve_scenario(opts.scenario)
        overrides = parse_overrides(list(opts.overrides)) or None
        self.loaded = load_scenario(self.scenario, overrides)
        self.ids = [a.id for a in self.loaded.config.auvs]
        self.swarm = opts.swarm or f"{self.loaded.name}-{secrets.token_hex(3)}"
        self.keys = Keys(self.swarm)  # validates the name
        check_live_auvs(len(self.ids))
        if opts.partition:
            parse_partition(opts.partition)
        # Everything is checked: hold the name for this launcher's life before using it.
        try:
            self.reservation = reservation.reserve(self.swarm)
        except reservation.NameInUse as e:
            raise LaunchError(str(e)) from None
        ports = free_ports(2 + len(self.ids))
        self.logdir = ensure_private_dir(runtime_dir() / self.swarm)
        clear_state_files(self.logdir)  # a new launch is a new cluster: every AUV starts at term 0
        # A fresh key per launch, handed to the children as a private file (never argv).
        self.auth = SwarmAuth(generate_key())
        self.key_file = key_file_path(self.logdir)
        self.key_file.unlink(missing_ok=True)
        write_key(self.key_file, self.auth.key)
        self.plan = plan_launch(
            opts,
            self.loaded,
            swarm=self.swarm,
            rerun=rerun_mode(opts.rerun),
            ports=ports,
            logdir=self.logdir,
        )
        self.view = View()
        self.console = Console(self.view, quiet=opts.quiet, as_json=opts.json)
        self.monitor = Monitor(self.keys, self.ids, self.view, self.console.event, self.auth)
        self.supervisor = Supervisor(self.plan.children, self.console.event)
        self.status_server = StatusServer(socket_path(self.logdir), self.status)
        self.serving = False
        self.entry: dict[str, Any] = {}
        self.stop_reason = ""
        self.exit_code = 0

    def status(self) -> dict[str, Any]:
        """What `swarm status` says, from the monitor's view (served on the status socket)."""
        peers = self.monitor.bus.peers if self.monitor.bus is not None else set()
        entry = self.entry or {"swarm": self.swarm, "ids": self.ids}
        return build_status(entry, self.view.nodes, self.view.world, peers)

    def write_registry(self) -> None:
        children = self.supervisor.children
        self.entry = {
            "swarm": self.swarm,
            "scenario": str(self.scenario),
            **registry.launcher_identity(os.getpid()),
            "started": time.time(),
            "speed": self.opts.speed,
            "ids": self.ids,
            "endpoints": {
                **self.plan.endpoints,
                "auv": {str(a): e for a, e in self.plan.auv_endpoints.items()},
            },
            "pids": {
                "world": children["world"].pid,
                "auv": {str(c.node): c.pid for c in children.values() if c.name != "world"},
            },
            "logs": str(self.logdir),
            "key_file": str(self.key_file),
        }
        if self.serving:
            self.entry["status_socket"] = str(self.status_server.path)
        registry.write(self.entry)

    async def _serve_status(self) -> None:
        try:
            await self.status_server.start()
            self.serving = True
        except OSError as e:
            self.console.event(f"no status socket ({e}); swarm status will listen on the bus")

    async def _restart(self, aid: int) -> None:
        c = await self.supervisor.restart(f"auv{aid}")
        self.write_registry()
        self.console.event(f"AUV{aid} restarted (pid {c.pid})")

    def _over(self) -> bool:
        """Whether the children's exits end the run (then the stop reason is set)."""
        ending = self.supervisor.check(mission_over=self.view.result is not None)
        if ending is None:
            return False
        self.stop_reason, self.exit_code = ending.reason, ending.exit_code
        if ending.crashed is not None:
            self.console.show_log_tail(ending.crashed)
        return True

    def _on_parent_gone(self) -> None:
        """The process that started us exited: stop exactly as on SIGTERM."""
        if self._stop is not None and not self._stop.is_set():
            self.stop_reason = "its parent process exited"
            self.exit_code = 143
            self._stop.set()

    async def run(self) -> int:
        loop = asyncio.get_running_loop()
        stop = self._stop = asyncio.Event()

        def on_signal(sig: signal.Signals) -> None:
            if stop.is_set():
                return
            if sig == signal.SIGTERM and self.parent_watch.gone():
                self._on_parent_gone()  # the kernel's PR_SET_PDEATHSIG
                return
            self.stop_reason = f"interrupted ({sig.name})"
            self.exit_code = 130 if sig == signal.SIGINT else 143
            stop.set()

        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            loop.add_signal_handler(sig, on_signal, sig)
        self.parent_watch.start(loop)
        try:
            self.monitor.attach(self.plan.endpoints["launcher"], loop)
            if not stop.is_set():  # else the parent was gone already: start nothing
                await self._serve_status()
                self.supervisor.spawn_all()
                self.write_registry()
                self.console.started(self.swarm, len(self.ids), self.loaded.name, self.opts.speed)
            period = self.console.status_period
            next_show = time.monotonic() + period
            restarting: set[asyncio.Task[None]] = set()
            while not stop.is_set():
                if self._over():
                    break
                while self.view.restarts:
                    task = loop.create_task(self._restart(self.view.restarts.pop(0)))
                    restarting.add(task)
                    task.add_done_callback(restarting.discard)
                self.monitor.note_leader()
                if time.monotonic() >= next_show:
                    next_show = time.monotonic() + period
                    self.console.show_status(self.monitor)
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), POLL_S)
            for task in list(restarting):
                task.cancel()
        finally:
            await self.status_server.close()
            self.console.clear_status()
            await self.supervisor.stop()
            self.parent_watch.close()
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                loop.remove_signal_handler(sig)
            registry.remove(self.swarm)
            self.reservation.release()
            self.monitor.close()
        return self.console.report(
            self.swarm,
            self.supervisor.children.values(),
            self.plan.result_file,
            self.logdir,
            self.stop_reason,
            self.exit_code,
        )


def run_launch(opts: LaunchOptions, parent: int | None = None) -> int:
    """Launch the swarm, supervise it to the end, print the result; the exit status.

    `parent`: the pid of the process that started us, read early (default: now).
    """
    launcher = Launcher(opts, parent)
    return asyncio.run(launcher.run())
