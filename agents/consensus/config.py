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
- Liveliness hints (the transport saw the leader's token vanish) replace the
  minimum timeout, whose job is to be sure the leader is gone, with two
  cheaper checks. The surviving followers poll in a fixed order, lowest id
  first, peer_lost_rank_step_s apart, instead of all at a random instant; and
  a poll started on a hint becomes a candidacy only after
  peer_lost_confirm_s without word from the leader. A live leader answers
  every pre-vote request in its lease with an immediate heartbeat, so a false
  hint (a transport flap, a token the mesh lost while the leader's traffic
  goes on) is refuted within one round trip and starts no election. Both grow
  by the round trip the leader last reported in its heartbeats, so on 0.5 s
  acoustic links a poll still reaches the next rank before its turn, and the
  constants are margins over it: the rank step is 20 ms, over five times a
  loopback or LAN round trip (a few ms); the confirm margin is 10 ms, as the
  refutation is already one measured round trip away. On a 2-core machine
  running six live processes, the reported round trip was about 5 ms, and a
  SIGKILL's token vanished 14-22 ms after the kill (the kernel closes a dead
  process's sockets only after it has unmapped its memory, which takes about
  10 ms for a process with scipy loaded). With `swarm bench live --kills 10`,
  a 10 ms margin gave a median failover of 44 ms, against 55 ms with 20 ms. A
  false hint that outlasts the margin costs one needless leader change, never
  safety. A random spread
  (peer_lost_delay_max_s, 0 by default) is still available.

- Resends. A (pre-)candidate resends unanswered requests every
  vote_retry_s, vote_retries times. Resending before an answer could be back
  costs a few small messages and beats loss; keeping all resends within
  0.75 s keeps polls left open in a partition from concluding together at
  the heal. Measured with `swarm chaos --schedules 1000 --seed 5`: 3 resends
  every 0.25 s gave failover p50 2.48 s and 6.4 % split votes, 6 every
  0.125 s 2.29 s and 3.4 %.

Failover (typically 2-4 s with the hint on such links) is short against a hunt
of hundreds of seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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
    first_election_max_s: float = param(
        0.0,
        min=0.0,
        max=120.0,
        unit="s",
        help="a node that starts fresh (no persisted state) draws its first election timeout"
        " from [0, this) instead of [min, max): nobody has led yet, so there is no lease to"
        " wait out; 0 (the default) draws it like any other. Liveness only (our choice)",
    )
    peer_lost_delay_max_s: float = param(
        0.0,
        min=0.0,
        max=60.0,
        unit="s",
        help="after a liveliness hint, add a random delay in [0, this) to the ranked one;"
        " 0 (the default) polls in the fixed rank order alone (our choice; see the module doc)",
    )
    peer_lost_rank_step_s: float = param(
        0.02,
        min=0.0,
        max=60.0,
        unit="s",
        help="after a liveliness hint, the surviving followers poll lowest id first, this far"
        " plus the leader's last reported round trip apart, so one stands alone (our choice;"
        " see the module doc)",
    )
    peer_lost_confirm_s: float = param(
        0.01,
        min=0.0,
        max=60.0,
        unit="s",
        help="a poll started on a liveliness hint becomes a candidacy only after this long"
        " plus the leader's last reported round trip without a heartbeat; a live leader"
        " answers pre-votes at once, so a false hint is refuted (our choice)",
    )
    vote_retry_s: float = param(
        0.125,
        min=0.001,
        max=60.0,
        unit="s",
        help="a (pre-)candidate resends unanswered (pre)vote requests this often (Raft 5.1"
        " retries RPCs without a response), so one lost message on a lossy link does not cost"
        " a whole election timeout (our choice)",
    )
    vote_retries: int = param(
        6,
        min=0,
        max=100,
        help="resends per campaign: 6 x 0.125 s keeps a campaign's resends within 0.75 s, so"
        " that polls left open during a partition do not all conclude at the instant it heals;"
        " resending often within that window beats loss (our choice; see the module doc)",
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


def on_cycle(
    base: ConsensusConfig,
    cycle_s: float,
    election_cycles_min: float = 2.0,
    election_cycles_max: float = 3.0,
) -> ConsensusConfig:
    """`base` with its timings counted in cycles of a shared acoustic channel.

    On a TDMA channel an AUV speaks once per cycle, in its own frame, so every
    timing of Raft is a number of cycles (`agents.comms.link`):
    - the leader's heartbeat is its own frame: one per cycle;
    - an answer (a vote, a grant, an acknowledgement) rides in the voter's next
      frame, so it reaches the asker within one cycle plus the sound's flight,
      which the slot's guard already covers. A lease of `election_cycles_min`
      (two cycles) holds through one lost acknowledgement: CheckQuorum still
      sees each follower's newest answer inside the window;
    - the election timeout is within [min, max) cycles (two to three), and a
      host that sends in slots ends it on the node's own slot
      (`RaftNode.align_to_slots`): with a range of one cycle that is the node's
      slot two to three cycles after the heartbeat it heard, so the slot order
      spreads the candidates and a poll never waits for its frame. A new leader
      is then elected within the timeout plus two cycles (one for the pre-vote,
      one for the vote). A (pre-)candidate resends its request in its next frame,
      twice; a swarm that has never had a leader polls within its first cycle.
    No liveliness tokens cross the water, so the hint timings are unused.
    PreVote, CheckQuorum and the lease keep their meaning; only the clock changes.
    """
    if not cycle_s > 0:
        raise ValueError(f"cycle_s: expected a value > 0, got {cycle_s!r}")
    if not 1.0 < election_cycles_min < election_cycles_max:
        raise ValueError(
            "election cycles: expected 1 < min < max, got "
            f"{election_cycles_min:g} and {election_cycles_max:g}"
        )
    return replace(
        base,
        heartbeat_s=cycle_s,
        election_timeout_min_s=election_cycles_min * cycle_s,
        election_timeout_max_s=election_cycles_max * cycle_s,
        vote_retry_s=cycle_s,
        vote_retries=2,
        first_election_max_s=cycle_s,
    )
