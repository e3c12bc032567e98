"""The per-user run directory: checked before it is trusted, never repaired.

Registry entries, swarm keys, logs, results and Raft state live there, so
whoever can write the directory can plant a symlink or a fake entry. It must
therefore be a real directory (not a symlink to one), owned by this user, with
no access for group or others. A missing one is created so; anything else is
refused with a `RunDirError` naming it (one line, exit status 2 at the command
line). A directory someone else prepared is not ours to chmod or chown.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path


class RunDirError(Exception):
    """The run directory (or a swarm's directory in it) is unsafe; str() names it and why."""


def problem(st: os.stat_result, uid: int) -> str | None:
    """Why a directory with this lstat is not private to `uid`, or None if it is."""
    if stat.S_ISLNK(st.st_mode):
        return "a symlink"
    if not stat.S_ISDIR(st.st_mode):
        return "not a directory"
    if st.st_uid != uid:
        return f"owned by uid {st.st_uid}, not by you (uid {uid})"
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        return f"mode {mode:04o}, open to group or others"
    return None


def check_private_dir(path: Path) -> Path:
    """`path` if it is a real directory owned by this user with mode 0700 (lstat: no symlink)."""
    try:
        st = os.lstat(path)
    except OSError as e:
        raise RunDirError(f"run directory {path}: {e.strerror}") from None
    why = problem(st, os.geteuid())
    if why is not None:
        raise RunDirError(
            f"run directory {path} is {why}; expected a real directory owned by you with mode "
            "0700: remove it, or set SWARM_RUNTIME_DIR to another path"
        )
    return path


def ensure_private_dir(path: Path) -> Path:
    """`path`, created 0700 if missing (its parents as usual), then checked."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    except OSError as e:
        raise RunDirError(f"cannot create run directory {path}: {e.strerror}") from None
    return check_private_dir(path)
