"""A swarm across hosts on one machine: each node in its own network namespace.

`topology` names the hosts, links and addresses (pure); `harness` makes them with
the `ip` tool, runs processes inside them, cuts and rejoins links, and removes
everything it made. `swarm hosts` is the command for people; the `netns` tests use
the harness directly.
"""

from swarm.netns.harness import Hosts, NetnsError, remove, swarms, sweep, unavailable
from swarm.netns.topology import Host, Topology, make_topology, new_tag

__all__ = [
    "Host",
    "Hosts",
    "NetnsError",
    "Topology",
    "make_topology",
    "new_tag",
    "remove",
    "swarms",
    "sweep",
    "unavailable",
]
