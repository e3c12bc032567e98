"""`swarm kill`: SIGKILL one AUV's process of a running swarm (like kill -9)."""

from __future__ import annotations

import argparse

from swarm.cli.common import add_swarm_option, ops_call


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    ki = sub.add_parser("kill", help="SIGKILL one AUV's process (like kill -9)")
    ki.add_argument("id", type=int, help="AUV id")
    add_swarm_option(ki)
    ki.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.ops.kill import kill

    pid = ops_call(kill, args.swarm, args.id)
    print(f"killed AUV{args.id} (pid {pid}, SIGKILL)")
    return 0
