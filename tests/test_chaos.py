"""The chaos harness: 1,000 random fault schedules must not break Raft's invariants."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.consensus import ConsensusConfig, RaftNode, VoteResponse
from agents.consensus.node import Envelope
from swarm.lab.chaos import ChaosConfig, format_chaos_report, heal_bound, run_chaos
from swarm.lab.chaos.report import CHUNK
from tests.processes import alive, children

ROOT = Path(__file__).resolve().parents[1]
KEYS = {
    "schedules",
    "seed",
    "violations",
    "violation_examples",
    "failover_ms",
    "split_vote_rate",
    "elections",
    "sim_time_s",
    "wall_time_s",
    "heal_bound_s",
}


@pytest.mark.slow
def test_thousand_schedules_without_violations() -> None:
    calls: list[tuple[int, int]] = []
    r = run_chaos(1000, seed=2024, progress=lambda k, n: calls.append((k, n)), workers=2)
    assert r["violations"] == 0, r["violation_examples"]
    assert set(r) >= KEYS and r["schedules"] == 1000
    assert calls[0] == (CHUNK, 1000) and calls[-1] == (1000, 1000)
    f = r["failover_ms"]
    assert f["count"] > 300 and 0 < f["p50"] <= f["p95"] <= f["max"]
    assert 0.0 <= r["split_vote_rate"] < 0.5 and r["elections"] > 1000
    assert r["heal_bound_s"] == pytest.approx(
        heal_bound(ConsensusConfig(), ChaosConfig()), abs=1e-3
    )
    assert r["heal_to_leader_ms"]["max"] < 1000 * r["heal_bound_s"]
    json.dumps(r)  # JSON-ready as is


def _untimed(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in ("wall_time_s", "schedules_per_s")}


def test_deterministic_for_a_seed() -> None:
    calls: list[tuple[int, int]] = []
    a, b = run_chaos(15, seed=5, progress=lambda k, n: calls.append((k, n))), run_chaos(15, seed=5)
    assert calls == [(k, 15) for k in range(1, 16)]  # one process: after every schedule
    a, b = _untimed(a), _untimed(b)
    assert a == b
    c = run_chaos(15, seed=6)
    assert c["sim_time_s"] != a["sim_time_s"] or c["failover_ms"] != a["failover_ms"]


def test_detects_a_node_that_votes_twice_in_a_term(monkeypatch: pytest.MonkeyPatch) -> None:
    """Teeth: break 'one vote per term' and the harness must see two leaders in a term."""

    def vote_for_anyone(self: RaftNode, m: object, now: float) -> list[Envelope]:
        if m.term > self.term:
            self._become_follower(m.term, None, now)
        return [Envelope(m.sender, VoteResponse(self.term, self.node_id, m.term == self.term))]

    monkeypatch.setattr(RaftNode, "_on_vote_request", vote_for_anyone)
    cfg = ChaosConfig(max_loss=0.0, leader_crash_p=1.0)
    r = run_chaos(40, seed=1, consensus=ConsensusConfig(prevote=False), chaos=cfg)
    assert r["violations"] > 0
    assert any("two leaders in term" in v for v in r["violation_examples"])


def test_reports_missing_leader_after_heal() -> None:
    r = run_chaos(3, seed=1, consensus=ConsensusConfig(enabled=False))
    assert r["violations"] == 3
    assert all("within" in v and "heal" in v for v in r["violation_examples"])


def test_heal_bound_follows_the_timeouts() -> None:
    cc, ch = ConsensusConfig(), ChaosConfig()
    d = ch.max_latency_s + ch.max_jitter_s
    e = cc.election_timeout_max_s
    assert heal_bound(cc, ch) == pytest.approx(e + ch.heal_attempts * (e + 4 * d) + 2 * d)


def test_human_report() -> None:
    r = run_chaos(5, seed=3)
    text = format_chaos_report(r)
    assert "5 schedules" in text and "failover" in text and "split-vote rate" in text
    assert "OK" in text
    bad = dict(r, violations=1, violation_examples=["schedule 0: t=1s: two leaders"])
    assert "FAILED" in format_chaos_report(bad) and "two leaders" in format_chaos_report(bad)


def test_amnesia_restarts_break_safety_and_the_harness_sees_it() -> None:
    """Restarts that forget term and vote (live nodes before the state file) are unsafe.

    A violation needs a node to die and come back within an election it voted in,
    so how many schedules show one depends on election timing: seed 2 shows over
    a hundred in 150 schedules (seed 11, used before, none once failover got faster).
    """
    r = run_chaos(150, seed=2, chaos=ChaosConfig(restart_mode="amnesia"))
    assert r["restart_mode"] == "amnesia" and r["violations"] > 0
    kinds = " ".join(r["violation_examples"])
    assert "two leaders in term" in kinds or "older than the majority-acknowledged" in kinds
    persisted = run_chaos(150, seed=2)
    assert persisted["restart_mode"] == "persisted" and persisted["violations"] == 0


def test_slow_writes_stay_safe_and_crashes_during_them_restart_from_the_state_before(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The live host's order around a write of the hard state: requests and heartbeats
    before it, answers (votes, grants, acknowledgements) after it.

    With writes of 200 ms a crash often lands in one, and the node then restarts from
    the state before it, with its requests already out: no invariant breaks. The
    restarts are watched to show that such crashes happen (a node comes back with an
    older state than it held when it died), and never with instant writes.
    """
    at_crash: dict[int, object] = {}
    older: list[int] = []
    crash, init = RaftNode.crash, RaftNode.__init__

    def crashing(self: RaftNode) -> None:
        at_crash[self.node_id] = self.hard_state
        crash(self)

    def restoring(self: RaftNode, node_id: int, *args: object, **kw: object) -> None:
        saved = kw.get("hard_state")
        if saved is not None and node_id in at_crash and saved != at_crash[node_id]:
            older.append(node_id)
        init(self, node_id, *args, **kw)

    monkeypatch.setattr(RaftNode, "crash", crashing)
    monkeypatch.setattr(RaftNode, "__init__", restoring)
    r = run_chaos(150, seed=2, chaos=ChaosConfig(write_s=0.2))
    assert r["write_ms"] == 200.0 and r["violations"] == 0
    assert "writes of 200 ms" in format_chaos_report(r)
    assert len(older) >= 5
    older.clear()
    assert run_chaos(40, seed=2)["violations"] == 0 and older == []


