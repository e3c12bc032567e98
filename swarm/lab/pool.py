"""Running a campaign's jobs in worker processes that stop when the campaign is stopped.

The campaign's process owns the signals: workers ignore SIGINT (a Ctrl-C in
a terminal reaches the whole process group) and keep the default SIGTERM,
while the parent turns SIGINT and SIGTERM into `Stopped`. On the way out,
for whatever reason, the parent terminates (then kills) every worker it
started, so no pool process outlives it; a parent killed outright (SIGKILL)
cannot, so each worker also leaves by itself once its parent is gone. Each finished job is handed to
`on_done` in the parent as it completes, so its caller can make it durable
before the next one. A worker that dies (OOM killer, `kill -9`) costs the
campaign only the job that killed it (see `run_jobs`).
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
    """A worker process ended without answering (killed, out of memory): the error a job
    that kills its worker comes back with."""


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


MAX_BREAKS = 2  # pools a job may be pending in when they break before it runs alone
SOLO_TRIES = 2  # alone, a job whose worker dies this many times is the one that kills it


def run_jobs(
    jobs: Iterable[Job],
    workers: int,
    on_done: Callable[[Job, RunOutput], None],
) -> None:
    """Run each job once on `workers` processes (in this process if workers <= 1).

    A job that raises comes back as a failed `RunOutput`. A worker that dies
    (killed, out of memory) breaks its pool, and every job not yet finished
    with it: those go to a fresh pool. The dead worker's job is not known,
    so a job pending in `MAX_BREAKS` broken pools then runs alone in a pool of
    one; if its worker dies there `SOLO_TRIES` times it is the one that kills
    it (a worker killed from outside once does not fail it): it comes back as
    a failed output (`WorkerDied` as its error), which `--resume` retries, and
    the rest go on.
    `Stopped` ends the whole run, after every worker has been stopped.
    """
    todo = list(dict.fromkeys(jobs))
    if workers <= 1:
        for job in todo:
            on_done(job, run_job_safe(job))
        return
    breaks: dict[Job, int] = {}
    while todo:
        alone = [j for j in todo if breaks.get(j, 0) >= MAX_BREAKS]
        if alone:
            job = alone[0]
            if all(_run_pool([job], 1, on_done) for _ in range(SOLO_TRIES)):
                on_done(job, _died(job))
            todo.remove(job)
            continue
        todo = _run_pool(todo, workers, on_done)
        for job in todo:
            breaks[job] = breaks.get(job, 0) + 1


def _died(job: Job) -> RunOutput:
    why = f"its worker process died (killed, or out of memory?) running {job}"
    return RunOutput({}, None, {"type": WorkerDied.__name__, "message": why})


@contextlib.contextmanager
def worker_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A process pool whose workers ignore SIGINT and leave when this process dies.

    Left by an exception (a `Stopped` signal included), the block first
    terminates, then kills, every worker it started, with SIGINT and SIGTERM
    held so that a second Ctrl-C cannot orphan them; left normally, the pool
    is shut down and joined.
    """
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(
        max_workers=workers, initializer=_worker_init, initargs=(os.getpid(),)
    )
    clean = False
    try:
        yield pool
        clean = True
    finally:
        with _signals_blocked():
            if not clean:
                _stop_workers([p for p in multiprocessing.active_children() if p not in before])
            pool.shutdown(wait=True, cancel_futures=True)


def _run_pool(
    todo: list[Job], workers: int, on_done: Callable[[Job, RunOutput], None]
) -> list[Job]:
    """Run `todo` on a fresh pool; the jobs left unfinished if a worker died ([] if none)."""
    with worker_pool(workers) as pool:
        pending: dict[Future[RunOutput], Job] = {pool.submit(run_job_safe, j): j for j in todo}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = False
            for fut in finished:
                try:
                    out = fut.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                on_done(pending.pop(fut), out)
            if broken:  # the others are lost with the pool, but for any already answered
                left = []
                for fut, job in pending.items():
                    if fut.done() and not fut.cancelled() and fut.exception() is None:
                        on_done(job, fut.result())
                    else:
                        left.append(job)
                return left
        return []
