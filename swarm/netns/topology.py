"""The hosts of a swarm in network namespaces: their names, links and addresses (pure).

Every host (a router, the world, each AUV, an outsider) is a network namespace of its
own with one link, `eth0`, the end of a veth pair whose other end sits on a bridge in
one more namespace, the switch. Nothing of it is in the namespace the harness runs in:
no link, no address, no route, so its traffic cannot leave the namespaces it made, and
cutting a host's switch port (`ip link set ... down` in the switch) is a real
partition that the kernel enforces.

Every name starts with PREFIX and the swarm's tag, so what a run left behind is known
by its name alone. Linux caps a link's name at 15 characters (IFNAMSIZ - 1); the
switch ports are `p<tag><index>`, and inside a host the link is always `eth0`.
The subnet is 10.X.Y.0/24 from the tag's first two bytes: private, and only ever
assigned inside the namespaces.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from typing import Any

PREFIX = "swn"  # every namespace this project makes starts with "swn-"
TAG_HEX = 6  # hex digits of a tag: 16 million swarms before two can share a name
HOST_LINK = "eth0"  # the host's end of its veth pair, inside its namespace
BRIDGE = "br0"  # the bridge, inside the switch namespace
IFNAMSIZ = 15  # the longest link name Linux takes


@dataclass(frozen=True)
class Host:
    """One host: its namespace, its switch port and its address."""

    name: str  # "router1", "world", "auv3", "outsider"
    netns: str  # the namespace: swn-<tag>-<name>
    port: str  # its veth end on the switch's bridge
    address: str  # its IPv4 address on eth0, inside its namespace


@dataclass(frozen=True)
class Topology:
    """A swarm's hosts on one switch."""

    tag: str
    hosts: tuple[Host, ...]
    prefix_len: int = 24

    @property
    def switch(self) -> str:
        """The namespace that holds the bridge and every host's switch port."""
        return f"{PREFIX}-{self.tag}-switch"

    @property
    def namespaces(self) -> tuple[str, ...]:
        return (*(h.netns for h in self.hosts), self.switch)

    @property
    def routers(self) -> tuple[Host, ...]:
        return tuple(h for h in self.hosts if h.name.startswith("router"))

    @property
    def auvs(self) -> tuple[Host, ...]:
        return tuple(h for h in self.hosts if h.name.startswith("auv"))

    def host(self, name: str) -> Host:
        for h in self.hosts:
            if h.name == name:
                return h
        raise KeyError(f"no host {name!r} in swarm {self.tag}: {', '.join(self.names())}")

    def names(self) -> list[str]:
        return [h.name for h in self.hosts]

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Topology:
        """The topology `to_json` wrote (a swarm's state file)."""
        hosts = tuple(Host(h["name"], h["netns"], h["port"], h["address"]) for h in data["hosts"])
        return cls(check_tag(data["tag"]), hosts)

    def to_json(self) -> dict[str, object]:
        return {
            "tag": self.tag,
            "switch": self.switch,
            "hosts": [
                {"name": h.name, "netns": h.netns, "port": h.port, "address": h.address}
                for h in self.hosts
            ],
        }


def new_tag() -> str:
    """A fresh random tag, so that two runs on one machine never share a name."""
    return secrets.token_hex(TAG_HEX // 2)


def check_tag(tag: str) -> str:
    """The tag, if it is TAG_HEX lowercase hex digits; ValueError otherwise."""
    if len(tag) != TAG_HEX or any(c not in "0123456789abcdef" for c in tag):
        raise ValueError(f"a tag is {TAG_HEX} lowercase hex digits, not {tag!r}")
    return tag


def make_topology(
    tag: str, routers: int = 1, auvs: int = 5, world: bool = True, outsider: bool = False
) -> Topology:
    """Routers first, then the world, the AUVs (auv1..auvN) and an outsider if asked."""
    check_tag(tag)
    if routers < 0 or auvs < 0:
        raise ValueError("routers and auvs are counts: 0 or more")
    names = [f"router{i}" for i in range(1, routers + 1)]
    names += ["world"] if world else []
    names += [f"auv{i}" for i in range(1, auvs + 1)]
    names += ["outsider"] if outsider else []
    if len(names) > 250:
        raise ValueError(f"{len(names)} hosts: one /24 holds 250 here")
    x, y = int(tag[0:2], 16), int(tag[2:4], 16)
    hosts = tuple(
        Host(name, f"{PREFIX}-{tag}-{name}", f"p{tag}{i:02x}", f"10.{x}.{y}.{i + 1}")
        for i, name in enumerate(names)
    )
    for h in hosts:
        assert len(h.port) <= IFNAMSIZ, h.port
    return Topology(tag, hosts)
