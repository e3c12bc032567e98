"""`swarm bench live`: failover, message latency and CPU of a real live swarm on this machine.

It launches a swarm (`swarm launch --keep-running`, no viewer, speed 1, the
scenario's default settings) and, once a leader is agreed:

- CPU: utime + stime of the world and the five AUV processes from
  /proc/<pid>/stat over a window, as percent of one core (summed).
- latency: state messages between AUV processes, from the sender's
  CLOCK_MONOTONIC stamp (an attachment every Zenoh publication carries) to
  the moment the receiver's event loop hands it to the agent; every AUV
  reports its samples in its node status. CLOCK_MONOTONIC is one clock for
  all processes of a machine, so the difference is a true one-way latency.
- failover after SIGKILL of the leader: from the kill to the moment the last
  survivor adopted the new leader. Nodes stamp that moment themselves
  (`NodeStatus.leader_since`, CLOCK_MONOTONIC, taken when the change
  happens), so the figure is not quantised by status messages. The killed
  node is restarted through the launcher before the next kill.
- failover after SIGSTOP of the leader (sockets stay open, so only missed
  heartbeats reveal it): the same, then SIGCONT and wait for the old leader
  to rejoin as a follower.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import secrets
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from swarm.lab.stats import p50_p99
from swarm.lab.zenoh_mesh import mesh_latency
from swarm.mission.paths import child_env, resolve_scenario
from swarm.net.authcodec import make_codec
from swarm.net.messages import NodeStatus, RestartRequest, status_key
from swarm.ops import registry
from swarm.ops.client import SwarmClient, auth_of

SETTLE_S = 1.0  # the swarm must agree this long before the next fault
FAILOVER_TIMEOUT_S = 20.0
REJOIN_TIMEOUT_S = 30.0
MESH_PAYLOAD_B = 250  # about an AuvState message with a target contact, tag included


def _cpu_ticks(pid: int) -> int | None:
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime, stime (fields 14 and 15 of stat)


def codec_costs_us(entry: dict[str, Any], n: int = 2000) -> dict[str, float]:
    """Median encode and decode time (us) of a state message with the swarm's codec."""
    from agents.messages import AuvState

    tx = make_codec(entry["swarm"], auth_of(entry))
    rx = make_codec(entry["swarm"], auth_of(entry))
    msg = AuvState(12.5, 250.0, 125.0, 0.5, 1.9, "follower", 3, 2, (12.0, 300.0, 200.0, 0.5, 0.1))
    enc: list[float] = []
    dec: list[float] = []
    for seq in range(1, n + 1):
        t0 = time.perf_counter()
        data = tx.encode(msg, 1, seq)
        t1 = time.perf_counter()
        rx.decode(data)
        t2 = time.perf_counter()
        enc.append((t1 - t0) * 1e6)
        dec.append((t2 - t1) * 1e6)
    return {
        "encode_us": round(float(np.median(enc)), 2),
        "decode_us": round(float(np.median(dec)), 2),
    }


def latency_breakdown(
    transit: list[float], hop: list[float], entry: dict[str, Any]
) -> dict[str, Any]:
    """Where a state message's latency goes: put to Zenoh's callback in the receiver
    (`transit`, Zenoh and the kernel), callback to handler on the receiver's event loop
    (`loop_hop`, which waits while the loop plans), and the codec (measured here)."""
    return {
        "transit_ms": p50_p99(transit),
        "loop_hop_ms": p50_p99(hop),
        **codec_costs_us(entry),
    }


def _summary(xs: list[float]) -> dict[str, float | int | None]:
    if not xs:
        return {"median": None, "max": None, "min": None, "n": 0}
    a = np.asarray(xs)
    return {
        "median": round(float(np.median(a)), 1),
        "max": round(float(a.max()), 1),
        "min": round(float(a.min()), 1),
        "n": len(xs),
    }


