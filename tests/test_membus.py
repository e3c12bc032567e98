"""The in-memory bus: ordering on the virtual clock, key expressions, and faults per link."""

from __future__ import annotations

from swarm.net.bus import Keys, key_matches
from swarm.net.faults import FaultModel, LinkFaults
from swarm.net.membus import MemoryHub


def test_key_expressions():
    assert key_matches("auv/s/auv/*/state", "auv/s/auv/3/state")
    assert not key_matches("auv/s/auv/*/state", "auv/s/auv/3/cmd")
    assert key_matches("auv/s/**", "auv/s/raft/1/2")
    assert key_matches("auv/**/state", "auv/s/auv/1/state")
    assert not key_matches("auv/t/**", "auv/s/raft/1/2")


def test_delivery_order_follows_latency_then_publication():
    faults = FaultModel(1, LinkFaults(latency_s=0.5))
    hub = MemoryHub(faults)
    got = []
    b1, b2 = hub.bus(1), hub.bus(2)
    b2.subscribe("k/**", lambda k, p: got.append((hub.now, p)))
    b1.publish("k/a", b"1")
    hub.now = 0.2
    b1.publish("k/b", b"2")
    hub.run_until(0.6)
    assert got == [(0.5, b"1")]
    hub.run_until(1.0)
    assert got[1] == (0.7, b"2")


def test_world_links_are_exempt_from_network_faults_but_auv_links_are_not():
    faults = FaultModel(1, LinkFaults(loss=1.0))
    hub = MemoryHub(faults)
    got = {1: [], 2: []}
    hub.bus(1).subscribe("x", lambda k, p: got[1].append(p))
    hub.bus(2).subscribe("x", lambda k, p: got[2].append(p))
    hub.bus(0).publish("x", b"w")  # world -> both
    hub.bus(1).publish("x", b"a")  # AUV1 -> AUV2: lost
    hub.run_until(1.0)
    assert got == {1: [b"w"], 2: [b"w"]}


def test_crashed_node_neither_sends_nor_receives():
    faults = FaultModel(1, LinkFaults())
    hub = MemoryHub(faults)
    got = []
    hub.bus(2).subscribe("x", lambda k, p: got.append(p))
    faults.crash(1)
    hub.bus(1).publish("x", b"a")
    faults.crash(2)
    hub.bus(3).publish("x", b"b")
    hub.run_until(1.0)
    assert got == []


def test_keys_reject_bad_swarm_ids():
    import pytest

    with pytest.raises(ValueError):
        Keys("a/b")
    assert Keys("demo").state(3) == "auv/demo/auv/3/state"


def test_indexed_routing_finds_what_a_scan_of_every_subscription_finds():
    # The hub looks only at expressions whose literal prefix starts the key; a plain
    # scan of all subscriptions with key_matches must give the same receivers.
    import random

    rnd = random.Random(5)
    words = ["a", "b", "c", "*", "**"]
    exprs = ["/".join(rnd.choice(words) for _ in range(rnd.randint(1, 4))) for _ in range(60)]
    hub = MemoryHub()
    subs = [(rnd.randint(1, 8), e, lambda k, p: None) for e in exprs]
    for node, e, h in subs:
        hub.bus(node).subscribe(e, h)
    for _ in range(300):
        key = "/".join(rnd.choice("abc") for _ in range(rnd.randint(1, 5)))
        src = rnd.randint(1, 8)
        plain = sorted({n for n, e, _ in subs if n != src and key_matches(e, key)})
        assert hub._receivers(src, key) == plain, key
        # A node's handlers in the order it subscribed them.
        assert hub._handlers(src, key) == [
            h for n, e, h in subs if n == src and key_matches(e, key)
        ]


