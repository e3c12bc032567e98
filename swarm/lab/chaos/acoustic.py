"""The acoustic channel of `swarm chaos --timings acoustic`: TDMA frames, sound's flight, loss.

Underwater, each AUV owns one slot of a TDMA cycle (slot order = id order)
and sends one frame per cycle, at the start of its slot. That frame carries
every consensus message the node produced since its last frame: votes and
acknowledgements ride in the voter's next frame, and a leader's heartbeat is
its own frame. Only the newest heartbeat of a node travels (an older pending
one, say the periodic one before a proposal, is replaced). A frame reaches
each other node after its airtime (the modem's transmit delay and the
longest frame's time on air) plus the sound's flight, distance / c, and each
receiver loses it or not with one draw (noise, fading, collisions), so all
messages of one frame share its fate at that receiver. A unicast message
rides in the same frame and is delivered to its addressee only. No
liveliness tokens cross the water: no peer_lost / peer_joined hints.

Heartbeats are re-dated to the frame's departure (`redate_heartbeats`):
`sent_at` is what a leader's lease counts from, and a follower's vote bar
starts when it hears the frame, which is after the frame left, so dating by
departure keeps `sent_at` <= the hearing time and the lease sound. Dating by
creation (up to one cycle earlier) would be sound too, but would cost a
leader up to half of its two-cycle lease.

Pieces, each testable alone (ns-3's UAN split): `AcousticChannel` (numbers
of the modem and the water, `departure` of a node's next frame, `flight_s`),
`Outbox` (one node's messages waiting for its frame) and `FrameRecord` (what
a run's optional log keeps of each frame).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from agents.consensus import Envelope, Heartbeat
from world.params import param

_EPS = 1e-9  # a time within this fraction of a cycle of a slot start is that slot start


@dataclass(frozen=True)
class AcousticChannel:
    """The TDMA channel the chaos cluster talks over (see the module doc)."""

    cycle_s: float = param(10.0, min=1e-3, unit="s", help="TDMA cycle: every AUV's slot once")
    slots: int = param(5, min=1, help="slots per cycle: one per AUV, in id order")
    frame_s: float = param(
        0.75,
        min=0.0,
        unit="s",
        help="from a slot's start to a frame's end leaving the modem (transmit delay + airtime)",
    )
    sound_speed_m_s: float = param(1500.0, min=1.0, unit="m/s", help="speed of sound")
    max_spread_m: float = param(
        2000.0,
        min=0.0,
        unit="m",
        help="node positions lie in a disc of a diameter drawn up to this, per schedule",
    )
    min_loss: float = param(0.0, min=0.0, max=1.0, help="frame loss per receiver drawn from here")
    max_loss: float = param(0.3, min=0.0, max=1.0, help="... to here (exclusive)")
    redate_heartbeats: bool = param(
        True, help="a heartbeat's sent_at is its frame's departure (else when it was made)"
    )

    def __post_init__(self) -> None:
        if not self.min_loss <= self.max_loss:
            raise ValueError(
                f"min_loss ({self.min_loss:g}) must not exceed max_loss ({self.max_loss:g})"
            )
        if self.frame_s + self.max_spread_m / self.sound_speed_m_s > self.slot_s * (1 + _EPS):
            raise ValueError(
                f"a slot of {self.slot_s:g} s cannot hold a frame of {self.frame_s:g} s plus"
                f" {self.max_spread_m:g} m of sound's flight"
            )

    @property
    def slot_s(self) -> float:
        return self.cycle_s / self.slots

    def slot_start(self, index: int, t: float) -> float:
        """The start of slot `index` in the cycle that contains t."""
        return math.floor(t / self.cycle_s + _EPS) * self.cycle_s + index * self.slot_s

    def departure(self, index: int, t: float, after: float = -math.inf) -> float:
        """When the frame of slot `index` that carries a message made at t leaves.

        The first start of that slot at or after t and strictly after `after`
        (the node's last frame): one frame per cycle.
        """
        c, off = self.cycle_s, index * self.slot_s
        k = math.ceil((t - off) / c - _EPS)
        if after > -math.inf:
            k = max(k, round((after - off) / c) + 1)
        return max(k * c + off, t)

    def flight_s(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        """The sound's travel time between two positions (m)."""
        return math.dist(a, b) / self.sound_speed_m_s

    def positions(self, rng: np.random.Generator) -> tuple[tuple[float, float], ...]:
        """Node positions: uniform in a disc of diameter uniform in [0, max_spread_m]."""
        r = 0.5 * self.max_spread_m * float(rng.uniform(0.0, 1.0))
        out = []
        for _ in range(self.slots):
            rho, phi = r * math.sqrt(float(rng.random())), 2 * math.pi * float(rng.random())
            out.append((rho * math.cos(phi), rho * math.sin(phi)))
        return tuple(out)


def unet_channel(members: int = 5, **changes: object) -> AcousticChannel:
    """The `unet-1024` modem's TDMA channel for `members` AUVs (`swarm.mission.comms`).

    The cycle is `CommsSection.slot_s` per AUV: transmit delay, the longest
    frame's airtime and a guard of the modem's range over c (about 10.4 s for 5).
    """
    from swarm.mission.comms import CommsSection, longest_airtime_s

    comms = CommsSection(modem="unet-1024", mac="tdma")
    profile = comms.profile()
    values: dict[str, object] = {
        "cycle_s": comms.slot_s(profile) * members,
        "slots": members,
        "frame_s": profile.tx_delay_s + longest_airtime_s(profile),
        "sound_speed_m_s": comms.water.sound_speed(),
        "max_spread_m": profile.max_range_m,
    }
    values.update(changes)
    return AcousticChannel(**values)


class Outbox:
    """One node's consensus messages waiting for its next frame, with when each was made.

    A heartbeat replaces the node's older pending heartbeat: the frame carries
    the newest one only (the highest version of the register).
    """

    __slots__ = ("pending",)

    def __init__(self) -> None:
        self.pending: list[tuple[float, Envelope]] = []

    def __bool__(self) -> bool:
        return bool(self.pending)

    def add(self, made_at: float, env: Envelope) -> None:
        if isinstance(env.msg, Heartbeat):
            self.pending = [p for p in self.pending if not isinstance(p[1].msg, Heartbeat)]
        self.pending.append((made_at, env))

    def clear(self) -> None:
        self.pending = []

    def take(self, departs_at: float, redate: bool) -> list[tuple[float, Envelope]]:
        """Empty the outbox into a frame leaving at `departs_at`.

        With `redate`, heartbeats are re-dated to the departure (never later
        than they leave: see the module doc).
        """
        frame, self.pending = self.pending, []
        if not redate:
            return frame
        return [
            (t, Envelope(e.to, dataclasses.replace(e.msg, sent_at=departs_at)))
            if isinstance(e.msg, Heartbeat)
            else (t, e)
            for t, e in frame
        ]


@dataclass(frozen=True)
class FrameRecord:
    """One frame, as a run's log keeps it: who sent it, when it left, what it carried
    (each envelope with when it was made) and when each receiver heard it."""

    src: int
    departs_at: float
    carried: tuple[tuple[float, Envelope], ...]
    heard: tuple[tuple[int, float], ...]


__all__ = ["AcousticChannel", "FrameRecord", "Outbox", "unet_channel"]
