"""`swarm restart`: respawn one AUV of a running swarm; it rejoins as a follower."""

from __future__ import annotations

import argparse

from swarm.cli.common import add_swarm_option, ops_call


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    re = sub.add_parser("restart", help="respawn one AUV; it rejoins as a follower")
    re.add_argument("id", type=int, help="AUV id")
    add_swarm_option(re)
    re.add_argument("--timeout", type=float, default=20.0, help="seconds to wait for it")
    re.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.ops import client as ops

    pid = ops_call(ops.restart, args.swarm, args.id, args.timeout)
    print(f"AUV{args.id} is back (pid {pid})")
    return 0
