"""The `swarm` command line: the top-level parser and the error handling around a command.

Each command is its own module in this package (`swarm.cli.sim`, `swarm.cli.bench`, ...)
with `add_parser(sub)` and `run(args) -> int`. Commands import what they need lazily
inside `run`, so `swarm --help` is instant. Every user error (a bad scenario file, an
unknown method) is one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import os

# The simulator's linear algebra is on small matrices, where OpenBLAS worker threads only
# add synchronisation (A/B on this 2-core machine: a few per cent faster in-process with one
# thread, results bit-identical), and `swarm experiments` parallelises with processes, which
# BLAS threads would oversubscribe. Set before numpy is first imported; an explicit setting
# in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import argparse
import sys
from collections.abc import Sequence

from swarm.cli import (
    bench,
    chaos,
    config,
    experiments,
    fuzz,
    hosts,
    kill,
    launch,
    netem,
    node,
    restart,
    router,
    sim,
    status,
    tls,
)
from swarm.cli.common import EXIT_USAGE, UserError

# The commands in the order `swarm --help` lists them.
COMMANDS = (
    sim,
    chaos,
    bench,
    experiments,
    fuzz,
    node,
    launch,
    status,
    kill,
    restart,
    netem,
    router,
    hosts,
    tls,
    config,
)


def command_name(command: object) -> str:
    """The subcommand a module adds: its own name (`swarm.cli.status` adds `status`)."""
    return str(getattr(command, "__name__", "")).rsplit(".", 1)[-1]


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole parser, or (`only`) the top level with just that command's subparser.

    Building all twelve subparsers costs tens of milliseconds, which `swarm status`
    (meant to answer at once) should not pay; `swarm --help` and an unknown
    command still get every one.
    """
    p = argparse.ArgumentParser(
        prog="swarm",
        description="AUV swarm hunting a moving target: simulate in-process, run live over "
        "Zenoh, inject faults, benchmark.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        if only is None or command_name(command) == only:
            command.add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    names = {command_name(c) for c in COMMANDS}
    parser = build_parser(args_in[0] if args_in and args_in[0] in names else None)
    args = parser.parse_args(args_in)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    from swarm.mission.config import ConfigError
    from swarm.mission.rundir import RunDirError

    try:
        return int(args.func(args) or 0)
    except (ConfigError, RunDirError, UserError) as e:
        print(f"swarm: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("swarm: interrupted", file=sys.stderr)
        return 130
