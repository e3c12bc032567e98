"""Minority and majority: the switch split 2 | 3 by links.

The leader and one follower go on one bridge; the other three AUVs, the routers and
the world stay on the other. The two cannot win a pre-vote, so they neither lead
nor raise their term, and their vehicles, cut off from their computers, stop once
their last command is older than vehicle.command_timeout_s: nothing moves on a
stale plan. The three elect a leader and hunt on. Healed, all five follow the
three's leader.

The split lasts 5 s. A link that carries nothing for Zenoh's link lease (10 s) is
closed, and a cut of 8 s already does that (TCP's retransmissions back off and resume
seconds after the heal); when those links closed, one of the three nodes stopped
routing anything until its connections recovered, and the three lost their quorum: in
1 of 4 runs split for 8 s and 1 of 7 for 14 s (docs/guide.md, "Several hosts"; the
cause inside Zenoh is not found).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from swarm.mission.scenario import load_scenario
from tests.live_swarm import SCENARIO
from tests.netns_swarm import NETNS_SWARM_MARKS, NetnsSwarm
from tests.test_netns_partition import ELECTION_BOUND_S, STEP_DOWN_BOUND_S, _first

pytestmark = NETNS_SWARM_MARKS
AUVS = 5
SPEED = 2.0
SPLIT_S = 5.0  # wall seconds split (10 s sim): see the module's docstring
CONFIG = load_scenario(SCENARIO).config
VEHICLE = CONFIG.vehicle
# A cut-off vehicle holds its last command for the timeout, then brakes from at most v_max.
STOPPED_BY_S = VEHICLE.command_timeout_s + VEHICLE.v_max / VEHICLE.a_max + 0.5


def _speeds(rows: list[dict[str, Any]], ids: set[int]) -> list[float]:
    return [r["poses"][str(i)][2] for r in rows for i in ids]


def _moving(swarm: NetnsSwarm, ids: set[int]) -> bool:
    rows = swarm.poses()
    return bool(rows) and min(rows[-1]["poses"][str(i)][2] for i in ids) > 1.0


def test_a_two_three_split_leaves_the_two_leaderless_and_still_and_the_three_hunting(
    tmp_path: Path,
) -> None:
    with NetnsSwarm(tmp_path, auvs=AUVS, speed=SPEED, world_args=()) as swarm:
        ((old, term),) = swarm.wait(swarm.settled, 60, "one leader that everyone follows")
        two = {old, next(i for i in range(1, AUVS + 1) if i != old)}
        three = set(range(1, AUVS + 1)) - two
        swarm.wait(lambda: _moving(swarm, two), 60, "the two's vehicles under way")
        split_at = time.monotonic()
        swarm.hosts.split([f"auv{i}" for i in two])
        new = swarm.wait(
            lambda: _first(swarm, three, split_at, lambda s: s["role"] == "leader"),
            10 * ELECTION_BOUND_S / SPEED,
            "a leader among the three",
        )
        time.sleep(SPLIT_S)
        heal_at = time.monotonic()
        swarm.hosts.heal()
        swarm.wait(
            lambda: all(
                _first(swarm, {i}, heal_at, lambda s: s["leader"] == new["id"]) for i in two
            ),
            60,
            "the two to follow the three's leader once healed",
        )
        led = swarm.terms_led()
        swarm.world.wait(timeout=600)
        out = json.loads(swarm.result.read_text())
    # The old leader steps down within STEP_DOWN_BOUND_S; its follower on the two's side
    # counts it heard for election_timeout_min_s after its last heartbeat.
    settled_at = split_at + (STEP_DOWN_BOUND_S + CONFIG.consensus.election_timeout_min_s) / SPEED
    small = [s for i in two for s in swarm.statuses(i) if settled_at < s["at"] < heal_at]
    big = []  # each of the three's statuses from when it first follows the new leader
    for i in three:
        rows = [s for s in swarm.statuses(i) if new["at"] <= s["at"] < heal_at]
        since = next((k for k, s in enumerate(rows) if s["leader"] == new["id"]), None)
        assert since is not None, f"AUV{i} never followed AUV{new['id']} while split"
        big += rows[since:]
    assert small, "the two sides' recorders heard nothing"
    assert [s for s in small if s["role"] == "leader"] == []  # the two never lead ...
    assert {s["term"] for s in small} == {term}  # ... nor raise their term (PreVote)
    assert not any(s["has_quorum"] for s in small)
    assert {s["leader"] for s in big} == {new["id"]} and new["term"] > term
    assert {t: ids for t, ids in led.items() if len(ids) > 1} == {}  # one leader per term

    # What the world integrated while split: the two stood still, the three hunted.
    still_from = split_at + STOPPED_BY_S / SPEED
    split_rows = [r for r in swarm.poses() if still_from < r["at"] < heal_at]
    assert len(split_rows) >= 4, "the world's recorder heard too little"
    assert max(_speeds(split_rows, two)) == 0.0
    for i in two:
        xy = {tuple(r["poses"][str(i)][:2]) for r in split_rows}
        assert len(xy) == 1, f"AUV{i}'s vehicle moved while cut off: {sorted(xy)[:3]}"
    assert max(_speeds(split_rows[-5:], three)) > 0.5
    stood = out["live"]["command_timeout_s"]
    assert set(stood) == {str(i) for i in two}, stood
    elected = (new["at"] - split_at) * SPEED
    # Whether the hunt still encircles with two of five stood still for some 20 s is
    # the hunt's matter, not the partition's: it is reported, not asserted.
    print(
        f"2 | 3 split for {SPLIT_S:g} s wall: AUV{new['id']} led the three after"
        f" {elected:.2f} s sim; the two's vehicles stood {stood} s sim;"
        f" {out['outcome']} at {out['capture_time_s']} s"
    )