def test_a_broadcast_is_delivered_in_receiver_order_before_what_it_triggers():
    # One queue entry per broadcast: the order is still (time, publication, receiver).
    hub = MemoryHub(FaultModel(1, LinkFaults()))
    got = []
    for node in (2, 3, 4):
        hub.bus(node).subscribe("all", lambda k, p, n=node: got.append((n, p)))
    hub.bus(3).subscribe("reply", lambda k, p: got.append((3, p)))
    hub.bus(2).subscribe("all", lambda k, p: hub.bus(2).publish("reply", b"r"))
    hub.bus(1).publish("all", b"x")
    assert hub.pending == 3
    assert hub.run_until(0.0) == 4
    assert got == [(2, b"x"), (3, b"x"), (4, b"x"), (3, b"r")]


def test_common_delay_is_offered_only_when_every_link_delivers_once_after_it():
    # The hub skips `deliveries` per receiver when the fault model has a common delay;
    # that is right only if deliveries would give [now + delay] and draw nothing.
    simple = FaultModel(3, LinkFaults(latency_s=0.25))
    assert simple.common_delay() == 0.25
    before = simple._u()
    again = FaultModel(3, LinkFaults(latency_s=0.25))
    assert all(again.deliveries(s, d, 1.0) == [1.25] for s in (1, 2) for d in (3, 4))
    assert again._u() == before  # no random number was drawn
    for lf in (LinkFaults(loss=0.1), LinkFaults(jitter_s=0.1), LinkFaults(duplicate=0.1)):
        assert FaultModel(3, lf).common_delay() is None
    f = FaultModel(3, LinkFaults())
    f.crash(2)
    assert f.common_delay() is None
    f.restart(2)
    f.partition([[1], [2]])
    assert f.common_delay() is None
    f.heal()
    f.set_link(1, 2, LinkFaults(latency_s=1.0))
    assert f.common_delay() is None
    f.clear_links()
    assert f.common_delay() == 0.0


class _Receiver:
    """A node whose handler is a bound method, so that a fan-out can cover it."""

    def __init__(self, node: int, log: list) -> None:
        self.node, self.log = node, log

    def on(self, key: str, payload: bytes) -> None:
        self.log.append((self.node, key, payload))


def _hub_with_receivers(fan: bool, log: list, fanned: list) -> MemoryHub:
    hub = MemoryHub(FaultModel(3))
    hub.bus(0).subscribe("s/*", lambda k, p: log.append((0, k, p)))  # not covered
    for node in (1, 2, 3, 5):
        hub.bus(node).subscribe("s/*", _Receiver(node, log).on)
    hub.bus(4).subscribe("s/*", lambda k, p: log.append((4, k, p)))  # not covered
    hub.bus(6).subscribe("s/*", _Receiver(6, log).on)
    hub.bus(6).subscribe("s/**", _Receiver(6, log).on)  # two handlers: not covered

    def fan_out(key: str, payload: bytes, handlers: list) -> None:
        fanned.append([h.__self__.node for h in handlers])
        for h in handlers:
            h(key, payload)

    if fan:
        hub.add_fan_out(_Receiver.on, fan_out)
    return hub


def test_a_fan_out_delivers_what_the_handlers_would_in_the_same_order():
    logs, fans = [], []
    for fan in (False, True):
        log: list = []
        fanned: list = []
        hub = _hub_with_receivers(fan, log, fanned)
        hub.faults.crash(3)
        hub.bus(2).publish("s/a", b"1")  # to 0, 1, 4, 5, 6, 6 (3 is down: never queued)
        hub.bus(0).publish("s/b", b"2")  # to 1, 2, (3: dropped at delivery), 4, 5, 6, 6
        hub.run_until(1.0)
        logs.append(log)
        fans.append(fanned)
        stats = dict(hub.stats)
        assert stats["dropped_dst_down"] == 1 and stats["delivered"] == 10
    assert logs[0] == logs[1] and len(logs[0]) == 12
    assert fans == [[], [[1], [5], [1, 2], [5]]]  # runs of covered receivers, in order
