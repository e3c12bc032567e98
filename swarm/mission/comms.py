"""The `[comms]` table: which modem the AUVs talk through, their MAC, and the water.

`comms.modem = "ideal"` (the default) is today's links: every AUV hears every
other at once, at any range, with unlimited bandwidth, and only the `[network]`
faults apply. Any other name is a modem profile of `world.modems.PROFILES`; each
of its fields can be overridden here (`--set comms.bit_rate_bps=500`), and the
water's parameters sit in `[comms.water]`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from agents.comms import MAC_NAMES, ModemTx, make_mac, tdma_guard_s, tdma_slot_s, wire
from agents.comms.link import SURFACE_ID, FrameLink
from swarm.mission.frame_host import FrameSchedule
from swarm.net.acoustic import AcousticLayer, Positions
from world.acoustic_medium import AcousticMedium
from world.modems import PROFILES, ModemProfile, Water
from world.params import param
from world.random_stream import uniforms

Airtime = Callable[[int], float]

IDEAL = "ideal"
PROTOCOLS = ("auto", "frames", "messages")
_PROFILE_HELP = {f.name: f.metadata.get("help", "") for f in dataclasses.fields(ModemProfile)}


def _keep(name: str) -> str:
    """An override's help: the profile field's own, and what leaving it unset means."""
    return f"{_PROFILE_HELP[name]} (unset: the modem profile's value)"


# The profile fields a scenario may override, in the profile's order.
OVERRIDABLE = (
    "centre_khz",
    "band_khz",
    "bit_rate_bps",
    "source_level_db",
    "header_bytes",
    "preamble_s",
    "max_frame_bytes",
    "modulation",
    "detection_threshold_db",
    "max_range_m",
    "tx_delay_s",
    "queue_frames",
)


@dataclass(frozen=True)
class CommsSection:
    modem: str = param(
        IDEAL,
        choices=(IDEAL, *PROFILES),
        help="how AUVs talk to each other: 'ideal' (every AUV hears every other at once, at"
        " any range, unlimited bandwidth; only [network] faults apply) or an acoustic modem"
        " profile (world.modems), whose frames cross a shared medium with delay, noise,"
        " fading, half duplex and collisions",
    )
    mac: str = param(
        "none",
        choices=MAC_NAMES,
        help="medium access of each AUV's modem (acoustic modems only): 'none' sends when"
        " ready, 'aloha' after a random backoff, 'tdma' in the AUV's own slot of a cycle in"
        " id order",
    )
    aloha_backoff_s: float = param(
        2.0, min=0.0, max=600.0, unit="s", help="ALOHA: the backoff is uniform in [0, this)"
    )
    tdma_slot_s: float = param(
        0.0,
        min=0.0,
        max=3600.0,
        unit="s",
        help="TDMA slot length; 0 = transmit delay + the largest frame's airtime + a guard of"
        " max_range_m over the speed of sound",
    )
    centre_khz: float | None = param(
        None, min=0.1, max=1000.0, unit="kHz", help=_keep("centre_khz")
    )
    band_khz: float | None = param(None, min=0.01, max=1000.0, unit="kHz", help=_keep("band_khz"))
    bit_rate_bps: float | None = param(
        None, min=1.0, max=1e7, unit="bit/s", help=_keep("bit_rate_bps")
    )
    source_level_db: float | None = param(
        None, min=0.0, max=300.0, unit="dB re 1 uPa", help=_keep("source_level_db")
    )
    header_bytes: int | None = param(None, min=0, max=4096, unit="B", help=_keep("header_bytes"))
    preamble_s: float | None = param(None, min=0.0, max=60.0, unit="s", help=_keep("preamble_s"))
    max_frame_bytes: int | None = param(
        None, min=1, max=65536, unit="B", help=_keep("max_frame_bytes")
    )
    modulation: str | None = param(None, choices=("fsk", "psk"), help=_keep("modulation"))
    detection_threshold_db: float | None = param(
        None, min=-50.0, max=100.0, unit="dB", help=_keep("detection_threshold_db")
    )
    max_range_m: float | None = param(None, min=1.0, max=1e6, unit="m", help=_keep("max_range_m"))
    tx_delay_s: float | None = param(None, min=0.0, max=60.0, unit="s", help=_keep("tx_delay_s"))
    queue_frames: int | None = param(None, min=1, max=100000, help=_keep("queue_frames"))
    guard_range_m: float = param(
        0.0,
        min=0.0,
        max=1e6,
        unit="m",
        help="TDMA: the largest distance between two nodes that a slot's quiet tail waits"
        " for sound to cross; 0 = the lesser of the modem's max_range_m and the chart's"
        " diagonal (no two nodes of the mission are farther apart), set when the scenario"
        " loads; a CommsSection used alone takes max_range_m",
    )
    protocol: str = param(
        "auto",
        choices=PROTOCOLS,
        help="what the AUVs say to each other: 'frames' (the acoustic protocol: one small"
        " authenticated binary frame per AUV per cycle, consensus timed in cycles;"
        " agents.comms.link), 'messages' (the LAN's msgpack messages, each through the"
        " modem: the channel study's baseline) or 'auto': frames over an acoustic modem,"
        " messages on the ideal links",
    )
    election_cycles_min: float = param(
        2.0,
        min=1.05,
        max=50.0,
        help="frames: the lower end of the election timeout, in cycles; also the lease and"
        " the CheckQuorum window, so it must outlast one lost acknowledgement (our choice)",
    )
    election_cycles_max: float = param(
        3.0,
        min=2.05,
        max=60.0,
        help="frames: the upper end (exclusive) of the election timeout, in cycles; at least"
        " election_cycles_min + 1, as a timeout ends on the AUV's own slot (one a cycle)",
    )
    surface_fix: bool = param(
        True,
        help="frames: the external target fix (sensing.target_fix_period_s) comes from a"
        " surface node in its own slot of the same channel, heard only when its frame"
        " arrives; false: no fix crosses the water, and the hunt relies on the sonar"
        " contacts the AUVs share in their frames",
    )
    surface_x: float | None = param(
        None,
        min=0.0,
        max=6553.0,
        unit="m",
        help="frames: the surface node's x (unset: the map's centre)",
    )
    surface_y: float | None = param(
        None,
        min=0.0,
        max=6553.0,
        unit="m",
        help="frames: the surface node's y (unset: the map's centre)",
    )
    water: Water = field(default_factory=Water)

    @property
    def acoustic(self) -> bool:
        return self.modem != IDEAL

    @property
    def frames(self) -> bool:
        """Whether the AUVs speak the acoustic frame protocol."""
        return self.protocol == "frames" or (self.protocol == "auto" and self.acoustic)

    def profile(self) -> ModemProfile:
        """The modem profile with this table's overrides (acoustic modems only)."""
        if not self.acoustic:
            raise ValueError("the ideal modem has no profile")
        base = PROFILES[self.modem]
        changes = {k: getattr(self, k) for k in OVERRIDABLE if getattr(self, k) is not None}
        return dataclasses.replace(base, **changes) if changes else base

    def slot_s(self, profile: ModemProfile) -> float:
        """The TDMA slot: `tdma_slot_s`, or transmit delay + longest airtime + guard."""
        if self.tdma_slot_s > 0:
            return self.tdma_slot_s
        return tdma_slot_s(
            longest_airtime_s(profile),
            profile.tx_delay_s,
            self.guard_m(profile),
            self.water.sound_speed(),
        )

    def guard_m(self, profile: ModemProfile) -> float:
        """The range a TDMA slot's guard covers: `guard_range_m`, else the modem's range."""
        return self.guard_range_m if self.guard_range_m > 0 else profile.max_range_m

    def guard_s(self, profile: ModemProfile) -> float:
        """A TDMA slot's quiet tail: sound's time over `guard_m`."""
        return tdma_guard_s(self.guard_m(profile), self.water.sound_speed())

    def check(self) -> tuple[str, str] | None:
        """The first problem as (key, what is wrong), or None; for the scenario loader."""
        if self.protocol == "frames" and not self.acoustic:
            return (
                "comms.protocol",
                "frames are paced by an acoustic modem's cycle; choose comms.modem too",
            )
        if not self.election_cycles_min + 1.0 <= self.election_cycles_max:
            return (
                "comms.election_cycles_max",
                f"expected at least election_cycles_min + 1 ({self.election_cycles_min + 1:g}):"
                " a timeout ends on the AUV's own slot, one cycle apart",
            )
        if not self.acoustic:
            return None
        try:
            profile = self.profile()
            profile.validate()
        except ValueError as e:
            name, _, what = str(e).partition(": ")
            if name in OVERRIDABLE and what:  # "field: what is wrong" names the key
                return f"comms.{name}", what
            return "comms", str(e)
        floor = wire.HEADER_BYTES + wire.STATE_BYTES + wire.TAG_BYTES
        if self.frames and profile.max_payload_bytes < floor:
            return (
                "comms.max_frame_bytes",
                f"a frame of the protocol needs {floor} B of payload (header, state, tag);"
                f" this modem carries {profile.max_payload_bytes} B",
            )
        if self.mac == "tdma" and self.tdma_slot_s > 0:
            need = profile.tx_delay_s + longest_airtime_s(profile) + self.guard_s(profile)
            if self.tdma_slot_s < need - 1e-9:
                return (
                    "comms.tdma_slot_s",
                    f"{self.tdma_slot_s:g} s is shorter than one largest frame: transmit"
                    f" delay + airtime + guard = {need:.3f} s",
                )
        return None


