"""The `swarm` command line.

Subcommands import what they need lazily so `swarm --help` is instant. Every
user error (a bad scenario file, an unknown method) is one line on stderr and
exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

# The simulator's linear algebra is on small matrices, where OpenBLAS worker threads only
# add synchronisation (A/B on this 2-core machine: a few per cent faster in-process with one
# thread, results bit-identical), and `swarm experiments` parallelises with processes, which
# BLAS threads would oversubscribe. Set before numpy is first imported; an explicit setting
# in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
from collections.abc import Sequence
from typing import Any

from swarm.mission.result import format_result_table

EXIT_USAGE = 2


class UserError(Exception):
    """An error the user can fix; printed as one line, exit status 2."""


# --- subcommands -----------------------------------------------------------------------
def cmd_sim(args: argparse.Namespace) -> int:
    from swarm.live.common import parse_overrides
    from swarm.mission.scenario import load_scenario
    from swarm.sim.runner import InProcessRun

    try:
        overrides = parse_overrides(args.set)
    except ValueError as e:
        raise UserError(str(e)) from None
    loaded = load_scenario(args.scenario, overrides=overrides or None)
    try:
        run = InProcessRun(loaded, args.method, args.seed, args.until, publish_plans=bool(args.rrd))
    except ValueError as e:
        raise UserError(str(e)) from None
    recorder = None
    if args.rrd:
        from swarm.viz.rerun_view import SimRecorder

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


def cmd_bench(args: argparse.Namespace) -> int:
    if args.what == "planner":
        from swarm.lab.bench_planner import format_planner_bench, run_planner_bench

        repeats = 200 if args.repeats is None else args.repeats
        result = run_planner_bench(repeats=repeats, seed=args.seed)
        print(json.dumps(result) if args.json else format_planner_bench(result))
        return 0
    if args.what == "sim":
        from swarm.lab.bench_sim import format_sim_bench, run_sim_bench

        try:
            auvs = [int(a) for a in args.auvs.split(",") if a.strip()]
        except ValueError:
            raise UserError(
                f"--auvs: expected numbers like 5,10,20,50, got {args.auvs!r}"
            ) from None
        result = run_sim_bench(
            auvs=auvs,
            repeats=3 if args.repeats is None else args.repeats,
            scale_until_s=args.until,
            progress=not args.json and sys.stderr.isatty(),
        )
        print(json.dumps(result) if args.json else format_sim_bench(result))
        return 0
    if args.what == "live":
        from swarm.lab.bench_live import format_live_bench, run_live_bench

        result = run_live_bench(
            scenario=args.scenario,
            kills=args.kills,
            stops=args.stops,
            cpu_window_s=args.cpu_window,
            progress=not args.json,
            overrides=args.set,
            raft_state=args.raft_state,
        )
        print(json.dumps(result) if args.json else format_live_bench(result))
        return 0
    raise UserError(f"unknown benchmark {args.what!r}")


def cmd_experiments(args: argparse.Namespace) -> int:
    from swarm.lab.campaign import CampaignError, run_campaign
    from swarm.lab.tables import EXPERIMENTS, PAPER_TABLES

    known = sorted({s for s, _ in PAPER_TABLES.values()})
    scenarios = [s for a in args.scenarios for s in a.split(",") if s]
    for s in scenarios:
        if s not in known:
            raise UserError(f"--scenarios: unknown scenario {s!r}; choose from {', '.join(known)}")
    experiments = [e for a in args.experiments for e in a.split(",") if e] or list(EXPERIMENTS)
    for e in experiments:
        if e not in EXPERIMENTS:
            raise UserError(
                f"--experiments: unknown experiment {e!r}; choose from {', '.join(EXPERIMENTS)}"
            )
    if args.runs < 1 or (args.jobs is not None and args.jobs < 1):
        raise UserError("--runs and --jobs must be at least 1")
    try:
        camp = run_campaign(
            args.out,
            runs=args.runs,
            workers=args.jobs,
            scenarios=scenarios or None,
            experiments=experiments,
            quick=args.quick,
            until_s=args.until,
            progress=not args.no_progress,
        )
    except CampaignError as e:
        raise UserError(str(e)) from None
    print(f"wrote {len(camp.files)} files to {camp.out_dir} (report: {camp.out_dir / 'report.md'})")
    return 0


# --- live swarm ------------------------------------------------------------------------
def cmd_node(args: argparse.Namespace) -> int:
    try:
        if args.role == "world":
            from swarm.live.world_node import run_world_node

            return run_world_node(args, _live_viewer())
        from swarm.live.auv_node import run_auv_node

        return run_auv_node(args)
    except ValueError as e:
        raise UserError(str(e)) from None


def _live_viewer() -> Any:
    """The Rerun recorder's constructor, or None if the viewer cannot be imported here."""
    try:
        from swarm.viz.rerun_view import LiveRecorder
    except ImportError as e:
        print(f"world: Rerun viewer unavailable ({e}); going on without it", file=sys.stderr)
        return None
    return LiveRecorder.start


