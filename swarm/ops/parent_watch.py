"""The launcher's own lifetime: it stops its swarm when whoever started it goes away.

The children of a launch notice the launcher's death (swarm.live.common.Lifetime);
this is the same for the launcher and its parent (a shell, `swarm bench live`, a
test, `timeout`). Otherwise a killed parent leaves the launcher, and so the whole
swarm, running forever under init.

On Linux the kernel tells us at once: `prctl(PR_SET_PDEATHSIG, SIGTERM)` makes
the parent's exit deliver SIGTERM, which the launcher already handles as a clean
stop. The request is made by the launcher itself, so nothing its parent does
(a new session, `start_new_session=True`) can lose it; the parent may have died
before the request, so getppid() is compared with the parent seen at start right
after it. A poll of getppid() backs it up everywhere (other systems, no libc).

PR_SET_PDEATHSIG fires when the *thread* that forked us exits; every caller in
this project forks from its main thread, as `subprocess` does by default.
"""

from __future__ import annotations

import asyncio
import ctypes
import ctypes.util
import os
import signal
import sys
from collections.abc import Callable

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
POLL_S = 0.25


def set_parent_death_signal(sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send `sig` when our parent exits; whether it was set."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


class ParentWatch:
    """Calls `on_gone` once when the process that started this one has exited."""

    def __init__(self, on_gone: Callable[[], None], parent: int | None = None) -> None:
        # The parent seen at start: read it as early as possible (the caller may pass what
        # it read before its heavy imports), since a parent that dies before that goes unseen.
        self.parent = os.getppid() if parent is None else parent
        self.on_gone = on_gone
        self.kernel = False  # PR_SET_PDEATHSIG in force
        self._fired = False
        self._task: asyncio.Task[None] | None = None

    def gone(self) -> bool:
        """Whether our parent has exited (we were reparented)."""
        return os.getppid() != self.parent

    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        """Arm the kernel's signal, close the race with the parent's exit, start the poll.

        Call it after the SIGTERM handler is installed, so the signal stops cleanly.
        """
        self.kernel = set_parent_death_signal(signal.SIGTERM)
        self._task = loop.create_task(self._poll())
        if self.gone():  # died before the request: the kernel will not tell us
            self._fire()

    def _fire(self) -> None:
        if not self._fired:
            self._fired = True
            self.on_gone()

    async def _poll(self) -> None:
        while not self._fired:
            await asyncio.sleep(POLL_S)
            if self.gone():
                self._fire()

    def close(self) -> None:
        """Stop watching (and disarm the kernel's signal: the swarm is already stopped)."""
        if self._task is not None:
            self._task.cancel()
        if self.kernel:
            set_parent_death_signal(0)
            self.kernel = False