class LiveBench:
    def __init__(self, client: SwarmClient, say: Callable[[str], None]) -> None:
        self.client = client
        self.say = say
        self.ids = [int(i) for i in client.entry["ids"]]

    def agreed(self, members: list[int]) -> tuple[int, int] | None:
        """(leader, term) if every member is alive and names the same live leader."""
        c = self.client
        views = []
        for a in members:
            st = c.nodes.get(a)
            if st is None or a not in c.bus.peers or st.leader < 0:
                return None
            views.append((st.leader, st.term))
        first = views[0]
        if any(v != first for v in views) or first[0] not in members:
            return None
        lead = c.nodes.get(first[0])
        if lead is None or lead.role != "leader":
            return None
        return first

    async def wait_agreed(
        self, members: list[int], timeout: float, not_leader: int | None = None
    ) -> tuple[int, int] | None:
        deadline = time.monotonic() + timeout
        since: float | None = None
        while time.monotonic() < deadline:
            got = self.agreed(members)
            if got is not None and got[0] != not_leader:
                since = since or time.monotonic()
                if time.monotonic() - since >= SETTLE_S:
                    return got
            else:
                since = None
            await asyncio.sleep(0.02)
        return None

    async def failover(
        self, members: list[int], old: int, old_term: int
    ) -> tuple[float, int] | None:
        """Wait until the survivors agree on a new leader: when the last adopted it (monotonic)
        and its term (a term more than one above the old one means a split vote), or None."""
        deadline = time.monotonic() + FAILOVER_TIMEOUT_S
        while time.monotonic() < deadline:
            got = self.agreed(members)
            if got is not None and got[0] != old and got[1] > old_term:
                last = max(self.client.nodes[a].leader_since for a in members)
                return last, got[1]
            await asyncio.sleep(0.005)
        return None

    async def cpu(self, window: float) -> dict[str, Any]:
        entry = registry.read(self.client.entry["swarm"]) or self.client.entry
        pids = {"world": entry["pids"]["world"]}
        pids.update({f"auv{k}": v for k, v in entry["pids"]["auv"].items()})
        tck = os.sysconf("SC_CLK_TCK")
        before = {n: _cpu_ticks(p) for n, p in pids.items()}
        t0 = time.monotonic()
        await asyncio.sleep(window)
        dt = time.monotonic() - t0
        after = {n: _cpu_ticks(p) for n, p in pids.items()}
        per = {
            n: round((after[n] - before[n]) / tck / dt * 100.0, 1)
            for n in pids
            if before[n] is not None and after[n] is not None
        }
        return {"total": round(sum(per.values()), 1), "per_process": per, "window_s": round(dt, 1)}


