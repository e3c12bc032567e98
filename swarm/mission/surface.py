"""The surface node: the external target fix as one more transmission on the AUVs' channel.

On the ideal links the world's target fix (`sensing.target_fix_period_s`, a USBL
or mothership tracker) reaches every AUV with its observation, for free. Over
water it cannot: the tracker is a buoy with a modem, and its fix is a frame like
any AUV's, in its own slot of the same cycle, heard by those AUVs whose modem
decodes it. `SurfaceNode` keeps the newest fix the tracker made and, at each of
its slots, composes the frame that carries it (the AUV frame layout, sender
`SURFACE_ID`, the buoy's position as its state and the fix as its target).
"""

from __future__ import annotations

from agents.comms import wire
from agents.comms.link import MAX_TARGET_AGE_S, SURFACE_ID
from swarm.mission.frame_host import FrameSchedule

_EPS = 1e-9


class SurfaceNode:
    """A moored buoy that relays the tracker's newest target fix once per cycle."""

    def __init__(
        self, x: float, y: float, key: bytes, schedule: FrameSchedule, lead_s: float
    ) -> None:
        self.x, self.y = x, y
        self.key = key
        self.schedule = schedule
        self.lead_s = lead_s
        self.fix: tuple[float, float, float] | None = None  # (t, x, y), the newest
        self._next_slot = schedule.next_at(0.0)
        self.frames_sent = 0

    def note_fix(self, fix: tuple[float, float, float] | None) -> None:
        """The tracker's fix of this tick, if it made one."""
        if fix is not None:
            self.fix = fix

    @property
    def next_due(self) -> float:
        return self._next_slot - self.lead_s

    def frame_if_due(self, now: float) -> bytes | None:
        """The frame for the slot at hand when it is time to hand it to the modem."""
        if now < self.next_due - _EPS:
            return None
        while self._next_slot - self.lead_s <= now + _EPS:
            self._next_slot = self.schedule.next_at(self._next_slot + self.schedule.slot_s)
        fix = self.fix
        if fix is None or now - fix[0] > MAX_TARGET_AGE_S:
            return None
        t, fx, fy = fix
        fx, fy = min(max(fx, 0.0), wire.POS_MAX), min(max(fy, 0.0), wire.POS_MAX)
        frame = wire.AcousticFrame(
            sender=SURFACE_ID,
            stamp=now,
            state=wire.StateField(self.x, self.y, 0.0, 0.0, 0, -1, "follower"),
            target=wire.TargetField(min(t, now), fx, fy, 0.0, 0.0),
            items=(),
        )
        self.frames_sent += 1
        return wire.encode_frame(frame, self.key)
