"""Live swarm: leader failover after SIGKILL, restart, and no orphans however the launcher ends.

Real processes over Zenoh on free loopback ports; every test uses a unique
swarm id and cleans up whatever it started (tests/live_swarm.py).
"""

from __future__ import annotations

import json
import math
import signal
import time

import pytest

from tests.live_swarm import LiveSwarm, swarm_pids, wait_for

pytestmark = pytest.mark.live

SPEED = 2.0
# SIGKILL -> the token vanishes (ms) -> the lowest surviving id polls at once, the next
# ones peer_lost_rank_step_s apart, and waits peer_lost_confirm_s -> vote (ms). 6 s wall
# leaves room for a loaded machine and one split vote.
FAILOVER_BOUND_S = 6.0


def test_sigkill_leader_new_leader_agreed_survivors_move_restart_and_no_orphans(tmp_path):
    with LiveSwarm(tmp_path, "--keep-running", "--duration", "100000", speed=SPEED) as sw:
        ids = sw.ids
        got = sw.wait_agreed(ids, 30)
        assert got is not None, "no leader agreed by all five AUVs"
        old, old_term = got
        # CPPPEA AUVs hold still until the leader's first plan (12 s of target track): kill
        # the leader only once the hunt is under way, so "keep moving" means something.
        start = {a: sw.watcher.nodes()[a].pose for a in ids}

        def all_moving() -> bool:
            now = sw.watcher.nodes()
            return all(
                math.hypot(now[a].pose[0] - start[a][0], now[a].pose[1] - start[a][1]) > 2.0
                for a in ids
            )

        assert wait_for(all_moving, 40), "the AUVs never started hunting"
        got = sw.wait_agreed(ids, 30)
        assert got is not None, "no leader agreed by all five AUVs"
        old, old_term = got

        # the status command shows the same picture
        st = json.loads(sw.cli("status", "--json").stdout)
        assert st["leader"] == old and st["term"] == old_term
        assert set(st["nodes"]) == {str(i) for i in ids}
        assert all(n["alive"] and n["pose"] is not None for n in st["nodes"].values())

        survivors = [a for a in ids if a != old]
        before = {a: sw.watcher.nodes()[a].pose for a in survivors}
        old_pid = sw.watcher.nodes()[old].pid
        t_kill = time.monotonic()
        r = sw.cli("kill", str(old))
        assert r.returncode == 0, r.stderr
        new = sw.wait_agreed(survivors, FAILOVER_BOUND_S, lambda lead, term: term > old_term)
        elapsed = time.monotonic() - t_kill
        assert new is not None, f"survivors did not agree on a new leader in {elapsed:.1f} s"
        assert new[0] != old and new[0] in survivors
        assert wait_for(lambda: old not in sw.watcher.peers(), 2), "dead AUV still seen alive"
        assert not any(p == old_pid for p in swarm_pids(sw.name))

        # the survivors keep hunting: each moves on after the kill
        def moved(a: int) -> float:
            now = sw.watcher.nodes()[a].pose
            return math.hypot(now[0] - before[a][0], now[1] - before[a][1])

        assert wait_for(lambda: all(moved(a) > 1.0 for a in survivors), 10), (
            "survivors stopped after the failover: "
            + ", ".join(f"AUV{a} {moved(a):.2f} m" for a in survivors)
        )

        # restart: the AUV comes back as a follower of the current leader
        r = sw.cli("restart", str(old))
        assert r.returncode == 0, r.stderr
        back = sw.wait_agreed(ids, 15)
        assert back is not None and back[0] != old, "restarted AUV did not rejoin as a follower"
        node = sw.watcher.nodes()[old]
        assert node.restarted and node.role == "follower" and node.pid != old_pid

        # the launcher itself is SIGKILLed: every child notices and exits
        pids = sw.node_pids()[:1] + [n.pid for n in sw.watcher.nodes().values()]
        assert sw.stop_launcher(signal.SIGKILL) == -signal.SIGKILL
        gone = wait_for(lambda: not swarm_pids(sw.name), 10)
        assert gone, f"orphans left: {swarm_pids(sw.name)} of {pids}"


def test_launcher_sigterm_stops_all_and_reports(tmp_path):
    with LiveSwarm(tmp_path, "--keep-running", "--duration", "100000", speed=SPEED) as sw:
        assert sw.wait_agreed(sw.ids, 30) is not None
        assert len(swarm_pids(sw.name)) == 1 + 1 + len(sw.ids)  # launcher, world, AUVs
        # the world learns the leader from the AUVs' state messages
        world_knows = wait_for(lambda: (w := sw.watcher.client.world) and w.leader >= 0, 10)
        assert world_knows, "the world never heard who leads"
        rc = sw.stop_launcher(signal.SIGTERM)
        assert rc == 143
        assert not swarm_pids(sw.name), "children left after SIGTERM"
        assert not (tmp_path / f"{sw.name}.json").exists(), "registry entry not removed"
        result = json.loads(sw.out.read_text())
        assert result["outcome"] == "interrupted"
        assert result["leaders"], "the result records the elected leader"
        assert result["live"]["stop"].startswith("interrupted")
        # the world is stopped before the AUVs: stopping the mission fails nobody
        assert result["failed_auvs"] == []


def test_mission_end_exits_zero_with_result(tmp_path):
    # 20 s: CPPPEA AUVs hold still until the leader's first plan (12 s of target track).
    with LiveSwarm(tmp_path, "--duration", "20", speed=4.0) as sw:
        assert wait_for(lambda: sw.proc.poll() is not None, 60), "mission did not end"
        assert sw.proc.returncode == 0, sw.err.read_text()[-2000:]
        r = json.loads(sw.out.read_text())
        assert r["sim_time_s"] == pytest.approx(20.0, abs=0.11)
        assert r["outcome"] == "timeout" and r["success"] is False
        assert r["travel_distance_m"] > 1.0  # commands reached the world: the AUVs moved
        assert r["leaders"] and r["leaders"][0]["term"] >= 1
        assert wait_for(lambda: not swarm_pids(sw.name), 5), "children left after the mission"
