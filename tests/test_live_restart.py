"""Live swarm: kill the leader's process and restart it, again and again; Raft stays safe.

A restarted AUV process restores its term, vote and task register from its state
file, so it never votes twice in a term. Every node status any AUV publishes is
watched: no term ever has two leaders.
"""

from __future__ import annotations

import pytest

from swarm.live.raft_store import state_file_path
from tests.live_swarm import LiveSwarm, wait_for

pytestmark = [pytest.mark.live, pytest.mark.slow]

ROUNDS = 20
SPEED = 2.0


def test_leader_killed_and_restarted_twenty_times_never_two_leaders_in_a_term(tmp_path):
    with LiveSwarm(tmp_path, "--keep-running", "--duration", "100000", speed=SPEED) as sw:
        ids = sw.ids
        assert sw.wait_agreed(ids, 30) is not None, "no leader agreed by all five AUVs"
        run_dir = tmp_path / sw.name
        terms = []
        for k in range(ROUNDS):
            got = sw.wait_agreed(ids, 30)
            assert got is not None, f"round {k}: the swarm did not agree after the restart"
            old, old_term = got
            terms.append(old_term)
            assert state_file_path(run_dir, old).exists(), "the leader keeps no state file"
            r = sw.cli("kill", str(old))
            assert r.returncode == 0, r.stderr
            survivors = [a for a in ids if a != old]
            new = sw.wait_agreed(survivors, 20, lambda lead, term, t0=old_term: term > t0)
            assert new is not None, f"round {k}: no new leader after killing AUV{old}"
            r = sw.cli("restart", str(old))
            assert r.returncode == 0, r.stderr
            back = wait_for(lambda o=old: sw.watcher.nodes().get(o), 20)
            assert back is not None
        assert sw.wait_agreed(ids, 30) is not None
        claims = sw.watcher.leader_claims()
        doubled = {t: a for t, a in claims.items() if len(a) > 1}
        assert not doubled, f"two leaders in one term: {doubled}"
        assert len(claims) >= ROUNDS  # every round elected a leader of a new term
        assert terms == sorted(terms) and len(set(terms)) == ROUNDS
        logs = " ".join(p.read_text() for p in run_dir.glob("auv*.log"))
        assert "restored Raft state" in logs
