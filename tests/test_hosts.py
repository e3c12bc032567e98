"""The hosts: what an AUV's host lets through from the bus to its agent."""

from __future__ import annotations

from agents.auv import AuvAgent
from agents.consensus import Heartbeat
from agents.messages import AuvState, Command
from swarm.mission.hosts import AuvHost
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import agent_params
from swarm.net.bus import Keys
from swarm.net.codec import Codec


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
