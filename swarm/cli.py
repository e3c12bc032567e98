"""The `swarm` command line.

Subcommands import what they need lazily so `swarm --help` is instant. Every
user error (a bad scenario file, an unknown method) is one line on stderr and
exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

EXIT_USAGE = 2


class UserError(Exception):
    """An error the user can fix; printed as one line, exit status 2."""


def _fmt(v: Any, unit: str = "", digits: int = 1) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        return f"{v:.{digits}f}{unit}"
    return f"{v}{unit}"


def format_result_table(r: dict[str, Any]) -> str:
    """A small human-readable table of one run."""
    rows = [
        ("scenario", r["scenario"]),
        ("method", r["method"]),
        ("seed", str(r["seed"])),
        ("success", "yes" if r["success"] else f"no ({r['outcome'].replace('_', ' ')})"),
        ("capture time", _fmt(r["capture_time_s"], " s")),
        ("travel distance", _fmt(r["travel_distance_m"], " m")),
        ("turning cost", _fmt(r["turning_cost_rad"], " rad")),
        ("min separation", _fmt(r["min_separation_m"], " m")),
        ("collisions", str(r["collisions"])),
        ("failed AUVs", ", ".join(f"AUV{a}" for a in r["failed_auvs"]) or "-"),
        (
            "leaders",
            " -> ".join(f"AUV{x['leader']}(t{x['term']})@{x['t']:.1f}s" for x in r["leaders"])
            or "-",
        ),
        ("sim time", _fmt(r["sim_time_s"], " s")),
        ("wall time", _fmt(r["wall_time_s"], " s", 2)),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"  {k:<{width}}  {v}" for k, v in rows]
    for c in r["collision_events"][:5]:
        lines.append(f"  {'':<{width}}  {c['kind']} collision at {c['t']:.1f} s: {c['ids']}")
    return "\n".join(lines)


# --- subcommands -----------------------------------------------------------------------
def cmd_sim(args: argparse.Namespace) -> int:
    from swarm.runner import InProcessRun
    from swarm.scenario import load_scenario

    loaded = load_scenario(args.scenario)
    try:
        run = InProcessRun(loaded, args.method, args.seed, args.until, publish_plans=bool(args.rrd))
    except ValueError as e:
        raise UserError(str(e)) from None
    recorder = None
    if args.rrd:
        from swarm.viz import SimRecorder

        recorder = SimRecorder.to_file(args.rrd, run)
    show_progress = not args.json and sys.stderr.isatty()

    def progress(t: float) -> None:
        print(f"\r  t = {t:6.1f} s", end="", file=sys.stderr, flush=True)

    import time

    t0 = time.perf_counter()
    if recorder is None:
        result = run.run(progress if show_progress else None)
    else:
        while run.step():
            recorder.log_tick()
        recorder.log_tick()
        recorder.close()
        result = run.result(time.perf_counter() - t0)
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


def cmd_chaos(args: argparse.Namespace) -> int:
    from swarm.chaos import format_chaos_report, run_chaos

    show = not args.json and sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        if show:
            print(f"\r  {done}/{total} schedules", end="", file=sys.stderr, flush=True)

    result = run_chaos(args.schedules, seed=args.seed, progress=progress)
    if show:
        print("\r" + " " * 30 + "\r", end="", file=sys.stderr)
    print(json.dumps(result) if args.json else format_chaos_report(result))
    return 0 if result["violations"] == 0 else 1


def cmd_bench(args: argparse.Namespace) -> int:
    if args.what == "planner":
        from swarm.bench_planner import format_planner_bench, run_planner_bench

        result = run_planner_bench(repeats=args.repeats, seed=args.seed)
        print(json.dumps(result) if args.json else format_planner_bench(result))
        return 0
    raise UserError(f"unknown benchmark {args.what!r}")


def cmd_config(args: argparse.Namespace) -> int:
    from swarm.config import describe_fields
    from swarm.scenario import Scenario

    for key, tp, default, help_ in describe_fields(Scenario):
        if args.grep and args.grep not in key:
            continue
        d = "" if default is None or default == () else f" = {default!r}"
        print(f"{key}{d}  ({tp})\n    {help_}")
    return 0


# --- parser ------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="swarm",
        description="AUV swarm hunting a moving target: simulate in-process, run live over "
        "Zenoh, inject faults, benchmark.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    from agents.methods import METHODS

    methods_help = "; ".join(f"{m.name}: {m.help}" for m in METHODS.values())
    s = sub.add_parser(
        "sim",
        help="run one whole hunt in this process on a virtual clock",
        description="Run one hunt in-process (deterministic: the same seed gives the same "
        "result). Prints a table, or one JSON object with --json.",
    )
    s.add_argument("scenario", help="scenario file, e.g. configs/table1.toml")
    s.add_argument(
        "--method",
        choices=list(METHODS),
        default=None,
        help=f"hunting method (default: the scenario's). {methods_help}",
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
        "--rrd",
        metavar="PATH",
        default=None,
        help="also record the run for the Rerun viewer (open with `rerun PATH`)",
    )
    s.set_defaults(func=cmd_sim)

    c = sub.add_parser(
        "chaos",
        help="random fault schedules against the consensus layer, checking invariants",
        description="Run N random fault schedules (crashes, restarts, loss, latency, partitions) "
        "on 5 consensus nodes on a virtual clock and check the safety invariants on every step. "
        "Exit status 1 if any invariant was violated.",
    )
    c.add_argument("--schedules", type=int, default=1000, help="number of schedules (default 1000)")
    c.add_argument("--seed", type=int, default=0, help="seed of the schedule generator")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=cmd_chaos)

    b = sub.add_parser(
        "bench", help="benchmarks (planner)", description="Measure the project's hot paths."
    )
    b.add_argument("what", choices=["planner"], help="planner: DWA cycle, SAGRRT and DAGRRT times")
    b.add_argument("--repeats", type=int, default=200, help="cycles to time (default 200)")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.set_defaults(func=cmd_bench)

    k = sub.add_parser("config", help="list every scenario key with its default and meaning")
    k.add_argument("grep", nargs="?", default="", help="only keys containing this text")
    k.set_defaults(func=cmd_config)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    from swarm.config import ConfigError

    try:
        return int(args.func(args) or 0)
    except (ConfigError, UserError) as e:
        print(f"swarm: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("swarm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
