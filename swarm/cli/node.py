"""`swarm node`: run one node of a live swarm, the world or one AUV (what `swarm launch` starts)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from swarm.cli.common import UserError, method_names


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from swarm.live.flags import add_node_options, add_raft_state_option

    methods = method_names()
    n = sub.add_parser(
        "node",
        help="run one node of a live swarm (what `swarm launch` starts)",
        description="Run the world or one AUV as its own process on Zenoh.",
    )
    roles = n.add_subparsers(dest="role", metavar="ROLE", required=True)
    w = roles.add_parser("world", help="the world: physics, sensing, scoring, viewer")
    add_node_options(w, methods)
    w.add_argument(
        "--rerun",
        default="off",
        metavar="MODE",
        help="spawn | web | save:PATH | off (default off)",
    )
    w.add_argument("--duration", type=float, default=None, metavar="S", help="sim seconds to run")
    w.add_argument("--result-file", default=None, help="write the result JSON here, not stdout")
    w.add_argument(
        "--join-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="wait this long for every AUV before starting (default 30)",
    )
    w.add_argument(
        "--keep-running",
        action="store_true",
        help="do not end at encirclement or escape; run until --duration",
    )
    w.set_defaults(func=run)
    a = roles.add_parser("auv", help="one AUV: consensus, hunting, planning")
    a.add_argument("--id", type=int, required=True, help="AUV id (from the scenario)")
    add_node_options(a, methods)
    a.add_argument("--plans", action="store_true", help="publish planner views for a viewer")
    a.add_argument("--restarted", action="store_true", help=argparse.SUPPRESS)
    add_raft_state_option(a)
    a.add_argument(
        "--state-file",
        default=None,
        metavar="PATH",
        help="where this AUV keeps its Raft term, vote and task register across restarts"
        " (default: auvN.raft in the swarm's run directory)",
    )
    a.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.net.zenohbus import SessionError

    try:
        from swarm.live.options import AuvOptions, WorldOptions, options_from_args

        if args.role == "world":
            from swarm.live.world_node import run_world_node

            return run_world_node(options_from_args(WorldOptions, args), _live_viewer())
        from swarm.live.auv_node import run_auv_node

        return run_auv_node(options_from_args(AuvOptions, args))
    except (ValueError, SessionError) as e:
        raise UserError(str(e)) from None


def _live_viewer() -> Any:
    """The Rerun recorder's constructor, or None if the viewer cannot be imported here."""
    try:
        from swarm.viz.rerun_view import LiveRecorder
    except ImportError as e:
        print(f"world: Rerun viewer unavailable ({e}); going on without it", file=sys.stderr)
        return None
    return LiveRecorder.start
