"""The live world node as the ocean: one acoustic medium between the AUV processes.

Each AUV node hands the world every frame its modem starts (`swarm.live.modem_link`),
with the start its MAC planned. The world puts it on the water of one
`world.acoustic_medium.AcousticMedium`, from the true positions of the vehicles
whose modems are on, when its first sound enters the water: the planned start
plus the profile's transmit delay. Each arrival is judged `hold_s` after it ends
on the world's clock, so that every frame that started before its end has been put
on the water first, as the medium requires, and a frame the medium delivers goes
to that receiver then, and only then.

Why a hold. A process does not act at the instant it planned: an AUV node's timer
fires late when the machine is busy, and the frame crosses Zenoh, each by a few
milliseconds of wall time, which at `--speed` 10 is tenths of a sim second, more
than a TDMA guard. Stamping a frame with the world's clock on arrival would turn
that lateness into collisions the water never made. So a frame enters the water
at its planned start, as a real modem's would, provided it comes within `hold_s`
of it (earlier or later: the two clocks differ by the Zenoh hop); beyond that it
is taken at the nearest edge of the window (counted: `late_handover`), which
keeps every frame that could overlap an arrival on the water before that arrival
is judged.
This is `swarm.net.acoustic.AcousticLayer`'s split (modems in the AUVs, the medium
here) across processes, with the same counters per receiver and the same
observer hook ("tx" and "rx" info dicts) for a viewer.

Time is the world's: `TickClock` is the sim time of the last tick extrapolated by
the wall clock at the launch's speed, never past the next tick, so arrivals happen
at their physical times at `--speed`, and never ahead of the integration.

No Zenoh here: the world node passes in the clock, a scheduler and where a
delivered frame goes, so this is testable without a bus.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Mapping
from typing import Any

from agents.comms import Frame
from swarm.live.modem_link import Cancellable
from swarm.net.acoustic import count_fate, rx_info
from world.acoustic_medium import AcousticMedium, Arrival
from world.modems import ModemProfile

Positions = Callable[[], Mapping[int, tuple[float, float]]]
Schedule = Callable[[float, Callable[[], None]], Cancellable]  # at world sim time t, call fn
DeliverFrame = Callable[[int, Frame], None]  # (receiver, frame)
Observer = Callable[[str, dict[str, Any]], None]

FOREIGN_ID = 255  # the medium's id of a modem not of the swarm (frame senders stop at 254)
EARLY_S = 1e-6  # sim seconds: a timer this close to its time counts as at it
HOLD_WALL_S = 0.05  # wall seconds a frame may come late (or early) and still start as planned
PRUNE_EVERY = 64  # resolved arrivals between two prunes of the medium's memory


class TickClock:
    """The world's sim time between ticks: the last tick's time plus the wall time since,
    at `speed`, capped at the next tick; monotonic non-decreasing."""

    def __init__(self, speed: float, dt: float) -> None:
        self.speed = speed
        self.dt = dt
        self._base_t = 0.0
        self._base_mono = time.monotonic()
        self._last = 0.0

    def tick(self, t: float) -> None:
        """The world publishes tick time `t` now."""
        self._base_t = t
        self._base_mono = time.monotonic()

    def now(self) -> float:
        ahead = min(self.dt, (time.monotonic() - self._base_mono) * self.speed)
        t = self._base_t + max(0.0, ahead)
        if t > self._last:
            self._last = t
        return self._last


class Ocean:
    """The medium, the frames in flight and their receivers, on the world's clock."""

    def __init__(
        self,
        medium: AcousticMedium,
        profile: ModemProfile,
        positions: Positions,
        clock: Callable[[], float],
        schedule: Schedule,
        deliver: DeliverFrame,
        hold_s: float = 0.0,
    ) -> None:
        """`hold_s` (sim seconds; the node passes HOLD_WALL_S times its speed): how far from
        its planned start a frame may be handed over and still start then."""
        self.hold_s = hold_s
        self.medium = medium
        self.profile = profile
        self.positions = positions
        self.clock = clock
        self.schedule = schedule
        self.deliver = deliver
        self.observers: list[Observer] = []
        self.rx_stats: dict[int, Counter[str]] = {}
        self.stats: Counter[str] = Counter()
        self.busy_s = 0.0  # the union of frames on the water, for utilisation
        self._busy_until = -math.inf
        self._pending: dict[int, tuple[Arrival, Cancellable | None]] = {}  # seq -> arrival
        self._seq = 0
        self._resolved = 0
        self._closed = False

    # --- a frame enters the water -------------------------------------------------------
    def transmit(self, src: int, frame: Frame, planned: float) -> None:
        """`src` hands over `frame` as its modem starts it at `planned` (its clock): it enters
        the water the transmit delay later (within the hold window of now, and never before
        `src`'s previous frame has left its modem)."""
        if self._closed:
            return
        where = self.positions()
        if src not in where:
            self.stats["tx_from_off"] += 1  # failed or gone: its modem is off
            return
        now = self.clock()
        start = planned
        if not now - self.hold_s <= planned <= now + self.hold_s:
            self.stats["late_handover" if planned < now else "early_handover"] += 1
            start = min(max(planned, now - self.hold_s), now + self.hold_s)
        t0 = max(start + self.profile.tx_delay_s, self.medium.busy_until(src))
        self._put(src, frame, t0, where)

    def inject(self, src: int, xy: tuple[float, float], frame: Frame) -> bool:
        """A frame from a modem that is not the swarm's, `src` at `xy`: it enters the water
        now (after the transmit delay), unless that modem is still sending its previous one
        (refused and counted, `foreign_busy`: one frame at a time, so it cannot flood the
        water faster than sound leaves it)."""
        if self._closed:
            return False
        t0 = self.clock() + self.profile.tx_delay_s
        if t0 < self.medium.busy_until(src):
            self.stats["foreign_busy"] += 1
            return False
        where = dict(self.positions())
        where[src] = xy
        self.stats["foreign_frames"] += 1
        self._put(src, frame, t0, where)
        return True

    def _put(
        self, src: int, frame: Frame, t0: float, where: Mapping[int, tuple[float, float]]
    ) -> None:
        """`frame` of `src` on the water from `t0`, heard from the positions `where`."""
        arrivals = self.medium.transmit(src, t0, frame.payload_bytes, where)
        airtime = self.medium.airtime_s(frame.payload_bytes)
        self._note_busy(t0, t0 + airtime)
        self.stats["frames"] += 1
        heard = set()
        for a in arrivals:
            heard.add(a.dst)
            self._seq += 1
            seq = self._seq
            self._pending[seq] = (a, None)
            due = a.t_end + self.hold_s
            self._pending[seq] = (a, self.schedule(due, lambda s=seq, f=frame: self._due(s, f)))
        for dst in frame.dsts:
            if dst not in heard and dst in where:  # on, but beyond the modem's range
                self.rx_stats.setdefault(dst, Counter())["lost_range"] += 1
        if self.observers:
            self._tell(
                "tx",
                {
                    "src": src,
                    "t": t0,
                    "airtime_s": airtime,
                    "xy": where.get(src),
                    "bytes": self.profile.header_bytes + frame.payload_bytes,
                    "key": frame.key,
                },
            )

    # --- an arrival ends ----------------------------------------------------------------
    def _due(self, seq: int, frame: Frame) -> None:
        entry = self._pending.get(seq)
        if entry is None or self._closed:
            return
        arrival = entry[0]
        due = arrival.t_end + self.hold_s
        if self.clock() < due - EARLY_S:  # the timer fired early, or the world lags
            self._pending[seq] = (arrival, self.schedule(due, lambda: self._due(seq, frame)))
            return
        del self._pending[seq]
        self._resolve(arrival, frame)

    def _resolve(self, arrival: Arrival, frame: Frame) -> None:
        fate = self.medium.resolve(arrival)
        if count_fate(self.rx_stats, frame, fate) and fate.delivered:
            self.deliver(arrival.dst, frame)
        if self.observers:
            self._tell("rx", rx_info(frame, fate, arrival.dst in frame.dsts))
        self._resolved += 1
        if self._resolved % PRUNE_EVERY == 0:
            self._prune()

    def _prune(self) -> None:
        """Forget what ended before every arrival still to be judged began."""
        starts = [a.t_start for a, _ in self._pending.values()]
        self.medium.prune(min(starts) if starts else self.clock())

    # --- bookkeeping --------------------------------------------------------------------
    def _note_busy(self, start: float, end: float) -> None:
        if start >= self._busy_until:
            self.busy_s += end - start
        elif end > self._busy_until:
            self.busy_s += end - self._busy_until
        self._busy_until = max(self._busy_until, end)

    def _tell(self, kind: str, info: dict[str, Any]) -> None:
        for observe in list(self.observers):
            try:
                observe(kind, info)
            except Exception:  # noqa: BLE001 - a viewer never decides what the water does
                self.observers.remove(observe)
                self.stats["observer_error"] += 1

    def in_flight(self) -> int:
        """Arrivals still to be judged."""
        return len(self._pending)

    def close(self) -> None:
        """The mission is over: what is still in flight is never judged."""
        self._closed = True
        for _, handle in self._pending.values():
            if handle is not None:
                handle.cancel()
        self._pending.clear()
