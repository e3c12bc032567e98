"""`swarm config`: list every scenario key with its default and meaning."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    k = sub.add_parser("config", help="list every scenario key with its default and meaning")
    k.add_argument("grep", nargs="?", default="", help="only keys containing this text")
    k.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.mission.config import describe_fields
    from swarm.mission.scenario import Scenario

    for key, tp, default, help_ in describe_fields(Scenario):
        if args.grep and args.grep not in key:
            continue
        d = "" if default is None or default == () else f" = {default!r}"
        print(f"{key}{d}  ({tp})\n    {help_}")
    return 0
