"""Running many independent tasks, one implementation for every command that batches
(``ntg solve FILES...``, ``ntg compare``, ``ntg sweep``): :func:`run_tasks`.

A :class:`Task` is a call ``fn(*args, **kwargs)`` of an importable module-level function whose
arguments and result are small picklable records (a mission, the ``--json`` dict of a plan, a
comparison's :class:`~ntgdsl.report.run.Run`), never a transcription. Where it runs is the
executor's business; three do the same job:

* :class:`Serial`: in this process, one after the other (callbacks such as an SQP progress
  display may be passed, since nothing is pickled);
* :class:`~ntgdsl.batch.process_pool.ProcessPool`: N worker processes on this machine, one task per
  process at a time, a worker that overruns a task's time limit killed and replaced;
* :class:`~ntgdsl.batch.dask_.DaskCluster`: a Dask distributed scheduler (``tcp://host:port``) or a
  local one started for the run.

:func:`run_tasks` hands tasks to the executor as it has room, in input order, and returns one
:class:`Outcome` per task **in input order**, whatever order they finish in. A task whose worker
process dies under it is run again, once by default (``retries``), then reported as
:attr:`TaskStatus.LOST`; an exception raised by the task itself is a result
(:attr:`TaskStatus.RAISED`, not retried: it would raise again). Nothing else is lost: the other
tasks' outcomes are unaffected.

:func:`make_executor` turns the command-line choices (``--jobs N``, ``--scheduler ADDRESS``) into an
executor. Times are wall-clock seconds.
"""

from __future__ import annotations

import heapq
import logging
import time
import traceback
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Protocol, Self

log = logging.getLogger(__name__)


class TaskStatus(Enum):
    """How a task ended (values are the spellings in reports)."""

    DONE = "done"
    RAISED = "raised"
    LOST = "lost"
    TIMED_OUT = "timed_out"
    SKIPPED = "skipped"

    @property
    def message(self) -> str:
        """Human sentence."""
        return {
            "done": "finished",
            "raised": "raised an exception",
            "lost": "its worker process died, on every attempt",
            "timed_out": "gave no answer within its time limit",
            "skipped": "not run (decided from the task it waits for)",
        }[self.value]


@dataclass(frozen=True)
class Task:
    """One call to run: ``fn(*args, **kwargs)``.

    Attributes
    ----------
    fn
        A module-level function (pickled by reference for worker processes and Dask).
    args, kwargs
        Its arguments; small picklable records.
    after
        Index of an earlier task that must finish first (e.g. the previous repeat of a timed run),
        or None. With ``skip`` of :func:`run_tasks`, that outcome may decide this task is not run.
    timeout
        Seconds this task may take once handed to a worker, or None. Past it a process pool
        kills and replaces the worker; Dask cannot stop a running task, so its result is dropped.
        :class:`Serial` cannot stop it either (the task's own limit, e.g. the SQP's, applies).
    label
        What the task is, for messages ("missions/a.toml", "formation / piqp #2").
    estimate
        Expected seconds (e.g. from an earlier run), or None. Of the tasks ready to start, those
        without an estimate go first in input order, then the longest expected first, so that
        one long task does not start last and run alone; outcomes stay in input order.
    """

    fn: Callable[..., Any]
    args: tuple[Any, ...] = ()
    kwargs: dict[str, Any] = field(default_factory=dict)
    after: int | None = None
    timeout: float | None = None
    label: str = ""
    estimate: float | None = None


@dataclass
class Outcome:
    """The end of one task.

    Attributes
    ----------
    index
        Position of the task in the list given to :func:`run_tasks`.
    status
        How it ended.
    value
        The task's return value (:attr:`TaskStatus.DONE`), or what ``skip`` returned
        (:attr:`TaskStatus.SKIPPED`); None otherwise.
    message
        Why it failed: the exception, the worker that died and its exit code, the time limit.
    attempts
        Times the task was started (0 when skipped; 2 after one retry).
    worker
        What ran its last attempt: ``"this process"``, ``"pid 1234"``, a Dask worker's address.
    seconds
        Wall time of the call in the worker [s]; NaN when it did not finish.
    """

    index: int
    status: TaskStatus
    value: Any = None
    message: str = ""
    attempts: int = 0
    worker: str = ""
    seconds: float = float("nan")

    @property
    def ok(self) -> bool:
        """The task ran to its end (or was skipped on purpose) and has a value."""
        return self.status in (TaskStatus.DONE, TaskStatus.SKIPPED)


