"""No single router whose loss stops the hunt: two routers, every node connected to both.

Every node dials both routers and the nodes before it, so the AUVs and the world
are linked directly and the routers carry no hunt traffic of their own: a router
is how a session that knows only the routers reaches the swarm (an operator's
`swarm status`, a viewer). Ten times during one hunt a router is SIGKILLed
(router1 and router2 in turn) and restarted a few seconds later. While it is down
the leader and its term never change, and a client that knows only the routers'
addresses, started on another host, hears every AUV through the router left.
The hunt ends encircled. The control: with one router, killed, such a client
hears nobody, while the swarm goes on with its leader over its direct links.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from tests.netns_swarm import NETNS_SWARM_MARKS, NetnsSwarm, recorded

pytestmark = NETNS_SWARM_MARKS
AUVS = 5
KILLS = 10
SPEED = 2.0
DOWN_S = 4.0  # wall seconds each router stays dead
HEAR_ALL_S = 20.0  # wall seconds a client on the router left may take to hear every AUV


def _heard(out: Path) -> set[int]:
    return {r["id"] for r in recorded(out) if "id" in r}


def _hears_all_through(swarm: NetnsSwarm, router: int, out: Path, wait_s: float) -> float | None:
    """Seconds until a client on auv1's host that knows only router `router` (0-based)'s
    address heard every AUV, None if it did not in wait_s."""
    argv = [sys.executable, "-m", "swarm.netns.recorder", "--swarm", swarm.swarm]
    argv += ["--connect", swarm.routers[router], *swarm.secure("auv1")]
    started = time.monotonic()
    with out.open("wb") as log:
        proc = swarm.hosts.spawn("auv1", argv, log, swarm.env)
        try:
            while time.monotonic() - started < wait_s:
                if _heard(out) >= set(range(1, swarm.n_auvs + 1)):
                    return time.monotonic() - started
                time.sleep(0.1)
            return None
        finally:
            proc.terminate()
            proc.wait(10)


def test_with_two_routers_either_may_die_and_the_hunt_goes_on_with_no_election(
    tmp_path: Path,
) -> None:
    heard_s: list[float] = []
    with NetnsSwarm(tmp_path, auvs=AUVS, routers=2, speed=SPEED, world_args=()) as swarm:
        ((leader, term),) = swarm.wait(swarm.settled, 60, "one leader that everyone follows")
        since = time.monotonic()
        for k in range(KILLS):
            dead, left = k % 2, 1 - k % 2
            swarm.kill_router(dead)
            t = _hears_all_through(swarm, left, tmp_path / f"client{k}.jsonl", HEAR_ALL_S)
            assert t is not None, f"kill {k}: a client on router{left + 1} heard not every AUV"
            heard_s.append(t)
            time.sleep(max(0.0, DOWN_S - t))
            swarm.start_router(dead)
        rows = [s for i in range(1, AUVS + 1) for s in swarm.statuses(i) if s["at"] > since]
        swarm.world.wait(timeout=600)
        out = json.loads(swarm.result.read_text())
    leading = {(s["id"], s["term"]) for s in rows if s["role"] == "leader"}
    print(
        f"{KILLS} router kills: leader {leader} kept term {term}; a client on the router"
        f" left heard every AUV in {min(heard_s):.1f}-{max(heard_s):.1f} s wall;"
        f" {out['outcome']} at {out['capture_time_s']} s"
    )
    assert leading == {(leader, term)}, f"a new election while routers died: {sorted(leading)}"
    assert {s["term"] for s in rows} == {term}
    assert {s["leader"] for s in rows} == {leader}
    assert out["outcome"] == "encircled"


def test_control_with_its_one_router_dead_a_client_that_knows_only_it_hears_nobody(
    tmp_path: Path,
) -> None:
    with NetnsSwarm(tmp_path, auvs=AUVS, routers=1, speed=SPEED) as swarm:
        ((leader, term),) = swarm.wait(swarm.settled, 60, "one leader that everyone follows")
        assert _hears_all_through(swarm, 0, tmp_path / "before.jsonl", HEAR_ALL_S) is not None
        swarm.kill_router(0)
        killed = time.monotonic()
        assert _hears_all_through(swarm, 0, tmp_path / "dead.jsonl", 5.0) is None
        assert _heard(tmp_path / "dead.jsonl") == set()
        # with no router at all, the swarm itself goes on over its direct links
        rows = [s for i in range(1, AUVS + 1) for s in swarm.statuses(i) if s["at"] > killed]
        assert rows and {(s["leader"], s["term"]) for s in rows} == {(leader, term)}
        swarm.start_router(0)
        assert _hears_all_through(swarm, 0, tmp_path / "back.jsonl", HEAR_ALL_S) is not None
