"""Make a namespace swarm, run processes in its hosts, cut their links, and remove it all.

`Hosts(topology).up()` makes the switch and one namespace per host with the `ip`
tool (root only), `spawn` runs a command inside a host, `cut`/`rejoin` take a
host's switch port down and up, and `down` stops every process and deletes every
namespace (which deletes their links with them). As a context manager it is
`up` on entry and `down` on exit, whatever the exit.

Nothing outlives its owner:
- every spawned process gets SIGTERM from the kernel when the process that spawned
  it dies (`swarm.netns.guard`: PR_SET_PDEATHSIG, which survives the exec into the
  command, and no command at all if the spawner died first), so a SIGKILLed test
  leaves no node running;
- `down` also kills whatever else runs in the namespaces (`ip netns pids`);
- a state file per swarm in STATE_DIR names its owner (pid and start time); `up`
  first sweeps the namespaces of swarms whose owner is dead, and `swarm hosts down`
  removes any swarm. A swarm made by `swarm hosts up` for a person has no owner and
  stays until `swarm hosts down`.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from swarm.netns.topology import BRIDGE, HOST_LINK, PREFIX, Topology
from swarm.ops.process import pid_alive, same_process, start_time

STATE_DIR = Path("/run/swarm-netns")
SPLIT_BRIDGE = "br1"  # the other side of a split, in the switch namespace


class NetnsError(RuntimeError):
    """An `ip` command failed: the command and what it said."""


def unavailable() -> str | None:
    """Why this machine cannot make namespaces (not Linux, not root, no `ip`), or None."""
    if not sys.platform.startswith("linux"):
        return "network namespaces are Linux only"
    if os.geteuid() != 0:
        return "making network namespaces needs root"
    if shutil.which("ip") is None:
        return "no `ip` on PATH (iproute2)"
    probe = f"{PREFIX}-probe-{os.getpid()}"
    made = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if made.returncode != 0:
        return f"`ip netns add` failed: {made.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Run `ip ARGS`; NetnsError with its message when it fails and `check`."""
    done = subprocess.run(["ip", *args], capture_output=True, text=True)
    if check and done.returncode != 0:
        raise NetnsError(f"ip {' '.join(args)}: {done.stderr.strip() or done.returncode}")
    return done


def namespaces() -> list[str]:
    """Every network namespace on the machine that this project made (by name)."""
    out = ip("netns", "list", check=False).stdout
    names = [line.split()[0] for line in out.splitlines() if line.strip()]
    return sorted(n for n in names if n.startswith(f"{PREFIX}-"))


def namespace_pids(ns: str) -> list[int]:
    """The processes running in namespace `ns`."""
    out = ip("netns", "pids", ns, check=False).stdout
    return [int(p) for p in out.split() if p.isdigit()]


def _tag_of(ns: str) -> str:
    return ns.split("-")[1] if ns.count("-") >= 2 else ""


def _state_file(tag: str) -> Path:
    return STATE_DIR / f"{tag}.json"


def _read_state(tag: str) -> dict[str, Any] | None:
    try:
        return json.loads(_state_file(tag).read_text())
    except (OSError, ValueError):
        return None


def _owner_alive(state: Mapping[str, Any] | None) -> bool:
    """Whether the swarm's owner runs; a swarm with no owner is held for a person."""
    if state is None:
        return False
    pid = state.get("pid")
    if pid is None:
        return True
    return same_process(int(pid), state.get("start"))


def _kill_all(pids: Sequence[int], grace_s: float) -> None:
    """SIGTERM, then SIGKILL what is left after grace_s."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, sig)
        deadline = time.monotonic() + grace_s
        while time.monotonic() < deadline and any(pid_alive(p) for p in pids):
            time.sleep(0.05)


def remove(tag: str, grace_s: float = 3.0) -> list[str]:
    """Stop every process in swarm `tag`'s namespaces and delete them; the names deleted."""
    mine = [n for n in namespaces() if _tag_of(n) == tag]
    pids = sorted({p for n in mine for p in namespace_pids(n)})
    if pids:
        _kill_all(pids, grace_s)
    for n in mine:
        ip("netns", "del", n, check=False)
    with contextlib.suppress(FileNotFoundError):
        _state_file(tag).unlink()
    return mine


def sweep() -> list[str]:
    """Remove the swarms whose owner is dead (or that have no state file); the names removed."""
    tags = {_tag_of(n) for n in namespaces()}
    if STATE_DIR.is_dir():
        tags |= {p.stem for p in STATE_DIR.glob("*.json")}
    removed: list[str] = []
    for tag in sorted(t for t in tags if t):
        if not _owner_alive(_read_state(tag)):
            removed += remove(tag)
    return removed


def swarms() -> list[dict[str, Any]]:
    """Each swarm on the machine: tag, namespaces, owner and whether it is alive."""
    by_tag: dict[str, list[str]] = {}
    for n in namespaces():
        by_tag.setdefault(_tag_of(n), []).append(n)
    out = []
    for tag, names in sorted(by_tag.items()):
        state = _read_state(tag)
        out.append(
            {
                "tag": tag,
                "namespaces": names,
                "owner": None if state is None else state.get("pid"),
                "owner_alive": _owner_alive(state),
                "topology": None if state is None else state.get("topology"),
            }
        )
    return out


