"""Batches on the command line: the ``--jobs`` / ``--scheduler`` options, the progress bar over tasks,
and ``ntg solve FILES...`` run through :func:`ntgdsl.batch.tasks.run_tasks` (:func:`solve_files`).

The library runs the tasks and never prints; this module parses the options, shows the bar on
stderr (terminals only) and writes the logs the workers send back.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape

from .console import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_NO_SOLUTION, EXIT_OK, err, error
from .layout import write_layout_next_to

if TYPE_CHECKING:
    from ntgdsl.batch.tasks import Executor, Outcome
    from ntgdsl.distributed.runners import ExecutorRunner
    from ntgdsl.io.solve_file import FileResult
    from ntgdsl.solution.solution import Solution
    from ntgdsl.sqp.result import Iteration


JobsOption = Annotated[
    int | None,
    typer.Option(
        "--jobs",
        "-j",
        min=1,
        show_default=False,
        help="Solve on N worker processes of this machine (default 1: in this process); with --scheduler local, "
        "the local cluster's workers (default: one per core).",
    ),
]
SchedulerOption = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        show_default=False,
        metavar="ADDRESS",
        help="Solve on a Dask cluster: the scheduler's address (tcp://HOST:PORT, as `dask scheduler` prints it), or "
        "'local' to start one on this machine (127.0.0.1) for the run. Needs Dask (the 'cluster' extra of ntg).",
    ),
]


@contextmanager
def executor_for(
    jobs: int | None, scheduler: str | None, *, exclusive: bool = False, isolate: bool = False
) -> Iterator[Executor]:
    """The executor of ``--jobs`` / ``--scheduler`` (see :func:`ntgdsl.batch.tasks.make_executor`), open for the
    ``with`` block; exits 2 with a message when it cannot be had."""
    import logging

    from ntgdsl.batch.executors import make_executor
    from ntgdsl.errors import BatchError

    if scheduler is not None:
        try:
            import distributed  # noqa: F401 - its import sets its loggers to INFO: keep them at ours (-v)
        except ImportError:
            pass
        else:
            logging.getLogger("distributed").setLevel(max(logging.getLogger().getEffectiveLevel(), logging.DEBUG))
    try:
        executor = make_executor(jobs, scheduler, exclusive=exclusive, isolate=isolate)
    except (ValueError, BatchError) as e:
        error(f"--scheduler {scheduler}: {e}" if scheduler and isinstance(e, BatchError) else str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    with executor:
        yield executor


class TaskBar:
    """A progress bar over tasks on stderr: done / total, elapsed time and what runs now.

    Drawn only when ``enabled`` (the CLI passes "stderr is a terminal"); redrawn on each event
    rather than by a thread of its own, so worker processes forked meanwhile inherit no thread.
    """

    def __init__(self, title: str, total: int, enabled: bool, console: Console = err, transient: bool = False) -> None:
        self._bar = None
        self._running: dict[Hashable, str] = {}
        if enabled:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self._bar = Progress(
                TextColumn(f"[bold]{escape(title)}[/bold]"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TextColumn("{task.description}"),
                console=console,
                auto_refresh=False,
                transient=transient,
            )
            self._task = self._bar.add_task("", total=total)

    @property
    def console(self) -> Console | None:
        """The bar's console (print above the bar with it), or None when no bar is drawn."""
        return self._bar.console if self._bar is not None else None

    def __enter__(self) -> TaskBar:
        if self._bar is not None:
            self._bar.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._bar is not None:
            self.describe("interrupted" if exc[0] is not None else "done")
            self._bar.stop()

    def describe(self, text: str) -> None:
        """Replace the text after the bar."""
        if self._bar is not None:
            self._bar.update(self._task, description=escape(text))
            self._bar.refresh()

    def _show_running(self) -> None:
        labels = list(self._running.values())
        self.describe(", ".join(labels[:3]) + (f" and {len(labels) - 3} more" if len(labels) > 3 else ""))

    def started(self, key: Hashable, label: str, attempt: int = 1) -> None:
        """A task was handed to a worker (``key`` names it until :meth:`finished`)."""
        self._running[key] = label if attempt == 1 else f"{label} (attempt {attempt})"
        self._show_running()

    def finished(self, key: Hashable, note: str = "") -> None:
        """A task ended; ``note`` (e.g. a failure) is printed above the bar."""
        self._running.pop(key, None)
        if self._bar is not None:
            if note:
                self._bar.console.print(note, style="red", highlight=False, markup=False)
            self._bar.advance(self._task)
            self._show_running()


def exit_code(r: FileResult) -> int:
    """0 planned, 1 no plan found (or the solve failed), 2 the file cannot be planned, 130 interrupted."""
    from ntgdsl.io.solve_file import INVALID

    if r.status == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_OK if r.converged else EXIT_BAD_INPUT if r.status == INVALID else EXIT_NO_SOLUTION


def _failed(path: str, o: Outcome) -> FileResult:
    from ntgdsl.io.solve_file import FileResult, error_record

    message = f"{path}: the solve {o.status.message}: {o.message}"
    return FileResult(path, error_record(path, message), error=message)


