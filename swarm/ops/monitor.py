"""What the launcher hears on the bus: world and node status, the result, operator requests.

The launcher joins the swarm's mesh itself, listening on its own endpoint, to
show a live status line, to hear restart requests from `swarm restart` and to
replay fault changes (`swarm netem`) to restarted nodes. Operator requests are
sent more than once; each is acted on once, by its nonce.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from swarm.net.auth import SwarmAuth
from swarm.net.authcodec import make_codec
from swarm.net.bus import Keys
from swarm.net.faults import FaultModel
from swarm.net.messages import (
    OPERATOR_ID,
    MissionResult,
    Netem,
    NodeStatus,
    RestartRequest,
    WorldStatus,
    apply_netem,
    describe_netem,
    result_key,
    status_key,
    world_status_key,
)
from swarm.net.zenohbus import ZenohBus, open_session


@dataclass
class View:
    """What the launcher knows of the swarm from the bus."""

    world: WorldStatus | None = None
    nodes: dict[int, NodeStatus] = field(default_factory=dict)
    result: MissionResult | None = None
    netem: list[tuple[int, bytes]] = field(default_factory=list)  # (nonce, payload) in order
    restarts: list[int] = field(default_factory=list)
    seen_nonces: set[int] = field(default_factory=set)


class Monitor:
    """Fills a `View` from the bus; tells fault changes and new leaders through `on_event`."""

    def __init__(
        self,
        keys: Keys,
        ids: list[int],
        view: View,
        on_event: Callable[[str], None],
        auth: SwarmAuth | None = None,
    ) -> None:
        self.keys = keys
        self.ids = ids
        self.view = view
        self.on_event = on_event
        self.codec = make_codec(keys.swarm, auth)
        self.session: Any = None
        self.bus: ZenohBus | None = None
        self._last_leader: tuple[int, int] | None = None

    def attach(self, listen: str, loop: asyncio.AbstractEventLoop) -> None:
        """Join the mesh on the launcher's endpoint (the others connect to it)."""
        self.session = open_session([listen], [])
        self.bus = ZenohBus(self.session, OPERATOR_ID, loop, None, keys=self.keys, token=False)
        k = self.keys
        self.bus.subscribe(world_status_key(k), self._on_world)
        self.bus.subscribe(status_key(k, "*"), self._on_node)
        self.bus.subscribe(result_key(k), self._on_result)
        self.bus.subscribe(k.control("restart"), self._on_restart)
        self.bus.subscribe(k.control("netem"), self._on_netem)
        self.bus.on_peer_up = self._on_peer_up

    def close(self) -> None:
        if self.bus is not None:
            self.bus.close()
        if self.session is not None:
            with contextlib.suppress(Exception):
                self.session.close()

    def _on_world(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is not None and isinstance(r.msg, WorldStatus):
            self.view.world = r.msg

    def _on_node(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is not None and isinstance(r.msg, NodeStatus) and key.endswith(f"/{r.sender}"):
            self.view.nodes[r.sender] = r.msg

    def _on_result(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is not None and isinstance(r.msg, MissionResult):
            self.view.result = r.msg

    def _on_restart(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None or not isinstance(r.msg, RestartRequest):
            return
        if r.msg.nonce in self.view.seen_nonces:
            return
        self.view.seen_nonces.add(r.msg.nonce)
        if r.msg.node in self.ids:
            self.view.restarts.append(r.msg.node)

    def _on_netem(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None or not isinstance(r.msg, Netem):
            return
        if r.msg.nonce in self.view.seen_nonces:
            return
        self.view.seen_nonces.add(r.msg.nonce)
        try:
            apply_netem(FaultModel(0), r.msg)  # only valid changes are worth replaying
        except (ValueError, TypeError):
            return
        self.view.netem.append((r.msg.nonce, payload))
        self.on_event(f"network faults changed: {describe_netem(r.msg)}")

    def _on_peer_up(self, peer: int) -> None:
        """Replay the fault changes so far to a node that (re)joined (others ignore repeats)."""
        for _, payload in self.view.netem:
            self.bus.publish(self.keys.control("netem"), payload)

    def live(self) -> int:
        """How many of the swarm's AUVs are on the bus."""
        return sum(1 for a in self.ids if a in self.bus.peers)

    def leader(self) -> tuple[int, int] | None:
        """(AUV, term) of the live AUV that says it leads, in the highest term."""
        best = None
        for aid, st in self.view.nodes.items():
            live_leader = aid in self.bus.peers and st.role == "leader"
            if live_leader and (best is None or st.term > best[1]):
                best = (aid, st.term)
        return best

    def note_leader(self) -> None:
        """Tell a change of leader as an event."""
        lead = self.leader()
        if lead is not None and lead != self._last_leader:
            self._last_leader = lead
            self.on_event(f"AUV{lead[0]} leads (term {lead[1]})")