def held(tag: str) -> Hosts:
    """The swarm `tag` as its state file describes it, to cut and rejoin its links.

    KeyError when there is no such swarm."""
    state = _read_state(tag)
    if state is None or not state.get("topology"):
        raise KeyError(f"no swarm {tag} here (swarm hosts list)")
    return Hosts(Topology.from_json(state["topology"]), held=state.get("pid") is None)


class Hosts:
    """One namespace swarm: make it, run in it, cut its links, remove it."""

    def __init__(self, topology: Topology, held: bool = False) -> None:
        """`held`: no owner; the swarm stays after this process until `remove(tag)`."""
        self.topology = topology
        self.held = held
        self.procs: list[subprocess.Popen[bytes]] = []

    # --- making and removing ------------------------------------------------------------
    def up(self) -> Hosts:
        """Sweep what dead owners left, then make the switch and every host."""
        sweep()
        topo = self.topology
        STATE_DIR.mkdir(parents=True, exist_ok=True)
        pid = None if self.held else os.getpid()
        state = {
            "tag": topo.tag,
            "pid": pid,
            "start": None if pid is None else start_time(pid),
            "topology": topo.to_json(),
        }
        # The state first: if this process dies half way, the next sweep finds the owner dead.
        _state_file(topo.tag).write_text(json.dumps(state))
        try:
            sw = topo.switch
            ip("netns", "add", sw)
            ip("-n", sw, "link", "set", "lo", "up")
            ip("-n", sw, "link", "add", BRIDGE, "type", "bridge")
            ip("-n", sw, "link", "set", BRIDGE, "up")
            for h in topo.hosts:
                ip("netns", "add", h.netns)
                ip("-n", h.netns, "link", "set", "lo", "up")
                ip("-n", sw, "link", "add", h.port, "type", "veth", "peer", "name", HOST_LINK,
                   "netns", h.netns)  # fmt: skip
                ip("-n", h.netns, "addr", "add", f"{h.address}/{topo.prefix_len}", "dev", HOST_LINK)
                ip("-n", h.netns, "link", "set", HOST_LINK, "up")
                ip("-n", sw, "link", "set", h.port, "master", BRIDGE, "up")
        except BaseException:
            self.down()
            raise
        return self

    def down(self, grace_s: float = 5.0) -> list[str]:
        """Stop the processes this object spawned, then everything in the namespaces, and
        delete the namespaces; the names deleted."""
        self.stop(grace_s)
        return remove(self.topology.tag)

    def __enter__(self) -> Hosts:
        return self.up()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.down()

    # --- running --------------------------------------------------------------------------
    def spawn(
        self,
        host: str,
        argv: Sequence[str],
        log: IO[bytes] | int | None = subprocess.DEVNULL,
        env: Mapping[str, str] | None = None,
    ) -> subprocess.Popen[bytes]:
        """Run `argv` inside `host`; the kernel sends it SIGTERM when this process dies."""
        ns = self.topology.host(host).netns
        guard = [sys.executable, "-m", "swarm.netns.guard", str(os.getpid()), "--"]
        cmd = ["ip", "netns", "exec", ns, *guard, *argv]
        proc = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT if log is not subprocess.DEVNULL else subprocess.DEVNULL,
            start_new_session=True,
            env=None if env is None else dict(env),
        )
        self.procs.append(proc)
        return proc

    def run(
        self, host: str, argv: Sequence[str], timeout: float = 30.0
    ) -> subprocess.CompletedProcess[str]:
        """Run `argv` inside `host` to its end; its output."""
        ns = self.topology.host(host).netns
        return subprocess.run(
            ["ip", "netns", "exec", ns, *argv], capture_output=True, text=True, timeout=timeout
        )

    def stop(self, grace_s: float = 5.0) -> None:
        """SIGTERM every spawned process's group, SIGKILL what is left after grace_s."""
        live = [p for p in self.procs if p.poll() is None]
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for p in live:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(p.pid, sig)
            deadline = time.monotonic() + grace_s
            for p in live:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(max(0.0, deadline - time.monotonic()))
            live = [p for p in live if p.poll() is None]
            if not live:
                break
        self.procs = [p for p in self.procs if p.poll() is None]

    # --- the network ----------------------------------------------------------------------
    def cut(self, host: str) -> None:
        """Take `host`'s switch port down: the kernel drops everything to and from it."""
        ip("-n", self.topology.switch, "link", "set", self.topology.host(host).port, "down")

    def rejoin(self, host: str) -> None:
        """Bring `host`'s switch port back up."""
        ip("-n", self.topology.switch, "link", "set", self.topology.host(host).port, "up")

    def split(self, hosts: Sequence[str]) -> None:
        """Move `hosts`' switch ports onto a second bridge: they reach each other, and
        nobody else (a partition of the network into two sides)."""
        sw = self.topology.switch
        if ip("-n", sw, "link", "show", SPLIT_BRIDGE, check=False).returncode != 0:
            ip("-n", sw, "link", "add", SPLIT_BRIDGE, "type", "bridge")
            ip("-n", sw, "link", "set", SPLIT_BRIDGE, "up")
        for name in hosts:
            ip("-n", sw, "link", "set", self.topology.host(name).port, "master", SPLIT_BRIDGE)

    def heal(self) -> None:
        """Every port back on the one bridge."""
        for h in self.topology.hosts:
            ip("-n", self.topology.switch, "link", "set", h.port, "master", BRIDGE)
