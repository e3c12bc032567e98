"""Live swarm over the acoustic channel with the frame protocol: both runtimes, one protocol.

`comms.protocol = "auto"` (the default) picks the acoustic frame protocol over a modem,
live as in-process: each AUV node runs the runner's `FramedAuvHost`, one authenticated
frame per cycle in its own TDMA slot through its modem and the world's ocean, and the
world runs the surface node, whose frame carries the target fix in its own slot.
Real processes over Zenoh on free loopback ports, a unique swarm id each, cleaned up
whatever happens (tests/live_swarm.py). Three launches, at `--speed 10` but the kill's
at 5 (at 20 the planners of five AUVs and the world fall behind on two busy cores and
the hunt is not the one the scenario describes):

- the command of the guide, `swarm launch configs/table1.toml --set
  comms.modem=unet-1024 --set comms.mac=tdma`, hunts to "encircled", with every AUV
  composing and hearing frames and the surface node sending its own;
- `swarm kill` of the leader: a survivor leads within the election timeout's upper end
  plus two cycles, found by silence alone, and `swarm restart` brings the killed AUV
  back as a follower;
- an outsider without the key sends a forged frame and replays a genuine one it
  overheard into the water (raw bytes on a frame key: a foreign modem), on a channel
  of 4 s slots, quiet enough that its frames are not lost to collisions: every AUV
  refuses both and counts them, and the leader and term stay as they were.
"""

from __future__ import annotations

import json
import time

import pytest

from agents.comms import wire
from agents.comms.link import SURFACE_ID
from swarm.live.ocean import HOLD_WALL_S
from swarm.mission.comms import frame_cycle_s, frame_nodes
from swarm.mission.scenario import load_scenario
from swarm.net.auth import OVERHEAD
from swarm.net.codec import Codec
from swarm.net.messages import OceanRx
from tests.live_swarm import SCENARIO, LiveSwarm, wait_for

pytestmark = pytest.mark.live

FRAMES = ("--set", "comms.modem=unet-1024", "--set", "comms.mac=tdma")  # auto: frames
SPEED = 10.0
# The kill and the restart at half that: a restarted process's start-up (imports, the
# agent and its chart) takes a few seconds of two busy cores, which at --speed 10 is some
# six cycles of 7.3 s during which frames go late and a leader can miss the acks of
# CheckQuorum's two cycles and stand down (seen under load, never at --speed 5).
KILL_SPEED = 5.0
# Live, each crossing of the water is judged HOLD_WALL_S of wall time after it ends
# (swarm.live.ocean), a quarter of a sim second at --speed 5; an election's critical path
# crosses it about four times (pre-vote request, grant, vote request, vote).
FAILOVER_SLACK_S = 4 * HOLD_WALL_S * KILL_SPEED
# The outsider's frames cross the water like any and collide like any: a slot of 4 s, of
# which the swarm's frames fill about half a second, leaves the water mostly quiet, so
# that the test is of forging and replaying, not of jamming. (Table 1's own slot, 1.2 s,
# is about half full, and most of the outsider's frames would collide.)
QUIET_SLOT_S = 4.0


def _channel(**comms: object) -> tuple[float, float, int]:
    """(one cycle of the frame protocol in sim s, the election timeout's upper end in
    cycles, the nodes with a slot) of the scenario the tests launch, with `comms` set."""
    table = {"modem": "unet-1024", "mac": "tdma", **comms}
    s = load_scenario(SCENARIO, {"comms": table}).config
    nodes = frame_nodes(s.comms, [a.id for a in s.auvs], s.sensing.target_fix_period_s)
    return frame_cycle_s(s.comms, len(nodes)), s.comms.election_cycles_max, len(nodes)


def _status(sw: LiveSwarm) -> dict | None:
    r = sw.cli("status", "--json", timeout=30)
    return json.loads(r.stdout) if r.returncode == 0 else None


def _framing(sw: LiveSwarm) -> dict | None:
    """The status once every AUV has composed and heard frames of the protocol."""
    s = _status(sw)
    c = s and s.get("comms")
    if not c or c.get("protocol") != "frames":
        return None
    rows = [n.get("comms", {}) for n in s["nodes"].values()]
    ok = all(r.get("frames_composed", 0) > 0 and r.get("frames_heard", 0) > 0 for r in rows)
    return s if ok else None