class Executor(Protocol):
    """Where tasks run. :func:`run_tasks` decides what starts when; an executor only starts and reports.

    ``wait`` returns events ``(key, kind, value, worker, seconds)``: ``kind`` is one of
    :data:`DONE` (``value`` is the result), :data:`RAISED` (``value`` is the exception's text),
    :data:`LOST` (the worker died; ``value`` says how) or :data:`TIMED_OUT` (``value`` says after how long).
    """

    description: str
    """What runs the tasks, for reports ("2 worker processes", "Dask tcp://127.0.0.1:8786, 4 workers")."""

    @property
    def slots(self) -> int:
        """How many tasks run at the same time; at most this many are started and not yet reported."""

    def start(
        self, key: int, fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any], timeout: float | None
    ) -> None:
        """Start ``fn(*args, **kwargs)`` (or queue it until a worker is ready)."""

    def wait(self, timeout: float) -> list[tuple[int, TaskStatus, Any, str, float]]:
        """Events of tasks that ended, waiting up to ``timeout`` [s] for at least one."""

    def close(self, kill: bool = False) -> None:
        """Release the workers; ``kill`` stops running tasks now."""

    def __enter__(self) -> Self:
        """The executor itself, open for a ``with`` block."""

    def __exit__(self, *exc: Any) -> None:
        """:meth:`close`, killing running tasks when the block ends by an exception."""


def describe_exception(e: BaseException) -> str:
    """``Type: message`` of an exception raised by a task (its last line when the message has several)."""
    return "".join(traceback.format_exception_only(type(e), e)).strip()


class Serial:
    """Runs each task in this process when :meth:`wait` is called; no retries are needed, none can be lost."""

    description = "this process, one task after the other"
    slots = 1

    def __init__(self) -> None:
        self._todo: list[tuple[int, Callable[..., Any], tuple[Any, ...], dict[str, Any]]] = []

    def start(
        self, key: int, fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any], timeout: float | None
    ) -> None:
        self._todo.append((key, fn, args, kwargs))

    def wait(self, timeout: float) -> list[tuple[int, TaskStatus, Any, str, float]]:
        events = []
        while self._todo:
            key, fn, args, kwargs = self._todo.pop(0)
            t0 = time.perf_counter()
            try:
                value = fn(*args, **kwargs)
            # any failure of the task's own code is its outcome (RAISED), as in a worker process; Ctrl-C
            # (KeyboardInterrupt, not an Exception) still stops the run
            except Exception as e:
                log.debug("task %d raised", key, exc_info=True)
                events.append((key, TaskStatus.RAISED, describe_exception(e), "this process", time.perf_counter() - t0))
                continue
            events.append((key, TaskStatus.DONE, value, "this process", time.perf_counter() - t0))
        return events

    def close(self, kill: bool = False) -> None:
        self._todo.clear()

    def __enter__(self) -> Serial:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close(kill=exc[0] is not None)


def run_tasks(
    tasks: Sequence[Task],
    executor: Executor | None = None,
    *,
    retries: int = 1,
    skip: Callable[[int, Outcome], Any] | None = None,
    on_start: Callable[[int, int], None] | None = None,
    on_done: Callable[[Outcome], None] | None = None,
    in_order: Callable[[Outcome], None] | None = None,
) -> list[Outcome]:
    """Run every task on ``executor`` (default :class:`Serial`); one :class:`Outcome` per task, in input order.

    Tasks start as the executor has room, in input order unless they carry an ``estimate`` (a task
    with ``after`` once that task has ended; a task run again before any other). The executor is
    not closed here: the caller opens and closes it (``with``).

    Parameters
    ----------
    tasks
        What to run; ``after`` must name an earlier task.
    executor
        :class:`Serial`, :class:`~ntgdsl.batch.process_pool.ProcessPool` or :class:`~ntgdsl.batch.dask_.DaskCluster`.
    retries
        Times a task whose worker process died is run again before it is reported
        :attr:`TaskStatus.LOST`, >= 0.
    skip
        Called as ``skip(index, outcome of tasks[index].after)`` when that task ends; a value other
        than None becomes task ``index``'s value (status :attr:`TaskStatus.SKIPPED`) and it is not run.
    on_start
        Called as ``on_start(index, attempt)`` when a task is handed to the executor (attempt 1, 2, …).
    on_done
        Called with each outcome as it is known, in the order tasks end (progress displays).
    in_order
        Called with each outcome in input order, as soon as it and every earlier one are known
        (printing results as they come while keeping their order).

    Returns
    -------
    list[Outcome]
        In input order. On an exception in this process (Ctrl-C), the outcomes known so far are
        attached to it as ``e.outcomes`` (in input order) and it is re-raised.
    """
    if retries < 0:
        raise ValueError(f"retries must be >= 0, got {retries}")
    for i, t in enumerate(tasks):
        if t.after is not None and not 0 <= t.after < i:
            raise ValueError(f"tasks[{i}].after must be the index of an earlier task, got {t.after}")
    run = _Run(tasks, executor if executor is not None else Serial(), retries, skip, on_start, on_done, in_order)
    try:
        run.run()
    except BaseException as e:  # Ctrl-C or a failing callback: re-raised, with what is known so far attached
        e.outcomes = [o for o in run.outcomes if o is not None]  # type: ignore[attr-defined]
        raise
    return [o for o in run.outcomes if o is not None]