def longest_airtime_s(profile: ModemProfile) -> float:
    """The airtime of the largest frame (preamble, header and the most payload)."""
    return profile.airtime_s(profile.max_payload_bytes)


def cycle_s(comms: CommsSection, n_auvs: int) -> float:
    """One TDMA cycle (every AUV's slot once), or nan when the MAC is not TDMA."""
    if not comms.acoustic or comms.mac != "tdma":
        return math.nan
    return comms.slot_s(comms.profile()) * n_auvs


def make_medium(comms: CommsSection, seed: int) -> AcousticMedium:
    """The water between the AUVs, with its own seeded stream (fading, frame errors)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xAC]))
    return AcousticMedium(comms.profile(), comms.water, rng)


def make_modem(
    comms: CommsSection, auv_id: int, auv_ids: Sequence[int], seed: int, medium_airtime: Airtime
) -> ModemTx:
    """AUV `auv_id`'s modem and MAC; its TDMA slot is its place among `auv_ids` (id order)."""
    profile = comms.profile()
    ids = sorted(auv_ids)
    draws = uniforms(np.random.default_rng(np.random.SeedSequence([seed, 0xAC, auv_id])))
    mac = make_mac(
        comms.mac,
        index=ids.index(auv_id),
        n_slots=len(ids),
        slot_s=comms.slot_s(profile),
        guard_s=comms.guard_s(profile),
        backoff_s=comms.aloha_backoff_s,
        draws=draws,
    )
    return ModemTx(
        auv_id,
        max_payload_bytes=profile.max_payload_bytes,
        header_bytes=profile.header_bytes,
        queue_frames=profile.queue_frames,
        airtime_s=medium_airtime,
        tx_delay_s=profile.tx_delay_s,
        mac=mac,
    )


