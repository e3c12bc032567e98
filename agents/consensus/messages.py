"""Wire messages of the consensus layer (Raft election and heartbeats).

Every message carries the sender's `term` and `sender` id, as Raft's RPCs do:
terms order everything, so a receiver can adopt a newer term or ignore a
stale message without knowing anything else. Log consistency is reduced to
one register, the task state, stamped (task_term, task_version); candidates
advertise that stamp instead of (lastLogTerm, lastLogIndex).

Frozen dataclasses with codec-friendly annotations only: the swarm codec
encodes and validates them from these annotations.

Leases. A heartbeat carries the leader's clock reading when it was sent
(`sent_at`) and the follower's acknowledgement echoes it, so the leader dates
each acknowledgement by when the heartbeat left, not when the ack came back.
A follower refuses votes for election_timeout_min_s after it *heard* that
heartbeat, which is no earlier than it was sent, so the leader's own lease
(majority-acknowledged send time + election_timeout_min_s) always ends before
any voter of that majority can help elect someone else.

Round trips. The same echo gives the leader each follower's round trip; it
sends the one within which a majority answers (`round_trip_s`) in every
heartbeat, so that when
its liveliness token vanishes the followers space their ranked polls by a
round trip of the links they actually have (see `RaftNode.peer_lost`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from agents.task import TaskState


@dataclass(frozen=True, slots=True)
class PreVoteRequest:
    """'Would you vote for me at `term`?' (Raft thesis 9.6); `term` is the sender's term + 1.

    Receiving one never changes the receiver's term or vote, so a node that
    rejoins after a partition cannot depose a healthy leader by asking.
    """

    KIND: ClassVar[str] = "raft.prevote"
    term: int
    sender: int
    task_term: int
    task_version: int


@dataclass(frozen=True, slots=True)
class PreVoteResponse:
    """Answer to a PreVoteRequest; `term` is the responder's current term.

    `prevote_term` echoes the term asked about, so a pre-candidate counts only
    answers to its current poll.
    """

    KIND: ClassVar[str] = "raft.prevote_resp"
    term: int
    sender: int
    granted: bool
    prevote_term: int


@dataclass(frozen=True, slots=True)
class VoteRequest:
    """RequestVote: a candidate at `term` with its task-register stamp."""

    KIND: ClassVar[str] = "raft.vote"
    term: int
    sender: int
    task_term: int
    task_version: int


@dataclass(frozen=True, slots=True)
class VoteResponse:
    """Vote granted or refused; `term` is the voter's term after handling the request."""

    KIND: ClassVar[str] = "raft.vote_resp"
    term: int
    sender: int
    granted: bool


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """The leader's periodic message carrying the whole replicated task register.

    The task state is small, so it travels in full every time: a follower that
    missed any number of heartbeats is repaired by the next one.
    """

    KIND: ClassVar[str] = "raft.heartbeat"
    term: int
    sender: int
    leader_id: int
    task_term: int
    task_version: int
    task: TaskState | None
    sent_at: float = 0.0  # the leader's clock when sent; echoed by the ack (leases)
    round_trip_s: float = 0.0  # round trip within which a majority answers (hint ranks)


@dataclass(frozen=True, slots=True)
class HeartbeatAck:
    """A follower's answer; ok=False (with its newer term) tells a stale leader to step down."""

    KIND: ClassVar[str] = "raft.heartbeat_ack"
    term: int
    sender: int
    ok: bool
    task_version: int
    sent_at: float = 0.0  # the acknowledged heartbeat's `sent_at`


@dataclass(frozen=True, slots=True)
class HardState:
    """What a node must keep across a restart: etcd's HardState plus the task register.

    `RaftNode.hard_state` gives it and `RaftNode(..., hard_state=...)` restores it.
    A host writes it to stable storage whenever it changes, before it sends the
    answers of the same call: a vote, a pre-vote grant or an acknowledgement
    promises something about this state, and a restarted node must keep the
    promise. (Requests and heartbeats promise nothing and may leave first.)
    Not a wire message (not in `Message`); its KIND names it in a state file.
    """

    KIND: ClassVar[str] = "raft.hard_state"
    term: int = 0
    voted_for: int | None = None
    task_term: int = 0
    task_version: int = 0
    task: TaskState | None = None


Message = PreVoteRequest | PreVoteResponse | VoteRequest | VoteResponse | Heartbeat | HeartbeatAck

# The answers: promises their receiver counts (a pre-vote grant, a vote, an acknowledgement
# of the task). A host sends them only once the hard state they promise is on disk;
# requests and heartbeats promise nothing and may leave before it.
ANSWERS: tuple[type, ...] = (PreVoteResponse, VoteResponse, HeartbeatAck)

__all__ = [
    "HardState",
    "Heartbeat",
    "HeartbeatAck",
    "Message",
    "PreVoteRequest",
    "PreVoteResponse",
    "VoteRequest",
    "VoteResponse",
]
