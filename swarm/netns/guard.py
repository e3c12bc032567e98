"""Run a command that dies with the process that started it (`swarm.netns.harness`).

    python -m swarm.netns.guard PID -- CMD [ARG...]

The harness starts every process in a host as `ip netns exec NS python -m
swarm.netns.guard PID -- CMD...`: `ip` execs into this guard, whose parent is then
the harness (PID). The guard asks the kernel for SIGTERM on its parent's death
(PR_SET_PDEATHSIG, which survives the exec below), then checks that the parent is
still PID: if the harness died before the request, nothing would ever send the
signal, so the guard exits instead of running an orphan. Then it execs CMD.
"""

from __future__ import annotations

import os
import signal
import sys

from swarm.ops.parent_watch import set_parent_death_signal

EXIT_ORPHANED = 70


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] != "--" or not argv[0].isdigit():
        print("usage: python -m swarm.netns.guard PARENT_PID -- CMD [ARG...]", file=sys.stderr)
        return 2
    parent, cmd = int(argv[0]), argv[2:]
    set_parent_death_signal(signal.SIGTERM)
    if os.getppid() != parent:
        return EXIT_ORPHANED  # the starter is gone already: run nothing
    os.execvp(cmd[0], cmd)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