def test_table1_on_unet_1024_tdma_hunts_to_encircled_over_frames(tmp_path):
    cycle, _, n_nodes = _channel()
    with LiveSwarm(tmp_path, *FRAMES, speed=SPEED) as sw:
        s = wait_for(lambda: _framing(sw), 60, 0.5)
        assert s, f"no frames composed and heard by every AUV: {_status(sw)}"
        c = s["comms"]
        assert (c["modem"], c["mac"], c["protocol"]) == ("unet-1024", "tdma", "frames")
        for aid, n in s["nodes"].items():
            # one frame per cycle, nothing queued behind it: the messages never go by water
            assert n["comms"]["queue_overflow_messages"] == 0, aid
            assert n["comms"]["frames_sent"] <= s["t"] / cycle + 1, aid
        text = sw.cli("status").stdout
        assert "comms   unet-1024 tdma frames  utilisation" in text, text
        st = wait_for(lambda: (x := _status(sw)) and x["leader"] is not None and x, 60, 0.5)
        assert st, "no leader shown by swarm status"

        assert wait_for(lambda: sw.proc.poll() is not None, 120), "mission did not end"
        assert sw.proc.returncode == 0, sw.err.read_text()[-2000:]
    r = json.loads(sw.out.read_text())
    assert r["outcome"] == "encircled", {k: r[k] for k in ("outcome", "sim_time_s", "leaders")}
    comms = r["comms"]
    assert comms["protocol"] == "frames" and comms["surface_frames"] > 0
    assert sum(a["frames_delivered"] for a in comms["per_auv"].values()) > 0
    # every node of the cycle (five AUVs and the surface node) once per cycle at most
    assert comms["medium"]["frames"] <= (r["sim_time_s"] / cycle + 1) * n_nodes
    assert r["leaders"] and r["leaders"][0]["term"] >= 1


def test_a_killed_leader_is_replaced_within_the_election_timeout_and_two_cycles(tmp_path):
    cycle, cycles_max, _ = _channel()
    bound_s = (cycles_max + 2) * cycle
    with LiveSwarm(
        tmp_path, "--keep-running", "--duration", "100000", *FRAMES, speed=KILL_SPEED
    ) as sw:
        ids = sw.ids
        got = sw.wait_agreed(ids, 60)
        assert got is not None, f"no leader agreed over frames: {_status(sw)}"
        old, old_term = got
        s = _status(sw)
        assert s is not None and (s["leader"], s["term"]) == (old, old_term)
        survivors = [a for a in ids if a != old]
        old_pid = sw.watcher.nodes()[old].pid
        r = sw.cli("kill", str(old))
        assert r.returncode == 0, r.stderr
        killed = time.monotonic()  # swarm kill has just sent the SIGKILL and exited
        t_kill = max(sw.watcher.clock_at(a, killed, KILL_SPEED) for a in survivors)

        def new_leader() -> tuple[int, int, float] | None:
            won = [
                (term, aid, t)
                for (term, aid), t in sw.watcher.claimed_at().items()
                if term > old_term and aid in survivors
            ]
            return min(won) if won else None

        got = wait_for(new_leader, bound_s / KILL_SPEED + 20)
        assert got is not None, f"no new leader: {_status(sw)}"
        term, new, t_won = got
        failover = t_won - t_kill
        assert failover <= bound_s + FAILOVER_SLACK_S, (
            f"AUV{new} led {failover:.1f} s ({failover / cycle:.2f} cycles) after the kill;"
            f" bound {bound_s:.1f} s + {FAILOVER_SLACK_S:.1f} s"
        )
        s = wait_for(lambda: (x := _status(sw)) and x["leader"] == new and x, 10, 0.3)
        assert s, f"swarm status does not show AUV{new}: {_status(sw)}"
        assert s["term"] >= term
        for a in survivors:  # silence, not the token, told them: nothing crosses the water
            assert s["nodes"][str(a)]["comms"]["liveliness_ignored"] >= 1, a

        r = sw.cli("restart", str(old))
        assert r.returncode == 0, r.stderr
        back = sw.wait_agreed(ids, 40)
        assert back is not None and back[0] != old, f"AUV{old} did not rejoin: {_status(sw)}"
        node = sw.watcher.nodes()[old]
        assert node.restarted and node.role == "follower" and node.pid != old_pid
        print(
            f"failover {failover:.1f} s = {failover / cycle:.2f} cycles of {cycle:.2f} s"
            f" (bound {bound_s:.1f} s); AUV{old} back under AUV{back[0]}, term {back[1]}"
        )


