"""The hosts: what an AUV's host lets through from the bus to its agent."""

from __future__ import annotations

import pytest

from agents.auv import AuvAgent
from agents.consensus import Heartbeat
from agents.messages import AuvState, Command
from swarm.mission.hosts import AuvHost
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import agent_params
from swarm.net.bus import Keys
from swarm.net.codec import Codec, DecodeCache


class SilentBus:
    node_id = 2

    def publish(self, key: str, payload: bytes) -> None:
        pass

    def subscribe(self, key_expr: str, handler) -> None:
        pass


def host() -> AuvHost:
    loaded = load_scenario(CONFIGS / "table1.toml")
    agent = AuvAgent(agent_params(loaded.config, 2, "proposed", 1, False), loaded.chart)
    return AuvHost(agent, SilentBus(), Codec("s1"), Keys("s1"), lambda: 50.0)


def test_host_takes_peer_messages_only_from_the_sender_their_key_and_body_name():
    h = host()
    codec = Codec("s1")
    state = AuvState(1.0, 10.0, 20.0, 0.0, 1.0)
    heard = []
    h.agent.on_message = lambda sender, msg, now: heard.append((sender, type(msg).__name__)) or []

    def deliver(key: str, msg, sender: int) -> None:
        h._on_peer_msg(key, codec.encode(msg, sender, 1))

    deliver("auv/s1/auv/3/state", state, 3)  # taken
    deliver("auv/s1/raft/all/3", Heartbeat(1, 3, 3, 0, 0, None), 3)  # taken
    deliver("auv/s1/auv/3/state", state, 4)  # the key names another sender
    deliver("auv/s1/auv/03/state", state, 3)  # not an id as a sender writes it
    deliver("auv/s1/raft/all/3", Heartbeat(1, 4, 4, 0, 0, None), 3)  # the body names another
    deliver("auv/s1/auv/3/state", Command(1, 0.0, 0.0), 3)  # not a kind AUVs send each other
    deliver("auv/s1/auv/2/state", state, 2)  # its own: ignored, not counted
    assert heard == [(3, "AuvState"), (3, "Heartbeat")]
    assert h.drops["mismatched"] == 4


def _hosts(count: int, codec_of) -> list[AuvHost]:
    loaded = load_scenario(CONFIGS / "table1.toml")
    out = []
    for aid in range(2, 2 + count):
        agent = AuvAgent(agent_params(loaded.config, aid, "proposed", 1, False), loaded.chart)
        out.append(AuvHost(agent, SilentBus(), codec_of(), Keys("s1"), lambda: 50.0))
    return out


def _deliveries() -> list[tuple[str, bytes]]:
    codec = Codec("s1")
    state = AuvState(1.0, 10.0, 20.0, 0.0, 1.0, target=(1.0, 40.0, 50.0, 0.5, 0.0))
    return [
        ("auv/s1/auv/3/state", codec.encode(state, 3, 1)),
        ("auv/s1/raft/all/3", codec.encode(Heartbeat(1, 3, 3, 0, 0, None), 3, 2)),
        ("auv/s1/auv/3/state", codec.encode(state, 4, 3)),  # the key names another sender
        ("auv/s1/raft/all/3", codec.encode(Heartbeat(1, 4, 4, 0, 0, None), 3, 4)),
        ("auv/s1/auv/3/state", codec.encode(Command(1, 0.0, 0.0), 3, 5)),  # not a peer kind
        ("auv/s1/auv/2/state", codec.encode(state, 2, 6)),  # host 2's own
        ("auv/s1/auv/3/state", b"\x93garbage"),  # malformed
        ("auv/s1/auv/3/state", Codec("other").encode(state, 3, 7)),  # a foreign swarm
    ]


def _seen(hosts: list[AuvHost]) -> list:
    return [
        (
            dict(h.drops),
            dict(h.codec.dropped),
            {k: (m, t) for k, (m, t) in h.agent.neighbours.items()},
            h.agent.raft.term,
            h.agent.raft.leader_id,
            h.agent.track.estimate(),
        )
        for h in hosts
    ]


@pytest.mark.parametrize("shared_cache", [True, False])
def test_one_delivery_to_many_hosts_does_what_each_host_would(shared_cache: bool):
    """Decoded and checked once, counted and handed over per host, as one by one (and
    one by one indeed where the codecs share no cache)."""

    def group() -> list[AuvHost]:
        cache = DecodeCache() if shared_cache else None
        return _hosts(4, lambda: Codec("s1", cache=cache))

    one_by_one, at_once = group(), group()
    for key, payload in _deliveries():
        for h in one_by_one:
            h._on_peer_msg(key, payload)
        AuvHost.peer_msg_to_many(key, payload, [h._on_peer_msg for h in at_once])
    assert _seen(at_once) == _seen(one_by_one)
    assert sum(h.drops["mismatched"] for h in at_once) == 3 * 3  # the named sender ignores its own
    assert sum(h.codec.dropped_total for h in at_once) == 2 * 4
    assert at_once[0].agent.neighbours  # the states did arrive
