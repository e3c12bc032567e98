"""The live acoustic plumbing without Zenoh: node modems (`swarm.live.modem_link`) handing
frames to the world's ocean (`swarm.live.ocean`), which judges and delivers them, on one
virtual clock; the same with the frame protocol's one key, and a foreign modem's frames;
and the checks the world makes of a frame's key."""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import time
from collections.abc import Callable

import numpy as np
import pytest

from agents.comms import Frame
from swarm.live.modem_link import ModemLink
from swarm.live.ocean import FOREIGN_ID, Ocean, TickClock
from swarm.live.world_node import _peer_key_of
from swarm.mission.comms import CommsSection, make_modem
from swarm.net.bus import Keys
from world.acoustic_medium import AcousticMedium
from world.modems import Water

KEYS = Keys("s1")
IDS = [1, 2, 3]


class Handle:
    def __init__(self) -> None:
        self.cancelled = False

    def cancel(self) -> None:
        self.cancelled = True


class VirtualTime:
    """One clock and one event queue for every node and the ocean (what the loops do live)."""

    def __init__(self) -> None:
        self.t = 0.0
        self._q: list[tuple[float, int, Handle, Callable[[], None]]] = []
        self._n = itertools.count()

    def now(self) -> float:
        return self.t

    def schedule(self, t: float, fn: Callable[[], None]) -> Handle:
        h = Handle()
        heapq.heappush(self._q, (t, next(self._n), h, fn))
        return h

    def run(self, until: float) -> None:
        while self._q and self._q[0][0] <= until:
            t, _, h, fn = heapq.heappop(self._q)
            self.t = max(self.t, t)
            if not h.cancelled:
                fn()
        self.t = max(self.t, until)


class Swarm:
    """Three AUV nodes' modem links and one ocean, joined as the live nodes join them."""

    def __init__(
        self,
        mac: str,
        positions: dict[int, tuple[float, float]],
        hold_s: float = 0.0,
        frames: bool = False,
    ):
        self.time = VirtualTime()
        self.frames = frames
        self.comms = CommsSection(modem="unet-1024", mac=mac, water=Water(fading="none"))
        profile = self.comms.profile()
        rng = np.random.default_rng(1)
        self.positions = dict(positions)
        self.ocean = Ocean(
            AcousticMedium(profile, self.comms.water, rng),
            profile,
            lambda: self.positions,
            self.time.now,
            self.time.schedule,
            self._to_node,
            hold_s=hold_s,
        )
        self.got: list[tuple[float, int, int, str, bytes]] = []  # (t, dst, src, key, payload)
        self.links = {a: self._link(a) for a in IDS}

    def _link(self, a: int) -> ModemLink:
        profile = self.comms.profile()
        modem = make_modem(self.comms, a, IDS, 1, profile.airtime_s)
        return ModemLink(
            a,
            IDS,
            KEYS,
            modem,
            self.time.now,
            self.time.schedule,
            lambda frame, planned: self.ocean.transmit(a, frame, planned),
            lambda src, key, payload: self.got.append((self.time.t, a, src, key, payload)),
            frames=self.frames,
        )

    def _to_node(self, dst: int, f: Frame) -> None:
        # the world's OceanRx carries what the receiver's Frame needs
        self.links[dst].receive(Frame(f.src, f.msg_id, f.index, f.count, f.key, (dst,), f.chunk))


NEAR = {1: (0.0, 0.0), 2: (300.0, 0.0), 3: (0.0, 450.0)}


def test_a_message_of_many_frames_crosses_whole_to_every_other_auv_at_its_arrival() -> None:
    sw = Swarm("tdma", NEAR)
    payload = bytes(range(200))  # 4 frames of unet-1024's 56-byte payload
    sw.links[1].offer(KEYS.state(1), payload)
    sw.time.run(200.0)
    assert sorted((dst, src, key, p) for _, dst, src, key, p in sw.got) == [
        (2, 1, KEYS.state(1), payload),
        (3, 1, KEYS.state(1), payload),
    ]
    c1, c2 = sw.links[1].counters(), sw.links[2].counters()
    assert c1["frames_sent"] == 4 and c1["offered_bytes"] == 200 and c1["payload_bytes_sent"] == 200
    assert c1["deferred_frames"] >= 3  # one frame a slot: the rest wait for later cycles
    assert c2["frames_received"] == 4 and c2["messages_received"] == 1
    assert sw.ocean.rx_stats[2]["frames_delivered"] == 4
    # the last frame reached AUV3 (450 m) later than AUV2 (300 m), by the sound's travel
    t2, t3 = (t for t, dst, *_ in sorted(sw.got, key=lambda g: g[1]))
    assert t3 - t2 == pytest.approx(150.0 / sw.comms.water.sound_speed(), abs=1e-9)
    assert sw.ocean.in_flight() == 0


