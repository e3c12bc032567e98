"""`swarm sim`: run one whole hunt in this process on a virtual clock."""

from __future__ import annotations

import argparse
import json
import sys

from swarm.cli.common import UserError, method_names, methods_help, preset_names


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser(
        "sim",
        help="run one whole hunt in this process on a virtual clock",
        description="Run one hunt in-process (deterministic: the same seed gives the same "
        "result). Prints a table, or one JSON object with --json.",
    )
    s.add_argument("scenario", help="scenario file, e.g. configs/table1.toml")
    s.add_argument(
        "--method",
        choices=method_names(),
        default=None,
        help=f"hunting method (default: the scenario's). {methods_help()}",
    )
    s.add_argument(
        "--seed",
        type=int,
        default=None,
        help="random seed for sensor/target/obstacle noise and elections (default: the scenario's)",
    )
    s.add_argument(
        "--until",
        type=float,
        default=None,
        metavar="SECONDS",
        help="stop after this much simulated time (default: world.duration_s)",
    )
    s.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    s.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set target.max_speed=1.029 --set network.loss=0.2"
        " (TOML values; repeatable)",
    )
    s.add_argument(
        "--preset",
        choices=preset_names(),
        default=None,
        help="run under a named set of key values (default: the scenario's `preset`, else"
        " 'project'): 'paper' runs each rule as the paper prints it; `swarm config --preset"
        " paper` lists its keys",
    )
    s.add_argument(
        "--rrd",
        metavar="PATH",
        default=None,
        help="also record the run for the Rerun viewer (open with `rerun PATH`)",
    )
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    from swarm.live.common import parse_overrides
    from swarm.mission.result import format_result_table
    from swarm.mission.scenario import load_scenario
    from swarm.sim.runner import InProcessRun

    try:
        overrides = parse_overrides(args.set)
    except ValueError as e:
        raise UserError(str(e)) from None
    if args.preset is not None:
        overrides["preset"] = args.preset
    loaded = load_scenario(args.scenario, overrides=overrides or None)
    try:
        sim = InProcessRun(loaded, args.method, args.seed, args.until, publish_plans=bool(args.rrd))
    except ValueError as e:
        raise UserError(str(e)) from None
    recorder = None
    if args.rrd:
        from swarm.viz.rerun_view import SimRecorder

        recorder = SimRecorder.to_file(args.rrd, sim)
    show_progress = not args.json and sys.stderr.isatty()

    def progress(t: float) -> None:
        print(f"\r  t = {t:6.1f} s", end="", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    if recorder is None:
        result = sim.run(progress if show_progress else None)
    else:
        while sim.step():
            recorder.log_tick()
        recorder.log_tick()
        recorder.close()
        result = sim.result(time.perf_counter() - t0)
    if show_progress:
        print("\r" + " " * 20 + "\r", end="", file=sys.stderr)
    out = result.to_json()
    if args.json:
        print(json.dumps(out))
    else:
        print(format_result_table(out))
        if args.rrd:
            print(f"  recording       {args.rrd}")
    return 0
