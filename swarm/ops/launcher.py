"""`swarm launch`: a whole live swarm on this machine with one command, and no orphans.

The launcher picks free loopback TCP ports, starts the world and one process
per AUV (`python -m swarm.cli node ...`), each in its own session and process
group, and wires them as a full mesh of explicit Zenoh endpoints in peer mode
(no router, no multicast: two swarms never meet). It joins the mesh itself,
listening on its own endpoint, to show a live status line, to hear restart
requests from `swarm restart` and to replay fault changes to restarted nodes.

Stopping. Every child is handed the read end of a pipe the launcher never
writes to; when the launcher goes, even by SIGKILL, the children read end of
file and exit. On Ctrl-C, SIGTERM, the end of the mission, or a child that
crashes (a non-zero exit, i.e. a traceback), the launcher sends SIGTERM to
each child's process group (SIGCONT too, for a frozen one), waits a grace
period, then SIGKILLs what is left. An AUV killed by a signal (`swarm kill`,
`kill -9`) is not a crash: the swarm is meant to survive it, and the launcher
only reports it. An AUV whose vehicle fails per the scenario exits with status 3.

A registry file (see swarm.ops.registry) names the swarm's endpoints and pids for
the operating commands; it is removed on exit. Children's stderr goes to log
files next to it, kept when something went wrong.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm.live.common import EXIT_VEHICLE_FAILED, parse_overrides, parse_partition
from swarm.live.raft_store import clear_state_files, state_file_path
from swarm.mission.paths import child_env, resolve_scenario, runtime_dir
from swarm.mission.scenario import load_scenario
from swarm.net.bus import Keys
from swarm.net.codec import Codec
from swarm.net.faults import FaultModel
from swarm.net.messages import (
    OPERATOR_ID,
    MissionResult,
    Netem,
    NodeStatus,
    RestartRequest,
    WorldStatus,
    apply_netem,
    describe_netem,
    result_key,
    status_key,
    world_status_key,
)
from swarm.net.zenohbus import ZenohBus, open_session
from swarm.ops import registry
from swarm.ops.options import LaunchOptions

GRACE_S = 3.0  # SIGTERM -> SIGKILL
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


def endpoint(port: int) -> str:
    return f"tcp/127.0.0.1:{port}"


def display_available() -> bool:
    if sys.platform == "darwin" or os.name == "nt":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def signal_name(rc: int) -> str:
    try:
        return signal.Signals(-rc).name
    except ValueError:
        return f"signal {-rc}"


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


@dataclass
class View:
    """What the launcher knows of the swarm from the bus."""

    world: WorldStatus | None = None
    nodes: dict[int, NodeStatus] = field(default_factory=dict)
    result: MissionResult | None = None
    netem: list[tuple[int, bytes]] = field(default_factory=list)  # (nonce, payload) in order
    restarts: list[int] = field(default_factory=list)
    seen_nonces: set[int] = field(default_factory=set)


class Launcher:
    def __init__(self, opts: LaunchOptions) -> None:
        self.opts = opts
        self.scenario = resolve_scenario(opts.scenario)
        overrides = parse_overrides(list(opts.overrides)) or None
        self.loaded = load_scenario(self.scenario, overrides)
        s = self.loaded.config
        self.ids = [a.id for a in s.auvs]
        self.swarm = opts.swarm or f"{self.loaded.name}-{secrets.token_hex(3)}"
        self.keys = Keys(self.swarm)  # validates the name
        if registry.read(self.swarm) is not None:
            raise LaunchError(f"a swarm named {self.swarm!r} is already running")
        if opts.partition:
            parse_partition(opts.partition)
        ports = free_ports(2 + len(self.ids))
        self.eps = {"launcher": endpoint(ports[0]), "world": endpoint(ports[1])}
        self.auv_eps = {a: endpoint(p) for a, p in zip(self.ids, ports[2:], strict=True)}
        self.logdir = runtime_dir() / self.swarm
        self.logdir.mkdir(mode=0o700, exist_ok=True)
        clear_state_files(self.logdir)  # a new launch is a new cluster: every AUV starts at term 0
        self.result_file = self.logdir / "result.json"
        self.rerun = self._rerun_mode(opts.rerun)
        self.view = View()
        self.children: dict[str, Child] = {}
        self.events: list[str] = []
        self.stop_reason = ""
        self.exit_code = 0
        self._pipe_r, self._pipe_w = os.pipe()
        self.session: Any = None
        self.bus: ZenohBus | None = None
        self._last_leader: tuple[int, int] | None = None
        self._status_shown = False
        self._tty = sys.stderr.isatty()
        self.t0 = time.monotonic()

    # --- setup -------------------------------------------------------------------------
    def _rerun_mode(self, mode: str) -> str:
        if mode == "spawn" and not display_available():
            print(
                "swarm: no display (DISPLAY/WAYLAND_DISPLAY unset): not spawning the Rerun viewer; "
                "use --rerun web or --rerun save:PATH to watch",
                file=sys.stderr,
            )
            return "off"
        return mode

    def _common_argv(self) -> list[str]:
        a = self.opts
        out = [str(self.scenario), "--swarm", self.swarm, "--speed", repr(float(a.speed))]
        if a.seed is not None:
            out += ["--seed", str(a.seed)]
        if a.method is not None:
            out += ["--method", a.method]
        for opt, v in (("--latency", a.latency), ("--jitter", a.jitter), ("--loss", a.loss)):
            if v is not None:
                out += [opt, repr(float(v))]
        if a.partition:
            out += ["--partition", a.partition]
        for item in a.overrides:
            out += ["--set", item]
        out += ["--parent-fd", str(self._pipe_r)]
        return out

    def _connects(self, own: str) -> list[str]:
        out = [self.eps["launcher"], self.eps["world"], *self.auv_eps.values()]
        return [x for e in out if e != own for x in ("--connect", e)]

    def _world_child(self) -> Child:
        ep = self.eps["world"]
        argv = ["node", "world", *self._common_argv(), "--listen", ep, *self._connects(ep)]
        argv += ["--rerun", self.rerun, "--result-file", str(self.result_file)]
        if self.opts.duration is not None:
            argv += ["--duration", repr(float(self.opts.duration))]
        if self.opts.keep_running:
            argv += ["--keep-running"]
        return Child("world", 0, argv, self.logdir / "world.log")

    def _auv_child(self, aid: int) -> Child:
        ep = self.auv_eps[aid]
        argv = ["node", "auv", "--id", str(aid), *self._common_argv(), "--listen", ep]
        argv += self._connects(ep)
        argv += ["--raft-state", self.opts.raft_state]
        argv += ["--state-file", str(state_file_path(self.logdir, aid))]
        if self.rerun != "off":
            argv += ["--plans"]
        return Child(f"auv{aid}", aid, argv, self.logdir / f"auv{aid}.log")

    def spawn(self, child: Child, restarted: bool = False) -> None:
        env = child_env()
        argv = [sys.executable, "-m", "swarm.cli", *child.argv]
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
                self.event(f"{child.name}: {line.strip()}")

    def write_registry(self) -> None:
        registry.write(
            {
                "swarm": self.swarm,
                "scenario": str(self.scenario),
                "launcher_pid": os.getpid(),
                "started": time.time(),
                "speed": self.opts.speed,
                "ids": self.ids,
                "endpoints": {
                    **self.eps,
                    "auv": {str(a): e for a, e in self.auv_eps.items()},
                },
                "pids": {
                    "world": self.children["world"].pid,
                    "auv": {
                        str(c.node): c.pid for c in self.children.values() if c.name != "world"
                    },
                },
                "logs": str(self.logdir),
            }
        )

    # --- bus ---------------------------------------------------------------------------
    def _attach_bus(self, loop: asyncio.AbstractEventLoop) -> None:
        self.session = open_session([self.eps["launcher"]], [])
        self.bus = ZenohBus(self.session, OPERATOR_ID, loop, None, keys=self.keys, token=False)
        self.codec = Codec(self.swarm)
        k = self.keys
        self.bus.subscribe(world_status_key(k), self._on_world)
        self.bus.subscribe(status_key(k, "*"), self._on_node)
        self.bus.subscribe(result_key(k), self._on_result)
        self.bus.subscribe(k.control("restart"), self._on_restart)
        self.bus.subscribe(k.control("netem"), self._on_netem)
        self.bus.on_peer_up = self._on_peer_up

    def _on_world(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is not None and isinstance(r.msg, WorldStatus):
            self.view.world = r.msg

    def _on_node(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is not None and isinstance(r.msg, NodeStatus) and key.endswith(f"/{r.sender}"):
            self.view.nodes[r.sender] = r.msg

    def _on_result(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is not None and isinstance(r.msg, MissionResult):
            self.view.result = r.msg

    def _on_restart(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None or not isinstance(r.msg, RestartRequest):
            return
        if r.msg.nonce in self.view.seen_nonces:
            return
        self.view.seen_nonces.add(r.msg.nonce)
        if r.msg.node in self.ids:
            self.view.restarts.append(r.msg.node)

    def _on_netem(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None or not isinstance(r.msg, Netem):
            return
        if r.msg.nonce in self.view.seen_nonces:
            return
        self.view.seen_nonces.add(r.msg.nonce)
        try:
            apply_netem(FaultModel(0), r.msg)  # only valid changes are worth replaying
        except (ValueError, TypeError):
            return
        self.view.netem.append((r.msg.nonce, payload))
        self.event(f"network faults changed: {describe_netem(r.msg)}")

    def _on_peer_up(self, peer: int) -> None:
        """Replay the fault changes so far to a node that (re)joined (others ignore repeats)."""
        for _, payload in self.view.netem:
            self.bus.publish(self.keys.control("netem"), payload)

    # --- status line -------------------------------------------------------------------
    def leader(self) -> tuple[int, int] | None:
        best = None
        for aid, st in self.view.nodes.items():
            live_leader = aid in self.bus.peers and st.role == "leader"
            if live_leader and (best is None or st.term > best[1]):
                best = (aid, st.term)
        return best

    def status_line(self) -> str:
        w = self.view.world
        live = sum(1 for a in self.ids if a in self.bus.peers)
        lead = self.leader()
        t = f"t {w.t:6.1f} s" if w is not None else "t      - s"
        if w is not None and not w.started:
            t = "waiting for AUVs"
        ld = f"leader AUV{lead[0]} term {lead[1]}" if lead else "leader -"
        err = w.encirclement_error_m if w is not None else None
        enc = f"encirclement {err:6.1f} m" if err is not None else "encirclement -"
        behind = f" | behind {w.behind_s:.1f} s" if w is not None and w.behind_s > 0.2 else ""
        return f"  {t} | {ld} | live {live}/{len(self.ids)} | {enc}{behind}"

    def event(self, text: str) -> None:
        w = self.view.world
        stamp = f"t={w.t:6.1f} s" if w is not None else f"+{time.monotonic() - self.t0:5.1f} s"
        line = f"  {stamp}  {text}"
        self.events.append(line)
        if self.opts.quiet:
            return
        if self._tty:
            print("\r\033[K" + line, file=sys.stderr, flush=True)
        else:
            print(line, file=sys.stderr, flush=True)

    def show_status(self) -> None:
        # Once the world has announced the result the AUV nodes exit on their own: a status
        # line then would read "live 0/5" as if every AUV had been lost. The result follows.
        if self.opts.quiet or self.view.result is not None:
            return
        if self._tty:
            print("\r\033[K" + self.status_line(), end="", file=sys.stderr, flush=True)
            self._status_shown = True
        else:
            print(self.status_line(), file=sys.stderr, flush=True)

    def clear_status(self) -> None:
        if self._tty and self._status_shown:
            print("\r\033[K", end="", file=sys.stderr, flush=True)

    def _note_leader(self) -> None:
        lead = self.leader()
        if lead is not None and lead != self._last_leader:
            self._last_leader = lead
            self.event(f"AUV{lead[0]} leads (term {lead[1]})")

    # --- supervision -------------------------------------------------------------------
    def _check_children(self) -> bool:
        """React to exited children; False when the run is over."""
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
                    self.stop_reason = "mission over"
                else:
                    self.stop_reason = f"the world process crashed ({_rc_text(rc)})"
                    self.exit_code = 1
                    self._show_log_tail(c)
                return False
            if c.stopping:
                c.state = "exited"
            elif rc < 0:
                c.state = "killed"
                self.event(f"AUV{c.node} process {c.pid} died ({signal_name(rc)})")
            elif rc == EXIT_VEHICLE_FAILED:
                c.state = "failed"
                self.event(f"AUV{c.node} vehicle failed (scenario); its process stopped")
            elif rc == 0:
                c.state = "exited"
                if self.view.result is None:  # at the mission's end AUV nodes exit on their own
                    self.event(f"AUV{c.node} process exited")
            else:
                c.state = "crashed"
                self.stop_reason = f"AUV{c.node} crashed ({_rc_text(rc)})"
                self.exit_code = 1
                self._show_log_tail(c)
                return False
        return True

    def _show_log_tail(self, c: Child) -> None:
        try:
            lines = c.log.read_text(errors="replace").splitlines()[-15:]
        except OSError:
            lines = []
        self.clear_status()
        print(f"swarm: {c.name} log ({c.log}):", file=sys.stderr)
        for ln in lines:
            print(f"  | {ln}", file=sys.stderr)

    async def _restart(self, aid: int) -> None:
        c = self.children[f"auv{aid}"]
        if c.running():
            c.stopping = True
            await _terminate([c], GRACE_S)
        self.spawn(c, restarted=True)
        c.restarts += 1
        self.write_registry()
        self.event(f"AUV{aid} restarted (pid {c.pid})")

    async def run(self) -> int:
        loop = asyncio.get_running_loop()
        stop = asyncio.Event()

        def on_signal(sig: signal.Signals) -> None:
            self.stop_reason = f"interrupted ({sig.name})"
            self.exit_code = 130 if sig == signal.SIGINT else 143
            stop.set()

        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            loop.add_signal_handler(sig, on_signal, sig)
        self.children["world"] = self._world_child()
        for aid in self.ids:
            self.children[f"auv{aid}"] = self._auv_child(aid)
        try:
            self._attach_bus(loop)
            for c in self.children.values():
                self.spawn(c)
            self.write_registry()
            if not self.opts.quiet:
                print(
                    f"swarm {self.swarm}: world + {len(self.ids)} AUVs "
                    f"({self.loaded.name}, speed {self.opts.speed:g}); Ctrl-C stops all",
                    file=sys.stderr,
                )
            period = 0.5 if self._tty else 5.0
            next_show = time.monotonic() + period
            restarting: set[asyncio.Task[None]] = set()
            while not stop.is_set():
                if not self._check_children():
                    break
                while self.view.restarts:
                    task = loop.create_task(self._restart(self.view.restarts.pop(0)))
                    restarting.add(task)
                    task.add_done_callback(restarting.discard)
                self._note_leader()
                if time.monotonic() >= next_show:
                    next_show = time.monotonic() + period
                    self.show_status()
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), POLL_S)
            for task in list(restarting):
                task.cancel()
        finally:
            self.clear_status()
            # The world first: it writes the result while the AUVs still answer, so an
            # interrupted mission does not report every AUV as lost.
            running = [c for c in self.children.values() if c.running()]
            await _terminate([c for c in running if c.name == "world"], GRACE_S)
            os.close(self._pipe_w)  # children see end of file and exit on their own
            await _terminate([c for c in running if c.name != "world"], GRACE_S)
            world = self.children.get("world")
            if world is not None and world.proc is not None and world.proc.stdout is not None:
                self._on_child_stdout(world)  # the last words
                with contextlib.suppress(Exception):
                    loop.remove_reader(world.proc.stdout.fileno())
                world.proc.stdout.close()
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                loop.remove_signal_handler(sig)
            registry.remove(self.swarm)
            if self.bus is not None:
                self.bus.close()
            if self.session is not None:
                with contextlib.suppress(Exception):
                    self.session.close()
            os.close(self._pipe_r)
        return self.report()

    def report(self) -> int:
        from swarm.mission.result import format_result_table

        result = None
        if self.result_file.exists():
            with contextlib.suppress(OSError, json.JSONDecodeError):
                result = json.loads(self.result_file.read_text(encoding="utf-8"))
        if result is None and self.view.result is not None:
            result = self.view.result.to_json()
        dropped: dict[str, int] = dict(result.get("dropped", {})) if result else {}
        for st in self.view.nodes.values():
            for c in st.dropped:
                dropped[c.name] = dropped.get(c.name, 0) + c.n
        lost = {
            c.node: c.state
            for c in self.children.values()
            if c.name != "world" and c.state != "exited"
        }
        clean = self.exit_code != 1 and result is not None
        if clean:
            shutil.rmtree(self.logdir, ignore_errors=True)
        if result is not None:
            result["dropped"] = dropped
            result.setdefault("live", {})
            result["live"].update(
                {
                    "swarm": self.swarm,
                    "stop": self.stop_reason,
                    "restarts": {c.node: c.restarts for c in self.children.values() if c.restarts},
                    "processes_lost": lost,
                }
            )
        if self.opts.json:
            print(
                json.dumps(
                    result
                    if result is not None
                    else {"swarm": self.swarm, "stop": self.stop_reason}
                )
            )
        else:
            if result is not None:
                print(format_result_table(result))
                if dropped:
                    print("  dropped         " + ", ".join(f"{k} {v}" for k, v in dropped.items()))
            print(f"  stop            {self.stop_reason or '-'}")
            if not clean:
                print(f"  logs            {self.logdir}")
        if self.exit_code == 0 and result is None:
            return 1
        return self.exit_code


def _rc_text(rc: int) -> str:
    return signal_name(rc) if rc < 0 else f"exit status {rc}"


def _killpg(pid: int, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pid, sig)


async def _terminate(children: list[Child], grace: float) -> None:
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


def run_launch(opts: LaunchOptions) -> int:
    """Launch the swarm, supervise it to the end, print the result; the exit status."""
    launcher = Launcher(opts)
    return asyncio.run(launcher.run())