def cmd_launch(args: argparse.Namespace) -> int:
    from swarm.ops.launcher import LaunchError, run_launch

    try:
        return run_launch(args)
    except (LaunchError, ValueError) as e:
        raise UserError(str(e)) from None


def _ops_call(fn: Any, *a: Any) -> Any:
    from swarm.ops.client import OpsError

    try:
        return fn(*a)
    except OpsError as e:
        raise UserError(str(e)) from None


def cmd_status(args: argparse.Namespace) -> int:
    from swarm.ops import client as ops

    s = _ops_call(ops.status, args.swarm, args.listen)
    print(json.dumps(s) if args.json else ops.format_status(s))
    return 0


def cmd_kill(args: argparse.Namespace) -> int:
    from swarm.ops import client as ops

    pid = _ops_call(ops.kill, args.swarm, args.id)
    print(f"killed AUV{args.id} (pid {pid}, SIGKILL)")
    return 0


def cmd_restart(args: argparse.Namespace) -> int:
    from swarm.ops import client as ops

    pid = _ops_call(ops.restart, args.swarm, args.id, args.timeout)
    print(f"AUV{args.id} is back (pid {pid})")
    return 0


def cmd_netem(args: argparse.Namespace) -> int:
    from swarm.ops import client as ops

    msg = _ops_call(
        ops.build_netem, args.loss, args.latency, args.jitter, args.partition, args.heal
    )
    name = _ops_call(ops.netem, args.swarm, msg)
    print(f"swarm {name}: network faults sent to every node")
    return 0


def cmd_router(args: argparse.Namespace) -> int:
    from swarm.live.router import run_router

    return run_router(args.listen, args.connect, args.multicast)


def cmd_config(args: argparse.Namespace) -> int:
    from swarm.mission.config import describe_fields
    from swarm.mission.scenario import Scenario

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
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set target.max_speed=1.029 --set network.loss=0.2"
        " (TOML values; repeatable)",
    )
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
    c.add_argument(
        "--restart-mode",
        choices=["persisted", "amnesia"],
        default="persisted",
        help="how crashed nodes come back: 'persisted' (default) restores term, vote and task"
        " register as a live node does from its state file; 'amnesia' starts them fresh, which"
        " is unsafe: the invariants should catch it",
    )
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=cmd_chaos)

    b = sub.add_parser(
        "bench",
        help="benchmarks (planner, live, sim)",
        description="Measure the project's hot paths.",
    )
    b.add_argument(
        "what",
        choices=["planner", "live", "sim"],
        help="planner: DWA cycle, SAGRRT and DAGRRT times; live: failover, latency and CPU of "
        "a live swarm; sim: in-process real-time factor of each scenario and of 5-50 AUVs",
    )
    b.add_argument(
        "--repeats",
        type=int,
        default=None,
        help="planner: cycles to time (default 200); sim: runs per figure, median (default 3)",
    )
    b.add_argument(
        "--auvs",
        default="5,10,20,50",
        metavar="N,N,...",
        help="sim: swarm sizes of the scaled table-1 scenario (default 5,10,20,50)",
    )
    b.add_argument(
        "--until",
        type=float,
        default=60.0,
        metavar="SECONDS",
        help="sim: simulated seconds of each scaled run (default 60)",
    )
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--kills", type=int, default=10, help="live: SIGKILL failovers (default 10)")
    b.add_argument("--stops", type=int, default=10, help="live: SIGSTOP failovers (default 10)")
    b.add_argument(
        "--cpu-window", type=float, default=10.0, help="live: seconds of CPU sampling (default 10)"
    )
    b.add_argument("--scenario", default=None, help="live: scenario (default configs/table1.toml)")
    b.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="live: override a scenario key for the benchmarked swarm",
    )
    from swarm.live.common import add_raft_state_option

    add_raft_state_option(b)
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.set_defaults(func=cmd_bench)

    x = sub.add_parser(
        "experiments",
        help="Monte-Carlo runs of the paper's comparisons and beyond: report.md, runs.jsonl, PNGs",
        description="Run every paper scenario with the methods the paper compares there over N "
        "seeds (noise and small initial-state perturbations), plus message loss/latency, swarm "
        "size and assignment sweeps on table 1, in parallel worker processes. Writes "
        "DIR/report.md, DIR/runs.jsonl and PNG figures. Deterministic per seed.",
    )
    x.add_argument("--runs", type=int, default=10, help="seeds per configuration (default 10)")
    x.add_argument(
        "--jobs", type=int, default=None, help="worker processes (default: the number of CPUs)"
    )
    x.add_argument("--out", default="experiments", help="output directory (default experiments/)")
    x.add_argument(
        "--scenarios",
        nargs="+",
        default=[],
        metavar="NAME",
        help="only these scenarios (table1 table3 table5 table5_2kn table7); sweeps use table1",
    )
    x.add_argument(
        "--experiments",
        nargs="+",
        default=[],
        metavar="NAME",
        help="only these experiments: paper loss latency scale assignment (default all)",
    )
    x.add_argument(
        "--quick", action="store_true", help="a smaller grid: 2 loss, 2 latency, 2 swarm sizes"
    )
    x.add_argument(
        "--until",
        type=float,
        default=None,
        metavar="SECONDS",
        help="cap every run at this much simulated time (default: the scenario's duration)",
    )
    x.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    x.set_defaults(func=cmd_experiments)

    _add_live_parsers(sub, list(METHODS))

    k = sub.add_parser("config", help="list every scenario key with its default and meaning")
    k.add_argument("grep", nargs="?", default="", help="only keys containing this text")
    k.set_defaults(func=cmd_config)
    return p


