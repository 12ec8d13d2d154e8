"""The executor for ``--jobs N`` / ``--scheduler ADDRESS`` (:func:`make_executor`): this process, worker processes
of this machine (:class:`~ntgdsl.batch.process_pool.ProcessPool`) or a Dask cluster
(:class:`~ntgdsl.batch.dask_.DaskCluster`)."""

from __future__ import annotations

from ntgdsl.batch.process_pool import ProcessPool
from ntgdsl.batch.tasks import Executor, Serial


def make_executor(
    jobs: int | None = None, scheduler: str | None = None, *, exclusive: bool = False, isolate: bool = False
) -> Executor:
    """The executor for ``--jobs N`` / ``--scheduler ADDRESS``, to be used in a ``with`` block.

    Parameters
    ----------
    jobs
        Worker processes on this machine, >= 1 (default 1: this process, unless ``isolate``); with
        ``scheduler="local"``, the local cluster's workers (default: one per core). Not with a
        remote scheduler, whose workers are its own.
    scheduler
        ``tcp://host:port`` of a running Dask scheduler, or ``"local"`` for a local cluster bound to
        127.0.0.1 (started here, stopped at the end).
    exclusive
        On Dask, one task per worker process at a time even if the worker has several threads
        (timed runs: solves sharing a process perturb each other's timings).
    isolate
        One job runs in a worker process too (so that a time limit can be enforced by a kill).

    Raises
    ------
    ValueError
        ``jobs`` < 1, or ``jobs`` with a remote scheduler.
    BatchError
        The scheduler cannot be reached or has no workers, or Dask is not installed.
    """
    if jobs is not None and jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    if scheduler is not None:
        if jobs is not None and scheduler != "local":
            raise ValueError(
                f"jobs ({jobs}) cannot be set for the scheduler at {scheduler}: its workers are "
                "started with `dask worker` (give jobs only with the local scheduler)"
            )
        from ntgdsl.batch.dask_ import DaskCluster  # lazy: Dask is an optional dependency (ntg[cluster])

        return DaskCluster(scheduler, workers=jobs, exclusive=exclusive)
    if (jobs or 1) == 1 and not isolate:
        return Serial()
    return ProcessPool(jobs or 1)
