"""`swarm router`: a Zenoh router (router mode, in Python) for multi-host swarms."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    ro = sub.add_parser("router", help="a Zenoh router (router mode, in Python) for multi-host")
    ro.add_argument(
        "--listen", action="append", default=[], metavar="EP", help="default tcp/0.0.0.0:7447"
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
    ro.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import os
    from pathlib import Path

    from swarm.cli.common import UserError
    from swarm.live.common import KEY_ENV
    from swarm.live.router import run_router
    from swarm.net.auth import SwarmKeyError, parse_key, read_key

    key = None
    if args.zenoh_auth:
        try:
            if args.key_file is not None:
                key = read_key(Path(args.key_file))
            elif os.environ.get(KEY_ENV, "").strip():
                key = parse_key(os.environ[KEY_ENV].strip(), f"${KEY_ENV}")
        except SwarmKeyError as e:
            raise UserError(str(e)) from e
        if key is None:
            raise UserError(f"--zenoh-auth needs the swarm's key: --key-file or ${KEY_ENV}")
    return run_router(args.listen, args.connect, args.multicast, transport_key=key)
