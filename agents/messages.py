"""Messages between the world and the AUVs, and among AUVs.

These are the only way information moves: the world tells each AUV what it
senses (`Observation`), an AUV answers with a `Command`, and AUVs share what
Assumption 4 of the paper lets them share (`AuvState`: own pose, role, and the
target as they see it). Consensus messages live in agents.consensus.messages.

All are frozen dataclasses with plain annotated fields so that swarm.net.codec can
encode and validate them generically (see that module).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True)
class Contact:
    """One object the sonar reports: a dynamic obstacle, a failed AUV's hull or the target."""

    kind: str  # "obstacle" | "hull" (id = the failed AUV's id) | "target"
    id: int
    x: float
    y: float
    vx: float
    vy: float
    radius: float  # inflated body radius (m)


@dataclass(frozen=True)
class Observation:
    """World -> one AUV, each tick: its own navigation fix and what it senses."""

    KIND: ClassVar[str] = "obs"
    tick: int
    t: float
    x: float
    y: float
    phi: float
    v: float
    w: float
    contacts: tuple[Contact, ...] = ()
    # Target fix from an external tracker (mothership / USBL), if one is due this tick.
    target_fix: tuple[float, float, float] | None = None  # (t, x, y)
    failed: bool = False  # the vehicle has failed (scenario failure): it no longer steers
    # Sonar returns off the static map (sensing.static_map = "sonar"): one point per beam
    # that met an obstacle within range, in the cell it met.
    static_hits: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Command:
    """AUV -> world: speed and turn rate to hold from this tick on."""

    KIND: ClassVar[str] = "cmd"
    tick: int
    v: float
    w: float


@dataclass(frozen=True)
class AuvState:
    """AUV -> all: pose, role, and the target estimate it holds (paper Assumption 4)."""

    KIND: ClassVar[str] = "state"
    t: float
    x: float
    y: float
    phi: float
    v: float
    role: str = "follower"
    term: int = 0
    leader: int = -1  # -1 when unknown
    target: tuple[float, float, float, float, float] | None = None  # (t, x, y, vx, vy)
    goal: tuple[float, float] | None = None  # where it is heading now


@dataclass(frozen=True)
class PlanView:
    """AUV -> world (viewer only): what the planner considered this cycle."""

    KIND: ClassVar[str] = "plan"
    t: float
    chosen: tuple[tuple[float, float], ...] = ()
    guidance: tuple[tuple[float, float], ...] = ()
    mode: str = ""
    trap: bool = False
    goal: tuple[float, float] | None = None
