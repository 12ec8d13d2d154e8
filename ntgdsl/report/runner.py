"""Solving for the comparison: one run (:func:`run_once`) and every (mission, backend, repeat)
(:func:`run_comparison`), run by :func:`ntgdsl.batch.tasks.run_tasks`: in this process, or in worker processes
killed when a solve overruns its limit by far, or on a Dask cluster.

:func:`run_once` never raises for a backend's sake: an unknown backend, an exception or a time-out
becomes a :class:`~ntgdsl.report.run.Run` with that status. Times are wall-clock seconds from
:func:`time.perf_counter`.
"""

from __future__ import annotations

import logging
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ntgdsl.batch.executors import make_executor
from ntgdsl.batch.tasks import Executor, Outcome, Task, TaskStatus, run_tasks
from ntgdsl.errors import UnknownBackend
from ntgdsl.mission import Mission
from ntgdsl.report.formatting import first_line
from ntgdsl.report.run import CRASHED, TIME_LIMIT, UNKNOWN_BACKEND, Run, mission_labels, plain
from ntgdsl.solve import solve
from ntgdsl.sqp.result import Status
from ntgdsl.verify import verify

log = logging.getLogger(__name__)

HARD_LIMIT_FACTOR = 1.5
HARD_LIMIT_GRACE = 5.0
"""An isolated solve is killed after ``HARD_LIMIT_FACTOR * time_limit + HARD_LIMIT_GRACE`` [s]: the SQP checks
its limit only between iterations, so one slow QP can overrun it; the kill bounds that."""


def prime_backend(backend: str) -> None:
    """Import the solver's Python modules, so that a first timed solve does not pay for imports."""
    import importlib

    family, _, solver = backend.partition(":")
    mods = {"osqp": ["osqp"], "piqp": ["piqp"], "qpsolvers": ["qpsolvers"], "cvxpy": ["cvxpy"]}.get(family, [])
    if family == "qpsolvers" and solver:
        mods.append(solver if solver != "highs" else "highspy")
    if family == "cvxpy":
        mods.append(
            {
                "": "clarabel",
                "CLARABEL": "clarabel",
                "OSQP": "osqp",
                "PIQP": "piqp",
                "SCS": "scs",
                "HIGHS": "highspy",
            }.get(solver, "")
        )
    for m in filter(None, mods):
        try:
            importlib.import_module(m)
        # priming only: whatever the import raises (ImportError, or a broken native build's OSError, AttributeError,
        # ...) is raised again by the solve's own import, inside run_once's try, and recorded with the run
        except Exception:
            pass


def with_time_limit(mission: Mission, time_limit: float | None) -> Mission:
    """A copy of ``mission`` whose ``[solver] time_limit`` is ``time_limit`` [s]."""
    return mission.model_copy(update={"solver": mission.solver.model_copy(update={"time_limit": time_limit})})


def column(backend: str, mode: str) -> str:
    """The report's column of a backend in a mode: ``piqp``, or ``piqp (distributed)``."""
    return backend if mode == "centralized" else f"{backend} ({mode})"


