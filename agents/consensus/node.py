"""A sans-IO Raft node electing a leader and replicating one register: the task state.

Like etcd's raft library, `RaftNode` is a pure state machine. The host hands
it `now` with every call (`tick`, `receive`, `peer_lost`, `propose`) and sends
the `Envelope`s it returns; it never reads a clock or touches a socket, so the
same code runs on a virtual clock in tests and chaos runs and on a monotonic
clock over Zenoh. `next_deadline` tells an event-driven host when the next
`tick` is due; calling `tick` more often (every world step) is also fine.

Single-register Raft. There is no log: the replicated state is one register,
the leader's `TaskState`, stamped (task_term, task_version). Only the leader of
term T writes stamps with task_term == T, and it bumps task_version on every
write, so one stamp names one value. A new leader starts from its own last
task state and re-publishes it under its own term as (T, 1) (also when that
state is None), so its stamp beats every stamp of earlier terms, and followers
replace their register whenever a current-term leader's stamp is newer. The
stamp also stands in for (lastLogTerm, lastLogIndex): a candidate is "up to
date" when its (task_term, task_version) is lexicographically >= the voter's,
so a task state acknowledged by a majority survives into the next term.

Rules implemented (Raft paper section 5, thesis 4.2.3 and 9.6, etcd):
- Any message with a higher term makes the receiver adopt it and become a
  follower, except a PreVoteRequest (never changes the receiver's state) and a
  (pre)vote request that arrives during a leader lease (ignored entirely).
- Messages from an older term change nothing; stale heartbeats and vote
  requests are answered with the receiver's term so the sender can catch up.
- At most one vote per term (persisted across restarts), only to up-to-date
  candidates; a majority of the configured membership elects.
- Candidates step down on a heartbeat of a term >= theirs.
- Election timeouts are uniform in [min, max), redrawn on every reset (a valid
  heartbeat, a granted vote, starting a campaign, a term change). A host that
  sends only in its own slots aligns them (`align_to_slots`): the timeout then
  ends on the node's next own slot, still within [min, max).
- Leader lease: a follower that heard a leader less than election_timeout_min_s
  ago, and a leader acknowledged by a majority within that window, ignore
  (pre)vote requests (active when prevote or check_quorum is on). Our
  addition: a vote is an acknowledgement too. A voter ignores other (pre)vote
  requests for election_timeout_min_s after granting one, so the new leader
  counts its votes as acknowledgements dated by when its campaign began (no
  later than any grant): it holds a lease from the moment it wins instead of
  one heartbeat round trip later.
- PreVote: a node first polls for term + 1 without bumping its own term; only a
  majority of grants lets it campaign. A pre-candidate still reports role
  'follower' (its term and vote are untouched), with `pre_candidate` True.
  Our additions, both only affecting liveness (pre-votes decide nothing):
  a pre-candidate abandons its poll when a strictly more up-to-date node
  polls too, and unanswered (pre)vote requests are resent a few times
  (vote_retries, every vote_retry_s) instead of waiting for the next timeout.
- CheckQuorum: a leader that has not been acknowledged by a majority within
  election_timeout_min_s steps down to follower.
- Heartbeats as proof of life (our additions, liveness only): a heartbeat
  older (by the leader's `sent_at`) than one already seen from the same
  leader and term is a reordered copy and refreshes nothing; after a
  liveliness hint, the lost leader's heartbeats that arrive within half the
  round trip it reported may have been in flight when it died, so they bring
  their task state but not the lease. Either would otherwise make the node
  ignore the survivors' polls for election_timeout_min_s.

Losing the majority: a leader needs votes from a majority of `members`, not of
the nodes alive, so with 3 of 5 dead no one can be elected and survivors can
never split into two leaders. A leader left in the minority steps down by
CheckQuorum. Survivors keep the last agreed task state (`task`) and report
`has_quorum` False until a majority is back; the hunting layer follows that
task for a lease after it last stood in a quorum (`AgentParams.plan_lease_s`),
then holds.

Crash and restart. What Raft persists is `hard_state`: term, vote and the
task register (the single-register stand-in for the log). A host writes it to
stable storage whenever it changes, before it sends the answers (votes,
pre-vote grants, acknowledgements) the same call returned, and before it
hands the node any later message (requests and heartbeats may leave while the
write runs: what the node counts for itself counts only on a later call).
A restarted process builds its node with
`RaftNode(..., hard_state=saved)`. `crash()` and `restart(now)` do the same
within one object (the in-process runner and the chaos harness): the volatile
state (role, leader, votes, acks, timers, lease) is lost, the hard state kept.
A node that comes back, either way, refuses (pre)votes for election_timeout_min_s
as if it were in a lease: it may have acknowledged a leader just before it
died, and that leader still counts on its lease. A node whose hard state was
lost (`lost_state=True`: a missing or unreadable state file) neither votes nor
campaigns for one full election_timeout_max_s, the time in which any election
it may have voted in before has finished (Raft's rule for a node that lost its
disk).

Validation. The node trusts no message: terms at or beyond MAX_TERM (it could
never campaign past them), heartbeats whose stamp is not of their own term or
whose leader is not their sender, (pre)vote requests whose stamp is not older
than the term they ask for, and negative stamps are dropped and counted in
`rejected`; so is an acknowledgement of a version the leader never wrote.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from agents.consensus.config import ConsensusConfig
from agents.consensus.messages import (
    HardState,
    Heartbeat,
    HeartbeatAck,
    Message,
    PreVoteRequest,
    PreVoteResponse,
    VoteRequest,
    VoteResponse,
)
from agents.task import TaskState
from world.random_stream import uniforms

FOLLOWER = "follower"
CANDIDATE = "candidate"
LEADER = "leader"
_NEVER = -math.inf
MAX_TERM = 2**53  # the wire's bound on terms and versions (exact in a float64)
_SLOT_EARLY_S = 1e-6  # an aligned deadline falls this much before the slot (align_to_slots)


@dataclass(frozen=True, slots=True)
class Envelope:
    """A message to send; `to` None means broadcast to every other member."""

    to: int | None
    msg: Message


class RaftNode:
    """One member of a Raft group; see the module docstring for the rules."""

    def __init__(
        self,
        node_id: int,
        members: tuple[int, ...],
        config: ConsensusConfig | None = None,
        seed: int = 0,
        *,
        hard_state: HardState | None = None,
        lost_state: bool = False,
    ) -> None:
        """A node starting for the first time, or restored from its persisted `hard_state`,
        or (`lost_state`) one that should have had a hard state but lost it."""
        members = tuple(members)
        if len(set(members)) != len(members):
            raise ValueError(f"members must be unique, got {members}")
        if node_id not in members:
            raise ValueError(f"node {node_id} is not among the members {members}")
        self._id = node_id
        self._members = members
        self._peers = tuple(m for m in members if m != node_id)  # in order, to send to
        self._peer_set = frozenset(self._peers)  # to check a sender against
        self._quorum = len(members) // 2 + 1
        self._cfg = config if config is not None else ConsensusConfig()
        # Mix the node id in: hosts often hand every node the scenario's seed.
        self._rand = uniforms(np.random.default_rng((seed, node_id))).__next__
        self._lease_on = self._cfg.prevote or self._cfg.check_quorum
        self._handlers = {
            PreVoteRequest: self._on_prevote_request,
            PreVoteResponse: self._on_prevote_response,
            VoteRequest: self._on_vote_request,
            VoteResponse: self._on_vote_response,
            Heartbeat: self._on_heartbeat,
            HeartbeatAck: self._on_heartbeat_ack,
        }
        # Persistent state (survives restart).
        hs = hard_state if hard_state is not None else HardState()
        self._term = hs.term
        self._voted_for: int | None = hs.voted_for
        self._task: TaskState | None = hs.task
        self._task_term = hs.task_term
        self._task_version = hs.task_version
        # Volatile state.
        self._up = True
        self._now = 0.0
        self.elections_started = 0  # terms this node opened as a candidate
        self.rejected: Counter[str] = Counter()  # invalid messages dropped, by reason
        self._joined_at: dict[int, float] = {}  # when each peer's token last appeared
        self._slot_period = 0.0  # > 0: elections start on the node's own send slots
        self._slot_phase = 0.0
        self._reset_volatile()
        self._fresh = hard_state is None and not lost_state  # never ran before
        # Time after the first call during which (pre)votes are refused (see module doc).
        if lost_state:
            self._bar_span = self._cfg.election_timeout_max_s
        elif hard_state is not None:
            self._bar_span = self._cfg.election_timeout_min_s
        else:
            self._bar_span = 0.0

    # --- host interface -------------------------------------------------------------
    def align_to_slots(self, period_s: float, phase_s: float) -> None:
        """Start every election on this node's own send slots: at phase_s + k * period_s.

        A host that sends once per slot (an acoustic TDMA cycle) would otherwise hold a
        poll made between its slots until the next one, adding up to a cycle to every
        failover. Aligned, the timeout is drawn in [min, max - period_s) and ends at the
        node's next own slot, so it stays in [min, max) and the poll leaves at once. With
        the on_cycle timings (two to three cycles) the draw has no width left: the
        timeout is the node's own slot two to three cycles after the heartbeat, and the
        slot order, not a draw, spreads the candidates (the earliest slot asks first).
        Call it before the node's first call.
        """
        lo, hi = self._cfg.election_timeout_min_s, self._cfg.election_timeout_max_s
        if not 0.0 < period_s <= hi - lo + 1e-9 * period_s:
            raise ValueError(
                f"slot period: expected > 0 and at most the election timeout's range"
                f" ({hi - lo:g} s), got {period_s!r}"
            )
        self._slot_period = float(period_s)
        self._slot_phase = float(phase_s) % period_s

    def _on_slot(self, t: float) -> float:
        """The node's first own send time at or after t (t itself when not aligned).

        A microsecond early, so that a host calling at the slot time, whatever its own
        rounding of that time, finds the deadline due.
        """
        p = self._slot_period
        if p <= 0.0:
            return t
        k = math.ceil((t + _SLOT_EARLY_S - self._slot_phase) / p - 1e-9)
        return self._slot_phase + k * p - _SLOT_EARLY_S

    def tick(self, now: float) -> list[Envelope]:
        """Fire due timers: heartbeats and CheckQuorum (leader), elections (others)."""
        if not self._ready(now):
            return []
        if self._role == LEADER:
            cfg = self._cfg
            if (
                cfg.check_quorum
                and now - self._leader_since >= cfg.election_timeout_min_s
                and not self._quorum_acked(now)
            ):
                self._become_follower(self._term, None, now)
                return []
            if now >= self._next_heartbeat:
                self._next_heartbeat = now + cfg.heartbeat_s
                return [self._heartbeat()]
            return []
        if self._poll_won and now >= self._confirm_at:
            return self._become_candidate(now)
        if now >= self._election_deadline:
            return self._campaign(now)
        if now >= self._retry_at and (self._pre_candidate or self._role == CANDIDATE):
            return self._retry_requests(now)
        return []

    def receive(self, msg: Message, now: float) -> list[Envelope]:
        """Handle one message from a peer; returns what to send in reply."""
        if not self._ready(now):
            return []
        handler = self._handlers.get(type(msg))
        if handler is None or msg.sender == self._id or msg.sender not in self._peer_set:
            return []
        problem = _invalid(msg)
        if problem is not None:
            self.rejected[problem] += 1
            return []
        return handler(msg, now)

    def peer_lost(self, peer_id: int, now: float) -> list[Envelope]:
        """The transport saw `peer_id`'s liveliness token vanish.

        A hint, not a fact: the transport is not authenticated. A follower
        whose leader vanished drops the leader's lease and polls in rank
        order (lowest id but the leader's first) instead of waiting a whole
        election timeout. The ranks are peer_lost_rank_step_s plus the round
        trip the leader last reported apart, so a poll reaches the next rank
        before its turn; a hinted follower that grants such a poll stands
        aside (a full election timeout, as after a vote), and so does a
        hinted poller that hears an equally up-to-date poller of lower rank.
        The ranks ignore who else may be down: every follower must compute
        the same ones, or two would poll together and split the vote. The
        poll turns into a candidacy only after peer_lost_confirm_s plus that
        round trip without a heartbeat, and a live leader answers the poll
        with one, so a false hint starts no election.
        """
        if not self._ready(now):
            return []
        ours = self._leader_id == peer_id or (
            self._leader_id is None and self._voted_for == peer_id  # it may lead by now
        )
        if self._role != FOLLOWER or not ours:
            return []
        self._leader_id = None
        self._voted_at = _NEVER
        self._heard_leader_at = _NEVER
        self._hinted = True
        self._may_defer = True
        self._lost_leader = (peer_id, self._term)
        self._in_flight_until = now + 0.5 * self._path_rtt
        cfg = self._cfg
        rank = sum(
            1 for m in self._members if m < self._id and m != peer_id and not self._rejoined(m, now)
        )
        delay = rank * (cfg.peer_lost_rank_step_s + self._path_rtt)
        if cfg.peer_lost_delay_max_s > 0.0:
            delay += self._rand() * cfg.peer_lost_delay_max_s
        self._election_deadline = max(self._barred_until, min(self._election_deadline, now + delay))
        # Polls that reached us before the hint did were ignored in the lease; answer them now,
        # as if they had just arrived (a delayed delivery, which Raft always allows).
        held, self._held_polls = self._held_polls, {}
        out = [e for m in held.values() for e in self._on_prevote_request(m, now)]
        return out + self.tick(now)

    def peer_joined(self, peer_id: int, now: float) -> None:
        """The transport saw `peer_id`'s liveliness token appear: a process (re)started.

        A restarted node may not poll until its restart bar ends (up to
        election_timeout_max_s), so for that long the hint ranks leave it out
        instead of waiting a rank step for a poll that cannot come. A hint too:
        a wrong one costs a rank step of liveness, never safety.
        """
        if peer_id in self._peers:
            self._joined_at[peer_id] = now

    def _rejoined(self, peer_id: int, now: float) -> bool:
        t = self._joined_at.get(peer_id)
        return t is not None and now - t < self._cfg.election_timeout_max_s

    def propose(self, task: TaskState, now: float) -> list[Envelope]:
        """Leader only: replace the task state (new version) and broadcast it at once."""
        if not self._ready(now) or self._role != LEADER:
            return []
        self._task = task
        self._task_version += 1
        return [self._heartbeat()]

    def crash(self) -> None:
        """Stop: the node ignores every call until `restart`."""
        self._up = False

    def restart(self, now: float) -> None:
        """Come back as a follower with the persistent state only (term, vote, task register).

        As a restored node does, it refuses (pre)votes for election_timeout_min_s.
        """
        self._up = True
        self._now = now
        self._fresh = False
        self._reset_volatile()
        self._barred_until = now + self._cfg.election_timeout_min_s
        self._arm_election(now)

    # --- read-only state ------------------------------------------------------------
    @property
    def hard_state(self) -> HardState:
        """What to persist before sending this call's messages (see the module doc)."""
        return HardState(
            self._term, self._voted_for, self._task_term, self._task_version, self._task
        )

    @property
    def hard_stamp(self) -> tuple[int, int | None, int, int]:
        """(term, vote, task_term, task_version): changes exactly when `hard_state` does.

        One stamp names one task state, so a host can compare this cheap tuple
        instead of whole hard states to know when to persist.
        """
        return (self._term, self._voted_for, self._task_term, self._task_version)

    @property
    def node_id(self) -> int:
        return self._id

    @property
    def members(self) -> tuple[int, ...]:
        return self._members

    @property
    def config(self) -> ConsensusConfig:
        return self._cfg

    @property
    def up(self) -> bool:
        return self._up

    @property
    def role(self) -> str:
        """'follower' | 'candidate' | 'leader' (a pre-candidate is still a follower)."""
        return self._role

    @property
    def pre_candidate(self) -> bool:
        """True while polling pre-votes (role stays 'follower', term unchanged)."""
        return self._pre_candidate

    @property
    def term(self) -> int:
        return self._term

    @property
    def voted_for(self) -> int | None:
        return self._voted_for

    @property
    def leader_id(self) -> int | None:
        return self._leader_id

    @property
    def task(self) -> TaskState | None:
        """The last task state this node holds (kept when the quorum is lost)."""
        return self._task

    @property
    def task_term(self) -> int:
        return self._task_term

    @property
    def task_version(self) -> int:
        return self._task_version

    @property
    def votes_granted(self) -> int:
        """Votes (or pre-votes) collected in the current campaign, own vote included."""
        return len(self._votes)

    @property
    def quorum_size(self) -> int:
        return self._quorum

    @property
    def election_timeout(self) -> float:
        """The current randomised election timeout, in [min, max)."""
        return self._timeout

    @property
    def next_deadline(self) -> float:
        """When `tick` next has something to do (an event-driven host's timer)."""
        if not self._up or not self._cfg.enabled:
            return math.inf
        if not self._armed:
            return self._now
        if self._role == LEADER:
            return self._next_heartbeat
        if self._poll_won:
            return self._confirm_at
        if self._pre_candidate or self._role == CANDIDATE:
            return min(self._election_deadline, self._retry_at)
        return self._election_deadline

    @property
    def has_quorum(self) -> bool:
        """As of the last call: leader acked by a majority, or follower hearing a leader,
        within election_timeout_min_s. False for candidates and pre-candidates."""
        if not self._up:
            return False
        if self._role == LEADER:
            return self._quorum_acked(self._now)
        if self._role == FOLLOWER and self._leader_id is not None:
            return self._now - self._heard_leader_at < self._cfg.election_timeout_min_s
        return False

    @property
    def lease_expiry(self) -> float:
        """Leader: until when, as of the last call, it holds a lease, -inf for others.

        The quorum-th latest send time among the heartbeats acknowledged (its own
        counting as now), plus election_timeout_min_s; see `messages` for why
        acknowledgements are dated by send time.
        """
        if not self._up or self._role != LEADER:
            return _NEVER
        times = sorted([self._now, *self._last_ack.values()], reverse=True)
        if len(times) < self._quorum:
            return _NEVER
        return times[self._quorum - 1] + self._cfg.election_timeout_min_s

    @property
    def acked_version(self) -> int:
        """Leader: the highest task_version of its term acknowledged by a majority."""
        if self._role != LEADER:
            return 0
        versions = sorted([self._task_version, *self._acked.values()], reverse=True)
        return versions[self._quorum - 1] if len(versions) >= self._quorum else 0

    # --- roles ----------------------------------------------------------------------
    def _reset_volatile(self) -> None:
        self._role = FOLLOWER
        self._pre_candidate = False
        self._leader_id: int | None = None
        self._votes: set[int] = set()
        self._rejects: set[int] = set()
        self._heard_leader_at = _NEVER
        self._leader_since = _NEVER
        self._last_ack: dict[int, float] = {}
        self._acked: dict[int, int] = {}
        self._next_heartbeat = _NEVER
        self._election_deadline = math.inf
        self._retry_at = math.inf
        self._retries_left = 0
        self._timeout = self._cfg.election_timeout_min_s
        self._barred_until = _NEVER
        self._armed = False
        self._hinted = False  # our leader's liveliness was lost, no heartbeat since
        self._may_defer = True  # may stand aside once for a poller (until a heartbeat)
        self._confirm_at = _NEVER  # a hinted poll may not conclude before this
        self._poll_won = False  # a hinted poll won, waiting for _confirm_at
        self._path_rtt = 0.0  # follower: the round trip its leader last reported
        self._rtt: dict[int, float] = {}  # leader: smoothed round trip to each follower
        self._rtt_sampled: dict[int, float] = {}  # leader: send time of each one's last sample
        self._held_polls: dict[int, PreVoteRequest] = {}  # ignored in our leader's lease
        self._lost_leader: tuple[int, int] | None = None  # (id, term) of the hinted leader
        self._in_flight_until = _NEVER  # its heartbeats until then may predate its death
        self._newest_heartbeat: tuple[int, int, float] = (0, -1, _NEVER)  # sender, term, sent_at
        self._campaign_at = _NEVER  # candidate: when it asked for votes (dates them as acks)
        self._voted_at = _NEVER  # follower: when it last granted a vote (a lease for that one)

    def _ready(self, now: float) -> bool:
        if not self._up or not self._cfg.enabled:
            return False
        self._now = now
        if not self._armed:
            if self._bar_span > 0.0:
                self._barred_until = now + self._bar_span
                self._bar_span = 0.0
            self._arm_election(now)
            if self._fresh and self._cfg.first_election_max_s > 0.0:
                # A swarm that has never met: no lease to respect, no leader to wait for.
                self._timeout = self._cfg.first_election_max_s * self._rand()
                self._election_deadline = self._on_slot(now + self._timeout)
            self._fresh = False
        return True

    def _arm_election(self, now: float) -> None:
        cfg = self._cfg
        lo, hi = cfg.election_timeout_min_s, cfg.election_timeout_max_s - self._slot_period
        self._timeout = lo + (hi - lo) * self._rand()
        if self._slot_period > 0.0:  # ends on the next own slot: still in [min, max)
            self._timeout = self._on_slot(now + self._timeout) - now
        self._election_deadline = self._on_slot(max(now + self._timeout, self._barred_until))
        self._armed = True

    def _become_follower(self, term: int, leader: int | None, now: float) -> None:
        if term > self._term:
            self._term = term
            self._voted_for = None
        self._role = FOLLOWER
        self._pre_candidate = False
        self._poll_won = False
        self._leader_id = leader
        self._votes = set()
        self._rejects = set()
        self._arm_election(now)

    def _campaign(self, now: float) -> list[Envelope]:
        """Election timeout: poll pre-votes (PreVote) or stand as a candidate."""
        self._leader_id = None
        self._arm_election(now)
        if not self._cfg.prevote:
            return self._become_candidate(now)
        self._role = FOLLOWER
        self._pre_candidate = True
        self._poll_won = False
        # No heartbeat since the hint, so _path_rtt is still the one the hint was ranked by.
        confirm = self._cfg.peer_lost_confirm_s + self._path_rtt
        self._confirm_at = now + confirm if self._hinted else _NEVER
        self._votes = {self._id}
        self._rejects = set()
        if len(self._votes) >= self._quorum:
            return self._become_candidate(now)
        self._start_retries(now)
        req = PreVoteRequest(self._term + 1, self._id, self._task_term, self._task_version)
        return [Envelope(None, req)]

    def _become_candidate(self, now: float) -> list[Envelope]:
        self._term += 1
        self._voted_for = self._id
        self._voted_at = _NEVER
        self._role = CANDIDATE
        self._pre_candidate = False
        self._poll_won = False
        self._hinted = False
        self._leader_id = None
        self._votes = {self._id}
        self._rejects = set()
        self.elections_started += 1
        self._campaign_at = now
        self._arm_election(now)
        if len(self._votes) >= self._quorum:
            return self._become_leader(now)
        self._start_retries(now)
        req = VoteRequest(self._term, self._id, self._task_term, self._task_version)
        return [Envelope(None, req)]

    def _start_retries(self, now: float) -> None:
        self._retries_left = self._cfg.vote_retries
        self._retry_at = now + self._cfg.vote_retry_s if self._retries_left > 0 else math.inf

    def _retry_requests(self, now: float) -> list[Envelope]:
        """Raft 5.1: resend unanswered (pre)vote requests; answers are idempotent.

        Retries are few and stop early: a poll kept alive until a partition
        heals would conclude at the same instant on every node, and they would
        all stand at once and split the vote.
        """
        self._retries_left -= 1
        self._retry_at = now + self._cfg.vote_retry_s if self._retries_left > 0 else math.inf
        if self._pre_candidate:
            req: Message = PreVoteRequest(
                self._term + 1, self._id, self._task_term, self._task_version
            )
        else:
            req = VoteRequest(self._term, self._id, self._task_term, self._task_version)
        answered = self._votes | self._rejects
        return [Envelope(p, req) for p in self._peers if p not in answered]

    def _become_leader(self, now: float) -> list[Envelope]:
        self._role = LEADER
        self._pre_candidate = False
        self._poll_won = False
        self._hinted = False
        self._leader_id = self._id
        self._leader_since = now
        # A vote is an acknowledgement: its voter holds off other candidates as if in our lease
        # (`_voted_at`), from when it granted it, which is after our campaign began.
        self._last_ack = dict.fromkeys(self._votes - {self._id}, self._campaign_at)
        self._acked = {}
        self._rtt = {}
        self._rtt_sampled = {}
        # Re-publish the last task state under this term (single-register Raft).
        self._task_term = self._term
        self._task_version = 1
        self._next_heartbeat = now + self._cfg.heartbeat_s
        return [self._heartbeat()]

    def _heartbeat(self) -> Envelope:
        hb = Heartbeat(
            self._term,
            self._id,
            self._id,
            self._task_term,
            self._task_version,
            self._task,
            self._now,
            self._majority_round_trip(),
        )
        return Envelope(None, hb)

    def _majority_round_trip(self) -> float:
        """The smoothed round trip within which a majority answers (the quorum-th fastest
        follower that acked within the lease window); 0 before a majority has acked."""
        window = self._cfg.election_timeout_min_s
        last = self._last_ack
        now = self._now
        rtts = sorted(r for j, r in self._rtt.items() if now - last[j] < window)
        k = self._quorum - 2  # the leader counts itself
        return rtts[k] if 0 <= k < len(rtts) else (rtts[-1] if rtts else 0.0)

    # --- helpers --------------------------------------------------------------------
    def _quorum_acked(self, now: float) -> bool:
        """A majority acknowledged heartbeats sent within the last election_timeout_min_s."""
        window = self._cfg.election_timeout_min_s
        count = 1
        for t in self._last_ack.values():
            if now - t < window:
                count += 1
        return count >= self._quorum

    def _in_lease(self, now: float) -> bool:
        """Raft 4.2.3: a live leader is known, so (pre)vote requests are not honoured.

        Also while barred after a restart or a lost state (see the module doc).
        """
        if now < self._barred_until:
            return True
        if not self._lease_on:
            return False
        if self._role == LEADER:
            return self._quorum_acked(now)
        window = self._cfg.election_timeout_min_s
        if self._voted_for is not None and now - self._voted_at < window:
            return True  # the candidate we voted for counts our vote as an acknowledgement
        return self._leader_id is not None and now - self._heard_leader_at < window

    def _up_to_date(self, task_term: int, task_version: int) -> bool:
        return (task_term, task_version) >= (self._task_term, self._task_version)

    # --- message handlers -----------------------------------------------------------
    def _on_prevote_request(self, m: PreVoteRequest, now: float) -> list[Envelope]:
        if self._in_lease(now):
            if self._role == LEADER:
                # Refute at once: the poller may have acted on a false liveliness hint.
                return [self._heartbeat()]
            if now >= self._barred_until:
                # The poller may have seen our leader vanish before we do: if we see it
                # too, the hint answers this (`peer_lost`); a heartbeat discards it.
                self._held_polls[m.sender] = m
            return []
        theirs, ours = (m.task_term, m.task_version), (self._task_term, self._task_version)
        if self._pre_candidate and theirs > ours:
            # Our addition: stand aside for a strictly more up-to-date poller. It
            # can win every vote we could and more; competing only splits the vote.
            self._pre_candidate = False
            self._poll_won = False
        grant = m.term > self._term and theirs >= ours
        if grant and self._may_defer and (not self._pre_candidate or m.sender < self._id):
            # Our addition, liveness only: after a hint, an earlier rank is polling and
            # can win. Wait a full election timeout, as after granting a vote.
            self._pre_candidate = False
            self._poll_won = False
            self._hinted = False
            self._may_defer = False
            self._arm_election(now)
        return [Envelope(m.sender, PreVoteResponse(self._term, self._id, grant, m.term))]

    def _on_prevote_response(self, m: PreVoteResponse, now: float) -> list[Envelope]:
        if m.term > self._term:
            self._become_follower(m.term, None, now)
            return []
        if not self._pre_candidate or m.prevote_term != self._term + 1:
            return []
        if m.granted:
            self._votes.add(m.sender)
            if len(self._votes) >= self._quorum:
                if now < self._confirm_at:
                    self._poll_won = True  # hinted: give a live leader time to refute
                    return []
                return self._become_candidate(now)
        else:
            self._rejects.add(m.sender)
            if len(self._rejects) >= self._quorum:
                self._pre_candidate = False  # lost the poll; wait for the timer
                self._poll_won = False
        return []

    def _on_vote_request(self, m: VoteRequest, now: float) -> list[Envelope]:
        if m.term > self._term and self._in_lease(now):
            return []  # do not even adopt the term (Raft 4.2.3)
        if m.term > self._term:
            self._become_follower(m.term, None, now)
        if m.term < self._term:
            return [Envelope(m.sender, VoteResponse(self._term, self._id, False))]
        free = self._voted_for is None and self._leader_id is None
        grant = (
            (free or self._voted_for == m.sender)
            and self._up_to_date(m.task_term, m.task_version)
            and now >= self._barred_until
        )
        if grant:
            self._voted_for = m.sender
            self._voted_at = now
            self._arm_election(now)
        return [Envelope(m.sender, VoteResponse(self._term, self._id, grant))]

    def _on_vote_response(self, m: VoteResponse, now: float) -> list[Envelope]:
        if m.term > self._term:
            self._become_follower(m.term, None, now)
            return []
        if self._role != CANDIDATE or m.term != self._term:
            return []
        if m.granted:
            self._votes.add(m.sender)
            if len(self._votes) >= self._quorum:
                return self._become_leader(now)
        else:
            self._rejects.add(m.sender)
            if len(self._rejects) >= self._quorum:
                self._become_follower(self._term, None, now)
        return []

    def _on_heartbeat(self, m: Heartbeat, now: float) -> list[Envelope]:
        if m.term < self._term:
            ack = HeartbeatAck(self._term, self._id, False, self._task_version)
            return [Envelope(m.sender, ack)]
        if self._role == LEADER and m.term == self._term:
            return []  # another leader in our term: impossible by the voting rules
        if self._hinted and now < self._in_flight_until and self._lost_leader == (m.sender, m.term):
            return self._on_heartbeat_in_flight(m)
        sender, term, sent_at = self._newest_heartbeat
        if (m.sender, m.term) == (sender, term) and m.sent_at < sent_at:
            return []  # overtaken by a newer one (reordered): no news, no proof of life
        self._newest_heartbeat = (m.sender, m.term, m.sent_at)
        if m.term > self._term or self._role != FOLLOWER or self._pre_candidate:
            self._become_follower(m.term, m.sender, now)
        else:
            self._arm_election(now)
        self._leader_id = m.sender
        self._heard_leader_at = now
        self._hinted = False
        self._may_defer = True
        self._held_polls.clear()
        self._path_rtt = min(m.round_trip_s, self._cfg.election_timeout_min_s)
        self._take_task(m)
        # The version held of this term: 0 while none is (after a heartbeat without one).
        held = self._task_version if self._task_term == self._term else 0
        ack = HeartbeatAck(self._term, self._id, True, held, m.sent_at)
        return [Envelope(m.sender, ack)]

    def _on_heartbeat_in_flight(self, m: Heartbeat) -> list[Envelope]:
        """A heartbeat of the hinted leader within half a round trip of the hint.

        It may have been on its way when the leader died (injected latency, jitter
        and reordering delay messages, not the transport's liveliness), so it is
        no proof of life: restoring the lease would make this node ignore the
        survivors' polls for a whole election_timeout_min_s. Its task state is
        valid (its term's leader wrote it) and is kept. A live leader's answer to
        a poll comes a full round trip after the poll, after this window, and
        refutes a false hint as before.
        """
        self._take_task(m)
        return []

    def _take_task(self, m: Heartbeat) -> None:
        """Replace the register with a current-term leader's newer stamp.

        A heartbeat of version 0 carries no task: proof of life only. The acoustic
        frame protocol sends one while a follower has not yet put the leader's plan
        back together from its fragments (`agents.comms.plan_codec`); the follower
        keeps its register, and its acknowledgement says it holds no version of
        this term yet.
        """
        if m.task_version == 0:
            return
        if (m.task_term, m.task_version) > (self._task_term, self._task_version):
            self._task = m.task
            self._task_term = m.task_term
            self._task_version = m.task_version

    def _on_heartbeat_ack(self, m: HeartbeatAck, now: float) -> list[Envelope]:
        if m.term > self._term:
            self._become_follower(m.term, None, now)
            return []
        if self._role != LEADER or m.term != self._term or not m.ok:
            return []
        if m.task_version > self._task_version or m.sent_at > now:
            self.rejected["ack_from_future"] += 1  # a version or a heartbeat never sent
            return []
        if m.sent_at > self._last_ack.get(m.sender, _NEVER):
            self._last_ack[m.sender] = m.sent_at
        if m.sent_at > self._rtt_sampled.get(m.sender, _NEVER):  # once per heartbeat
            self._rtt_sampled[m.sender] = m.sent_at
            sample = now - m.sent_at
            old = self._rtt.get(m.sender)
            # TCP's smoothing (RFC 6298, alpha = 1/8) over the newest acks only.
            self._rtt[m.sender] = sample if old is None else old + (sample - old) / 8.0
        if m.task_version > self._acked.get(m.sender, 0):
            self._acked[m.sender] = m.task_version
        return []


def _invalid(m: Message) -> str | None:
    """Why a message cannot come from an honest node, or None."""
    if not 0 <= m.term < MAX_TERM:
        return "term_out_of_range"
    if isinstance(m, Heartbeat):
        honest = m.task_term == m.term and m.leader_id == m.sender and m.round_trip_s >= 0.0
        # Version 0 names no task: a heartbeat that brings none (see `_take_task`).
        stamp_ok = 0 < m.task_version < MAX_TERM or (m.task_version == 0 and m.task is None)
        return None if honest and stamp_ok else "heartbeat_stamp"
    if isinstance(m, (VoteRequest, PreVoteRequest)):
        honest = 0 <= m.task_term < m.term and 0 <= m.task_version < MAX_TERM
        return None if honest else "request_stamp"
    if isinstance(m, HeartbeatAck) and not 0 <= m.task_version < MAX_TERM:
        return "ack_stamp"
    return None
