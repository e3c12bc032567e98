"""`swarm status`: leader, term and every node of a running swarm."""

from __future__ import annotations

import argparse
import json

from swarm.cli.common import add_swarm_option, ops_call


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    st = sub.add_parser("status", help="leader, term and every node of a running swarm")
    add_swarm_option(st)
    st.add_argument("--json", action="store_true", help="print one JSON object")
    st.add_argument("--listen", type=float, default=1.0, help="seconds to listen (default 1)")
    st.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.ops import client as ops

    s = ops_call(ops.status, args.swarm, args.listen)
    print(json.dumps(s) if args.json else ops.format_status(s))
    return 0