def test_what_goes_by_water_and_to_whom() -> None:
    link = Swarm("none", NEAR).links[2]
    assert link.carries(KEYS.state(2)) and link.carries(KEYS.raft("all", 2))
    assert link.carries(KEYS.raft(3, 2)) and not link.carries(KEYS.raft(2, 3))
    assert not link.carries(KEYS.cmd(2)) and not link.carries(KEYS.plan(2))
    assert link.world_copy(KEYS.state(2)) and link.world_copy(KEYS.raft("all", 2))
    assert not link.world_copy(KEYS.raft(3, 2))  # the world never listened to unicasts
    assert link.dsts(KEYS.state(2)) == (1, 3) and link.dsts(KEYS.raft(3, 2)) == (3,)
    link.offer(KEYS.raft(9, 2), b"x")  # no such AUV: nothing is queued
    assert link.counters()["no_destination"] == 1 and len(link.modem) == 0


def test_with_frames_only_the_frame_key_goes_by_water_to_every_other_auv() -> None:
    link = Swarm("tdma", NEAR, frames=True).links[2]
    assert link.carries(KEYS.frame(2)) and not link.carries(KEYS.frame(3))
    assert not link.carries(KEYS.state(2)) and not link.carries(KEYS.raft("all", 2))
    assert not link.carries(KEYS.raft(3, 2))  # votes and acks ride in the frame
    assert not link.world_copy(KEYS.state(2)) and not link.world_copy(KEYS.frame(2))
    assert link.dsts(KEYS.frame(2)) == (1, 3)


def test_a_frame_that_missed_its_slot_is_superseded_by_the_next() -> None:
    sw = Swarm("tdma", NEAR, frames=True)
    slot = sw.comms.slot_s(sw.comms.profile())
    cycle = 3 * slot
    link = sw.links[2]  # its slot is the second of each cycle
    sw.time.run(slot + 0.7)  # too late in its slot for a frame to fit: deferred a cycle
    link.offer(KEYS.frame(2), b"old" * 10)
    assert link.counters()["deferred_frames"] == 1
    sw.time.run(cycle + slot - 0.1)  # the next frame, just before the next slot
    link.offer(KEYS.frame(2), b"new" * 10)
    sw.time.run(2 * cycle)
    assert sorted((dst, p) for _, dst, _, _, p in sw.got) == [(1, b"new" * 10), (3, b"new" * 10)]
    c = link.counters()
    assert c["frames_superseded"] == 1 and c["frames_sent"] == 1


def test_a_foreign_modems_frame_reaches_every_auv_and_it_sends_one_at_a_time() -> None:
    sw = Swarm("tdma", NEAR, frames=True)
    sw.time.run(5.0)
    frame = Frame(FOREIGN_ID, 1, 0, 1, KEYS.frame(2), tuple(IDS), b"forged")
    assert sw.ocean.inject(FOREIGN_ID, (100.0, 100.0), frame)
    again = Frame(FOREIGN_ID, 2, 0, 1, KEYS.frame(2), tuple(IDS), b"flood")
    assert not sw.ocean.inject(FOREIGN_ID, (100.0, 100.0), again)  # still on the water
    sw.time.run(30.0)
    assert sorted((dst, src, key, p) for _, dst, src, key, p in sw.got) == [
        (a, FOREIGN_ID, KEYS.frame(2), b"forged") for a in IDS
    ]
    assert sw.ocean.stats["foreign_frames"] == 1 and sw.ocean.stats["foreign_busy"] == 1
    assert FOREIGN_ID not in sw.positions  # it is in the water only while it sends
    assert sw.ocean.inject(FOREIGN_ID, (100.0, 100.0), again)  # done: it may send again


def test_a_unicast_reaches_only_its_addressee() -> None:
    sw = Swarm("none", NEAR)
    sw.links[2].offer(KEYS.raft(3, 2), b"vote")
    sw.time.run(30.0)
    assert [(dst, src, p) for _, dst, src, _, p in sw.got] == [(3, 2, b"vote")]
    assert 1 not in sw.ocean.rx_stats  # AUV1 heard it, but it was not addressed there


