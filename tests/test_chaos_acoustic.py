"""`swarm chaos --timings acoustic`: Raft's invariants on a TDMA channel, with teeth.

The acoustic cluster sends one frame per node per cycle, delays it by its airtime and
distance / c, loses it per receiver and gives no liveliness hints
(`swarm.lab.chaos.acoustic`). The 10,000-schedule figure is the CLI's (closing note of
issue 31); these tests hold the properties a regression would break.
"""

from __future__ import annotations

import json

import pytest

from agents.consensus import ConsensusConfig, RaftNode, VoteResponse
from agents.consensus.config import on_cycle
from agents.consensus.node import Envelope
from swarm.lab.chaos import acoustic_config, format_chaos_report, run_chaos, unet_channel


def _untimed(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in ("wall_time_s", "schedules_per_s")}


def test_persisted_restarts_keep_every_invariant_and_failover_is_counted_in_cycles() -> None:
    channel = unet_channel()
    r = run_chaos(200, seed=1, chaos=acoustic_config(channel))
    assert r["violations"] == 0, r["violation_examples"]
    assert r["timings"] == "acoustic" and r["liveliness_hints"] is False
    assert r["cycle_s"] == pytest.approx(channel.cycle_s, abs=1e-4)
    f_s, f_c = r["failover_s"], r["failover_cycles"]
    assert f_s["count"] > 50  # leaders do crash, and are replaced
    assert f_c["p50"] == pytest.approx(f_s["p50"] / channel.cycle_s, abs=0.01)
    # A crashed leader's successor needs at least a timeout (counted in cycles) and a
    # vote round: more than one cycle, and well within the heal bound.
    assert 1.0 < f_c["p50"] <= f_c["max"] < r["heal_bound_cycles"]
    assert r["elections"] > 2 * r["schedules"]  # second and later elections are exercised
    json.dumps(r)
    text = format_chaos_report(r)
    assert "OK" in text and "cycles" in text


def test_acoustic_chaos_is_deterministic_for_a_seed() -> None:
    cfg = acoustic_config(unet_channel())
    a, b = run_chaos(20, seed=9, chaos=cfg), run_chaos(20, seed=9, chaos=cfg)
    assert _untimed(a) == _untimed(b)
    c = run_chaos(20, seed=10, chaos=cfg)
    assert _untimed(c) != _untimed(a)


def test_amnesia_is_caught_on_the_acoustic_channel() -> None:
    """Restarts that forget term and vote break safety here too (seed 7's schedule 41
    elects two leaders in term 1); the same schedules with persisted state do not."""
    amnesia = run_chaos(50, seed=7, chaos=acoustic_config(unet_channel(), restart_mode="amnesia"))
    assert amnesia["violations"] > 0
    assert any("schedule 41: " in v for v in amnesia["violation_examples"])
    persisted = run_chaos(50, seed=7, chaos=acoustic_config(unet_channel()))
    assert persisted["violations"] == 0


def test_a_node_that_votes_twice_is_seen_on_the_acoustic_channel(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Teeth: with 'one vote per term' broken, votes riding in frames elect two leaders."""

    def vote_for_anyone(self: RaftNode, m: object, now: float) -> list[Envelope]:
        if m.term > self.term:
            self._become_follower(m.term, None, now)
        return [Envelope(m.sender, VoteResponse(self.term, self.node_id, m.term == self.term))]

    channel = unet_channel()
    cc = on_cycle(ConsensusConfig(prevote=False), channel.cycle_s)
    cfg = acoustic_config(channel, max_loss=0.0, leader_crash_p=1.0)
    control = run_chaos(60, seed=1, consensus=cc, chaos=cfg)
    # (without PreVote one schedule misses the heal bound: liveness, not safety)
    assert not any("two leaders" in v for v in control["violation_examples"])
    monkeypatch.setattr(RaftNode, "_on_vote_request", vote_for_anyone)
    r = run_chaos(60, seed=1, consensus=cc, chaos=cfg)
    assert r["violations"] > 0
    assert any("two leaders in term" in v for v in r["violation_examples"])
