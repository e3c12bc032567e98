"""No single router whose loss stops the hunt: two routers, every node connected to both.

Once the mesh has formed, the nodes (each listening on its own address) also link
to each other directly, so a router's death does not cut running nodes off; what a
router is for is joining. An AUV that restarts knows only the routers' endpoints:
with one router dead it must find the swarm through the other. So ten times one
router is SIGKILLed (router1 and router2 in turn), a follower is SIGKILLed and
restarted while it is dead, and the follower must be back in the swarm before the
router returns. The leader and its term never change, and the hunt goes on to
encirclement. The control: with a single router, killed, a restarted AUV hears
nobody.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from swarm.netns import harness
from tests.netns_swarm import NetnsSwarm

WHY = harness.unavailable()
pytestmark = [
    pytest.mark.netns,
    pytest.mark.live,
    pytest.mark.skipif(WHY is not None, reason=f"no network namespaces: {WHY}"),
]
AUVS = 5
KILLS = 10
SPEED = 2.0
REJOIN_S = 30.0  # wall seconds a restarted AUV may take to follow the leader again


def _rejoined(swarm: NetnsSwarm, auv: int, after: float, leader: int) -> bool:
    """Whether AUV `auv` said, after `after`, that it follows `leader` with a quorum."""
    return any(
        s["at"] > after and s["leader"] == leader and s["has_quorum"] for s in swarm.statuses(auv)
    )


def _restart(swarm: NetnsSwarm, auv: int) -> float:
    """SIGKILL AUV `auv` and start it again; the time it was started."""
    swarm.kill_auv(auv)
    started = time.monotonic()
    swarm.start_auv(auv)
    return started


def test_with_two_routers_either_may_die_and_a_restarted_auv_joins_through_the_other(
    tmp_path: Path,
) -> None:
    rejoin_s: list[float] = []
    with NetnsSwarm(tmp_path, auvs=AUVS, routers=2, speed=SPEED, world_args=()) as swarm:
        ((leader, term),) = swarm.wait(swarm.settled, 60, "one leader that everyone follows")
        followers = [i for i in range(1, AUVS + 1) if i != leader]
        since = time.monotonic()
        for k in range(KILLS):
            swarm.kill_router(k % 2)
            auv = followers[k % len(followers)]
            started = _restart(swarm, auv)
            swarm.wait(
                lambda: _rejoined(swarm, auv, started, leader),  # noqa: B023
                REJOIN_S,
                f"AUV{auv} to rejoin through router{2 - k % 2} alone",
            )
            rejoin_s.append(time.monotonic() - started)
            swarm.start_router(k % 2)
        rows = [s for i in range(1, AUVS + 1) for s in swarm.statuses(i) if s["at"] > since]
        leading = {(s["id"], s["term"]) for s in rows if s["role"] == "leader"}
        terms = {s["term"] for s in rows if s["term"] > 0}  # a restarted node starts at its own
        swarm.world.wait(timeout=600)
        out = json.loads(swarm.result.read_text())
    print(
        f"{KILLS} router kills: leader {leader} kept term {term}; restarted AUVs rejoined in"
        f" {min(rejoin_s):.1f}-{max(rejoin_s):.1f} s wall; {out['outcome']} at"
        f" {out['capture_time_s']} s"
    )
    assert leading == {(leader, term)}, f"a new election while routers died: {sorted(leading)}"
    assert terms == {term}, sorted(terms)
    assert out["outcome"] == "encircled"


def test_control_with_one_router_dead_a_restarted_auv_finds_nobody(tmp_path: Path) -> None:
    with NetnsSwarm(tmp_path, auvs=AUVS, routers=1, speed=SPEED) as swarm:
        ((leader, _),) = swarm.wait(swarm.settled, 60, "one leader that everyone follows")
        auv = next(i for i in range(1, AUVS + 1) if i != leader)
        swarm.kill_router(0)
        started = _restart(swarm, auv)
        time.sleep(REJOIN_S / 2)
        assert not _rejoined(swarm, auv, started, leader)
        # the others, linked directly, still follow their leader
        others = [s for i in range(1, AUVS + 1) if i != auv for s in swarm.statuses(i)]
        assert {s["leader"] for s in others if s["at"] > started} == {leader}
        swarm.start_router(0)  # and with the router back it joins
        swarm.wait(lambda: _rejoined(swarm, auv, started, leader), REJOIN_S, "the rejoin")