def test_two_auvs_sending_at_once_collide_at_the_third_and_tdma_keeps_them_apart() -> None:
    # 1 and 2 the same distance from 3: both frames overlap there entirely
    where = {1: (-300.0, 0.0), 2: (300.0, 0.0), 3: (0.0, 0.0)}
    sw = Swarm("none", where)
    sw.links[1].offer(KEYS.state(1), b"a" * 40)
    sw.links[2].offer(KEYS.state(2), b"b" * 40)
    sw.time.run(30.0)
    assert sw.ocean.rx_stats[3]["lost_collision"] == 2
    assert not [g for g in sw.got if g[1] == 3]
    sw = Swarm("tdma", where)
    sw.links[1].offer(KEYS.state(1), b"a" * 40)
    sw.links[2].offer(KEYS.state(2), b"b" * 40)
    sw.time.run(60.0)
    assert sorted(src for _, dst, src, _, _ in sw.got if dst == 3) == [1, 2]


def test_range_and_an_off_modem_are_counted() -> None:
    sw = Swarm("none", {1: (0.0, 0.0), 2: (100.0, 0.0), 3: (5000.0, 0.0)})
    sw.links[1].offer(KEYS.state(1), b"hi")
    sw.time.run(30.0)
    assert sw.ocean.rx_stats[3]["lost_range"] == 1 and [g[1] for g in sw.got] == [2]
    del sw.positions[2]  # failed, or its process died: its modem is off
    sw.links[2].offer(KEYS.state(2), b"gone")
    sw.time.run(60.0)
    assert sw.ocean.stats["tx_from_off"] == 1


def test_a_frame_handed_over_late_starts_when_planned_within_the_hold() -> None:
    sw = Swarm("none", NEAR, hold_s=0.5)
    frame = Frame(1, 1, 0, 1, KEYS.state(1), (2, 3), b"x")
    sw.time.t = 10.0
    sw.ocean.transmit(1, frame, planned=9.8)  # 0.2 s late: within the hold
    assert sw.ocean.medium.busy_until(1) == pytest.approx(
        9.8 + sw.comms.profile().tx_delay_s + sw.ocean.medium.airtime_s(1)
    )
    sw.ocean.transmit(1, Frame(1, 2, 0, 1, KEYS.state(1), (2, 3), b"y"), planned=1.0)
    assert sw.ocean.stats["late_handover"] == 1  # far too late: taken at the window's edge
    # nothing is judged before its end plus the hold, so a late frame still interferes
    sw.time.run(10.3)
    assert not sw.got
    sw.time.run(30.0)
    assert sorted(g[1] for g in sw.got) == [2, 2, 3, 3]


def test_observers_see_each_transmission_and_each_reception() -> None:
    sw = Swarm("none", NEAR)
    seen: list[tuple[str, dict]] = []
    sw.ocean.observers.append(lambda kind, info: seen.append((kind, info)))
    sw.links[1].offer(KEYS.state(1), b"hello")
    sw.time.run(30.0)
    assert [k for k, _ in seen] == ["tx", "rx", "rx"]
    tx = seen[0][1]
    assert tx["src"] == 1 and tx["xy"] == NEAR[1] and tx["key"] == KEYS.state(1)
    assert {i["dst"] for k, i in seen if k == "rx"} == {2, 3}
    assert all(i["delivered"] and i["cause"] is None for k, i in seen if k == "rx")


def test_a_closed_link_and_ocean_send_and_deliver_nothing() -> None:
    sw = Swarm("tdma", NEAR)
    sw.links[3].offer(KEYS.state(3), b"later")  # AUV3's slot is the third of the cycle
    sw.links[3].close()
    sw.links[1].offer(KEYS.state(1), b"now")
    sw.ocean.close()
    sw.time.run(100.0)
    assert not sw.got and sw.links[3].counters()["frames_sent"] == 0


def test_the_tick_clock_runs_with_the_wall_and_never_past_the_next_tick() -> None:
    clock = TickClock(speed=1e6, dt=0.1)
    clock.tick(5.0)
    t = clock.now()
    assert 5.0 <= t <= 5.1
    assert clock.now() >= t  # monotonic
    time.sleep(0.001)
    assert clock.now() == pytest.approx(5.1)  # capped at the next tick
    slow = TickClock(speed=1e-9, dt=0.1)
    slow.tick(5.0)
    slow.now()
    slow.tick(4.0)  # a tick behind the clock never turns it back
    assert slow.now() == pytest.approx(5.0)