def run_once(
    mission: Mission,
    backend: str,
    time_limit: float | None = None,
    *,
    label: str | None = None,
    repeat: int = 1,
    mode: str = "centralized",
) -> Run:
    """Solve ``mission`` with ``backend`` under ``time_limit`` [s] in ``mode`` (centralized, distributed) and verify
    the result; never raises an Exception.

    The SQP stops at its first iteration past the limit with ``time_limit`` (distributed: the limit bounds each
    module's SQP; the run is timed as a whole). A converged run that ends past the limit keeps ``converged`` but
    does not count as a success.
    """
    name = label or mission.name
    run = Run(name, str(mission.source), column(backend, mode), repeat, status="", mode=mode)
    m = with_time_limit(mission, time_limit) if time_limit is not None else mission
    if m.solver.mode != mode:
        m = m.model_copy(update={"solver": m.solver.model_copy(update={"mode": mode})})
    prime_backend(backend)
    t0 = time.perf_counter()
    try:
        sol = solve(m, backend)
    except UnknownBackend as e:
        run.status, run.message = UNKNOWN_BACKEND, str(e)
        return run
    # the comparison records a crashing backend (any exception of its solve) as this run's result and goes on
    except Exception as e:
        run.wall_time = time.perf_counter() - t0
        run.status = f"{CRASHED}: {type(e).__name__}: {first_line(str(e))}"
        run.message = "".join(traceback.format_exception_only(type(e), e)).strip()
        log.debug("%s with %s crashed", name, backend, exc_info=True)
        return run
    run.wall_time = time.perf_counter() - t0
    r = sol.result
    run.status, run.message = r.status.value, r.message
    run.converged = r.status is Status.CONVERGED
    if r.status is Status.TIME_LIMIT:
        run.status = TIME_LIMIT
    run.sqp_time, run.build_time, run.qp_time = float(r.solve_time), float(r.build_time), float(r.qp_time)
    run.sqp_iterations, run.qp_iterations, run.qp_setups = int(r.iterations), int(r.qp_iterations), int(r.setups)
    run.cost, run.sqp_violation = float(r.cost), float(r.violation)
    run.history = [_iteration_dict(it) for it in r.history]
    rounds = getattr(sol, "rounds", [])
    run.rounds, run.messages = max(len(rounds) - 1, 0), sum(rd.messages for rd in rounds)
    try:
        rep = verify(sol)
        run.verified, run.max_violation = bool(rep.ok), float(rep.max_violation)
        if not rep.ok:
            run.message += "; verify: " + "; ".join(f"{c.name} {c.worst:+.3g} {c.unit}" for c in rep.failed)
    # a checker that crashes on this backend's solution is recorded in the run (not verified), not a lost comparison
    except Exception as e:
        run.verified = False
        run.message += f"; verify crashed: {type(e).__name__}: {first_line(str(e))}"
    within = time_limit is None or run.wall_time <= time_limit
    if run.converged and not within:
        run.message += f"; finished after the time limit ({run.wall_time:.3g} s > {time_limit:g} s)"
    run.success = bool(run.converged and run.verified and within)
    return run


def _iteration_dict(it: Any) -> dict[str, Any]:
    d = asdict(it)
    keep = (
        "k",
        "cost",
        "violation",
        "merit",
        "penalty",
        "trust_radius",
        "accepted",
        "stopped",
        "qp_status",
        "qp_iterations",
        "qp_time",
        "build_time",
        "rows",
    )
    return {k: plain(d[k]) for k in keep if k in d}


def _as_run(outcome: Outcome, label: str, source: str, backend: str, repeat: int) -> Run:
    """A task's outcome as a run: its :class:`Run`, or a ``crashed`` / ``time_limit`` run when it gave none."""
    if outcome.ok:
        return outcome.value
    if outcome.status is TaskStatus.TIMED_OUT:
        return Run(label, source, backend, repeat, TIME_LIMIT, message=outcome.message, wall_time=outcome.seconds)
    if outcome.status is TaskStatus.LOST:
        return Run(
            label,
            source,
            backend,
            repeat,
            f"{CRASHED}: worker process died",
            message=f"the solver crashed its worker process (e.g. a segmentation fault): {outcome.message}",
        )
    return Run(label, source, backend, repeat, f"{CRASHED}: {first_line(outcome.message)}", message=outcome.message)


def run_comparison(
    missions: Sequence[Mission],
    backends: Sequence[str],
    repeats: int = 3,
    time_limit: float | None = 60.0,
    *,
    isolate: bool = True,
    executor: Executor | None = None,
    progress: Callable[[Run | None, str], None] | None = None,
    modes: Sequence[str] = ("centralized",),
) -> list[Run]:
    """Solve every mission with every backend in every mode ``repeats`` times; the runs in (mission, backend, mode,
    repeat) order.

    The repeats of one (mission, backend) run one after the other; different cells run in
    parallel when the executor has several workers (one solve per worker process at a time).

    Parameters
    ----------
    missions
        Validated missions.
    backends
        Backend names; unknown ones give ``unknown_backend`` rows.
    repeats
        Runs per (mission, backend), >= 1.
    time_limit
        Per solve [s]; None for none.
    isolate
        Without ``executor``: solve in a worker process (killed after :data:`HARD_LIMIT_FACTOR` x limit +
        :data:`HARD_LIMIT_GRACE` s), or in this process (a hung solver then hangs the run).
    executor
        Where to solve (:func:`ntgdsl.batch.tasks.make_executor`); a process pool kills a worker past
        the hard limit, Dask drops its result. A worker that dies is replaced and its run tried
        once more, then recorded as ``crashed``.
    progress
        Called as ``progress(None, "mission / backend #k")`` when a run starts and ``progress(run, "")``
        when it ends (skipped repeats too).
    modes
        ``centralized``, ``distributed``: each backend in each mode, as its own column (:func:`column`).

    Returns
    -------
    list[Run]
        One per (mission, backend, repeat), in that order. On KeyboardInterrupt, the runs so far
        (the exception is re-raised with them as ``e.runs``).
    """

    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    comparison = _Comparison(missions, backends, repeats, time_limit, modes, progress)
    own = make_executor(1, isolate=isolate) if executor is None else None
    try:
        outcomes = run_tasks(
            comparison.tasks,
            executor if own is None else own,
            skip=comparison.skip,
            on_start=comparison.started,
            on_done=comparison.done,
        )
    except KeyboardInterrupt as e:
        if own is not None:
            own.close(kill=True)
        e.runs = [comparison.run_of(o) for o in sorted(getattr(e, "outcomes", []), key=lambda o: o.index)]  # type: ignore[attr-defined]
        raise
    if own is not None:
        own.close()
    return [comparison.run_of(o) for o in outcomes]


