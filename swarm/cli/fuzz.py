"""`swarm fuzz`: scenarios nobody wrote by hand, run and reported by the cause of each contact."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from swarm.cli.common import UserError, campaign_dir, method_names

if TYPE_CHECKING:
    from swarm.lab.fuzz.campaign import FuzzSpec

CHANNEL_NAMES = ("ideal", "acoustic")


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    x = sub.add_parser(
        "fuzz",
        help="draw N random scenarios, run each, report every contact by its cause",
        description="Draw N scenarios from a seed (a map of rocks, U-shaped traps, walls"
        " with gaps or a mix; 3 to 10 AUVs; a target of a random behaviour at up to the"
        " AUVs' speed; 0 to 4 movers crossing the hunt; no failure, the leader's or some"
        " AUVs'; the ideal links or the acoustic channel, unet-1024 with TDMA and the frame"
        " protocol), each start and the target's route kept feasible. Writes DIR/fuzz.json,"
        " every scenario as DIR/scenarios/NAME.toml with its map (`swarm sim FILE` replays"
        " it exactly), one line per finished run in DIR/runs.jsonl (each collision with its"
        " cause: what touched what, who closed on whom, the time to contact 1 s before,"
        " whether the other was in the sonar's view or known by message), then"
        " DIR/report.md, DIR/summary.json and DIR/min_distances.png. The same seed draws the"
        " same scenarios, and each scenario runs the same. Ctrl-C or SIGTERM stops the"
        " workers and keeps the finished runs; --resume DIR runs the rest.",
    )
    x.add_argument("--scenarios", type=int, default=None, help="how many to draw (default 100)")
    x.add_argument("--seed", type=int, default=None, help="the campaign's seed (default 1)")
    x.add_argument(
        "--channels",
        nargs="+",
        default=None,
        choices=CHANNEL_NAMES,
        help="the channels a scenario may draw (default both)",
    )
    x.add_argument(
        "--method",
        default=None,
        choices=method_names(),
        help="the hunting method every scenario runs (default proposed)",
    )
    x.add_argument(
        "--until",
        type=float,
        default=None,
        metavar="SECONDS",
        help="cap every run at this much simulated time (default: each scenario's duration,"
        " at most 600 s)",
    )
    x.add_argument("--out", default=None, help="output directory (default fuzz/)")
    x.add_argument(
        "--resume",
        metavar="DIR",
        default=None,
        help="finish the campaign in DIR: its options come from DIR/fuzz.json (any given must"
        " match); the scenarios without an ok line in DIR/runs.jsonl run again",
    )
    x.add_argument(
        "--report",
        metavar="DIR",
        default=None,
        help="only write the report of the runs DIR/runs.jsonl holds so far (of a campaign"
        " stopped or still running), without running anything",
    )
    x.add_argument(
        "--jobs", type=int, default=None, help="worker processes (default: the number of CPUs)"
    )
    x.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster instead (an address, or 'local'); the workers must see"
        " DIR/scenarios at the same path (a shared directory); needs pip install -e"
        " '.[cluster]'",
    )
    x.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    x.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.lab.campaign import CampaignStopped
    from swarm.lab.dask_pool import DaskMissing
    from swarm.lab.fuzz.campaign import FuzzError, read_spec, report_only, run_fuzz
    from swarm.lab.fuzz.generate import DrawError
    from swarm.lab.run_log import RunLogError

    if args.scenarios is not None and args.scenarios < 1:
        raise UserError("--scenarios must be at least 1")
    if args.jobs is not None and args.jobs < 1:
        raise UserError("--jobs must be at least 1")
    if args.seed is not None and args.seed < 0:
        raise UserError("--seed must be at least 0")
    try:
        if args.report is not None:
            out = Path(args.report)
            summary = report_only(out)
            done = summary["runs"]
            print(f"wrote the report of {done} runs in {out} (report: {out / 'report.md'})")
            return 0
        if args.resume is not None:
            out = campaign_dir(args, "fuzz")
            spec = read_spec(out)
            asked = _spec(args, spec)
            if asked != spec:
                raise UserError(f"--resume {out}: the options given differ from its fuzz.json")
        else:
            out = campaign_dir(args, "fuzz")
            spec = _spec(args, None)
        records = run_fuzz(
            out,
            spec,
            workers=args.jobs,
            progress=not args.no_progress,
            resume=args.resume is not None,
            scheduler=args.scheduler,
        )
    except (FuzzError, RunLogError, DaskMissing, DrawError) as e:
        raise UserError(str(e)) from None
    except CampaignStopped as e:
        print(f"swarm: {e}", file=sys.stderr)
        return e.exit_code
    print(f"ran {len(records)} scenarios in {out} (report: {out / 'report.md'})")
    return 0


def _spec(args: argparse.Namespace, base: FuzzSpec | None) -> FuzzSpec:
    """The campaign the options ask for; an option not given comes from `base` (a resume)."""
    from swarm.lab.fuzz.campaign import FuzzSpec

    if base is None:
        base = FuzzSpec(seed=1, scenarios=100)
    return FuzzSpec(
        seed=base.seed if args.seed is None else args.seed,
        scenarios=base.scenarios if args.scenarios is None else args.scenarios,
        channels=base.channels if args.channels is None else tuple(dict.fromkeys(args.channels)),
        method=base.method if args.method is None else args.method,
        until_s=base.until_s if args.until is None else args.until,
    )
