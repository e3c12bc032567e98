"""`swarm netem`: change the network faults of a running swarm."""

from __future__ import annotations

import argparse

from swarm.cli.common import add_swarm_option, ops_call


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    ne = sub.add_parser("netem", help="change network faults of a running swarm")
    add_swarm_option(ne)
    ne.add_argument("--loss", type=float, default=None, metavar="P", help="loss probability")
    ne.add_argument("--latency", type=float, default=None, metavar="MS", help="one-way delay")
    ne.add_argument("--jitter", type=float, default=None, metavar="MS", help="delay jitter")
    ne.add_argument("--partition", default=None, metavar="GROUPS", help='e.g. "1,2|3,4,5"')
    ne.add_argument("--heal", action="store_true", help="remove the partition")
    ne.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.ops import client as ops

    msg = ops_call(ops.build_netem, args.loss, args.latency, args.jitter, args.partition, args.heal)
    name = ops_call(ops.netem, args.swarm, msg)
    print(f"swarm {name}: network faults sent to every node")
    return 0
