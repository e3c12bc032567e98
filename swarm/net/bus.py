"""The bus interface every node talks through, and the key space.

Two implementations: `swarm.net.membus` (in-memory, virtual clock, deterministic)
and `swarm.net.zenohbus` (Eclipse Zenoh). A node publishes bytes on a key and
subscribes handlers to key expressions; it never learns which bus it is on.
Key expressions follow Zenoh's syntax: `*` matches one chunk, `**` any number.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

Handler = Callable[[str, bytes], None]

WORLD_ID = 0  # node id of the world; AUVs are 1..N


class Bus(Protocol):
    node_id: int

    def publish(self, key: str, payload: bytes) -> None: ...

    def subscribe(self, key_expr: str, handler: Handler) -> None: ...


class Keys:
    """The key space of one swarm (see DESIGN.md): `auv/<swarm>/...`."""

    def __init__(self, swarm: str) -> None:
        if not swarm or any(c in swarm for c in "/*?#$ "):
            raise ValueError(f"invalid swarm id {swarm!r}: use letters, digits, '-' or '_'")
        self.swarm = swarm
        self.root = f"auv/{swarm}"

    def tick(self) -> str:
        return f"{self.root}/world/tick"

    def obs(self, auv: int | str) -> str:
        return f"{self.root}/world/obs/{auv}"

    def cmd(self, auv: int | str) -> str:
        return f"{self.root}/auv/{auv}/cmd"

    def state(self, auv: int | str) -> str:
        return f"{self.root}/auv/{auv}/state"

    def plan(self, auv: int | str) -> str:
        return f"{self.root}/auv/{auv}/plan"

    def raft(self, to: int | str, sender: int | str) -> str:
        return f"{self.root}/raft/{to}/{sender}"

    def frame(self, sender: int | str) -> str:
        """An AUV's (or the surface node's) frame of the acoustic protocol, heard by the AUVs."""
        return f"{self.root}/frame/{sender}"

    def ocean_tx(self, auv: int | str) -> str:
        """An AUV's acoustic frames, each handed to the world (the ocean) as it starts."""
        return f"{self.root}/ocean/tx/{auv}"

    def ocean_rx(self, auv: int | str) -> str:
        """The frames the world's medium delivered to this AUV's modem."""
        return f"{self.root}/ocean/rx/{auv}"

    def alive(self, node: int | str) -> str:
        return f"{self.root}/alive/{node}"

    def control(self, what: str) -> str:
        return f"{self.root}/control/{what}"

    def all(self) -> str:
        return f"{self.root}/**"


def key_matches(expr: str, key: str) -> bool:
    """Zenoh-style matching of a key against an expression with `*` and `**`."""
    return _match(expr.split("/"), key.split("/"))


def _match(e: list[str], k: list[str]) -> bool:
    if not e:
        return not k
    head = e[0]
    if head == "**":
        return any(_match(e[1:], k[i:]) for i in range(len(k) + 1))
    if not k:
        return False
    if head == "*" or head == k[0]:
        return _match(e[1:], k[1:])
    return False
