"""`swarm router`: a Zenoh router in this Python process, for swarms spread over hosts.

Nodes on other machines start with `--connect tcp/<router-host>:7447`; the
router forwards between them. No separate zenohd binary is needed: a session
opened in router mode is a router. Multicast scouting stays off unless asked
for, so a router only serves the nodes that connect to it. With a transport
key (`--zenoh-auth`) it only opens transports to sessions that know the
swarm's user and password (`swarm.net.transport_auth`); with TLS files
(`--tls`) it listens on `tls/` only and links only with holders of the swarm
CA's certificates (`swarm.net.tls`).
"""

from __future__ import annotations

import signal
import sys
import threading

from swarm.net.tls import TlsFiles
from swarm.net.zenohbus import open_session

DEFAULT_LISTEN = "tcp/0.0.0.0:7447"
DEFAULT_LISTEN_TLS = "tls/0.0.0.0:7447"


def run_router(
    listen: list[str],
    connect: list[str],
    multicast: bool = False,
    transport_key: bytes | None = None,
    tls: TlsFiles | None = None,
) -> int:
    eps = listen or [DEFAULT_LISTEN if tls is None else DEFAULT_LISTEN_TLS]
    session = open_session(
        eps, connect, mode="router", multicast=multicast, transport_key=transport_key, tls=tls
    )
    done = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        done.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    print(
        f"zenoh router {session.zid()} listening on {', '.join(eps)}"
        + (" (transport authentication on)" if transport_key is not None else "")
        + (" (mutual TLS)" if tls is not None else ""),
        file=sys.stderr,
        flush=True,
    )
    try:
        while not done.wait(0.5):
            pass
    finally:
        session.close()
    return 0
