"""Running a campaign's jobs in worker processes that stop when the campaign is stopped.

The campaign's process owns the signals: workers ignore SIGINT (a Ctrl-C in
a terminal reaches the whole process group) and keep the default SIGTERM,
while the parent turns SIGINT and SIGTERM into `Stopped`. On the way out,
for whatever reason, the parent terminates (then kills) every worker it
started, so no pool process outlives it; a parent killed outright (SIGKILL)
cannot, so each worker also leaves by itself once its parent is gone. Each finished job is handed to
`on_done` in the parent as it completes, so its caller can make it durable
before the next one.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from types import FrameType

from swarm.lab.jobs import Job, RunOutput, run_job_safe

STOP_GRACE_S = 5.0  # how long a terminated worker may take before it is killed
PARENT_POLL_S = 0.5  # how often a worker checks that the campaign's process is alive


class Stopped(BaseException):
    """SIGINT or SIGTERM reached the campaign (a BaseException, like KeyboardInterrupt,
    so that no `except Exception` of a run swallows it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class WorkerDied(RuntimeError):
    """A worker process ended without answering (killed, out of memory)."""


def _worker_init(parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()


def _exit_with_parent(parent: int) -> None:
    """A parent killed hard (SIGKILL, OOM) cannot stop its workers; they notice and leave."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise `Stopped` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        raise Stopped(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while workers are being stopped: a second Ctrl-C must not
    interrupt the clean-up and orphan them (a held signal is delivered afterwards)."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _stop_workers(workers: list[multiprocessing.process.BaseProcess]) -> None:
    for p in workers:
        p.terminate()
    for p in workers:
        p.join(STOP_GRACE_S)
        if p.is_alive():
            p.kill()
            p.join()


def run_jobs(
    jobs: Iterable[Job],
    workers: int,
    on_done: Callable[[Job, RunOutput], None],
) -> None:
    """Run each job once on `workers` processes (in this process if workers <= 1).

    A job that raises comes back as a failed `RunOutput`; `Stopped` and
    `WorkerDied` end the whole run, after every worker has been stopped.
    """
    todo = list(dict.fromkeys(jobs))
    if workers <= 1:
        for job in todo:
            on_done(job, run_job_safe(job))
        return
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(
        max_workers=workers, initializer=_worker_init, initargs=(os.getpid(),)
    )
    clean = False
    try:
        pending: dict[Future[RunOutput], Job] = {pool.submit(run_job_safe, j): j for j in todo}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                job = pending.pop(fut)
                try:
                    out = fut.result()
                except BrokenProcessPool as e:
                    raise WorkerDied(
                        f"a worker process died (killed, or out of memory?) running {job}"
                    ) from e
                on_done(job, out)
        clean = True
    finally:
        with _signals_blocked():
            if not clean:
                _stop_workers([p for p in multiprocessing.active_children() if p not in before])
            pool.shutdown(wait=True, cancel_futures=True)
