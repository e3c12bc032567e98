"""`swarm router`: a Zenoh router (router mode, in Python) for multi-host swarms."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    ro = sub.add_parser("router", help="a Zenoh router (router mode, in Python) for multi-host")
    ro.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="EP",
        help="default tcp/0.0.0.0:7447 (tls/0.0.0.0:7447 with --tls)",
    )
    ro.add_argument("--connect", action="append", default=[], metavar="EP", help="other routers")
    ro.add_argument("--multicast", action="store_true", help="also answer multicast scouting")
    ro.add_argument(
        "--zenoh-auth",
        action="store_true",
        help="open transports only to sessions with the user and password derived from the"
        " swarm's key (nodes started with --zenoh-auth); the key from --key-file or $SWARM_KEY",
    )
    ro.add_argument(
        "--key-file", default=None, metavar="PATH", help="the swarm's key, for --zenoh-auth"
    )
    ro.add_argument(
        "--tls",
        default=None,
        metavar="DIR",
        help="mutual TLS on every link: DIR is the router's directory from `swarm tls`"
        " (ca.pem, cert.pem, key.pem); endpoints must be tls/HOST:PORT",
    )
    ro.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.cli.common import UserError
    from swarm.live.common import KEY_ENV, swarm_key, tls_files
    from swarm.live.router import run_router
    from swarm.net.auth import SwarmKeyError
    from swarm.net.tls import TlsError
    from swarm.net.zenohbus import SessionError

    key = None
    if args.zenoh_auth:
        try:
            key = swarm_key(args.key_file)
        except SwarmKeyError as e:
            raise UserError(str(e)) from e
        if key is None:
            raise UserError(f"--zenoh-auth needs the swarm's key: --key-file or ${KEY_ENV}")
    try:
        tls = tls_files(args.tls)
        return run_router(args.listen, args.connect, args.multicast, transport_key=key, tls=tls)
    except (TlsError, SessionError) as e:
        raise UserError(str(e)) from None
