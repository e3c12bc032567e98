"""Elections on a node's own send slots (`RaftNode.align_to_slots`), as a TDMA host runs it.

A node that speaks only in its slot would hold a poll made between slots until the next
one: up to a cycle added to every failover. Aligned, the timeout ends on the node's own
slot and stays within [min, max); these tests hold that, and the failover it buys on a
lossless acoustic channel against the same schedules unaligned.
"""

from __future__ import annotations

import math

import pytest

from agents.consensus import ConsensusConfig, Heartbeat, RaftNode
from agents.consensus.config import on_cycle
from swarm.lab.chaos import acoustic_config, run_chaos, unet_channel

CYCLE = 10.0
IDS = (1, 2, 3, 4, 5)


def _follower(seed: int, phase: float | None) -> RaftNode:
    node = RaftNode(3, IDS, on_cycle(ConsensusConfig(), CYCLE), seed=seed)
    if phase is not None:
        node.align_to_slots(CYCLE, phase)
    node.tick(0.0)
    return node


def _hear_heartbeat(node: RaftNode, t: float) -> None:
    hb = Heartbeat(term=1, sender=1, leader_id=1, task_term=1, task_version=1, task=None, sent_at=t)
    node.receive(hb, t)


@pytest.mark.parametrize("heard_at", [0.5, 3.999, 4.0, 17.25, 123.456])
def test_an_aligned_timeout_ends_on_the_nodes_own_slot_within_min_and_max(heard_at) -> None:
    node = _follower(seed=1, phase=4.0)
    _hear_heartbeat(node, heard_at)
    deadline = node.next_deadline
    # on the slot grid 4 + 10 k, a microsecond early so that a host calling then finds it due
    k = (deadline + 1e-6 - 4.0) / CYCLE
    assert k == pytest.approx(round(k), abs=1e-9)
    assert heard_at + 2 * CYCLE - 1e-6 <= deadline < heard_at + 3 * CYCLE
    assert node.election_timeout == pytest.approx(deadline - heard_at)
    assert node.tick(deadline)  # due at that moment: the poll goes in that slot's frame


def test_the_slot_order_not_a_draw_places_an_aligned_timeout() -> None:
    aligned = {_follower(seed, phase=7.0) for seed in range(5)}
    free = {_follower(seed, phase=None) for seed in range(5)}
    for node in aligned | free:
        _hear_heartbeat(node, 1.0)
    assert len({n.next_deadline for n in aligned}) == 1  # one slot in [2, 3) cycles
    assert len({n.next_deadline for n in free}) == 5  # the control: a draw per seed


def test_a_wider_range_still_draws_among_the_slots() -> None:
    cfg = on_cycle(ConsensusConfig(), CYCLE, 2.0, 5.0)
    deadlines = set()
    for seed in range(40):
        node = RaftNode(2, IDS, cfg, seed=seed)
        node.align_to_slots(CYCLE, 0.0)
        node.tick(0.0)
        _hear_heartbeat(node, 1.0)
        d = node.next_deadline
        assert 1.0 + 2 * CYCLE <= d < 1.0 + 5 * CYCLE
        deadlines.add(round(d, 6))
    assert deadlines == {30.0 - 1e-6, 40.0 - 1e-6, 50.0 - 1e-6}


def test_a_slot_period_longer_than_the_timeouts_range_is_refused() -> None:
    node = RaftNode(2, IDS, on_cycle(ConsensusConfig(), CYCLE))
    with pytest.raises(ValueError, match="slot period"):
        node.align_to_slots(CYCLE * 1.5, 0.0)
    with pytest.raises(ValueError, match="slot period"):
        node.align_to_slots(0.0, 0.0)


def test_an_unaligned_node_is_unchanged() -> None:
    """No host call, no grid: the deadline is the draw itself (goldens rely on it)."""
    node = _follower(seed=3, phase=None)
    _hear_heartbeat(node, 2.5)
    assert node.next_deadline == 2.5 + node.election_timeout
    assert 2 * CYCLE <= node.election_timeout < 3 * CYCLE
    assert not math.isclose((node.next_deadline + 1e-6) % CYCLE, 0.0, abs_tol=1e-9)


def _lossless_failover(monkeypatch, aligned: bool) -> dict:
    if not aligned:
        monkeypatch.setattr(RaftNode, "align_to_slots", lambda self, period, phase: None)
    channel = unet_channel(min_loss=0.0, max_loss=0.0)
    cfg = acoustic_config(
        channel, asymmetric_link_p=0.0, max_partitions=0, max_crashes=1, leader_crash_p=1.0
    )
    return run_chaos(120, seed=1, chaos=cfg)


def test_failover_on_a_lossless_channel_is_within_four_cycles_with_aligned_timeouts(
    monkeypatch,
) -> None:
    """Two cycles of timeout from the last heartbeat (the first follower's slot after
    it), a cycle for the pre-vote, the votes in the voters' next frames: under four
    cycles from the crash. Unaligned, the poll waits for its slot and some exceed it."""
    aligned = _lossless_failover(monkeypatch, aligned=True)
    assert aligned["violations"] == 0
    assert aligned["failover_cycles"]["count"] > 50
    assert aligned["failover_cycles"]["max"] < 4.0
    unaligned = _lossless_failover(monkeypatch, aligned=False)
    assert unaligned["violations"] == 0
    assert unaligned["failover_cycles"]["max"] > 4.0
    assert unaligned["failover_cycles"]["p50"] > aligned["failover_cycles"]["p50"]
