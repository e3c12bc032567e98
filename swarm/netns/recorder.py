"""Record the AUV nodes' statuses as JSON lines: who leads, in which term, seen from one host.

    python -m swarm.netns.recorder --swarm S --connect EP [--world] [--tls DIR] [--key-file K]

Started inside a host's namespace and connected to that host's own node, it keeps
hearing the node when the host is cut off from the switch (the traffic never leaves
the namespace), so a test sees the cut-off side of a partition too. Each status
that passes the swarm's message check becomes one line on stdout:

    {"at": 1234.5, "id": 3, "t": 52.1, "role": "leader", "term": 4, "leader": 3,
     "has_quorum": true}

With --world, connected to the world's host, it records the world's statuses
instead (id 0): where each vehicle is and how fast it goes, as the world integrates
it, so a test sees what a cut-off AUV's vehicle does:

    {"at": 1234.6, "id": 0, "t": 52.2, "poses": {"3": [x, y, v]}}

`at` is CLOCK_MONOTONIC, shared by every process of the machine; `t` the node's
clock (sim seconds). It stops on SIGTERM, SIGINT or the end of its parent.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from typing import Any

import zenoh

from swarm.live.common import swarm_key, tls_files
from swarm.net.auth import SwarmAuth
from swarm.net.authcodec import make_codec
from swarm.net.bus import WORLD_ID, Keys
from swarm.net.messages import NodeStatus, WorldStatus, status_key, world_status_key
from swarm.net.zenohbus import SessionError, open_session


def status_line(sender: int, msg: NodeStatus, at: float) -> dict[str, Any]:
    """What one status says about leadership."""
    return {
        "at": round(at, 4),
        "id": sender,
        "t": round(msg.t, 3),
        "role": msg.role,
        "term": msg.term,
        "leader": msg.leader,
        "has_quorum": msg.has_quorum,
    }


def world_line(msg: WorldStatus, at: float) -> dict[str, Any]:
    """Where each vehicle is and how fast it goes, as one world status says."""
    poses = {str(p.id): [round(p.x, 3), round(p.y, 3), round(p.v, 4)] for p in msg.poses}
    return {"at": round(at, 4), "id": WORLD_ID, "t": round(msg.t, 3), "poses": poses}


def _open_when_listening(
    connect: list[str], transport_key: bytes | None, tls: str | None, wait_s: float
) -> zenoh.Session:
    """A client session on `connect`, retried until the node there listens or wait_s ends."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return open_session(
                [], connect, "client", transport_key=transport_key, tls=tls_files(tls)
            )
        except SessionError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarm.netns.recorder", description=__doc__)
    p.add_argument("--swarm", required=True, help="the swarm id")
    p.add_argument("--connect", action="append", required=True, metavar="EP")
    p.add_argument("--tls", default=None, metavar="DIR", help="this host's `swarm tls` directory")
    p.add_argument("--key-file", default=None, help="the swarm's key (else $SWARM_KEY)")
    p.add_argument("--zenoh-auth", action="store_true", help="authenticate the transport too")
    p.add_argument(
        "--world", action="store_true", help="record the world's statuses, not the AUVs'"
    )
    p.add_argument(
        "--wait-s",
        type=float,
        default=30.0,
        help="keep trying this long for the node to listen (it may start after the recorder)",
    )
    args = p.parse_args(argv)
    key = swarm_key(args.key_file)
    auth = None if key is None else SwarmAuth(key)
    codec = make_codec(args.swarm, auth)
    session = _open_when_listening(
        args.connect, key if args.zenoh_auth else None, args.tls, args.wait_s
    )
    lock = threading.Lock()

    def write(row: dict[str, Any]) -> None:
        with lock:
            sys.stdout.write(json.dumps(row) + "\n")
            sys.stdout.flush()

    def on_status(sample: Any) -> None:
        r = codec.decode(bytes(sample.payload))
        key_expr = str(sample.key_expr)
        if r is None or not isinstance(r.msg, NodeStatus) or not key_expr.endswith(f"/{r.sender}"):
            return
        write(status_line(r.sender, r.msg, time.monotonic()))

    def on_world(sample: Any) -> None:
        r = codec.decode(bytes(sample.payload))
        if r is None or r.sender != WORLD_ID or not isinstance(r.msg, WorldStatus):
            return
        write(world_line(r.msg, time.monotonic()))

    keys = Keys(args.swarm)
    if args.world:
        sub = session.declare_subscriber(world_status_key(keys), on_world)
    else:
        sub = session.declare_subscriber(status_key(keys, "*"), on_status)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    print(json.dumps({"recording": args.swarm}), flush=True)
    try:
        while not done.wait(0.5):
            pass
    finally:
        sub.undeclare()
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
