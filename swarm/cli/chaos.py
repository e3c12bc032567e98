"""`swarm chaos`: random fault schedules against the consensus layer, checking invariants."""

from __future__ import annotations

import argparse
import json
import sys


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    c = sub.add_parser(
        "chaos",
        help="random fault schedules against the consensus layer, checking invariants",
        description="Run N random fault schedules (crashes, restarts, loss, latency, partitions) "
        "on 5 consensus nodes on a virtual clock and check the safety invariants on every step. "
        "Exit status 1 if any invariant was violated.",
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
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.lab.chaos import ChaosConfig, format_chaos_report, run_chaos

    show = not args.json and sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        if show:
            print(f"\r  {done}/{total} schedules", end="", file=sys.stderr, flush=True)

    chaos = ChaosConfig(restart_mode=args.restart_mode)
    result = run_chaos(args.schedules, seed=args.seed, progress=progress, chaos=chaos)
    if show:
        print("\r" + " " * 30 + "\r", end="", file=sys.stderr)
    print(json.dumps(result) if args.json else format_chaos_report(result))
    return 0 if result["violations"] == 0 else 1