def test_the_world_takes_a_frame_only_on_a_key_of_the_senders_own_peer_traffic() -> None:
    assert _peer_key_of(KEYS, 2, KEYS.state(2), (1, 3))
    assert _peer_key_of(KEYS, 2, KEYS.raft("all", 2), (1, 3))
    assert _peer_key_of(KEYS, 2, KEYS.raft(3, 2), (3,))
    assert not _peer_key_of(KEYS, 2, KEYS.raft(3, 2), (1, 3))  # a unicast to two AUVs
    assert not _peer_key_of(KEYS, 2, KEYS.state(3), (1, 3))  # speaking for AUV3
    assert not _peer_key_of(KEYS, 2, KEYS.cmd(2), (1,))
    assert not _peer_key_of(KEYS, 2, KEYS.frame(2), (1, 3))  # the messages protocol has none
    # with the frame protocol, only the sender's own frame key
    assert _peer_key_of(KEYS, 2, KEYS.frame(2), (1, 3), frames=True)
    assert not _peer_key_of(KEYS, 2, KEYS.frame(3), (1, 3), frames=True)
    assert not _peer_key_of(KEYS, 2, KEYS.state(2), (1, 3), frames=True)
    assert not _peer_key_of(KEYS, 2, KEYS.raft(3, 2), (3,), frames=True)


def test_status_joins_each_modems_counters_with_the_worlds_receptions() -> None:
    from swarm.net.messages import CommsCounts, Count, NodeStatus, WorldStatus
    from swarm.ops.status_view import build_status, format_status

    def node(comms: dict[str, int]) -> NodeStatus:
        mine = tuple(Count(k, v) for k, v in comms.items())
        return NodeStatus(1, 100.0, "follower", 1, 2, 0.0, True, None, (), comms=mine)

    nodes = {
        1: node({"frames_sent": 4, "offered_bytes": 1000, "payload_bytes_sent": 200}),
        2: node({"frames_sent": 2, "queue_overflow_frames": 7, "liveliness_ignored": 1}),
    }
    world = WorldStatus(
        *(9, 100.0, 1000, 1.0, True, 0.0, (0.0, 0.0), None, False, ""),
        comms_modem="unet-1024",
        comms_mac="tdma",
        comms_busy_s=25.0,
        comms_medium=(Count("delivered", 5), Count("collision", 1)),
        comms_rx=(CommsCounts(2, (Count("frames_delivered", 4), Count("lost_collision", 1))),),
    )
    s = build_status({"swarm": "s1", "ids": [1, 2]}, nodes, world, {0, 1, 2})
    one, two = s["nodes"]["1"]["comms"], s["nodes"]["2"]["comms"]
    assert one["offered_bps"] == 80.0 and one["carried_bps"] == 16.0  # over 100 s
    assert two["frames_delivered"] == 4 and two["frames_lost_collision"] == 1
    assert two["queue_overflow_frames"] == 7 and two["liveliness_ignored"] == 1
    c = s["comms"]
    assert (c["modem"], c["mac"], c["utilisation"]) == ("unet-1024", "tdma", 0.25)
    assert c["medium"] == {"delivered": 5, "collision": 1} and c["total"]["frames_sent"] == 6
    text = format_status(s)
    assert "comms   unet-1024 tdma  utilisation 25.0 %" in text
    assert "tx 2 frames (overflow 7" in text and "lost hd 0 coll 1" in text
    ideal = build_status(
        {"swarm": "s1", "ids": [1]},
        {},
        WorldStatus(9, 1.0, 10, 1.0, True, 0.0, (0.0, 0.0), None, False, ""),
        {0},
    )
    assert "comms" not in ideal and "comms" not in ideal["nodes"]["1"]
    nodes[1] = node({"frames_sent": 4, "frames_composed": 5, "frames_heard": 17})
    framed = build_status(
        {"swarm": "s1", "ids": [1, 2]},
        nodes,
        dataclasses.replace(world, comms_protocol="frames"),
        {0, 1, 2},
    )
    assert framed["comms"]["protocol"] == "frames"
    assert framed["nodes"]["1"]["comms"]["frames_heard"] == 17
    text = format_status(framed)
    assert "comms   unet-1024 tdma frames  utilisation 25.0 %" in text
    assert "carried  frames composed 5, heard 17" in text
    assert "frames composed" not in text.split("AUV2")[1]  # no such counters: not shown
