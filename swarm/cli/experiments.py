"""`swarm experiments`: Monte-Carlo runs of the paper's comparisons and beyond."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from swarm.cli.common import UserError, campaign_dir, preset_names

if TYPE_CHECKING:
    from swarm.lab.campaign_file import CampaignSpec


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    x = sub.add_parser(
        "experiments",
        help="Monte-Carlo runs of the paper's comparisons and beyond: report.md, runs.jsonl, PNGs",
        description="Run every paper scenario with the methods the paper compares there over N "
        "seeds (noise and small initial-state perturbations), plus message loss/latency, swarm "
        "size and assignment sweeps on table 1, in parallel worker processes. Writes "
        "DIR/campaign.json (the plan) first, appends each run to DIR/runs.jsonl as it finishes "
        "(a run that raises is a failed line, not the end), then DIR/report.md and PNG "
        "figures. Deterministic per seed. Ctrl-C or SIGTERM stops the workers and keeps the "
        "finished runs; --resume DIR runs the rest.",
    )
    x.add_argument("--runs", type=int, default=None, help="seeds per configuration (default 10)")
    x.add_argument(
        "--jobs", type=int, default=None, help="worker processes (default: the number of CPUs)"
    )
    x.add_argument(
        "--out",
        default=None,
        help="output directory (default experiments/); an earlier campaign there is replaced",
    )
    x.add_argument(
        "--resume",
        metavar="DIR",
        default=None,
        help="finish the campaign in DIR: run the jobs that have no line in DIR/runs.jsonl "
        "and the ones that failed, then write the report. Its arguments come from "
        "DIR/campaign.json; any of --runs --scenarios --experiments --quick --until given "
        "must match them",
    )
    x.add_argument(
        "--scenarios",
        nargs="+",
        default=None,
        metavar="NAME",
        help="only these scenarios (table1 table3 table5 table5_2kn table7 table7_1.1kn);"
        " sweeps use table1",
    )
    x.add_argument(
        "--experiments",
        nargs="+",
        default=None,
        metavar="NAME",
        help="only these experiments: paper loss latency scale assignment ablation sensed-map"
        " table6-goal table6-draw targets acoustic acoustic-scale (default all but the two"
        " acoustic ones); paper: Tables"
        " 2, 4, 6 (4 kn and 2 kn) and 8 (the obstacle at 11 kn and at 1.1 kn); ablation:"
        " Tables 1, 3, 5, 5_2kn and 7"
        " with the paper preset, the project's defaults, the paper preset with each departure"
        " switched back, with the stricter sonar-only target, and with each alternative"
        " (P_h over the interceptors, P_h held); sensed-map: Table 7 with the chart and with"
        " each AUV's own sonar map; table6-goal: Table 6's methods on table5 with the target's"
        " goal at 200-280 m along its bow; table6-draw: Table 6's methods on table5 and"
        " table5_2kn with the second failing AUV fixed, each AUV in turn (failures[1].who);"
        " targets: Tables 1 and 3 with every target behaviour"
        " (target.behaviour.kind), proposed against tracking, with the leader's prediction"
        " error on the live track; acoustic: Tables 1, 3, 5_2kn and 7, the proposed method"
        " beside the ideal links, over every modem profile (comms.modem) and MAC (comms.mac)"
        " with the LAN's messages unchanged and with the acoustic frame protocol"
        " (comms.protocol); acoustic-scale: Table 1 scaled to 10 and 50 AUVs on the ideal"
        " links and on unet-1024/tdma/frames (50 AUVs: 3 seeds)",
    )
    x.add_argument(
        "--quick",
        action="store_true",
        default=None,
        help="a smaller grid: 2 loss, 2 latency, 2 swarm sizes, 5 acoustic channels"
        " (ideal; unet-1024 with messages and frames; nano-640 and fsk-80 with frames;"
        " all TDMA), 2 seeds of 50 AUVs",
    )
    x.add_argument(
        "--until",
        type=float,
        default=None,
        metavar="SECONDS",
        help="cap every run at this much simulated time (default: the scenario's duration)",
    )
    x.add_argument(
        "--preset",
        choices=preset_names(),
        default=None,
        help="run every experiment but the ablation under this scenario preset (default"
        " 'project'; 'paper': each rule as printed, `swarm config --preset paper`)",
    )
    x.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the jobs on a Dask distributed cluster instead of the process pool: a"
        " scheduler's address (tcp://HOST:8786, from `dask scheduler`; start `dask worker"
        " ADDRESS` on each host) or 'local' for a LocalCluster of --jobs workers here;"
        " needs pip install -e '.[cluster]'. Same runs.jsonl either way",
    )
    x.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    x.set_defaults(func=run)


def _asked_spec(args: argparse.Namespace, base: CampaignSpec | None) -> CampaignSpec:
    """The campaign the options ask for; options not given come from `base` (a resume)."""
    from swarm.lab.campaign_file import CampaignSpec
    from swarm.lab.tables import DEFAULT_EXPERIMENTS, EXPERIMENTS, PAPER_TABLES

    known = sorted({s for s, _ in PAPER_TABLES.values()})
    if args.scenarios is None:
        scenarios = list(base.scenarios or []) if base else []
    else:
        scenarios = [s for a in args.scenarios for s in a.split(",") if s]
    for s in scenarios:
        if s not in known:
            raise UserError(f"--scenarios: unknown scenario {s!r}; choose from {', '.join(known)}")
    if args.experiments is None:
        experiments = list(base.experiments) if base else list(DEFAULT_EXPERIMENTS)
    else:
        experiments = [e for a in args.experiments for e in a.split(",") if e] or list(
            DEFAULT_EXPERIMENTS
        )
    for e in experiments:
        if e not in EXPERIMENTS:
            raise UserError(
                f"--experiments: unknown experiment {e!r}; choose from {', '.join(EXPERIMENTS)}"
            )
    preset = args.preset if args.preset is not None else (base.preset if base else "project")
    runs = args.runs if args.runs is not None else (base.runs if base else 10)
    quick = args.quick if args.quick is not None else (base.quick if base else False)
    until = args.until if args.until is not None else (base.until_s if base else None)
    return CampaignSpec.of(runs, scenarios or None, experiments, quick, until, preset)


def run(args: argparse.Namespace) -> int:
    from swarm.lab.campaign import CampaignError, CampaignStopped, run_campaign
    from swarm.lab.campaign_file import CampaignFileError, check_matches, read_campaign
    from swarm.lab.dask_pool import DaskMissing
    from swarm.lab.run_log import RunLogError

    if (args.runs is not None and args.runs < 1) or (args.jobs is not None and args.jobs < 1):
        raise UserError("--runs and --jobs must be at least 1")
    try:
        if args.resume is not None:
            out = campaign_dir(args, "experiments")
            stored, _ = read_campaign(out)
            spec = _asked_spec(args, stored)
            check_matches(out, stored, spec)
        else:
            out = campaign_dir(args, "experiments")
            spec = _asked_spec(args, None)
        camp = run_campaign(
            out,
            spec,
            workers=args.jobs,
            progress=not args.no_progress,
            resume=args.resume is not None,
            scheduler=args.scheduler,
        )
    except (CampaignError, CampaignFileError, RunLogError, DaskMissing) as e:
        raise UserError(str(e)) from None
    except CampaignStopped as e:
        print(f"swarm: {e}", file=sys.stderr)
        return e.exit_code
    print(f"wrote {len(camp.files)} files to {camp.out_dir} (report: {camp.out_dir / 'report.md'})")
    return 0