def _refused(sw: LiveSwarm, reason: str) -> dict[int, int]:
    return {
        a: sum(c.n for c in st.dropped if c.name == reason) for a, st in sw.watcher.nodes().items()
    }


def test_a_forged_and_a_replayed_frame_change_nothing_and_are_counted(tmp_path):
    cycle, _, _ = _channel(tdma_slot_s=QUIET_SLOT_S)
    quiet = ("--set", f"comms.tdma_slot_s={QUIET_SLOT_S}")
    with LiveSwarm(
        tmp_path, "--keep-running", "--duration", "100000", *FRAMES, *quiet, speed=SPEED
    ) as sw:
        ids = sw.ids
        got = sw.wait_agreed(ids, 60)
        assert got is not None, f"no leader agreed over frames: {_status(sw)}"
        lead, term = got
        keys = sw.watcher.client.keys
        session = sw.watcher.client.session
        # What an outsider hears: the world's deliveries, whose envelopes are tagged but not
        # encrypted, so a genuine frame of the leader is there to copy without the key.
        plain = Codec(sw.name)
        captured: list[bytes] = []

        def on_rx(sample) -> None:
            r = plain.decode(sample.payload.to_bytes()[:-OVERHEAD])
            if r is not None and isinstance(r.msg, OceanRx) and r.msg.src == lead:
                captured.append(r.msg.chunk)

        sub = session.declare_subscriber(keys.ocean_rx("*"), on_rx)
        assert wait_for(lambda: captured, 2 * cycle / SPEED + 10), "no frame of the leader heard"
        sub.undeclare()
        genuine = captured[0]
        assert genuine[1] == lead  # the frame's sender byte
        # A forged heartbeat of a later term under the leader's id, and a forged target fix
        # of the surface node, tagged with a key that is not the swarm's.
        t = sw.watcher.nodes()[lead].t
        stranger = bytes(32)
        forged = [
            wire.encode_frame(
                wire.AcousticFrame(
                    sender=lead,
                    stamp=t,
                    state=wire.StateField(100.0, 100.0, 0.0, 1.0, term + 50, lead, "leader"),
                    target=None,
                    items=(wire.HeartbeatItem(1, 0, 0, 0),),
                ),
                stranger,
            ),
            wire.encode_frame(
                wire.AcousticFrame(
                    sender=SURFACE_ID,
                    stamp=t,
                    state=wire.StateField(250.0, 250.0, 0.0, 0.0, 0, -1, "follower"),
                    target=wire.TargetField(t, 10.0, 10.0, 0.0, 0.0),
                ),
                stranger,
            ),
        ]

        def every_auv_refused_both() -> bool:
            bad, replayed = _refused(sw, "frame_bad_tag"), _refused(sw, "frame_replayed")
            # the leader hears its own frame again: not a member's, refused as such
            replayed[lead] = _refused(sw, "frame_not_member").get(lead, 0)
            return all(bad.get(a, 0) > 0 and replayed.get(a, 0) > 0 for a in ids)

        for _ in range(8):  # a frame lost to a collision with a genuine one is sent again
            # one at a time: a foreign modem sends a frame only once its last has left it
            for data, key in ((forged[0], keys.frame(lead)), (genuine, keys.frame(lead))):
                session.put(key, data)
                time.sleep(0.15)
            session.put(keys.frame(SURFACE_ID), forged[1])
            if wait_for(every_auv_refused_both, 1.5):
                break
        assert every_auv_refused_both(), {
            "bad_tag": _refused(sw, "frame_bad_tag"),
            "replayed": _refused(sw, "frame_replayed"),
            "not_member": _refused(sw, "frame_not_member"),
        }
        time.sleep(cycle / SPEED)  # a cycle for anything that got through to act
        assert sw.wait_agreed(ids, 5) == (lead, term), "the leader or the term changed"
        assert all(st.term == term for st in sw.watcher.nodes().values())
        s = _status(sw)
        assert s is not None and (s["leader"], s["term"]) == (lead, term)
        assert s["comms"]["medium"]["foreign_frames"] >= 3
        for a in ids:
            dropped = s["nodes"][str(a)]["dropped"]
            assert dropped["frame_bad_tag"] >= 1, a
            assert dropped["frame_not_member" if a == lead else "frame_replayed"] >= 1, a