class _Run:
    """The state of one :func:`run_tasks`: what is ready, running and done."""

    def __init__(
        self,
        tasks: Sequence[Task],
        executor: Executor,
        retries: int,
        skip: Callable[[int, Outcome], Any] | None,
        on_start: Callable[[int, int], None] | None,
        on_done: Callable[[Outcome], None] | None,
        in_order: Callable[[Outcome], None] | None,
    ) -> None:
        self.tasks, self.executor, self.retries = tasks, executor, retries
        self.skip, self.on_start, self.on_done, self.in_order = skip, on_start, on_done, in_order
        self.outcomes: list[Outcome | None] = [None] * len(tasks)
        self.attempts = [0] * len(tasks)
        self.successors: dict[int, list[int]] = defaultdict(list)
        self.ready: list[tuple[int, float, int]] = []  # (retry 0 / no estimate 1 / estimate 2, -estimate, index)
        for i, t in enumerate(tasks):
            if t.after is None:
                self.ready.append(self.rank(i))
            else:
                self.successors[t.after].append(i)
        heapq.heapify(self.ready)
        self.running: set[int] = set()
        self.flushed = 0
        self.remaining = len(tasks)

    def rank(self, i: int) -> tuple[int, float, int]:
        """The heap key of a task that became ready."""
        est = self.tasks[i].estimate
        return (1, 0.0, i) if est is None else (2, -est, i)

    def finish(self, o: Outcome) -> None:
        """Record an outcome; its successors become ready (or are skipped); flush what is known in order."""
        self.outcomes[o.index] = o
        self.remaining -= 1
        if self.on_done:
            self.on_done(o)
        for j in self.successors.pop(o.index, []):
            value = self.skip(j, o) if self.skip else None
            if value is not None:
                self.finish(Outcome(j, TaskStatus.SKIPPED, value))
            else:
                heapq.heappush(self.ready, self.rank(j))
        while self.in_order and self.flushed < len(self.outcomes):
            known = self.outcomes[self.flushed]
            if known is None:
                break
            self.in_order(known)
            self.flushed += 1

    def run(self) -> None:
        """Start what the executor has room for, take its answers, until every task has an outcome."""
        while self.remaining:
            while self.ready and len(self.running) < max(self.executor.slots, 1):
                i = heapq.heappop(self.ready)[2]
                t = self.tasks[i]
                self.attempts[i] += 1
                self.running.add(i)
                if self.on_start:
                    self.on_start(i, self.attempts[i])
                self.executor.start(i, t.fn, t.args, t.kwargs, t.timeout)
            if not self.running:  # cannot happen with valid `after` indices
                raise RuntimeError("no task can start: their `after` tasks never ended")
            for key, kind, value, worker, seconds in self.executor.wait(0.5):
                self.answer(key, kind, value, worker, seconds)

    def answer(self, key: int, kind: TaskStatus, value: Any, worker: str, seconds: float) -> None:
        """One answer of the executor: a task's value, its error, or its lost worker (run again if it may)."""
        if key not in self.running:
            return  # a late answer to a task already reported (e.g. a timed-out Dask task)
        self.running.discard(key)
        label = self.tasks[key].label or f"task {key}"
        if kind is TaskStatus.LOST and self.attempts[key] <= self.retries:
            log.warning("%s: %s; running it again (attempt %d)", label, value, self.attempts[key] + 1)
            heapq.heappush(self.ready, (0, 0.0, key))
            return
        status = kind
        if status is TaskStatus.LOST and self.attempts[key] > 1:
            value = f"{value}; its worker died on each of {self.attempts[key]} attempts"
        done = status is TaskStatus.DONE
        self.finish(
            Outcome(
                key, status, value if done else None, "" if done else str(value), self.attempts[key], worker, seconds
            )
        )