async def _bench(
    scenario: str | None,
    kills: int,
    stops: int,
    cpu_window_s: float,
    overrides: list[str],
    say: Callable[[str], None],
    config: Any,
    raft_state: str = "fsync",
) -> dict[str, Any]:
    swarm = f"bench-{secrets.token_hex(3)}"
    path = resolve_scenario(scenario)
    env = child_env()
    argv = [sys.executable, "-m", "swarm.cli", "launch", str(path), "--rerun", "off"]
    argv += ["--swarm", swarm, "--keep-running", "--duration", "1000000", "--quiet", "--json"]
    argv += ["--raft-state", raft_state]
    for item in overrides:
        argv += ["--set", item]
    launcher = subprocess.Popen(
        argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, env=env
    )
    stopped: set[int] = set()
    client: SwarmClient | None = None
    try:
        entry = None
        for _ in range(200):
            entry = registry.read(swarm)
            if entry is not None or launcher.poll() is not None:
                break
            await asyncio.sleep(0.05)
        if entry is None:
            raise RuntimeError("the bench swarm did not start")
        client = SwarmClient(entry, asyncio.get_running_loop())
        lat: list[float] = []
        transit: list[float] = []
        hop: list[float] = []
        collect = {"on": False}
        # A codec of its own: the client's would take the client's own decode of the same
        # status for a replay and drop it here.
        tap = make_codec(entry["swarm"], auth_of(entry))

        def on_node(key: str, payload: bytes) -> None:
            r = tap.decode(payload) if collect["on"] else None
            if r is not None and isinstance(r.msg, NodeStatus):
                lat.extend(r.msg.latency_ms)
                transit.extend(r.msg.transit_ms)
                hop.extend(r.msg.hop_ms)

        client.bus.subscribe(status_key(client.keys, "*"), on_node)
        bench = LiveBench(client, say)
        ids = bench.ids
        say("waiting for the swarm to elect a leader ...")
        got = await bench.wait_agreed(ids, 60.0)
        if got is None:
            raise RuntimeError("no agreed leader within 60 s")
        say(f"leader AUV{got[0]} (term {got[1]}); sampling CPU and latency for {cpu_window_s:g} s")
        collect["on"] = True
        cpu = await bench.cpu(cpu_window_s)
        collect["on"] = False

        async def failover(i: int, sig: signal.Signals, verb: str) -> float | None:
            """Signal the agreed leader; ms until the others agree on a new one, or None."""
            got = await bench.wait_agreed(ids, REJOIN_TIMEOUT_S)
            if got is None:
                raise RuntimeError(f"the swarm did not settle between {verb} runs")
            lead, term = got
            pid = client.nodes[lead].pid
            others = [a for a in ids if a != lead]
            t = time.monotonic()
            os.kill(pid, sig)
            if sig == signal.SIGSTOP:
                stopped.add(pid)
            got_new = await bench.failover(others, lead, term)
            if sig == signal.SIGSTOP:
                os.kill(pid, signal.SIGCONT)
                stopped.discard(pid)
            ms = None if got_new is None else (got_new[0] - t) * 1000.0
            if got_new is not None:
                terms_used[verb].append(got_new[1] - term)
            if ms is None:
                say(f"  {verb} {i + 1}: AUV{lead}: no new leader within {FAILOVER_TIMEOUT_S:g} s")
            else:
                say(f"  {verb} {i + 1}: AUV{lead} {sig.name} -> new leader in {ms:.0f} ms")
            if sig == signal.SIGKILL:  # bring the killed AUV back before the next round
                client.publish(
                    client.keys.control("restart"), RestartRequest(secrets.randbits(48), lead)
                )
                deadline = time.monotonic() + REJOIN_TIMEOUT_S
                while time.monotonic() < deadline:
                    st = client.nodes.get(lead)
                    if st is not None and st.pid != pid and lead in client.bus.peers:
                        break
                    await asyncio.sleep(0.05)
            return ms

        terms_used: dict[str, list[int]] = {"kill": [], "stop": []}  # new term - old, per fault
        kills_got = [await failover(i, signal.SIGKILL, "kill") for i in range(kills)]
        stops_got = [await failover(i, signal.SIGSTOP, "stop") for i in range(stops)]
        kill_ms = [m for m in kills_got if m is not None]
        stop_ms = [m for m in stops_got if m is not None]
        kill_fail = len(kills_got) - len(kill_ms)
        stop_fail = len(stops_got) - len(stop_ms)

        cfg = _consensus_settings(config)
        return {
            "failover_sigkill_ms": {**_summary(kill_ms), "failed": kill_fail},
            "failover_sigstop_ms": {**_summary(stop_ms), "failed": stop_fail},
            # a failover whose new leader's term is more than one above the old leader's
            # went through more than one election: a split vote (or a lost one)
            "split_votes": {
                verb: {"split": sum(1 for d in ds if d > 1), "of": len(ds)}
                for verb, ds in (("sigkill", terms_used["kill"]), ("sigstop", terms_used["stop"]))
            },
            "latency_ms": p50_p99(lat),
            "latency_breakdown": latency_breakdown(transit, hop, entry),
            "cpu_percent": cpu["total"],
            "cpu": cpu,
            "settings": {
                "scenario": str(path),
                "speed": 1.0,
                "processes": 1 + len(ids),
                "overrides": list(overrides),
                "raft_state": raft_state,
                **cfg,
            },
        }
    finally:
        for pid in stopped:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGCONT)
        if client is not None:
            client.close()
        if launcher.poll() is None:
            launcher.send_signal(signal.SIGTERM)
            try:
                launcher.wait(timeout=15)
            except subprocess.TimeoutExpired:
                launcher.kill()
                launcher.wait()


def _scenario_config(path: Any, overrides: list[str]) -> Any:
    """The benchmarked scenario's config with the overrides, loaded once per bench."""
    from swarm.live.common import parse_overrides
    from swarm.mission.scenario import load_scenario

    return load_scenario(path, parse_overrides(overrides) or None).config


