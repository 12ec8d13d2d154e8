"""Tasks of :func:`ntgdsl.batch.tasks.run_tasks` on a Dask distributed cluster: :class:`DaskCluster`.

The cluster is a scheduler (``dask scheduler``) and workers (``dask worker``) on one or several
machines, with ntg installed in the same version on each; ``"local"`` starts one here for the run
(:func:`local_cluster`), bound to 127.0.0.1. Functions are sent by reference, so workers import
them from their own ntg; arguments and results are small records.

A worker that dies while it runs a task makes the scheduler give up on the task
(:class:`distributed.KilledWorker`) once it has died on ``allowed-failures`` + 1 workers: the local
cluster sets that to 0, so the first death comes back here and :func:`~ntgdsl.batch.tasks.run_tasks`
runs the task once more. A remote scheduler applies its own setting first (default 3;
``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0 dask scheduler ...`` for the same behaviour).
A task past its ``timeout`` is reported ``timed_out`` and its result dropped: Dask cannot stop a
running task, so its worker finishes it first.
"""

from __future__ import annotations

import itertools
import logging
import os
import threading
import time
import traceback
from collections.abc import Callable
from contextlib import nullcontext
from typing import Any

from ntgdsl.batch.tasks import TaskStatus
from ntgdsl.errors import BatchError

log = logging.getLogger(__name__)

_PROCESS_LOCK = threading.Lock()
"""In a worker process: held while an exclusive task runs, so one runs at a time whatever the threads."""

_SESSION = itertools.count()

CONNECT_TIMEOUT = 30.0
"""Default seconds to reach a scheduler and to see its first worker."""


def _run_in_worker(
    fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any], exclusive: bool
) -> tuple[Any, float, str]:
    """What a worker runs: the task, timed [s], with the worker's address."""
    from distributed import get_worker

    with _PROCESS_LOCK if exclusive else nullcontext():
        t0 = time.perf_counter()
        value = fn(*args, **kwargs)
        seconds = time.perf_counter() - t0
    return value, seconds, get_worker().address


def local_cluster(workers: int | None = None) -> Any:
    """A ``distributed.LocalCluster`` on 127.0.0.1: ``workers`` processes (default: one per core) of one
    thread each, no dashboards, ``allowed_failures`` 0 (a task whose worker dies comes back at once).
    Every port it opens is on the loopback interface."""
    try:
        from distributed import LocalCluster
    except ImportError as e:
        raise BatchError(_NOT_INSTALLED) from e
    n = workers or os.cpu_count() or 1
    return LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        worker_dashboard_address=None,
        silence_logs=logging.CRITICAL,
        # no dashboard; its HTTP server (health, metrics) on a free loopback port, not 8787
        scheduler_kwargs={"allowed_failures": 0, "dashboard_address": "127.0.0.1:0"},
    )


_NOT_INSTALLED = "Dask distributed is not installed; pip install 'ntg[cluster]' (or pip install 'dask[distributed]')"


