"""Running a campaign's jobs on a Dask distributed cluster (`swarm experiments --scheduler`).

The same contract as `swarm.lab.pool.run_jobs`: each job runs once, a job that
raises comes back as a failed `RunOutput` (`run_job_safe` catches it on the
worker), and every finished job is handed to `on_done` in this process as it
completes, so the campaign appends its lines to runs.jsonl as they come. A
job's result depends on nothing but the job, so a cluster gives the same
runs.jsonl as the process pool.

`address` is a scheduler's address (`tcp://HOST:8786`, from `dask scheduler`)
or "local", which starts a `LocalCluster` of `workers` single-threaded worker
processes here and stops it afterwards. On the way out, for whatever reason
(`Stopped` from Ctrl-C included), the futures still pending are cancelled and
the client (and a local cluster) closed. Dask is optional: `pip install -e
'.[cluster]'`; without it this module says so in one line.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from swarm.lab.jobs import Job, RunOutput, run_job_safe

LOCAL = "local"


class DaskMissing(RuntimeError):
    """--scheduler needs dask.distributed, which is an optional extra."""


def _distributed() -> Any:
    try:
        import dask.distributed as dd
    except ImportError as e:
        raise DaskMissing(
            "--scheduler needs Dask: pip install -e '.[cluster]' (dask[distributed])"
        ) from e
    return dd


def run_jobs_dask(
    jobs: Iterable[Job],
    address: str,
    workers: int,
    on_done: Callable[[Job, RunOutput], None],
) -> None:
    """Run each job once on the cluster at `address` ("local": a LocalCluster here)."""
    dd = _distributed()
    todo = list(dict.fromkeys(jobs))
    cluster = None
    if address == LOCAL:
        cluster = dd.LocalCluster(
            n_workers=max(1, workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,  # logging.ERROR: the campaign's progress bar is the output
        )
        client = dd.Client(cluster)
    else:
        client = dd.Client(address, timeout=30)
    futures: dict[Any, Job] = {}
    try:
        # pure=False: equal jobs are deduplicated above; each submission must run.
        futures = {client.submit(run_job_safe, job, pure=False): job for job in todo}
        for fut in dd.as_completed(list(futures)):
            try:
                out = fut.result()
            except Exception as e:  # noqa: BLE001 - the cluster's error (KilledWorker, ...)
                # run_job_safe returns a run's own errors; this one is the cluster's: Dask
                # has already rerun the task on other workers (distributed's
                # allowed-failures) and they kept dying. Dask counts every task assigned
                # to a dying worker, so a task queued behind a killer can end here too:
                # a failed line, which --resume retries, and the campaign goes on.
                out = RunOutput({}, None, {"type": type(e).__name__, "message": str(e)})
            on_done(futures[fut], out)
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
        client.close()
        if cluster is not None:
            cluster.close()