def _consensus_settings(config: Any) -> dict[str, Any]:
    c = config.consensus
    return {
        "heartbeat_s": c.heartbeat_s,
        "election_timeout_s": [c.election_timeout_min_s, c.election_timeout_max_s],
        "peer_lost_delay_max_s": c.peer_lost_delay_max_s,
        "peer_lost_rank_step_s": c.peer_lost_rank_step_s,
        "peer_lost_confirm_s": c.peer_lost_confirm_s,
        "prevote": c.prevote,
        "check_quorum": c.check_quorum,
    }


def run_live_bench(
    scenario: str | None = None,
    kills: int = 10,
    stops: int = 10,
    cpu_window_s: float = 10.0,
    progress: bool = True,
    overrides: list[str] | None = None,
    raft_state: str = "fsync",
    baseline: bool = True,
) -> dict[str, Any]:
    """Bench a live swarm; with `baseline`, then a bare Zenoh mesh of its shape (same run)."""

    def say(text: str) -> None:
        if progress:
            print(text, file=sys.stderr, flush=True)

    over = list(overrides or [])
    config = _scenario_config(resolve_scenario(scenario), over)
    result = asyncio.run(
        _bench(scenario, kills, stops, cpu_window_s, over, say, config, raft_state)
    )
    result["transport_baseline"] = None
    if baseline:
        n, period = len(config.auvs), config.agent.state_period_s
        say(f"bare Zenoh mesh of {n} processes, a {MESH_PAYLOAD_B} B put every {period:g} s ...")
        result["transport_baseline"] = mesh_latency(n, cpu_window_s, period, MESH_PAYLOAD_B)
    return result


def _breakdown_lines(b: dict[str, Any] | None) -> list[str]:
    if not b:
        return []
    t, h = b["transit_ms"], b["loop_hop_ms"]
    return [
        f"    put -> Zenoh callback  p50 {t['p50']} ms  p99 {t['p99']} ms  (n={t['n']})",
        f"    callback -> handler    p50 {h['p50']} ms  p99 {h['p99']} ms  (the receiver's loop)",
        f"    codec                  encode {b['encode_us']} us, decode {b['decode_us']} us"
        " (outside the measured latency)",
    ]


def _baseline_lines(b: dict[str, Any] | None) -> list[str]:
    if not b:
        return []
    lat, tr = b["latency_ms"], b["transit_ms"]
    return [
        f"    bare Zenoh, same run   p50 {lat['p50']} ms  p99 {lat['p99']} ms  (n={lat['n']};"
        f" put -> callback p50 {tr['p50']} ms; {b['processes']} plain processes, a"
        f" {b['payload_bytes']} B put every {b['period_s']:g} s)",
    ]


def format_live_bench(r: dict[str, Any]) -> str:
    k, s, lat = r["failover_sigkill_ms"], r["failover_sigstop_ms"], r["latency_ms"]
    st = r["settings"]
    lines = [
        f"live swarm bench ({st['processes']} processes, speed {st['speed']:g}, {st['scenario']})",
        f"  failover after SIGKILL   median {k['median']} ms  max {k['max']} ms  "
        f"(n={k['n']}, failed {k['failed']})",
        f"  failover after SIGSTOP   median {s['median']} ms  max {s['max']} ms  "
        f"(n={s['n']}, failed {s['failed']})",
        "  split votes              "
        + ", ".join(
            f"{v['split']} of {v['of']} after {k.upper()}"
            for k, v in r.get("split_votes", {}).items()
        ),
        f"  state-message latency    p50 {lat['p50']} ms  p99 {lat['p99']} ms  (n={lat['n']})",
        *_breakdown_lines(r.get("latency_breakdown")),
        *_baseline_lines(r.get("transport_baseline")),
        f"  CPU of the processes     {r['cpu_percent']} % of one core  "
        + " ".join(f"{n} {v}" for n, v in r["cpu"]["per_process"].items()),
        f"  consensus: heartbeat {st['heartbeat_s']} s, election timeout "
        f"{st['election_timeout_s']} s, peer-lost rank step {st.get('peer_lost_rank_step_s')} s,"
        f" confirm {st.get('peer_lost_confirm_s')} s,"
        f" Raft state {st.get('raft_state', 'fsync')}",
    ]
    return "\n".join(lines)