class DaskCluster:
    """Runs tasks on a Dask scheduler; use in a ``with`` block.

    No more tasks are submitted than the workers have threads (processes if ``exclusive``), so the
    scheduler gives each to an idle worker and no worker holds a task it cannot start at once:
    when one dies, only the tasks it was running are charged an attempt. After a loss the list of
    workers is read again before anything else is submitted (the dead one is gone from it; its
    replacement joins when it has started).

    Parameters
    ----------
    address
        ``tcp://host:port`` of a running scheduler, or ``"local"`` (:func:`local_cluster`).
    workers
        Workers of the local cluster (only with ``"local"``).
    exclusive
        One task per worker process at a time, even on workers with several threads.
    connect_timeout
        Seconds to reach the scheduler and to see its first worker; default :data:`CONNECT_TIMEOUT`.
    """

    refresh_interval = 0.25
    """Seconds between looks at the scheduler's list of workers."""

    def __init__(
        self, address: str, workers: int | None = None, exclusive: bool = False, connect_timeout: float | None = None
    ) -> None:
        connect_timeout = CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
        try:
            from distributed import Client
        except ImportError as e:
            raise BatchError(_NOT_INSTALLED) from e
        self.exclusive = exclusive
        self._futures: dict[Any, tuple[int, float, str]] = {}
        self._queue: list[tuple[int, Callable[..., Any], tuple[Any, ...], dict[str, Any], float | None]] = []
        self._capacity: dict[str, int] = {}
        self._seen = -1.0
        self._session = f"ntg-{os.getpid()}-{next(_SESSION)}"
        self._counter = itertools.count()
        self._cluster = local_cluster(workers) if address == "local" else None
        target = self._cluster.scheduler_address if self._cluster is not None else address
        try:
            self.client = Client(target, timeout=connect_timeout, set_as_default=False)
        except (OSError, TimeoutError) as e:
            self._close_cluster()
            raise BatchError(
                f"cannot reach the Dask scheduler at {address} ({e}); "
                "is `dask scheduler` running there, and is the address the one it printed?"
            ) from None
        try:
            self.client.wait_for_workers(1, timeout=connect_timeout)
        except (OSError, TimeoutError):
            self.close()
            raise BatchError(
                f"the Dask scheduler at {address} has no workers after {connect_timeout:g} s; start "
                f"some with `dask worker {target} --host <this worker's address>`"
            ) from None
        self._refresh(force=True)
        where = "a local Dask cluster" if self._cluster is not None else f"the Dask scheduler at {address}"
        threads = sum(self.client.nthreads().values())
        self.description = f"{where}: {len(self._capacity)} worker processes, {threads} threads" + (
            ", one task per process at a time" if exclusive else ""
        )

    @property
    def scheduler_address(self) -> str:
        """The scheduler's ``tcp://host:port``."""
        scheduler = self.client.scheduler
        assert scheduler is not None and scheduler.address is not None  # the client connected in __init__
        return scheduler.address

    def workers(self) -> int:
        """Worker processes connected now."""
        return len(self.client.nthreads())

    def _refresh(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._seen > self.refresh_interval:
            self._capacity = {a: (1 if self.exclusive else max(1, int(n))) for a, n in self.client.nthreads().items()}
            self._seen = now

    @property
    def slots(self) -> int:
        """Tasks at once: worker processes if exclusive, else their threads (as last seen)."""
        self._refresh()
        return max(1, sum(self._capacity.values()))

    def _dispatch(self) -> None:
        while self._queue and len(self._futures) < self.slots:
            key, fn, args, kwargs, timeout = self._queue.pop(0)
            name = f"{self._session}-{key}-{next(self._counter)}"
            fut = self.client.submit(_run_in_worker, fn, args, kwargs, self.exclusive, key=name, pure=False)
            deadline = time.perf_counter() + timeout if timeout is not None else float("inf")
            self._futures[fut] = (key, deadline, "")

    def start(
        self, key: int, fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any], timeout: float | None
    ) -> None:
        self._queue.append((key, fn, args, kwargs, timeout))
        self._dispatch()

    def wait(self, timeout: float) -> list[tuple[int, TaskStatus, Any, str, float]]:
        from distributed import KilledWorker
        from distributed import wait as dask_wait

        now = time.perf_counter()
        soonest = min([d for _, d, _ in self._futures.values()] + [now + timeout])
        if self._queue:  # waiting for a worker (one that died is being replaced): look again soon
            soonest = min(soonest, now + self.refresh_interval)
        done: set = set()
        if self._futures:
            try:
                with self.client.as_current():
                    done, _ = dask_wait(
                        list(self._futures), timeout=max(0.01, soonest - now), return_when="FIRST_COMPLETED"
                    )
            except TimeoutError:
                pass
        else:
            time.sleep(max(0.0, soonest - now))
        events = []
        for fut in done:
            key, _, addr = self._futures.pop(fut)
            if fut.status == "finished":
                value, seconds, worker = fut.result()
                events.append((key, TaskStatus.DONE, value, worker, seconds))
            elif fut.status == "cancelled":
                events.append(
                    (
                        key,
                        TaskStatus.LOST,
                        "the scheduler cancelled the task (its scheduler or connection was lost)",
                        addr,
                        float("nan"),
                    )
                )
            else:
                e = fut.exception()
                if isinstance(e, KilledWorker):
                    where = getattr(getattr(e, "last_worker", None), "address", "") or "process"
                    events.append((key, TaskStatus.LOST, f"its Dask worker {where} died", where, float("nan")))
                else:
                    text = "".join(traceback.format_exception_only(type(e), e)).strip()
                    events.append((key, TaskStatus.RAISED, text, addr, float("nan")))
            fut.release()
        now = time.perf_counter()
        for fut, (key, deadline, addr) in list(self._futures.items()):
            if now > deadline:
                del self._futures[fut]
                fut.cancel()
                events.append(
                    (
                        key,
                        TaskStatus.TIMED_OUT,
                        "no answer within its time limit; result dropped (Dask cannot stop "
                        "a running task: its worker finishes it first)",
                        addr,
                        float("nan"),
                    )
                )
        self._refresh(force=any(kind == TaskStatus.LOST for _, kind, *_ in events))
        self._dispatch()
        return events

    def _close_cluster(self) -> None:
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def close(self, kill: bool = False) -> None:
        """Cancel what is still running or queued, disconnect, and stop the local cluster if one was started."""
        self._queue.clear()
        if self._futures:
            self.client.cancel(list(self._futures))
            self._futures.clear()
        self.client.close()
        self._close_cluster()

    def __enter__(self) -> DaskCluster:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close(kill=exc[0] is not None)
