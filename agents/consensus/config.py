"""Consensus timing and feature switches, with the reasons for the defaults.

Raft needs broadcastTime << electionTimeout << MTBF (Raft paper, section 5.6).
Our links are acoustic-like: the chaos harness injects up to 500 ms one-way
latency plus 100 ms jitter, so a request/response round trip can take 1.2 s.
The Raft paper's 150-300 ms would fire elections on every slow heartbeat.
We keep etcd's 100 ms heartbeat but not its 1000 ms election timeout:

- election_timeout_min_s = 1.5 s. It is also the leader lease and the
  CheckQuorum window, and a new leader must hear its first acks within it, so
  it must exceed the worst round trip (1.2 s) with margin. With 1.0 s, leaders
  on 0.5 s links stepped down before their first acks arrived.
- election_timeout_max_s = 3.5 s. Split votes happen when several nodes stand
  within about one one-way delay of each other; a 2 s spread is over three
  times the worst delay. Measured with `swarm chaos` (1,000 schedules, crashes
  on loss-free links with up to 0.6 s delay): 18 % of elections split with
  [1, 2) s against 6 % here, and the slowest recovery after a heal fell from
  7.6 s to 6.9 s; failover p50 rose from 2.2 s to 2.4 s.
- peer_lost_delay_max_s = 0.3 s. A liveliness hint (the transport saw the
  leader's process vanish) replaces the minimum timeout, whose job is to be
  sure the leader is gone, but keeps a random spread, or every follower would
  stand at the same instant. 0.3 s is wide against a loopback or LAN round trip
  (a few ms), so a split vote is rare, and it keeps a killed leader's failover
  near 100 ms live (`swarm bench live`); a split costs one election timeout.

Failover (typically 2-4 s with the hint on such links) is short against a hunt
of hundreds of seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

from world.params import param


@dataclass(frozen=True)
class ConsensusConfig:
    """Parameters of `RaftNode`; all times in seconds of the caller's clock."""

    enabled: bool = param(
        True,
        help="run the consensus node at all; False makes it inert (never campaigns, never"
        " leads), for baselines without the consistency algorithm",
    )
    heartbeat_s: float = param(
        0.1,
        min=0.005,
        max=10.0,
        unit="s",
        help="leader heartbeat period (etcd's default 100 ms; our choice, the paper gives none)",
    )
    election_timeout_min_s: float = param(
        1.5,
        min=0.01,
        max=60.0,
        unit="s",
        help="lower end of the randomised election timeout; also the leader lease (a follower"
        " refuses (pre)votes this long after a heartbeat) and the CheckQuorum window, so it"
        " must exceed the worst round trip: 1.2 s on 0.5 s acoustic links (our choice)",
    )
    election_timeout_max_s: float = param(
        3.5,
        min=0.02,
        max=120.0,
        unit="s",
        help="upper end (exclusive) of the randomised election timeout; a spread of 2 s, over"
        " three times the worst one-way delay, keeps split votes rare (our choice)",
    )
    peer_lost_delay_max_s: float = param(
        0.3,
        min=0.0,
        max=60.0,
        unit="s",
        help="after the transport reports the leader's liveliness token gone, campaign after a"
        " random delay in [0, this) instead of a full timeout; 0 means at once. The spread"
        " keeps followers from all standing together (our choice; see the module doc)",
    )
    vote_retry_s: float = param(
        0.25,
        min=0.001,
        max=60.0,
        unit="s",
        help="a (pre-)candidate resends unanswered (pre)vote requests this often (Raft 5.1"
        " retries RPCs without a response), so one lost message on a lossy link does not cost"
        " a whole election timeout (our choice)",
    )
    vote_retries: int = param(
        3,
        min=0,
        max=100,
        help="resends per campaign; few, so that polls left open during a partition do not all"
        " conclude at the instant it heals (our choice)",
    )
    prevote: bool = param(
        True,
        help="PreVote (Raft thesis 9.6): poll a majority before bumping the term, so a node"
        " rejoining after a partition cannot depose a healthy leader",
    )
    check_quorum: bool = param(
        True,
        help="CheckQuorum: a leader not acknowledged by a majority within the minimum election"
        " timeout steps down, so a leader cut off from the majority does not lead on alone",
    )

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Reject timings that make Raft's timer reasoning false."""
        if not self.election_timeout_min_s < self.election_timeout_max_s:
            raise ValueError(
                "election_timeout_min_s must be < election_timeout_max_s, got "
                f"{self.election_timeout_min_s} and {self.election_timeout_max_s}"
            )
        if not self.heartbeat_s < self.election_timeout_min_s:
            raise ValueError(
                f"heartbeat_s ({self.heartbeat_s}) must be < election_timeout_min_s "
                f"({self.election_timeout_min_s}), or followers time out between heartbeats"
            )
