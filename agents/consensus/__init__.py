"""Raft-style leader election replicating the swarm's task state (paper section 5.1), sans-IO.

See `agents.consensus.node` for the rules, the single-register simplification
and what happens when the majority is lost.
"""

from agents.consensus.config import ConsensusConfig
from agents.consensus.messages import (
    ANSWERS,
    HardState,
    Heartbeat,
    HeartbeatAck,
    Message,
    PreVoteRequest,
    PreVoteResponse,
    VoteRequest,
    VoteResponse,
)
from agents.consensus.node import CANDIDATE, FOLLOWER, LEADER, MAX_TERM, Envelope, RaftNode

__all__ = [
    "ANSWERS",
    "CANDIDATE",
    "FOLLOWER",
    "LEADER",
    "MAX_TERM",
    "ConsensusConfig",
    "Envelope",
    "HardState",
    "Heartbeat",
    "HeartbeatAck",
    "Message",
    "PreVoteRequest",
    "PreVoteResponse",
    "RaftNode",
    "VoteRequest",
    "VoteResponse",
]
