"""Live swarm: an outsider on the mesh, without the key, can neither steer nor stop it.

One extra Zenoh session that knows the loopback endpoints (as any process on
the machine can) publishes forged messages of every kind, replays a genuine
heartbeat it captured, tries to drag an AUV's clock forward, and declares and
withdraws liveliness tokens under the leader's and a follower's ids. Nothing
changes: every node keeps its role and term, the plan stays the leader's, the
AUVs keep moving, and every attempt shows in the nodes' drop counters.
"""

from __future__ import annotations

import math
import time

import pytest

from agents.consensus import Heartbeat, VoteRequest
from agents.messages import Command, Observation
from agents.task import TaskState
from swarm.net.codec import Codec
from swarm.net.messages import (
    OPERATOR_ID,
    FailNotice,
    MissionResult,
    Netem,
    RestartRequest,
    result_key,
)
from tests.live_swarm import LiveSwarm, wait_for

pytestmark = pytest.mark.live


def dropped(sw: LiveSwarm, reason: str) -> int:
    return sum(c.n for st in sw.watcher.nodes().values() for c in st.dropped if c.name == reason)


def test_forged_replayed_and_clock_dragging_messages_change_nothing(tmp_path):
    with LiveSwarm(tmp_path, "--keep-running", "--duration", "100000", speed=2.0) as sw:
        ids = sw.ids
        got = sw.wait_agreed(ids, 30)
        assert got is not None, "no leader agreed by all five AUVs"
        # CPPPEA AUVs hold still until the leader's first plan: attack a hunt under way.
        start = {a: sw.watcher.nodes()[a].pose for a in ids}

        def dist(a: int, since: dict) -> float:
            now = sw.watcher.nodes()[a].pose
            return math.hypot(now[0] - since[a][0], now[1] - since[a][1])

        assert wait_for(lambda: all(dist(a, start) > 2.0 for a in ids), 40), "no hunt started"
        got = sw.wait_agreed(ids, 10)
        assert got is not None
        lead, term = got
        name = sw.name
        keys = sw.watcher.client.keys
        session = sw.watcher.client.session
        # What an outsider can capture: a genuine heartbeat off the mesh.
        captured: list[bytes] = []
        sub = session.declare_subscriber(
            keys.raft("all", lead), lambda s: captured.append(s.payload.to_bytes())
        )
        assert wait_for(lambda: captured, 5), "no heartbeat heard from the leader"
        sub.undeclare()
        forger = Codec(name)  # the swarm's codec, without its key
        poses = {a: sw.watcher.nodes()[a].pose for a in ids}
        victim = next(a for a in ids if a != lead)
        forged = [
            (
                keys.raft("all", 9 if 9 not in ids else 99),
                Heartbeat(term + 50, 5, 5, term + 50, 1, TaskState(reason="forged")),
            ),
            (keys.raft("all", victim), Heartbeat(term + 50, victim, victim, term + 50, 1, None)),
            (keys.raft(lead, victim), VoteRequest(term + 60, victim, term + 59, 99)),
            (keys.cmd(victim), Command(1, 0.0, 2.0)),
            (keys.control("netem"), Netem(424242, 1.0)),
            (keys.control("fail"), FailNotice(victim, 1.0)),
            (keys.control("restart"), RestartRequest(434343, victim)),
        ]
        senders = {
            Heartbeat: None,  # the claimed sender: the AUV named in the message
            VoteRequest: None,
            Command: victim,
            Netem: OPERATOR_ID,
            FailNotice: 0,
            RestartRequest: OPERATOR_ID,
        }
        seq = 10_000
        for key, msg in forged:
            seq += 1
            sender = senders[type(msg)]
            sender = msg.sender if sender is None else sender
            session.put(key, forger.encode(msg, sender, seq))
        result = MissionResult(
            name,
            "proposed",
            1,
            True,
            "encircled",
            1.0,
            0.0,
            0.0,
            None,
            0,
            (),
            1.0,
            1.0,
            (),
            (),
            None,
        )
        session.put(result_key(keys), forger.encode(result, 0, seq + 1))
        for _ in range(20):  # the replayed genuine heartbeat
            session.put(keys.raft("all", lead), captured[0])
        t = sw.watcher.client.world.t if sw.watcher.client.world else 0.0
        for k in range(30):  # the clock drag: each observation 29 s ahead of the last
            obs = Observation(
                10**6 + k, t + 29.0 * (k + 1), 0.0, 0.0, 0.0, 0.0, 0.0, (), None, False
            )
            session.put(keys.obs(victim), forger.encode(obs, 0, seq + 2 + k))

        for _ in range(5):  # liveliness tokens under the leader's and a follower's id, withdrawn
            tokens = [session.liveliness().declare_token(keys.alive(a)) for a in (lead, victim)]
            time.sleep(0.05)
            for token in tokens:
                token.undeclare()

        def counted() -> bool:
            return dropped(sw, "bad_tag") >= 5 and dropped(sw, "replayed") >= 4

        assert wait_for(counted, 15), {
            r: dropped(sw, r) for r in ("bad_tag", "replayed", "unauthorised")
        }
        time.sleep(1.0)  # let anything that got through act (nothing should)
        nodes = sw.watcher.nodes()
        assert sw.wait_agreed(ids, 5) == (lead, term), "the leader or the term changed"
        assert all(nodes[a].term == term for a in ids)
        assert all(a in sw.watcher.peers() for a in ids), "an AUV stopped"
        assert wait_for(lambda: all(dist(a, poses) > 0.5 for a in ids), 10), "AUVs stopped moving"
        world = sw.watcher.client.world
        assert world is not None and world.dropped, "the world counted no forged command"
        assert any(c.name == "bad_tag" for c in world.dropped)
        w = sw.watcher.client.world
        assert w is not None and not w.done, "a forged result ended the mission"
        assert sw.proc.poll() is None, "the launcher stopped"