def _add_live_parsers(sub: Any, methods: list[str]) -> None:
    from swarm.live.common import add_fault_options, add_node_options, add_raft_state_option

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
    w.set_defaults(func=cmd_node)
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
    a.set_defaults(func=cmd_node)

    la = sub.add_parser(
        "launch",
        help="start a live swarm: the world and one process per AUV over Zenoh",
        description="Start the world and one process per AUV on loopback (Zenoh peer mode on "
        "explicit endpoints), show a live status line, print the mission's result. Ctrl-C stops "
        "every process.",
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
    la.add_argument("--method", choices=methods, default=None, help="hunting method")
    la.add_argument("--seed", type=int, default=None, help="random seed")
    la.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key"
    )
    la.add_argument(
        "--keep-running", action="store_true", help="run until --duration even after the end"
    )
    la.add_argument("--quiet", action="store_true", help="no status line or event lines")
    add_raft_state_option(la)
    la.set_defaults(func=cmd_launch)

    def swarm_opt(p: argparse.ArgumentParser) -> None:
        p.add_argument("--swarm", default=None, help="which swarm (optional if only one runs)")

    st = sub.add_parser("status", help="leader, term and every node of a running swarm")
    swarm_opt(st)
    st.add_argument("--json", action="store_true", help="print one JSON object")
    st.add_argument("--listen", type=float, default=1.0, help="seconds to listen (default 1)")
    st.set_defaults(func=cmd_status)

    ki = sub.add_parser("kill", help="SIGKILL one AUV's process (like kill -9)")
    ki.add_argument("id", type=int, help="AUV id")
    swarm_opt(ki)
    ki.set_defaults(func=cmd_kill)

    re = sub.add_parser("restart", help="respawn one AUV; it rejoins as a follower")
    re.add_argument("id", type=int, help="AUV id")
    swarm_opt(re)
    re.add_argument("--timeout", type=float, default=20.0, help="seconds to wait for it")
    re.set_defaults(func=cmd_restart)

    ne = sub.add_parser("netem", help="change network faults of a running swarm")
    swarm_opt(ne)
    ne.add_argument("--loss", type=float, default=None, metavar="P", help="loss probability")
    ne.add_argument("--latency", type=float, default=None, metavar="MS", help="one-way delay")
    ne.add_argument("--jitter", type=float, default=None, metavar="MS", help="delay jitter")
    ne.add_argument("--partition", default=None, metavar="GROUPS", help='e.g. "1,2|3,4,5"')
    ne.add_argument("--heal", action="store_true", help="remove the partition")
    ne.set_defaults(func=cmd_netem)

    ro = sub.add_parser("router", help="a Zenoh router (router mode, in Python) for multi-host")
    ro.add_argument(
        "--listen", action="append", default=[], metavar="EP", help="default tcp/0.0.0.0:7447"
    )
    ro.add_argument("--connect", action="append", default=[], metavar="EP", help="other routers")
    ro.add_argument("--multicast", action="store_true", help="also answer multicast scouting")
    ro.set_defaults(func=cmd_router)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    from swarm.mission.config import ConfigError

    try:
        return int(args.func(args) or 0)
    except (ConfigError, UserError) as e:
        print(f"swarm: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("swarm: interrupted", file=sys.stderr)
        return 130
