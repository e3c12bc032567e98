"""`swarm status`: leader, term and every node of a running swarm, once or `--watch`ed.

The fast path asks the launcher's status socket (swarm.ops.status_socket) and
imports neither Zenoh nor numpy, so a call answers in well under a second; only
when no socket answers (a swarm started by hand, an older launcher) does it join
the mesh and listen (`--listen` seconds).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from typing import Any

from swarm.cli.common import UserError, add_swarm_option, ops_call


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    st = sub.add_parser("status", help="leader, term and every node of a running swarm")
    add_swarm_option(st)
    st.add_argument("--json", action="store_true", help="print one JSON object (per refresh)")
    st.add_argument(
        "--listen",
        type=float,
        default=1.0,
        help="seconds to listen on the bus when the launcher's status socket does not answer"
        " (default 1)",
    )
    st.add_argument(
        "--watch",
        type=float,
        nargs="?",
        const=2.0,
        default=None,
        metavar="S",
        help="refresh every S seconds (default 2) until Ctrl-C",
    )
    st.set_defaults(func=run)


def fetch(swarm: str | None, listen_s: float) -> dict[str, Any]:
    """The swarm's status: from its launcher's socket, else by listening on its mesh."""
    from swarm.ops import registry
    from swarm.ops.status_socket import read_status

    try:
        entry = registry.find(swarm)
    except LookupError as e:
        raise UserError(str(e)) from None
    path = entry.get("status_socket")
    s = read_status(path) if path else None
    if s is not None:
        return s
    from swarm.ops import client

    return ops_call(client.status, entry["swarm"], listen_s)


def watch(swarm: str | None, listen_s: float, period: float, as_json: bool) -> int:
    """Print the status every `period` seconds, in place on a terminal, until Ctrl-C."""
    from swarm.ops.status_view import format_status

    tty = sys.stdout.isatty() and not as_json
    shown = 0
    # Ctrl-C, `kill -INT` or SIGTERM stop it, also when started where SIGINT is ignored
    # (a background job of a non-interactive shell inherits SIG_IGN).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        while True:
            s = fetch(swarm, listen_s)
            if as_json:
                text = json.dumps(s)
            else:
                stamp = time.strftime("%H:%M:%S")
                text = f"{format_status(s)}\n  ({stamp}, every {period:g} s; Ctrl-C stops)"
            if tty and shown:
                sys.stdout.write(f"\033[{shown}F\033[J")  # back to the first line, clear below
            print(text if tty or as_json else text + "\n", flush=True)
            shown = text.count("\n") + 1
            time.sleep(period)
    except KeyboardInterrupt:
        return 0


def run(args: argparse.Namespace) -> int:
    if args.watch is not None:
        if not args.watch > 0:
            raise UserError(f"--watch: expected a positive number of seconds, got {args.watch}")
        return watch(args.swarm, args.listen, args.watch, args.json)
    s = fetch(args.swarm, args.listen)
    if args.json:
        print(json.dumps(s))
    else:
        from swarm.ops.status_view import format_status

        print(format_status(s))
    return 0
