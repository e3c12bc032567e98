"""Real partitions: the leader's host cut off the switch, ten times over.

The kernel drops the cut host's packets, so nothing in the nodes' own code (netem)
plays a part: Zenoh's links stall and the consensus has to notice. Each cut must
give a new leader among the majority within the bound the consensus settings give,
the cut-off leader must step down by CheckQuorum, and after it rejoins it follows
the new leader. No two AUVs may say they lead in one term, in any status recorded
on any host at any time.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swarm.mission.scenario import load_scenario
from tests.live_swarm import SCENARIO
from tests.netns_swarm import NETNS_SWARM_MARKS, NetnsSwarm

pytestmark = NETNS_SWARM_MARKS
AUVS = 5
CUTS = 10
Status = dict[str, Any]
Pred = Callable[[Status], bool]
SPEED = 2.0  # sim seconds per wall second: the consensus settings are in sim seconds

CONSENSUS = load_scenario(SCENARIO).config.consensus
# A follower stands after its election timeout (at most election_timeout_max_s after the
# last heartbeat it heard); a pre-vote and a vote follow, each resent every vote_retry_s
# while unanswered. So the majority has a leader within this of the cut:
ELECTION_BOUND_S = CONSENSUS.election_timeout_max_s + 2 * CONSENSUS.vote_retry_s + 0.5
# A leader not acknowledged by a majority within election_timeout_min_s steps down;
# it checks once per heartbeat.
STEP_DOWN_BOUND_S = CONSENSUS.election_timeout_min_s + 2 * CONSENSUS.heartbeat_s + 0.5


def _first(swarm: NetnsSwarm, ids: set[int], after: float, pred: Pred) -> Status | None:
    """The earliest status of one of `ids`, recorded after `after`, for which pred holds."""
    rows = [s for i in ids for s in swarm.statuses(i) if s["at"] > after and pred(s)]
    return min(rows, key=lambda s: s["at"]) if rows else None


def _cut_the_leader(swarm: NetnsSwarm) -> tuple[float, float]:
    """Cut the leader's host, then rejoin it once it has stepped down and a new leader is
    elected: (sim seconds from the cut to the new leader, to the old one stepping down)."""
    ((old, term),) = swarm.wait(swarm.settled, 60, "one leader that everyone follows")
    rest = set(range(1, swarm.n_auvs + 1)) - {old}
    cut_at = time.monotonic()
    swarm.hosts.cut(f"auv{old}")
    new = swarm.wait(
        lambda: _first(swarm, rest, cut_at, lambda s: s["role"] == "leader" and s["term"] > term),
        10 * ELECTION_BOUND_S / SPEED,
        "a new leader",
    )
    down = swarm.wait(
        lambda: _first(swarm, {old}, cut_at, lambda s: s["role"] != "leader"),
        10 * STEP_DOWN_BOUND_S / SPEED,
        "the cut-off leader to step down",
    )
    rejoin_at = time.monotonic()
    swarm.hosts.rejoin(f"auv{old}")
    swarm.wait(
        lambda: _first(
            swarm, {old}, rejoin_at, lambda s: s["role"] == "follower" and s["leader"] in rest
        ),
        60,
        "the old leader to follow after it rejoins",
    )
    return (new["at"] - cut_at) * SPEED, (down["at"] - cut_at) * SPEED


def test_cutting_the_leaders_host_elects_anew_in_the_bound_and_the_old_leader_follows(
    tmp_path: Path,
) -> None:
    with NetnsSwarm(tmp_path, auvs=AUVS, speed=SPEED) as swarm:
        swarm.wait(lambda: len(swarm.latest()) == AUVS, 60, "every AUV's status")
        times = [_cut_the_leader(swarm) for _ in range(CUTS)]
        led = swarm.terms_led()
    elected_s, stepped_s = [t[0] for t in times], [t[1] for t in times]
    print(
        f"new leader after a cut (sim s): median {statistics.median(elected_s):.2f},"
        f" max {max(elected_s):.2f} (bound {ELECTION_BOUND_S:.2f});"
        f" the cut-off leader stepped down after median {statistics.median(stepped_s):.2f},"
        f" max {max(stepped_s):.2f} (bound {STEP_DOWN_BOUND_S:.2f})"
    )
    assert {t: ids for t, ids in led.items() if len(ids) > 1} == {}  # one leader per term
    assert max(elected_s) <= ELECTION_BOUND_S, elected_s
    assert max(stepped_s) <= STEP_DOWN_BOUND_S, stepped_s
