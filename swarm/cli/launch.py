"""`swarm launch`: start a live swarm, the world and one process per AUV over Zenoh."""

from __future__ import annotations

import argparse
import os

from swarm.cli.common import UserError, method_names
from swarm.ops.limits import MAX_LIVE_AUVS, WHY


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from swarm.live.flags import add_fault_options, add_raft_state_option

    la = sub.add_parser(
        "launch",
        help="start a live swarm: the world and one process per AUV over Zenoh",
        description="Start the world and one process per AUV on loopback (Zenoh peer mode on "
        "explicit endpoints), show a live status line, print the mission's result. Ctrl-C stops "
        f"every process. At most {MAX_LIVE_AUVS} AUVs ({WHY}). Every option and the scenario "
        "(map files up to 16 MiB and 4,000,000 cells) are checked before anything starts; the "
        "run directory must be yours, not a symlink, mode 0700.",
    )
    la.add_argument(
        "scenario", nargs="?", default=None, help="scenario file (default configs/table1.toml)"
    )
    la.add_argument(
        "--rerun",
        default="spawn",
        metavar="MODE",
        help="spawn | web | save:PATH | off (default spawn; off when there is no display)",
    )
    la.add_argument("--speed", type=float, default=1.0, help="sim seconds per wall second")
    add_fault_options(la)
    la.add_argument("--duration", type=float, default=None, metavar="S", help="sim seconds to run")
    la.add_argument("--swarm", default=None, help="swarm id (default: a fresh unique one)")
    la.add_argument("--json", action="store_true", help="print the result as one JSON object")
    la.add_argument("--method", choices=method_names(), default=None, help="hunting method")
    la.add_argument("--seed", type=int, default=None, help="random seed")
    la.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key"
    )
    la.add_argument(
        "--keep-running", action="store_true", help="run until --duration even after the end"
    )
    la.add_argument("--quiet", action="store_true", help="no status line or event lines")
    add_raft_state_option(la)
    la.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    parent = os.getppid()  # before the heavy imports: the launcher stops when this one exits
    from swarm.ops.launcher import LaunchError, run_launch
    from swarm.ops.options import LaunchOptions

    try:
        opts = LaunchOptions(
            scenario=args.scenario,
            rerun=args.rerun,
            speed=args.speed,
            latency=args.latency,
            jitter=args.jitter,
            loss=args.loss,
            partition=args.partition,
            duration=args.duration,
            swarm=args.swarm,
            json=args.json,
            method=args.method,
            seed=args.seed,
            overrides=tuple(args.set),
            keep_running=args.keep_running,
            quiet=args.quiet,
            raft_state=args.raft_state,
        )
        return run_launch(opts, parent)
    except (LaunchError, ValueError) as e:
        raise UserError(str(e)) from None