def test_detects_leases_that_overlap(monkeypatch: pytest.MonkeyPatch) -> None:
    """Teeth: a leader cut off from the majority that keeps leading (no CheckQuorum) and
    believes its lease never ends overlaps the next leader's."""
    monkeypatch.setattr(
        RaftNode, "lease_expiry", property(lambda n: math.inf if n.role == "leader" else -1.0)
    )
    r = run_chaos(60, seed=11, consensus=ConsensusConfig(check_quorum=False))
    assert any("leases overlap" in v for v in r["violation_examples"])


def test_worker_processes_give_the_serial_result() -> None:
    """Schedules are spread over processes in chunks that finish in any order: the
    aggregate (percentiles, examples of violations, counts) is still the serial one."""
    calls: list[tuple[int, int]] = []
    cfg = ChaosConfig(restart_mode="amnesia")  # violations too, so their order is checked
    serial = run_chaos(70, seed=2, chaos=cfg)
    spread = run_chaos(70, seed=2, chaos=cfg, workers=2, progress=lambda k, n: calls.append((k, n)))
    assert serial.pop("workers") == 1 and spread.pop("workers") == 2
    assert _untimed(spread) == _untimed(serial)
    assert serial["violations"] > 0 and serial["violation_examples"]
    assert calls[-1] == (70, 70) and [k for k, _ in calls] == sorted(k for k, _ in calls)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_chaos_and_its_workers(sig: signal.Signals) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarm.cli", "chaos", "--schedules", "100000", "--jobs", "2"],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None and len(workers) < 2:
            workers |= children(proc.pid)
            time.sleep(0.02)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + sig, err
    assert f"stopped by {sig.name}" in err and not out
    assert len(workers) == 2, "the worker processes were not seen"
    assert not [p for p in workers if alive(p)], "a chaos worker outlived the command"
