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
    ro.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.live.router import run_router

    return run_router(args.listen, args.connect, args.multicast)
