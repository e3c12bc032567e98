"""`swarm chaos`: random fault schedules against the consensus layer, checking invariants."""

from __future__ import annotations

import argparse
import json
import os
import sys


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    c = sub.add_parser(
        "chaos",
        help="random fault schedules against the consensus layer, checking invariants",
        description="Run N random fault schedules (crashes, restarts, loss, latency, partitions) "
        "on 5 consensus nodes on a virtual clock and check the safety invariants on every step. "
        "Exit status 1 if any invariant was violated. Ctrl-C or SIGTERM stops the workers.",
    )
    c.add_argument("--schedules", type=int, default=1000, help="number of schedules (default 1000)")
    c.add_argument("--seed", type=int, default=0, help="seed of the schedule generator")
    c.add_argument(
        "--restart-mode",
        choices=["persisted", "amnesia"],
        default="persisted",
        help="how crashed nodes come back: 'persisted' (default) restores term, vote and task"
        " register as a live node does from its state file; 'amnesia' starts them fresh, which"
        " is unsafe: the invariants should catch it",
    )
    c.add_argument(
        "--write-ms",
        type=float,
        default=0.0,
        help="how long a node's write of its Raft state takes, as on a live AUV (default 0:"
        " instant): requests and heartbeats leave before it, answers after it, and a node that"
        " crashes during it restarts from the state before",
    )
    c.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="worker processes (default: the number of CPUs); the result is the same for any"
        " number, as each schedule has its own seed",
    )
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.cli.common import UserError
    from swarm.lab.chaos import ChaosConfig, format_chaos_report, run_chaos
    from swarm.lab.pool import Stopped, WorkerDied, stop_on_signals

    if args.schedules < 1 or (args.jobs is not None and args.jobs < 1):
        raise UserError("--schedules and --jobs must be at least 1")
    if not 0.0 <= args.write_ms < 10_000.0:
        raise UserError("--write-ms must be in [0, 10000)")
    workers = args.jobs or os.cpu_count() or 1

    show = not args.json and sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        if show:
            print(f"\r  {done}/{total} schedules", end="", file=sys.stderr, flush=True)

    chaos = ChaosConfig(restart_mode=args.restart_mode, write_s=args.write_ms / 1e3)
    try:
        with stop_on_signals():
            result = run_chaos(
                args.schedules, seed=args.seed, progress=progress, chaos=chaos, workers=workers
            )
    except Stopped as e:
        print(f"\nswarm: chaos stopped by {e}; no result", file=sys.stderr)
        return 128 + e.signum
    except WorkerDied as e:
        print(f"\nswarm: error: {e}", file=sys.stderr)
        return 1
    if show:
        print("\r" + " " * 30 + "\r", end="", file=sys.stderr)
    print(json.dumps(result) if args.json else format_chaos_report(result))
    return 0 if result["violations"] == 0 else 1
