"""Where things are: the repository's scenarios, the default scenario, the per-user run directory.

Every module that needs a path asks here, so a move of a module never breaks
a path computed from its own location.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from swarm.mission.rundir import ensure_private_dir

REPO_ROOT = Path(__file__).resolve().parents[2]
CONFIGS = REPO_ROOT / "configs"
DEFAULT_SCENARIO = Path("configs") / "table1.toml"


class ScenarioPathError(ValueError):
    """The scenario file named (or the default) is not there; the message says where it looked."""


def resolve_scenario(arg: str | None) -> Path:
    """The scenario file: as given (cwd-relative), else relative to the repository checkout.

    The default, configs/table1.toml, lives in the repository next to the
    package (an editable install or a checkout); a wheel install does not
    ship configs/, and then a scenario file must be given.
    """
    rel = Path(arg) if arg else DEFAULT_SCENARIO
    for p in (rel, REPO_ROOT / rel) if not rel.is_absolute() else (rel,):
        if p.is_file():
            return p.resolve()
    if arg is None:
        raise ScenarioPathError(
            f"the default scenario {DEFAULT_SCENARIO} was not found in {Path.cwd()} nor in "
            f"{REPO_ROOT} (the package seems installed without the repository's configs/): "
            "pass a scenario file, e.g. swarm launch path/to/table1.toml"
        )
    raise ScenarioPathError(f"scenario file not found: {arg}")


def runtime_dir() -> Path:
    """$SWARM_RUNTIME_DIR, else $XDG_RUNTIME_DIR/auv-swarm, else /tmp/auv-swarm-<uid>.

    Created 0700 if missing; RunDirError if it is a symlink, someone else's or
    open to group or others (see swarm.mission.rundir).
    """
    env = os.environ.get("SWARM_RUNTIME_DIR")
    if env:
        d = Path(env)
    elif os.environ.get("XDG_RUNTIME_DIR") and os.access(os.environ["XDG_RUNTIME_DIR"], os.W_OK):
        d = Path(os.environ["XDG_RUNTIME_DIR"]) / "auv-swarm"
    else:
        d = Path(tempfile.gettempdir()) / f"auv-swarm-{os.getuid()}"
    return ensure_private_dir(d)


def child_env() -> dict[str, str]:
    """The environment for a child `python -m swarm.cli`: this one, with the checkout importable."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env
