"""`swarm chaos`: random fault schedules against the consensus layer, checking invariants."""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from swarm.lab.chaos import ChaosConfig


class _Paragraphs(argparse.HelpFormatter):
    """Wraps the description paragraph by paragraph (argparse joins them into one)."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        fill = super()._fill_text
        return "\n\n".join(fill(p, width, indent) for p in text.split("\n\n"))


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    c = sub.add_parser(
        "chaos",
        help="random fault schedules against the consensus layer, checking invariants",
        description="Run N random fault schedules (crashes, restarts, loss, latency, partitions) "
        "on 5 consensus nodes on a virtual clock and check the safety invariants on every step. "
        "Exit status 1 if any invariant was violated. Ctrl-C or SIGTERM stops the workers.\n\n"
        "--timings acoustic puts the nodes on an underwater TDMA channel instead of LAN-like "
        "links: each node owns one slot of the cycle (id order) and sends one frame per cycle "
        "at its slot's start, carrying every consensus message it made since its last frame "
        "(the newest heartbeat only, dated by the frame's departure); a frame reaches each "
        "other node after its airtime plus distance / 1500 m/s (positions drawn per schedule, "
        "up to 2 km apart) or is lost, one draw per frame and receiver (--frame-loss). There "
        "are no liveliness hints. Raft's timings are counted in cycles (heartbeat 1 cycle, "
        "election timeout 2-3, lease 2), and so are the schedules (a fault phase of 10-20 "
        "cycles: crashes, restarts, partitions, extra loss on one link); the report gives "
        "failover and heal times in seconds and in cycles.",
        formatter_class=_Paragraphs,
    )
    c.add_argument("--schedules", type=int, default=1000, help="number of schedules (default 1000)")
    c.add_argument("--seed", type=int, default=0, help="seed of the schedule generator")
    c.add_argument(
        "--timings",
        choices=["lan", "acoustic"],
        default="lan",
        help="'lan' (default): LAN-like links with latency, jitter, loss and liveliness hints;"
        " 'acoustic': TDMA frames over water, see above",
    )
    c.add_argument(
        "--cycle-s",
        type=float,
        default=None,
        help="acoustic: the TDMA cycle in seconds (default: the unet-1024 modem's cycle for 5"
        " AUVs, its slot (transmit delay + longest airtime + 2 km guard) times 5, about 10.4 s)",
    )
    c.add_argument(
        "--frame-loss",
        type=float,
        nargs=2,
        metavar=("MIN", "MAX"),
        default=None,
        help="acoustic: each schedule's frame loss per receiver is drawn in [MIN, MAX)"
        " (default 0 0.3), at the start and at each change; it stays after the heal",
    )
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
    acoustic = args.timings == "acoustic"
    if not acoustic and (args.cycle_s is not None or args.frame_loss is not None):
        raise UserError("--cycle-s and --frame-loss need --timings acoustic")

    show = not args.json and sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        if show:
            print(f"\r  {done}/{total} schedules", end="", file=sys.stderr, flush=True)

    if acoustic:
        chaos = _acoustic_config(args)
    else:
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


def _acoustic_config(args: argparse.Namespace) -> ChaosConfig:
    from swarm.cli.common import UserError
    from swarm.lab.chaos import acoustic_config, unet_channel

    changes: dict[str, float] = {}
    if args.cycle_s is not None:
        changes["cycle_s"] = args.cycle_s
    if args.frame_loss is not None:
        lo, hi = args.frame_loss
        if not 0.0 <= lo <= hi < 1.0:
            raise UserError("--frame-loss MIN MAX: expected 0 <= MIN <= MAX < 1")
        changes["min_loss"], changes["max_loss"] = lo, hi
    try:
        channel = unet_channel(**changes)
    except ValueError as e:
        raise UserError(f"--cycle-s: {e}") from None
    return acoustic_config(channel, restart_mode=args.restart_mode, write_s=args.write_ms / 1e3)
