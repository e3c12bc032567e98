"""`swarm experiments`: Monte-Carlo runs of the paper's comparisons and beyond."""

from __future__ import annotations

import argparse

from swarm.cli.common import UserError


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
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
    x.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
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
