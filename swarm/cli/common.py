"""What the `swarm` command modules share: the user error, its exit status, shared options.

Nothing here imports the packages the commands drive at module level, so building
the parser (and `swarm --help`) stays instant.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

EXIT_USAGE = 2


class UserError(Exception):
    """An error the user can fix; printed as one line, exit status 2."""


def method_names() -> list[str]:
    """The names of the hunting methods, for `--method` choices."""
    from agents.methods import METHODS

    return list(METHODS)


def preset_names() -> list[str]:
    """The names of the scenario presets, for `--preset` choices."""
    from swarm.mission.presets import PRESETS

    return list(PRESETS)


def methods_help() -> str:
    """One line naming every hunting method with its help, for `--method` help texts."""
    from agents.methods import METHODS

    return "; ".join(f"{m.name}: {m.help}" for m in METHODS.values())


def add_swarm_option(p: argparse.ArgumentParser) -> None:
    """`--swarm`: which running swarm an operator command talks to."""
    p.add_argument("--swarm", default=None, help="which swarm (optional if only one runs)")


def ops_call(fn: Any, *a: Any) -> Any:
    """Call an operator function, turning its `OpsError` into a `UserError`."""
    from swarm.ops.errors import OpsError

    try:
        return fn(*a)
    except OpsError as e:
        raise UserError(str(e)) from None


def campaign_dir(args: argparse.Namespace, default: str) -> Path:
    """The directory a campaign command writes: `--resume DIR`, else `--out`, else `default`.

    `--resume` and `--out` naming different directories is a mistake, not a choice.
    """
    if args.resume is None:
        return Path(args.out if args.out is not None else default)
    out = Path(args.resume)
    if args.out is not None and Path(args.out).resolve() != out.resolve():
        raise UserError(f"--resume {out} and --out {args.out} name different directories")
    return out
