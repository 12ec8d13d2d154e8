"""A pool of worker processes on this machine for :func:`ntgdsl.batch.tasks.run_tasks`: :class:`ProcessPool`.

Each worker is a process that imports ntg once, says "ready", then runs one task at a time,
sent and answered over its own pipe; so the pool knows which task every worker holds. A worker
that dies (killed, out of memory, a segmentation fault in a solver) is reported as ``lost`` for
the task it held and replaced; a task that overruns its ``timeout`` has its worker killed and
replaced. On Linux the workers are forked from this process (no second import of numpy, scipy
and ntg: a worker is ready in milliseconds); elsewhere they are spawned (fresh interpreters).
Workers ignore Ctrl-C: the calling process handles it and kills them (``close(kill=True)``).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import wait as wait_for
from typing import Any

from ntgdsl.batch.tasks import TaskStatus
from ntgdsl.errors import BatchError

log = logging.getLogger(__name__)

PRELOAD = ("ntgdsl", "ntgdsl.solve", "ntgdsl.verify")
"""Modules a spawned worker imports before it is ready (forked ones have them already)."""


def _worker_main(conn: Any, preload: tuple[str, ...]) -> None:
    """Loop of a worker process: receive ``(key, fn, args, kwargs)``, answer ``(key, kind, value, seconds)``."""
    import importlib
    import signal
    import traceback
    import warnings

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it kills this process
    logging.disable(logging.CRITICAL)
    warnings.simplefilter("ignore")
    for name in preload:
        importlib.import_module(name)
    conn.send(("ready", os.getpid()))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        key, fn, args, kwargs = msg
        t0 = time.perf_counter()
        try:
            reply = (key, TaskStatus.DONE, fn(*args, **kwargs), time.perf_counter() - t0)
        # a process boundary: whatever the task raises is its outcome (RAISED), and the worker goes on
        except Exception as e:
            reply = (
                key,
                TaskStatus.RAISED,
                "".join(traceback.format_exception_only(type(e), e)).strip(),
                time.perf_counter() - t0,
            )
        try:
            conn.send(reply)
        # pickling the result may raise anything (PicklingError, TypeError, AttributeError, RecursionError, ...):
        # it is the task's outcome, not the end of the worker
        except Exception as e:
            conn.send((key, TaskStatus.RAISED, f"the result cannot be sent back: {type(e).__name__}: {e}", reply[3]))


@dataclass
class _Worker:
    proc: Any
    conn: Any
    started: float
    pid: int | None = None
    key: int | None = None
    sent: float = 0.0
    deadline: float = float("inf")

    @property
    def ready(self) -> bool:
        return self.pid is not None

    @property
    def name(self) -> str:
        return f"pid {self.pid or self.proc.pid}"


class ProcessPool:
    """Up to ``jobs`` worker processes, started as tasks arrive; use in a ``with`` block.

    Parameters
    ----------
    jobs
        Worker processes, >= 1: tasks that run at the same time.
    method
        ``multiprocessing`` start method; default ``fork`` on Linux, else ``spawn``.
    """

    start_timeout = 120.0
    """Seconds a new worker may take to import ntg and say it is ready."""

    max_start_failures = 3
    """Workers that may die or hang while starting, in a row, before the pool gives up (:class:`BatchError`)."""

    def __init__(self, jobs: int, method: str | None = None) -> None:
        if jobs < 1:
            raise ValueError(f"jobs must be >= 1, got {jobs}")
        self.jobs = jobs
        self._ctx = mp.get_context(method or ("fork" if sys.platform.startswith("linux") else "spawn"))
        self._workers: list[_Worker] = []
        self._queue: list[tuple[int, Callable[..., Any], tuple[Any, ...], dict[str, Any], float | None]] = []
        self._failed: list[tuple[int, TaskStatus, Any, str, float]] = []
        self._start_failures = 0
        self.description = f"{jobs} worker process{'es' * (jobs != 1)} on this machine"

    @property
    def slots(self) -> int:
        return self.jobs

    def pids(self) -> list[int]:
        """Process ids of the workers alive now."""
        return [w.proc.pid for w in self._workers if w.proc.is_alive()]

    # ----------------------------------------------------------------- workers

    def _spawn(self) -> None:
        parent, child = self._ctx.Pipe()
        # every concrete start method's context has Process; typeshed's BaseContext (get_context of a str) does not
        proc = self._ctx.Process(  # type: ignore[attr-defined]
            target=_worker_main, args=(child, PRELOAD), daemon=True, name="ntg-worker"
        )
        proc.start()
        child.close()
        self._workers.append(_Worker(proc, parent, time.perf_counter()))

    def _remove(self, w: _Worker, kill: bool) -> None:
        if kill and w.proc.is_alive():
            w.proc.kill()
        w.proc.join(5.0)
        if w.proc.is_alive():  # asked to stop but still busy
            w.proc.kill()
            w.proc.join(5.0)
        w.conn.close()
        self._workers.remove(w)

    def _dispatch(self) -> None:
        """Send queued tasks to idle workers; start workers up to ``jobs`` for the rest."""
        while self._queue:
            idle = next((w for w in self._workers if w.ready and w.key is None), None)
            if idle is None:
                starting = sum(not w.ready for w in self._workers)
                while starting < len(self._queue) and len(self._workers) < self.jobs:
                    self._spawn()
                    starting += 1
                return
            key, fn, args, kwargs, timeout = self._queue.pop(0)
            idle.key, idle.sent = key, time.perf_counter()
            idle.deadline = idle.sent + timeout if timeout is not None else float("inf")
            try:
                idle.conn.send((key, fn, args, kwargs))
            except (OSError, EOFError):
                pass  # died meanwhile: wait() sees it and reports the task lost
            # arguments that cannot be pickled may raise anything (PicklingError, TypeError, AttributeError, ...):
            # the task's outcome, not the end of the run
            except Exception as e:
                idle.key = None
                self._failed.append(
                    (
                        key,
                        TaskStatus.RAISED,
                        f"the task cannot be sent to a worker: {type(e).__name__}: {e}",
                        idle.name,
                        float("nan"),
                    )
                )

    def _died(self, w: _Worker, events: list[tuple[int, TaskStatus, Any, str, float]]) -> None:
        code = w.proc.exitcode if not w.proc.is_alive() else None
        self._remove(w, kill=True)
        how = f"exit code {code}" if code is None or code >= 0 else f"killed by signal {-code}"
        if w.key is not None:
            events.append((w.key, TaskStatus.LOST, f"worker process {w.pid} died ({how})", w.name, float("nan")))
        elif not w.ready:
            self._start_failures += 1
            if self._start_failures >= self.max_start_failures:
                raise BatchError(f"{self._start_failures} worker processes died while starting (last: {how})")

    # ----------------------------------------------------------------- executor

    def start(
        self, key: int, fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any], timeout: float | None
    ) -> None:
        self._queue.append((key, fn, args, kwargs, timeout))
        self._dispatch()

    def wait(self, timeout: float) -> list[tuple[int, TaskStatus, Any, str, float]]:
        events, self._failed = self._failed, []
        now = time.perf_counter()
        soonest = min(
            [w.deadline for w in self._workers if w.key is not None]
            + [w.started + self.start_timeout for w in self._workers if not w.ready]
            + [now + timeout]
        )
        if not events and self._workers:
            handles = [w.conn for w in self._workers] + [w.proc.sentinel for w in self._workers]
            wait_for(handles, max(0.0, soonest - now))
        for w in list(self._workers):
            try:
                while w.conn.poll():
                    msg = w.conn.recv()
                    if msg[0] == "ready":
                        w.pid = msg[1]
                        self._start_failures = 0
                        continue
                    key, kind, value, seconds = msg
                    events.append((key, kind, value, w.name, seconds))
                    w.key, w.deadline = None, float("inf")
            except (EOFError, OSError):
                self._died(w, events)
                continue
            if not w.proc.is_alive():
                self._died(w, events)
        now = time.perf_counter()
        for w in list(self._workers):
            if w.key is not None and now > w.deadline:
                events.append(
                    (
                        w.key,
                        TaskStatus.TIMED_OUT,
                        f"no answer after {now - w.sent:.3g} s: worker process {w.pid} killed",
                        w.name,
                        now - w.sent,
                    )
                )
                w.key = None
                self._remove(w, kill=True)
            elif not w.ready and now > w.started + self.start_timeout:
                log.warning("worker process %s did not start within %g s; killed", w.proc.pid, self.start_timeout)
                self._remove(w, kill=True)
                self._start_failures += 1
                if self._start_failures >= self.max_start_failures:
                    raise BatchError(
                        f"{self._start_failures} worker processes did not start within {self.start_timeout:g} s"
                    )
        self._dispatch()
        return events

    def close(self, kill: bool = False) -> None:
        """Stop the workers: ask them to finish (or kill them now with ``kill``)."""
        self._queue.clear()
        for w in list(self._workers):
            try:
                if not kill and w.key is None:
                    w.conn.send(None)
            except (OSError, EOFError):
                pass
            self._remove(w, kill=kill or w.key is not None)

    def __enter__(self) -> ProcessPool:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close(kill=exc[0] is not None)
