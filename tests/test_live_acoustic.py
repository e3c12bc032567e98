"""Live swarm over the acoustic channel, with the messages protocol: the world process is
the ocean.

Real processes over Zenoh on free loopback ports, a unique swarm id each, cleaned up
whatever happens (tests/live_swarm.py). Both launches pin `comms.protocol=messages`
(the LAN's messages, each through the modem: the channel study's baseline); the
acoustic frame protocol, which "auto" picks over a modem, is tests/test_live_frames.py.
Two launches, short and fast:

- table1 on `unet-1024` with TDMA, as issue 30 asks: frames cross the world,
  `swarm status` shows the counters, it runs to its end, and its `.rrd` shows the
  wavefronts.
- the same modem and MAC with the channel made fast enough for today's consensus
  (1 Mbps, 4 kB frames, 0.6 s slots) and consensus timings of seconds: a leader is
  elected over the water, and after `swarm kill` of it the survivors elect a new one
  by silence alone, no sooner than an election timeout after the kill (a liveliness
  hint would do it in milliseconds), and each survivor counts the token it ignored;
  a partition (`swarm netem`) then drops what crosses the water, on top of it.
  At unet-1024's own 1 kbps today's protocol elects no leader at all (its states
  alone overflow the modems' queues), which is issue 30's measurement, not a test.
"""

from __future__ import annotations

import json
import time

import pytest

from tests.live_swarm import LiveSwarm, wait_for
from tests.test_viz import read_rrd

pytestmark = pytest.mark.live

ACOUSTIC = (
    *("--set", "comms.modem=unet-1024", "--set", "comms.mac=tdma"),
    *("--set", "comms.protocol=messages"),
)
FAST_CHANNEL = (
    *ACOUSTIC,
    *("--set", "comms.bit_rate_bps=1000000", "--set", "comms.max_frame_bytes=4096"),
    *("--set", "comms.preamble_s=0.01", "--set", "comms.tx_delay_s=0.01"),
    *("--set", "comms.max_range_m=600", "--set", "comms.tdma_slot_s=0.6"),
    *("--set", "consensus.heartbeat_s=1", "--set", "agent.state_period_s=1"),
    *("--set", "consensus.election_timeout_min_s=10"),
    *("--set", "consensus.election_timeout_max_s=20"),
    # AUVs that hear each other seldom bump into each other: keep them all in the hunt
    *("--set", "world.collision_disables=false"),
)
ELECTION_TIMEOUT_MIN_S = 10.0


def _status(sw: LiveSwarm, *extra: str) -> dict | None:
    r = sw.cli("status", "--json", *extra, timeout=30)
    return json.loads(r.stdout) if r.returncode == 0 else None


def test_unet_1024_tdma_runs_to_its_end_with_frames_crossing_the_world(tmp_path):
    rrd = tmp_path / "live.rrd"
    saved = ("--rerun", f"save:{rrd}")  # the harness's --rerun off comes first: this one wins
    with LiveSwarm(tmp_path, "--duration", "120", *ACOUSTIC, *saved, speed=20.0) as sw:

        def counting() -> dict | None:
            s = _status(sw)
            c = s and s.get("comms")
            ok = c and c["total"]["frames_delivered"] > 0
            sent = ok and all(n["comms"]["frames_sent"] > 0 for n in s["nodes"].values())
            return s if sent else None  # every AUV's slot has come round once

        s = wait_for(counting, 40, 0.3)
        assert s, f"no frames crossed the world: {_status(sw)}"
        c = s["comms"]
        assert (c["modem"], c["mac"], c["protocol"]) == ("unet-1024", "tdma", "messages")
        assert 0.0 < c["utilisation"] <= 1.0 and c["medium"]["delivered"] > 0
        for aid, n in s["nodes"].items():
            assert n["comms"]["frames_sent"] > 0, aid
            assert n["comms"]["offered_bps"] > n["comms"]["carried_bps"] > 0, aid
        assert c["total"]["queue_overflow_messages"] > 0  # today's traffic does not fit
        text = sw.cli("status").stdout
        assert "comms   unet-1024 tdma messages  utilisation" in text and "tx " in text, text

        assert wait_for(lambda: sw.proc.poll() is not None, 60), "mission did not end"
        assert sw.proc.returncode == 0, sw.err.read_text()[-2000:]
        r = json.loads(sw.out.read_text())
        assert r["outcome"] in ("timeout", "encircled", "target_escaped")
        comms = r["comms"]
        assert comms["modem"] == "unet-1024" and comms["medium"]["delivered"] > 0
        assert comms["protocol"] == "messages"
        assert sum(a["frames_delivered"] for a in comms["per_auv"].values()) > 0

    # the recording draws the water: a wavefront from every AUV, delivery lines, queues
    paths, rows, _ = read_rrd(rrd)
    waves = {p for p in paths if p.startswith("/world/acoustic/waves/")}
    assert waves == {f"/world/acoustic/waves/{i}" for i in sw.ids}
    assert any(p.startswith("/world/acoustic/links/") for p in paths)
    queued = [v for t, (v,) in rows["/comms/queue/1:Scalars:scalars"]]
    assert max(queued) > 0 and rows["/comms/utilisation:Scalars:scalars"]


def test_a_killed_leader_is_found_by_silence_alone(tmp_path):
    with LiveSwarm(
        tmp_path, "--keep-running", "--duration", "100000", *FAST_CHANNEL, speed=10.0
    ) as sw:
        ids = sw.ids
        got = sw.wait_agreed(ids, 60)
        assert got is not None, f"no leader agreed over the water: {_status(sw)}"
        old, old_term = got
        survivors = [a for a in ids if a != old]
        t_kill_sim = sw.watcher.nodes()[survivors[0]].t
        t_kill = time.monotonic()
        r = sw.cli("kill", str(old))
        assert r.returncode == 0, r.stderr
        new = sw.wait_agreed(survivors, 60, lambda lead, term: term > old_term)
        elapsed = time.monotonic() - t_kill
        assert new is not None, f"no new leader {elapsed:.1f} s after the kill: {_status(sw)}"
        assert new[0] in survivors
        t_new_sim = sw.watcher.nodes()[new[0]].t
        # silence, not the token: nobody moved before an election timeout had passed
        assert t_new_sim - t_kill_sim >= ELECTION_TIMEOUT_MIN_S, (t_kill_sim, t_new_sim)
        s = _status(sw)
        assert s is not None and s["leader"] == new[0]
        for a in survivors:
            assert s["nodes"][str(a)]["comms"]["liveliness_ignored"] >= 1, a
        assert s["comms"]["total"]["frames_delivered"] > 0

        # the network faults still apply on top of the water: cut AUV `new` off
        lonely = new[0]
        rest = ",".join(str(a) for a in survivors if a != lonely)
        r = sw.cli("netem", "--partition", f"{lonely}|{rest}")
        assert r.returncode == 0, r.stderr

        def cut_off() -> bool:
            st = sw.watcher.nodes().get(lonely)
            return st is not None and any(c.name == "dropped_fault" and c.n > 0 for c in st.dropped)

        assert wait_for(cut_off, 15), "a partition did not stop messages that crossed the water"
