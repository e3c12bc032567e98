"""The command-line flags of the live nodes, apart from the nodes themselves.

Building the `swarm` parser needs these for every subcommand that starts nodes
(node, launch, bench), so they live here with argparse alone: `swarm --help`
and `swarm status` must not pay for numpy and the scenario loader.
"""

from __future__ import annotations

import argparse

from swarm.live.options import RAFT_STATE_MODES


def add_node_options(p: argparse.ArgumentParser, methods: list[str]) -> None:
    """Options shared by `swarm node world`, `swarm node auv` (and passed on by launch)."""
    p.add_argument("scenario", help="scenario file, e.g. configs/table1.toml")
    p.add_argument(
        "--key-file",
        default=None,
        metavar="PATH",
        help="the swarm's 32-byte key (64 hex digits, mode 0600): every message is tagged"
        " and checked with it; `swarm launch` makes one per swarm. Without it, $SWARM_KEY (64 hex"
        " digits) is used; without either, messages are not authenticated (warned at start)",
    )
    p.add_argument(
        "--zenoh-auth",
        action="store_true",
        help="also authenticate Zenoh transports with a user and password derived from the"
        " swarm's key, so sessions without it cannot even join the mesh (the multi-host"
        " layout; every node and the `swarm router` need it); needs the key",
    )
    p.add_argument(
        "--tls",
        default=None,
        metavar="DIR",
        help="encrypt every Zenoh link with mutual TLS: DIR holds ca.pem, cert.pem and key.pem"
        " (one host's directory from `swarm tls`); every --listen/--connect endpoint must then be"
        " tls/HOST:PORT, and only holders of the swarm CA's certificates get a link",
    )
    p.add_argument("--method", choices=methods, default=None, help="hunting method")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    p.add_argument(
        "--speed", type=float, default=1.0, help="sim seconds per wall second (default 1)"
    )
    p.add_argument("--swarm", required=True, help="swarm id: namespaces every key")
    p.add_argument(
        "--listen", action="append", default=[], metavar="EP", help="Zenoh endpoint to listen on"
    )
    p.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="EP",
        help="Zenoh endpoint to connect to (a peer or a `swarm router`); repeatable",
    )
    p.add_argument(
        "--mode",
        choices=["peer", "client"],
        default=None,
        help="Zenoh mode (default: peer when --listen is given, else client: a node that"
        " listens nowhere is reached through the router it connects to)",
    )
    add_fault_options(p)
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. consensus.heartbeat_s=0.05 (TOML value syntax)",
    )
    p.add_argument("--parent-fd", type=int, default=None, help=argparse.SUPPRESS)


def add_fault_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--latency", type=float, default=None, metavar="MS", help="one-way delay (ms)")
    p.add_argument("--jitter", type=float, default=None, metavar="MS", help="delay jitter (ms)")
    p.add_argument("--loss", type=float, default=None, metavar="P", help="loss probability")
    p.add_argument(
        "--partition",
        default=None,
        metavar="GROUPS",
        help='start partitioned, e.g. "1,2|3,4,5"',
    )


def add_raft_state_option(p: argparse.ArgumentParser) -> None:
    """`--raft-state`: how AUV nodes persist Raft's hard state (shared by node, launch, bench)."""
    p.add_argument(
        "--raft-state",
        choices=RAFT_STATE_MODES,
        default="fsync",
        help="fsync (default): AUV nodes write term, vote and task register to their state"
        " file, synced, before sending what depends on them, so a restarted AUV keeps its"
        " vote; off: keep them in memory only, which is unsafe across restarts and is there"
        " to measure what persisting costs",
    )