def make_acoustic_layer(
    comms: CommsSection,
    auv_ids: Sequence[int],
    seed: int,
    positions: Positions,
    is_up: Callable[[int], bool],
) -> AcousticLayer:
    """Modems for `auv_ids` and one medium, for the in-process hub."""
    medium = make_medium(comms, seed)
    modems = {a: make_modem(comms, a, auv_ids, seed, medium.airtime_s) for a in auv_ids}
    return AcousticLayer(medium, modems, positions, is_up)


def frame_nodes(comms: CommsSection, auv_ids: Sequence[int], fix_period_s: float) -> list[int]:
    """Who owns a slot of the frame protocol's cycle: the AUVs, and the surface node
    when it relays a target fix."""
    ids = sorted(auv_ids)
    if comms.surface_fix and fix_period_s > 0:
        ids.append(SURFACE_ID)
    return ids


def surface_position(comms: CommsSection, width: float, height: float) -> tuple[float, float]:
    """Where the surface node floats: `comms.surface_x`/`surface_y`, by default the
    centre of a chart `width` x `height`."""
    x = comms.surface_x if comms.surface_x is not None else width / 2
    y = comms.surface_y if comms.surface_y is not None else height / 2
    return float(x), float(y)


def frame_cycle_s(comms: CommsSection, n_nodes: int) -> float:
    """One cycle of the frame protocol: every node's slot once (with any MAC: the frames
    are paced by it, and TDMA also places them in it)."""
    return comms.slot_s(comms.profile()) * n_nodes


def frame_schedule(comms: CommsSection, node_id: int, nodes: Sequence[int]) -> FrameSchedule:
    """Node `node_id`'s place in the cycle (its slot, in id order)."""
    ids = sorted(nodes)
    return FrameSchedule(ids.index(node_id), len(ids), comms.slot_s(comms.profile()))


def frame_key(swarm_id: str, swarm_key: bytes | None) -> bytes:
    """The key the frames' tags are made with: the swarm's own, or (no key configured)
    one derived from the swarm id, which then guards against corruption, not forgery."""
    if swarm_key is not None:
        return hashlib.sha256(b"auv-frame-key\0" + swarm_key).digest()
    return hashlib.sha256(b"auv-frame-open\0" + swarm_id.encode()).digest()


def make_frame_link(
    comms: CommsSection, auv_id: int, auv_ids: Sequence[int], key: bytes, n_nodes: int
) -> FrameLink:
    """AUV `auv_id`'s side of the frame protocol: frames of the modem's payload, and a
    replay window of one cycle (a frame older than that has been superseded)."""
    return FrameLink(
        auv_id,
        tuple(auv_ids),
        key,
        comms.profile().max_payload_bytes,
        max_age_s=frame_cycle_s(comms, n_nodes),
    )