_RunSpec = tuple["Mission", str, str, str, int]
"""One run of a comparison: (mission, its label, backend, mode, repeat)."""


class _Comparison:
    """The runs of one :func:`run_comparison`: a task per (mission, backend, mode, repeat), the repeats of a cell
    chained (``after``), and the :class:`Run` of each outcome as it comes in (see :func:`run_comparison` for the
    parameters)."""

    def __init__(
        self,
        missions: Sequence[Mission],
        backends: Sequence[str],
        repeats: int,
        time_limit: float | None,
        modes: Sequence[str],
        progress: Callable[[Run | None, str], None] | None,
    ) -> None:
        hard = None if time_limit is None else HARD_LIMIT_FACTOR * time_limit + HARD_LIMIT_GRACE
        labels = mission_labels(missions)
        self.cells: list[_RunSpec] = [
            (m, label, b, mode, k)
            for m, label in zip(missions, labels, strict=True)
            for b in backends
            for mode in modes
            for k in range(1, repeats + 1)
        ]
        self.tasks = [
            Task(
                run_once,
                (m, b, time_limit),
                {"label": label, "repeat": k, "mode": mode},
                after=i - 1 if k > 1 else None,
                timeout=hard,
                label=f"{label} / {column(b, mode)} #{k}",
            )
            for i, (m, label, b, mode, k) in enumerate(self.cells)
        ]
        self.progress = progress
        self.runs: dict[int, Run] = {}

    def run_of(self, o: Outcome) -> Run:
        """The run of a task's outcome (made once, then the same object)."""
        if o.index not in self.runs:
            m, label, b, mode, k = self.cells[o.index]
            self.runs[o.index] = _as_run(o, label, str(m.source), column(b, mode), k)
            self.runs[o.index].mode = mode
        return self.runs[o.index]

    def skip(self, i: int, prev: Outcome) -> Run | None:
        """Run ``i`` not run, as the repeat before it (``prev``) ended with a time-out or an unknown backend; or
        None to run it."""
        before = self.run_of(prev)
        if before.status not in (TIME_LIMIT, UNKNOWN_BACKEND):
            return None
        m, label, b, mode, k = self.cells[i]
        return Run(
            label,
            str(m.source),
            column(b, mode),
            k,
            before.status,
            skipped=True,
            mode=mode,
            message=f"not run: repeat {before.repeat} ended with {before.status}",
        )

    def started(self, i: int, attempt: int) -> None:
        """Task ``i`` was handed to a worker (``attempt`` 1, 2, …): ``progress(None, "mission / backend #k")``."""
        if self.progress:
            self.progress(None, self.tasks[i].label + (f" (attempt {attempt})" if attempt > 1 else ""))

    def done(self, o: Outcome) -> None:
        """A task ended: ``progress(run, "")``."""
        if self.progress:
            self.progress(self.run_of(o), "")


def command_line(
    files: Sequence[str | Path],
    backends: Sequence[str],
    repeats: int,
    time_limit: float | None,
    directory: Path,
    isolate: bool,
    jobs: int | None = None,
    scheduler: str | None = None,
    modes: Sequence[str] = ("centralized",),
) -> str:
    """The ``ntg compare`` command that reproduces a comparison."""
    import shlex

    parts = ["ntg", "compare", *[str(f) for f in files], "--backends", ",".join(backends), "--repeats", str(repeats)]
    if tuple(modes) != ("centralized",):
        parts += ["--modes", ",".join(modes)]
    if time_limit is not None:
        parts += ["--time-limit", f"{time_limit:g}"]
    parts += ["-o", str(directory)]
    if not isolate:
        parts.append("--in-process")
    if jobs is not None:
        parts += ["--jobs", str(jobs)]
    if scheduler is not None:
        parts += ["--scheduler", scheduler]
    return " ".join(shlex.quote(p) for p in parts)
