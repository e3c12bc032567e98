"""The namespace harness: hosts that reach each other and nothing else, real cuts, and
nothing left behind, even when its owner is SIGKILLed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from swarm.cli import main
from swarm.netns import harness
from swarm.netns.topology import IFNAMSIZ, PREFIX, Topology, check_tag, make_topology, new_tag

WHY = harness.unavailable()
needs_netns = pytest.mark.skipif(WHY is not None, reason=f"no network namespaces: {WHY}")


# --- the topology (pure) ----------------------------------------------------------------
def test_a_topology_names_every_host_within_linux_limits_and_one_subnet():
    topo = make_topology("a1b2c3", routers=2, auvs=10, outsider=True)
    assert topo.names()[:3] == ["router1", "router2", "world"]
    assert topo.names()[-1] == "outsider" and len(topo.auvs) == 10 and len(topo.routers) == 2
    assert all(len(h.port) <= IFNAMSIZ for h in topo.hosts)
    assert len({h.address for h in topo.hosts}) == len(topo.hosts)
    assert {h.address.rsplit(".", 1)[0] for h in topo.hosts} == {"10.161.178"}  # a1, b2
    assert all(h.netns.startswith(f"{PREFIX}-a1b2c3-") for h in topo.hosts)
    assert topo.switch == f"{PREFIX}-a1b2c3-switch"
    assert Topology.from_json(json.loads(json.dumps(topo.to_json()))) == topo


def test_tags_are_checked_and_fresh_ones_differ():
    assert check_tag(new_tag()) and new_tag() != new_tag()
    for bad in ("12", "ABCDEF", "a1b2c3d", "a1-2c3"):
        with pytest.raises(ValueError, match="hex digits"):
            check_tag(bad)
    with pytest.raises(ValueError, match="counts"):
        make_topology("a1b2c3", routers=-1)


# --- the harness (root) -------------------------------------------------------------------
def _root_view() -> tuple[str, str]:
    """The links and addresses of the namespace the tests run in."""
    links = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True).stdout
    addrs = subprocess.run(["ip", "-o", "addr"], capture_output=True, text=True).stdout
    # A link's counters and state flags change on their own; its index and name do not.
    names = "\n".join(line.split(":")[1].strip() for line in links.splitlines())
    return names, addrs


def _connects(hosts: harness.Hosts, src: str, dst: str, port: int) -> bool:
    """Whether a TCP connection from host `src` to a listener on `dst` succeeds."""
    addr = hosts.topology.host(dst).address
    probe = (
        "import socket, sys\n"
        "try:\n"
        f"    socket.create_connection(('{addr}', {port}), timeout=1.5).close()\n"
        "except OSError:\n"
        "    sys.exit(1)\n"
    )
    return hosts.run(src, [sys.executable, "-c", probe]).returncode == 0


def _listen(hosts: harness.Hosts, host: str, port: int) -> subprocess.Popen[bytes]:
    addr = hosts.topology.host(host).address
    server = (
        "import socket\n"
        f"s = socket.socket(); s.bind(('{addr}', {port})); s.listen(8)\n"
        "while True:\n"
        "    s.accept()[0].close()\n"
    )
    proc = hosts.spawn(host, [sys.executable, "-c", server])
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not _connects(hosts, host, host, port):
        time.sleep(0.1)
    return proc


@pytest.mark.netns
@needs_netns
def test_hosts_reach_each_other_a_cut_stops_them_and_down_leaves_nothing():
    before = _root_view()
    topo = make_topology(new_tag(), routers=1, auvs=2, world=False)
    with harness.Hosts(topo) as hosts:
        assert set(topo.namespaces) <= set(harness.namespaces())
        assert _root_view() == before  # no link, no address outside the namespaces
        _listen(hosts, "router1", 7447)
        assert _connects(hosts, "auv1", "router1", 7447)
        assert _connects(hosts, "auv2", "router1", 7447)
        hosts.cut("auv1")
        assert not _connects(hosts, "auv1", "router1", 7447)  # the kernel drops it
        assert _connects(hosts, "auv2", "router1", 7447)  # the others are untouched
        hosts.rejoin("auv1")
        assert _connects(hosts, "auv1", "router1", 7447)
        server_pids = harness.namespace_pids(topo.host("router1").netns)
        assert server_pids
    assert not [n for n in harness.namespaces() if topo.tag in n]
    assert not any(harness.pid_alive(p) for p in server_pids)
    assert not (harness.STATE_DIR / f"{topo.tag}.json").exists()
    assert _root_view() == before


OWNER = textwrap.dedent(
    """
    import sys, time
    from swarm.netns import Hosts, make_topology
    hosts = Hosts(make_topology(sys.argv[1], routers=1, auvs=1, world=False)).up()
    child = hosts.spawn("auv1", [sys.executable, "-c", "import time; time.sleep(600)"])
    print(child.pid, flush=True)
    time.sleep(600)
    """
)


@pytest.mark.netns
@needs_netns
def test_a_sigkilled_owner_leaves_no_process_and_the_next_sweep_removes_its_hosts():
    tag = new_tag()
    owner = subprocess.Popen([sys.executable, "-c", OWNER, tag], stdout=subprocess.PIPE, text=True)
    try:
        child = int(owner.stdout.readline())
        assert harness.pid_alive(child)
        os.kill(owner.pid, signal.SIGKILL)
        owner.wait(10)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and harness.pid_alive(child):
            time.sleep(0.05)
        assert not harness.pid_alive(child)  # SIGTERM from the kernel: its parent died
        left = [n for n in harness.namespaces() if tag in n]
        assert left  # nobody ran down: the namespaces are still there ...
        assert [s["owner_alive"] for s in harness.swarms() if s["tag"] == tag] == [False]
        removed = harness.sweep()  # ... until the next run's sweep
        assert set(left) <= set(removed)
        assert not [n for n in harness.namespaces() if tag in n]
    finally:
        if owner.poll() is None:
            owner.kill()
        harness.remove(tag)


@pytest.mark.netns
@needs_netns
def test_the_hosts_command_makes_lists_cuts_and_removes_a_held_swarm(capsys):
    tag = new_tag()
    try:
        assert main(["hosts", "up", "--tag", tag, "--auvs", "2", "--json"]) == 0
        made = json.loads(capsys.readouterr().out)
        assert [h["name"] for h in made["hosts"]] == ["router1", "world", "auv1", "auv2"]
        harness.sweep()  # a held swarm has no owner to lose: a sweep keeps it
        assert main(["hosts", "list", "--json"]) == 0
        (mine,) = [s for s in json.loads(capsys.readouterr().out) if s["tag"] == tag]
        assert mine["owner"] is None and mine["owner_alive"] and len(mine["namespaces"]) == 5
        assert main(["hosts", "cut", tag, "auv1"]) == 0
        port = made["hosts"][2]["port"]
        shown = harness.ip("-n", made["switch"], "link", "show", port).stdout
        assert "state DOWN" in shown or ",UP" not in shown
        assert main(["hosts", "rejoin", tag, "auv1"]) == 0
        assert main(["hosts", "cut", tag, "auv9"]) == 2
        assert "no host 'auv9'" in capsys.readouterr().err
        assert main(["hosts", "up", "--tag", tag]) == 2  # one tag, one swarm
        assert main(["hosts", "down", tag]) == 0
        assert not [n for n in harness.namespaces() if tag in n]
    finally:
        harness.remove(tag)


def test_the_hosts_command_explains_what_it_needs(capsys, monkeypatch):
    monkeypatch.setattr(harness, "unavailable", lambda: "making network namespaces needs root")
    assert main(["hosts", "list"]) == 2
    assert "needs root" in capsys.readouterr().err


@pytest.mark.netns
@needs_netns
def test_a_split_puts_two_sides_on_two_bridges_and_heal_joins_them_again():
    topo = make_topology(new_tag(), routers=1, auvs=3, world=False)
    with harness.Hosts(topo) as hosts:
        _listen(hosts, "router1", 7447)
        _listen(hosts, "auv1", 7448)
        hosts.split(["auv1", "auv2"])
        assert _connects(hosts, "auv2", "auv1", 7448)  # the minority side reaches itself
        assert not _connects(hosts, "auv2", "router1", 7447)  # but not the other side
        assert _connects(hosts, "auv3", "router1", 7447)
        assert not _connects(hosts, "auv3", "auv1", 7448)
        hosts.heal()
        assert _connects(hosts, "auv2", "router1", 7447)
        assert _connects(hosts, "auv3", "auv1", 7448)


def test_the_guard_runs_nothing_when_its_starter_is_gone_and_execs_the_command_otherwise(
    tmp_path,
):
    marker = tmp_path / "ran"
    cmd = [sys.executable, "-c", f"open({str(marker)!r}, 'w').close()"]
    guard = [sys.executable, "-m", "swarm.netns.guard"]
    wrong_parent = subprocess.run([*guard, "1", "--", *cmd])  # its parent is us, not pid 1
    assert wrong_parent.returncode == 70 and not marker.exists()
    ran = subprocess.run([*guard, str(os.getpid()), "--", *cmd])
    assert ran.returncode == 0 and marker.exists()
    assert subprocess.run([*guard, "x"], capture_output=True).returncode == 2
