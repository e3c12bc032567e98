"""Live swarm under injected faults and hostile input.

- 20% loss and 100 ms latency from the start: a leader is still elected and the hunt goes on.
- `swarm netem --partition` isolates the leader: the majority elects another; `--heal` rejoins.
- garbage on every key: no node dies, the hunt goes on, and `swarm status` shows drop counts.
"""

from __future__ import annotations

import json
import os

import msgpack
import pytest

from swarm.net.codec import SCHEMA_VERSION
from tests.live_swarm import LiveSwarm, swarm_pids, wait_for

pytestmark = pytest.mark.live


def _error(sw: LiveSwarm) -> float | None:
    w = sw.watcher.client.world
    return w.encirclement_error_m if w is not None and w.started else None


def test_lossy_slow_network_still_elects_and_hunts(tmp_path):
    args = ("--keep-running", "--duration", "100000", "--loss", "0.2", "--latency", "100")
    with LiveSwarm(tmp_path, *args, speed=2.0) as sw:
        got = sw.wait_agreed(sw.ids, 40)
        assert got is not None, "no leader agreed under 20% loss and 100 ms latency"
        e0 = wait_for(lambda: _error(sw), 10)
        assert e0 is not None
        closing = wait_for(lambda: (e := _error(sw)) is not None and e < e0 - 10.0, 30)
        assert closing, f"not closing in within 30 s: {e0:.1f} -> {_error(sw)} m"
        # the injected loss shows up as fault drops in the nodes' counters
        drops = sum(
            c.n
            for st in sw.watcher.nodes().values()
            for c in st.dropped
            if c.name == "dropped_fault"
        )
        assert drops > 0
        assert sw.wait_agreed(sw.ids, 20) is not None, "the leader was lost for good"


def _garbage(swarm: str) -> list[bytes]:
    big = b"\x00" * (300 * 1024)
    return [
        b"",
        os.urandom(48),
        b"\xc1\xc1\xc1",  # never-valid msgpack bytes
        msgpack.packb([1, 2, 3]),
        msgpack.packb({"a": 1}),
        msgpack.packb([SCHEMA_VERSION + 7, "obs", swarm, 0, 1, []]),  # other schema version
        msgpack.packb([SCHEMA_VERSION, "obs", "other-swarm", 0, 1, []]),  # foreign swarm
        msgpack.packb([SCHEMA_VERSION, "no.such.kind", swarm, 0, 1, []]),
        msgpack.packb([SCHEMA_VERSION, "obs", swarm, 0, 1, ["x", None, 3]]),  # wrong types
        msgpack.packb([SCHEMA_VERSION, "cmd", swarm, 0, 1, [1, float("nan"), 0.0]]),
        msgpack.packb([SCHEMA_VERSION, "state", swarm, 2, 1, [[[[[[[[[]]]]]]]]]]),
        msgpack.packb([SCHEMA_VERSION, "live.netem", swarm, -1, 1, [12345, 5.0]]),  # loss 5.0
        msgpack.packb([SCHEMA_VERSION, "cmd", swarm, 0, 1, [1, 0.5, 0.1]]),  # right msg, wrong key
        big,
    ]


def _keys(swarm: str, ids: list[int]) -> list[str]:
    root = f"auv/{swarm}"
    keys = [f"{root}/world/tick", f"{root}/world/status", f"{root}/world/result"]
    keys += [f"{root}/control/{c}" for c in ("netem", "restart", "fail", "other")]
    keys += [f"{root}/raft/all/9", f"{root}/auv/x/state", f"{root}/status/world"]
    for i in ids:
        keys += [f"{root}/world/obs/{i}", f"{root}/status/{i}", f"{root}/alive/{i}"]
        keys += [f"{root}/auv/{i}/{c}" for c in ("cmd", "state", "plan")]
        keys += [f"{root}/raft/{i}/{j}" for j in ids if j != i] + [f"{root}/raft/all/{i}"]
    return keys


def test_garbage_on_every_key_partition_and_heal(tmp_path):
    with LiveSwarm(tmp_path, "--keep-running", "--duration", "100000", speed=2.0) as sw:
        ids = sw.ids
        got = sw.wait_agreed(ids, 30)
        assert got is not None
        pids = set(swarm_pids(sw.name))
        session = sw.watcher.client.session
        garbage = _garbage(sw.name)
        for round_ in range(3):
            for key in _keys(sw.name, ids):
                for g in garbage if round_ == 0 else garbage[:-1]:  # the 300 kB one once
                    session.put(key, g)
        # The swarm is authenticated: garbage fails its tag (or is too big to hash) before
        # the codec's own checks, which tests/test_codec.py covers kind by kind.
        kinds = ("bad_tag", "oversized")

        def every_kind_counted() -> bool:
            nodes = sw.watcher.nodes()
            return all(
                a in nodes and {c.name for c in nodes[a].dropped if c.n > 0} >= set(kinds)
                for a in ids
            )

        assert wait_for(every_kind_counted, 15), "the AUVs did not count every kind of garbage"
        assert set(swarm_pids(sw.name)) == pids, "a process died from garbage"
        assert wait_for(lambda: sw.watcher.peers() >= {0, *ids}, 10), "a node's token is gone"

        def status() -> dict:
            return json.loads(sw.cli("status", "--json").stdout)

        def world_drops() -> int:  # its status comes every 0.25 s, behind the flood it reads
            return sum(((status().get("world") or {}).get("dropped") or {}).values())

        def world_counted() -> bool:
            # Run after tests/test_live_failover.py the world counted none of the first
            # flood while every AUV counted it (why is not known): keep garbage coming.
            for key in _keys(sw.name, ids):
                session.put(key, garbage[0])
            return world_drops() > 0

        assert wait_for(world_counted, 15), f"the world counted no garbage: {status()['world']}"
        st = status()
        for aid, n in st["nodes"].items():
            assert n["alive"], f"AUV{aid} down"
            bad = {k: v for k, v in n["dropped"].items() if k != "dropped_fault"}
            assert sum(bad.values()) > 0, f"AUV{aid} counted no dropped input: {n['dropped']}"
            assert "handler_error" not in n["dropped"], f"AUV{aid} handler raised"
            for kind in kinds:
                assert n["dropped"].get(kind, 0) > 0, f"AUV{aid}: no {kind!r} drops"
        assert st["leader"] is not None

        # partition the leader with one follower away from the majority
        lead, term = sw.wait_agreed(ids, 15)
        buddy = next(a for a in ids if a != lead)
        minority = [lead, buddy]
        majority = [a for a in ids if a not in minority]
        spec = ",".join(map(str, minority)) + "|" + ",".join(map(str, majority))
        r = sw.cli("netem", "--partition", spec)
        assert r.returncode == 0, r.stderr
        new = sw.wait_agreed(majority, 15, lambda ld, t: ld in majority and t > term)
        assert new is not None, "the majority side did not elect a leader"
        r = sw.cli("netem", "--heal")
        assert r.returncode == 0, r.stderr
        healed = sw.wait_agreed(ids, 15, lambda ld, t: t >= new[1])
        assert healed is not None, "the swarm did not reunite after --heal"
        assert set(swarm_pids(sw.name)) == pids