def solve_files(
    files: list[Path],
    backend: str | None,
    log_targets: dict[Path, Path],
    rate: float,
    executor: Executor,
    show: Callable[[FileResult], None],
    quiet: bool = False,
    with_layout: bool = False,
    on_iterate: Callable[[Iteration, Solution], None] | None = None,
    mode: str | None = None,
    runner: ExecutorRunner | None = None,
) -> int:
    """Solve every file on ``executor``; ``show`` each result in input order as soon as it and the earlier ones
    are known (with ``record["log"]`` once its log is written, and ``record["layout"]`` with ``with_layout``:
    the Foxglove layout next to it); return the worst exit code. ``on_iterate`` (in this process only, i.e.
    with the serial executor) gets each SQP iteration and its iterate's plan (the live view). ``mode``
    (centralized, distributed) overrides each mission's ``[solver] mode``; ``runner``: where a distributed solve's
    modules run (:class:`~ntgdsl.distributed.runners.ExecutorRunner`; serial executor only).

    A file that cannot be read, loaded or solved gives an ``invalid`` or ``error`` result and the others go on.
    """
    from ntgdsl.batch.tasks import Serial, Task, run_tasks
    from ntgdsl.errors import Interrupted
    from ntgdsl.io.solve_file import FileResult, logged_solve_time, read_text, solve_file

    bar = TaskBar("solve", len(files), enabled=err.is_terminal and not quiet, transient=True)
    serial = isinstance(executor, Serial)
    # with more files than workers, those whose previous log says they took longest start first
    guess = not serial and len(files) > executor.slots
    tasks = []
    for f in files:
        args: tuple[Any, ...] = (str(f), read_text(f), backend, rate if f in log_targets else None)
        estimate = logged_solve_time(log_targets[f]) if guess and f in log_targets else None
        tasks.append(
            Task(
                solve_file,
                args + ((_iteration_display(bar, str(f)), on_iterate) if serial else ()),
                {"mode": mode, "runner": runner},
                label=str(f),
                estimate=estimate,
            )
        )
    results = _Results(files, log_targets, with_layout, bar, show)
    with bar:
        try:
            run_tasks(
                tasks,
                executor,
                on_start=lambda i, k: bar.started(i, str(files[i]), k),
                on_done=results.done,
                in_order=results.in_order,
            )
        except Interrupted as e:  # Ctrl-C in a solve here: log and show its last iterate; the rest is not run
            if isinstance(e.partial, FileResult):
                results.interrupted(e.partial)
            raise
    return results.code


def _iteration_display(bar: TaskBar, path: str) -> Callable[[Iteration], None] | None:
    """What shows each SQP iteration of ``path``'s solve after the bar (None when no bar is drawn)."""
    if bar.console is None:
        return None

    def show_iteration(it: Iteration) -> None:
        bar.describe(
            f"{path}: SQP iteration {it.k + 1} · cost {it.cost:.6g} · violation {it.violation:.1e} · "
            f"Δ {it.trust_radius:.3g}"
        )

    return show_iteration


class _Results:
    """The results of :func:`solve_files` as they come: each log written, each result shown in input order, the
    worst exit code so far (:attr:`code`)."""

    def __init__(
        self,
        files: list[Path],
        log_targets: dict[Path, Path],
        with_layout: bool,
        bar: TaskBar,
        show: Callable[[FileResult], None],
    ) -> None:
        self.files, self.log_targets, self.with_layout, self.bar, self.show = files, log_targets, with_layout, bar, show
        self.code = EXIT_OK

    def in_order(self, o: Outcome) -> None:
        """A task's outcome, in input order: its result (a failed one if the task gave none), its log written,
        shown."""
        f = self.files[o.index]
        r = o.value if o.ok else _failed(str(f), o)
        self.code = max(self.code, exit_code(r))
        if r.log is not None:
            self._write_log(r, r.log, self.log_targets[f])
            r.log = None
        self.show(r)

    def interrupted(self, r: FileResult) -> None:
        """The result of a solve that Ctrl-C stopped (its last iterate): its log written, shown."""
        f = next(f for f in self.files if str(f) == r.file)
        if r.log is not None and f in self.log_targets:
            self._write_log(r, r.log, self.log_targets[f])
            r.log = None
        self.show(r)

    def _write_log(self, r: FileResult, log: bytes, target: Path) -> None:
        """Write a result's log (and with ``with_layout`` its layout next to it) and name them in its record;
        exit code 2 when it cannot be written."""
        from ntgdsl.io.atomic_file import atomic_file

        try:
            with atomic_file(target) as out:
                out.write(log)
            r.record["log"] = str(target)
            if self.with_layout:
                r.record["layout"] = str(write_layout_next_to(target))
        except OSError as e:
            error(f"{target}: cannot write the log: {e.strerror or e}", self.bar.console or err)
            self.code = EXIT_BAD_INPUT

    def done(self, o: Outcome) -> None:
        """A task ended (in any order): the bar moves on, a failure is printed above it."""
        self.bar.finished(o.index, "" if o.ok else f"{self.files[o.index]}: {o.status.message}: {o.message}")
