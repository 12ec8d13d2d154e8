r"""Solver comparison across QP backends: the runs, their metrics, and the report of ``ntg compare``.

Three parts, usable on their own:

1. **Runs.** :func:`run_once` solves one mission with one backend and checks the result with the
   independent :func:`ntgdsl.verify.verify`; it never raises for a backend's sake: an unknown
   backend, an exception or a time-out becomes a :class:`Run` with that status.
   :func:`run_comparison` runs every (mission, backend, repeat), by default in a separate worker
   process that is killed (and replaced) when a solve overruns its time limit by far.
2. **Metrics** (:func:`summarise`), following qpbenchmark's definitions:

   * a run *succeeds* when the SQP converged, :func:`~ntgdsl.verify.verify` passes, and it
     finished within the time limit;
   * per (mission, backend) *cell*: median wall time [s] and its min–max over the repeats,
     the time split, the final cost and its relative gap to the lowest cost any backend reached
     with a successful run on that mission, the largest violation the checker found;
   * per backend: success rate over all runs, and the shifted geometric mean of the runtime

     .. math::

         \mathrm{sgm}_b = \exp\Big(\frac1M \sum_{i=1}^M \log(t_{b,i} + s)\Big) - s

     over the M missions, where :math:`t_{b,i}` is the median over the repeats of the wall time
     [ms] (a failed run counts as the time limit), with shift s = 10 ms, divided by the best
     backend's: 1.0 is the fastest, 2.0 twice as slow. qpbenchmark uses seconds with shift
     10 s; here most solves take well under a second, so a 10 s shift would rate every backend
     about 1.0, and milliseconds keep the comparison informative. The 10 s variant is reported
     too, for comparison with qpbenchmark's tables.
3. **Writing** (:func:`write_report`): ``report.md``, ``results.csv`` and ``results.json`` (one
   row per run) and PNG figures (convergence per mission, runtime bars), each written to a
   temporary file and renamed into place.

Times are wall-clock seconds from :func:`time.perf_counter` unless a name says ``_ms``.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import platform
import re
import statistics
import tempfile
import time
import traceback
from collections import Counter
from dataclasses import asdict, dataclass, field, fields
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence

if TYPE_CHECKING:
    from ntgdsl.mission import Mission

log = logging.getLogger(__name__)

SHIFT_MS = 10.0
"""Shift of the shifted geometric mean of runtimes [ms]."""
QPBENCHMARK_SHIFT_S = 10.0
"""qpbenchmark's shift [s], for the secondary runtime column."""
HARD_LIMIT_FACTOR = 1.5
HARD_LIMIT_GRACE = 5.0
"""An isolated solve is killed after ``HARD_LIMIT_FACTOR * time_limit + HARD_LIMIT_GRACE`` [s]: the SQP checks
its limit only between iterations, so one slow QP can overrun it; the kill bounds that."""

# statuses beyond the SQP's own (converged, infeasible, iteration_limit, backend_error)
TIME_LIMIT = "time_limit"
UNKNOWN_BACKEND = "unknown_backend"
CRASHED = "crashed"


# =========================================================================== runs


@dataclass
class Run:
    """One solve of one mission with one backend.

    Attributes
    ----------
    mission
        Label of the mission (its name; ``name (file)`` when two files share a name).
    source
        File the mission came from.
    backend
        Backend name as given (``piqp``, ``qpsolvers:clarabel``, …).
    repeat
        1-based repeat number.
    status
        The SQP's status value (``converged``, ``infeasible``, ``iteration_limit``, ``backend_error``),
        or ``time_limit``, ``unknown_backend``, ``crashed: <exception>``.
    message
        Longer explanation (the SQP's message, the exception, why a repeat was skipped).
    success
        Converged, verified, and within the time limit.
    converged
        The SQP reported ``converged``.
    verified
        :func:`ntgdsl.verify.verify` passed; ``None`` when there was no solution to check.
    wall_time
        Wall time of :func:`ntgdsl.solve` [s] (backend setup, temporal check, transcription,
        initial guess, SQP); NaN when nothing was timed.
    sqp_time
        Wall time of the SQP loop alone [s].
    build_time
        Building/updating QPs: screening, linearization, assembly and the backend's setup or update [s].
    qp_time
        Inside the QP solver calls [s].
    sqp_iterations, qp_iterations, qp_setups
        SQP iterations, QP solver iterations summed over them (0 when the backend does not report
        them), backend setups (a new sparsity pattern needs one).
    cost
        Final objective value (mission's cost units); NaN without a solution.
    sqp_violation
        Largest constraint violation the SQP saw at the end [m].
    max_violation
        Largest excess of a failed independent check [m], [m/s] or [s]; 0 when all checks pass.
    skipped
        True for a repeat not run because an earlier repeat of the same cell hit the time limit.
    history
        Per SQP iteration: ``k, cost, violation, merit, penalty, trust_radius, accepted, qp_status,
        qp_iterations, qp_time, build_time, rows`` (see :class:`ntgdsl.sqp.Iteration`).
    """

    mission: str
    source: str
    backend: str
    repeat: int
    status: str
    message: str = ""
    success: bool = False
    converged: bool = False
    verified: bool | None = None
    wall_time: float = math.nan
    sqp_time: float = math.nan
    build_time: float = math.nan
    qp_time: float = math.nan
    sqp_iterations: int = 0
    qp_iterations: int = 0
    qp_setups: int = 0
    cost: float = math.nan
    sqp_violation: float = math.nan
    max_violation: float = math.nan
    skipped: bool = False
    history: list[dict[str, Any]] = field(default_factory=list)

    @property
    def rest_time(self) -> float:
        """SQP time outside building and solving QPs: merit evaluations, acceptance, bookkeeping [s]."""
        return self.sqp_time - self.build_time - self.qp_time

    @property
    def pre_time(self) -> float:
        """Wall time before the SQP loop: backend creation, temporal check, transcription, initial guess [s]."""
        return self.wall_time - self.sqp_time

    def row(self) -> dict[str, Any]:
        """The flat record of ``results.csv`` (no history)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "history"}
        d["rest_time"] = self.rest_time
        d["pre_time"] = self.pre_time
        return d

    def to_dict(self) -> dict[str, Any]:
        """The record of ``results.json`` (with history)."""
        d = self.row()
        d["history"] = self.history
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Run:
        """Inverse of :meth:`to_dict` (``null`` numbers become NaN)."""
        kw: dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in d:
                continue
            v = d[f.name]
            if v is None and f.type in ("float",):
                v = math.nan
            kw[f.name] = v
        return cls(**kw)


CSV_COLUMNS = [f.name for f in fields(Run) if f.name != "history"] + ["rest_time", "pre_time"]
"""Columns of ``results.csv``, in order."""


def _first_line(text: str, limit: int = 160) -> str:
    line = (text.strip().splitlines() or [""])[0]
    return line if len(line) <= limit else line[: limit - 1] + "…"


def prime_backend(backend: str) -> None:
    """Import the solver's Python modules, so that a first timed solve does not pay for imports."""
    import importlib

    family, _, solver = backend.partition(":")
    mods = {"osqp": ["osqp"], "piqp": ["piqp"], "qpsolvers": ["qpsolvers"], "cvxpy": ["cvxpy"]}.get(family, [])
    if family == "qpsolvers" and solver:
        mods.append(solver if solver != "highs" else "highspy")
    if family == "cvxpy":
        mods.append({"": "clarabel", "CLARABEL": "clarabel", "OSQP": "osqp", "PIQP": "piqp", "SCS": "scs",
                     "HIGHS": "highspy"}.get(solver, ""))
    for m in filter(None, mods):
        try:
            importlib.import_module(m)
        except Exception:  # noqa: BLE001 - a missing module shows up in the run itself
            pass


def with_time_limit(mission: Mission, time_limit: float | None) -> Mission:
    """A copy of ``mission`` whose ``[solver] time_limit`` is ``time_limit`` [s]."""
    return mission.model_copy(update={"solver": mission.solver.model_copy(update={"time_limit": time_limit})})


def run_once(mission: Mission, backend: str, time_limit: float | None = None, *, label: str | None = None,
             repeat: int = 1) -> Run:
    """Solve ``mission`` with ``backend`` under ``time_limit`` [s] and verify the result; never raises an Exception.

    The SQP stops at its first iteration past the limit with ``iteration_limit``; such a run is
    recorded as ``time_limit``. A converged run that ends past the limit keeps ``converged`` but
    does not count as a success.
    """
    import ntgdsl
    from ntgdsl.errors import UnknownBackend
    from ntgdsl.sqp import Status
    from ntgdsl.verify import verify

    name = label or mission.name
    run = Run(name, str(mission.source), backend, repeat, status="")
    m = with_time_limit(mission, time_limit) if time_limit is not None else mission
    prime_backend(backend)
    t0 = time.perf_counter()
    try:
        sol = ntgdsl.solve(m, backend)
    except UnknownBackend as e:
        run.status, run.message = UNKNOWN_BACKEND, str(e)
        return run
    except Exception as e:  # noqa: BLE001 - a crashing backend is a result, not the end of the comparison
        run.wall_time = time.perf_counter() - t0
        run.status = f"{CRASHED}: {type(e).__name__}: {_first_line(str(e))}"
        run.message = "".join(traceback.format_exception_only(type(e), e)).strip()
        log.debug("%s with %s crashed", name, backend, exc_info=True)
        return run
    run.wall_time = time.perf_counter() - t0
    r = sol.result
    run.status, run.message = r.status.value, r.message
    run.converged = r.status is Status.CONVERGED
    timed_out = "time limit" in (r.message or "") or (
        time_limit is not None and run.wall_time > time_limit and r.status is Status.ITERATION_LIMIT)
    if timed_out and not run.converged:
        run.status = TIME_LIMIT
    run.sqp_time, run.build_time, run.qp_time = float(r.solve_time), float(r.build_time), float(r.qp_time)
    run.sqp_iterations, run.qp_iterations, run.qp_setups = int(r.iterations), int(r.qp_iterations), int(r.setups)
    run.cost, run.sqp_violation = float(r.cost), float(r.violation)
    run.history = [_iteration_dict(it) for it in r.history]
    try:
        rep = verify(sol)
        run.verified, run.max_violation = bool(rep.ok), float(rep.max_violation)
        if not rep.ok:
            run.message += "; verify: " + "; ".join(f"{c.name} {c.worst:+.3g} {c.unit}" for c in rep.failed)
    except Exception as e:  # noqa: BLE001
        run.verified = False
        run.message += f"; verify crashed: {type(e).__name__}: {_first_line(str(e))}"
    within = time_limit is None or run.wall_time <= time_limit
    if run.converged and not within:
        run.message += f"; finished after the time limit ({run.wall_time:.3g} s > {time_limit:g} s)"
    run.success = bool(run.converged and run.verified and within)
    return run


def _iteration_dict(it: Any) -> dict[str, Any]:
    d = asdict(it)
    keep = ("k", "cost", "violation", "merit", "penalty", "trust_radius", "accepted", "qp_status", "qp_iterations",
            "qp_time", "build_time", "rows")
    return {k: _plain(d[k]) for k in keep if k in d}


def _plain(v: Any) -> Any:
    """numpy scalars to Python ones."""
    if hasattr(v, "item") and not isinstance(v, (list, dict, str)):
        return v.item()
    return v


def _worker_main(conn: Any) -> None:
    """Loop of the worker process: receive (mission, backend, time limit, label, repeat), send a Run."""
    import signal
    import warnings

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it kills this process
    logging.disable(logging.CRITICAL)
    warnings.simplefilter("ignore")
    import ntgdsl  # noqa: F401 - imported before "ready", so start-up does not count against a solve's limit

    conn.send("ready")
    while True:
        try:
            task = conn.recv()
        except (EOFError, KeyboardInterrupt):
            return
        if task is None:
            return
        mission, backend, time_limit, label, repeat = task
        conn.send(run_once(mission, backend, time_limit, label=label, repeat=repeat))


class Worker:
    """A worker process (started on first use) that runs :func:`run_once`; killed and restarted when a solve overruns.

    One long-lived process keeps the solvers' imports and caches warm across runs, as a run in
    the calling process would; only a kill (or a crash) costs a restart.
    """

    start_timeout = 120.0
    """Seconds to wait for a new worker to import ntg."""

    def __init__(self) -> None:
        self._proc: Any = None
        self._conn: Any = None

    def _start(self) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")  # a fresh interpreter: no inherited threads, locks or global state
        parent, child = ctx.Pipe()
        self._proc = ctx.Process(target=_worker_main, args=(child,), daemon=True, name="ntg-compare-worker")
        self._proc.start()
        child.close()
        self._conn = parent
        try:
            if parent.poll(self.start_timeout) and parent.recv() == "ready":
                return
        except (EOFError, OSError):
            pass
        self._stop(kill=True)
        raise RuntimeError(f"the comparison's worker process did not start within {self.start_timeout:g} s")

    def run(self, mission: Mission, backend: str, time_limit: float | None, label: str, repeat: int,
            hard_limit: float | None) -> Run:
        """Like :func:`run_once`, in the worker; a result later than ``hard_limit`` [s] is a ``time_limit`` run."""
        if self._proc is None or not self._proc.is_alive():
            self._start()
        t0 = time.perf_counter()
        try:
            self._conn.send((mission, backend, time_limit, label, repeat))
            ready = self._conn.poll(hard_limit)
            if ready:
                return self._conn.recv()
        except (EOFError, OSError):
            proc = self._proc
            self._stop(kill=True)
            code = proc.exitcode if proc is not None else None
            return Run(label, str(mission.source), backend, repeat, f"{CRASHED}: worker process died (exit code {code})",
                       message="the solver crashed the worker process (e.g. a segmentation fault)",
                       wall_time=time.perf_counter() - t0)
        wall = time.perf_counter() - t0
        self._stop(kill=True)
        return Run(label, str(mission.source), backend, repeat, TIME_LIMIT,
                   message=f"no answer after {wall:.3g} s (time limit {_f(time_limit, 'g', 'none')} s): worker killed",
                   wall_time=wall)

    def _stop(self, kill: bool = False) -> None:
        if self._proc is None:
            return
        try:
            if kill:
                self._proc.kill()
            else:
                self._conn.send(None)
            self._proc.join(5.0)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join(5.0)
        except (OSError, ValueError):
            pass
        finally:
            self._conn.close()
            self._proc = self._conn = None

    def close(self) -> None:
        """Stop the worker process (after its current solve)."""
        self._stop(kill=False)

    def kill(self) -> None:
        """Stop the worker process now."""
        self._stop(kill=True)


def mission_labels(missions: Sequence[Mission]) -> list[str]:
    """Names of the missions, with the file added where two share a name."""
    counts = Counter(m.name for m in missions)
    return [m.name if counts[m.name] == 1 else f"{m.name} ({m.source})" for m in missions]


def run_comparison(missions: Sequence[Mission], backends: Sequence[str], repeats: int = 3,
                   time_limit: float | None = 60.0, *, isolate: bool = True,
                   progress: Callable[[Run | None, str], None] | None = None) -> list[Run]:
    """Solve every mission with every backend ``repeats`` times, mission by mission, backend by backend.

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
        Solve in a worker process (killed after :data:`HARD_LIMIT_FACTOR` x limit +
        :data:`HARD_LIMIT_GRACE` s); False solves in this process (a hung solver then hangs the run).
    progress
        Called as ``progress(None, "mission / backend #k")`` before each run and ``progress(run, "")``
        after it (skipped repeats too).

    Returns
    -------
    list[Run]
        One per (mission, backend, repeat), in that order. On KeyboardInterrupt, the runs so far
        (the exception is re-raised with them as ``e.runs``).
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    hard = None if time_limit is None else HARD_LIMIT_FACTOR * time_limit + HARD_LIMIT_GRACE
    worker = Worker() if isolate else None
    runs: list[Run] = []
    labels = mission_labels(missions)
    try:
        for mission, label in zip(missions, labels):
            for backend in backends:
                for k in range(1, repeats + 1):
                    prev = runs[-1] if k > 1 else None
                    if prev is not None and prev.status in (TIME_LIMIT, UNKNOWN_BACKEND):
                        run = Run(label, str(mission.source), backend, k, prev.status, skipped=True,
                                  message=f"not run: repeat {prev.repeat} ended with {prev.status}")
                    else:
                        if progress:
                            progress(None, f"{label} / {backend} #{k}")
                        if worker is not None:
                            run = worker.run(mission, backend, time_limit, label, k, hard)
                        else:
                            run = run_once(mission, backend, time_limit, label=label, repeat=k)
                    runs.append(run)
                    if progress:
                        progress(run, "")
    except KeyboardInterrupt as e:
        if worker is not None:
            worker.kill()
        e.runs = runs  # type: ignore[attr-defined]
        raise
    finally:
        if worker is not None:
            worker.close()
    return runs


# =========================================================================== metrics


def shifted_geometric_mean(values: Iterable[float], shift: float = SHIFT_MS) -> float:
    r"""``exp(mean(log(v + shift))) - shift`` of non-negative values (qpbenchmark's ``shgeom``).

    Raises
    ------
    ValueError
        A value is negative or NaN, ``shift`` < 1, or there are no values.
    """
    v = [float(x) for x in values]
    if not v:
        raise ValueError("shifted geometric mean of no values")
    if any(not (x >= 0) for x in v):
        raise ValueError(f"shifted geometric mean needs non-negative values, got {[x for x in v if not x >= 0]}")
    if shift < 1.0:
        raise ValueError(f"shift must be >= 1, got {shift}")
    return math.exp(sum(math.log(x + shift) for x in v) / len(v)) - shift


def normalised_by_best(means: dict[str, float]) -> dict[str, float]:
    """Each value divided by the smallest (1.0 = best); all 1.0 when the smallest is 0."""
    if not means:
        return {}
    best = min(means.values())
    return {k: (v / best if best > 0 else 1.0) for k, v in means.items()}


def relative_gap(cost: float, best: float) -> float:
    """(cost - best) / |best| (absolute difference when |best| < 1e-12); NaN when either is NaN."""
    if not (math.isfinite(cost) and math.isfinite(best)):
        return math.nan
    return (cost - best) / abs(best) if abs(best) >= 1e-12 else cost - best


def _median(xs: Iterable[float]) -> float:
    v = [x for x in xs if isinstance(x, (int, float)) and math.isfinite(x)]
    return float(statistics.median(v)) if v else math.nan


def _quartiles(xs: list[float]) -> tuple[float, float]:
    v = sorted(x for x in xs if math.isfinite(x))
    if not v:
        return math.nan, math.nan
    if len(v) < 2:
        return v[0], v[0]
    q = statistics.quantiles(v, n=4, method="inclusive")
    return q[0], q[2]


@dataclass
class Cell:
    """All repeats of one (mission, backend); times [s], medians over the timed repeats."""

    mission: str
    source: str
    backend: str
    runs: list[Run]
    status: str
    successes: int
    wall_median: float
    wall_min: float
    wall_max: float
    wall_q1: float
    wall_q3: float
    build: float
    qp: float
    rest: float
    pre: float
    sqp_iterations: float
    qp_iterations: float
    cost: float
    gap: float
    max_violation: float
    runtime: float
    """Median over the repeats of (wall time if the run succeeded, else the time limit) [s]: the value
    entering the shifted geometric mean."""

    @property
    def success(self) -> bool:
        """Every repeat succeeded."""
        return self.successes == len(self.runs)


@dataclass
class BackendSummary:
    """One backend over all missions."""

    backend: str
    runs: int
    successes: int
    missions: int
    missions_solved: int
    sgm_ms: float
    """Shifted geometric mean over missions of the cell runtimes [ms], shift :data:`SHIFT_MS`."""
    sgm_normalised: float
    """``sgm_ms`` divided by the best backend's."""
    sgm_s10_normalised: float
    """The same with runtimes in seconds and shift 10 s (qpbenchmark's convention), normalised."""

    @property
    def success_rate(self) -> float:
        """Successful runs / runs."""
        return self.successes / self.runs if self.runs else 0.0


@dataclass
class Summary:
    """Cells in (mission, backend) order and per-backend summaries in backend order."""

    cells: list[Cell]
    backends: list[BackendSummary]
    best_cost: dict[str, float]
    """Per mission, the lowest cost of a successful run (NaN when none succeeded)."""
    time_limit: float | None

    def cell(self, mission: str, backend: str) -> Cell:
        """The cell of a (mission, backend)."""
        for c in self.cells:
            if c.mission == mission and c.backend == backend:
                return c
        raise KeyError(f"no results for mission '{mission}' with backend '{backend}'")

    def backend(self, name: str) -> BackendSummary:
        """The summary of a backend."""
        for b in self.backends:
            if b.backend == name:
                return b
        raise KeyError(f"no backend '{name}' (compared: {', '.join(b.backend for b in self.backends)})")


def _cell_status(runs: list[Run]) -> str:
    counts = Counter(r.status for r in runs)
    if len(counts) == 1:
        return runs[0].status
    return "mixed: " + ", ".join(f"{s} ×{n}" for s, n in counts.most_common())


def summarise(runs: Sequence[Run], time_limit: float | None, shift_ms: float = SHIFT_MS) -> Summary:
    """Per-cell and per-backend metrics of a comparison (see the module docstring for the definitions).

    Parameters
    ----------
    runs
        The runs, any order; every backend should have been run on every mission.
    time_limit
        The per-solve limit [s]: a failed run counts as this in the runtime mean. Without one,
        failures count as the slowest run seen (at least 1 s).
    shift_ms
        Shift of the shifted geometric mean [ms].
    """
    missions = list(dict.fromkeys(r.mission for r in runs))
    backends = list(dict.fromkeys(r.backend for r in runs))
    penalty = time_limit
    if penalty is None:
        penalty = max([r.wall_time for r in runs if math.isfinite(r.wall_time)] + [1.0])
    best_cost: dict[str, float] = {}
    for m in missions:
        ok = [r.cost for r in runs if r.mission == m and r.success and math.isfinite(r.cost)]
        best_cost[m] = min(ok) if ok else math.nan
    cells: list[Cell] = []
    for m in missions:
        for b in backends:
            rs = [r for r in runs if r.mission == m and r.backend == b]
            if not rs:
                continue
            timed = [r for r in rs if not r.skipped and math.isfinite(r.wall_time)]
            walls = [r.wall_time for r in timed]
            q1, q3 = _quartiles(walls)
            solved = [r for r in timed if math.isfinite(r.sqp_time)]
            cost = _median(r.cost for r in rs)
            viol = [r.max_violation for r in rs if math.isfinite(r.max_violation)]
            cells.append(Cell(
                mission=m, source=rs[0].source, backend=b, runs=rs, status=_cell_status(rs),
                successes=sum(r.success for r in rs),
                wall_median=_median(walls), wall_min=min(walls, default=math.nan), wall_max=max(walls, default=math.nan),
                wall_q1=q1, wall_q3=q3,
                build=_median(r.build_time for r in solved), qp=_median(r.qp_time for r in solved),
                rest=_median(r.rest_time for r in solved), pre=_median(r.pre_time for r in solved),
                sqp_iterations=_median(r.sqp_iterations for r in solved),
                qp_iterations=_median(r.qp_iterations for r in solved),
                cost=cost, gap=relative_gap(cost, best_cost[m]),
                max_violation=max(viol) if viol else math.nan,
                runtime=float(statistics.median([r.wall_time if r.success else penalty for r in rs])),
            ))
    sgm = {b: shifted_geometric_mean([c.runtime * 1e3 for c in cells if c.backend == b], shift_ms) for b in backends}
    sgm_s = {b: shifted_geometric_mean([c.runtime for c in cells if c.backend == b], QPBENCHMARK_SHIFT_S)
             for b in backends}
    norm, norm_s = normalised_by_best(sgm), normalised_by_best(sgm_s)
    summaries = []
    for b in backends:
        rs = [r for r in runs if r.backend == b]
        bc = [c for c in cells if c.backend == b]
        summaries.append(BackendSummary(b, len(rs), sum(r.success for r in rs), len(bc), sum(c.success for c in bc),
                                        sgm[b], norm[b], norm_s[b]))
    return Summary(cells, summaries, best_cost, time_limit)


# =========================================================================== environment


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (``platform.processor()`` elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "Hardware", "cpu model"):
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


PACKAGES = ("ntg", "numpy", "scipy", "osqp", "piqp", "qpsolvers", "clarabel", "cvxpy", "highspy", "scs",
            "matplotlib")
"""Packages whose versions the report lists (those installed)."""


def package_versions(names: Sequence[str] = PACKAGES) -> dict[str, str]:
    """Installed versions of ``names`` (missing ones left out)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for n in names:
        try:
            out[n] = version(n)
        except PackageNotFoundError:
            continue
    return out


def source_revision() -> str:
    """``git <commit>`` of the ntg source tree (``+ local changes`` when dirty), or "" outside a git checkout."""
    import subprocess

    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=5)
        if head.returncode != 0:
            return ""
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""
    return f"git {head.stdout.strip()}" + (" + local changes" if dirty else "")


def environment() -> dict[str, Any]:
    """Date, machine, Python and package versions, for the report header."""
    return {
        "source": source_revision(),
        "date": datetime.now().astimezone().isoformat(timespec="seconds"),
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "python_implementation": platform.python_implementation(),
        "packages": package_versions(),
    }


# =========================================================================== writing


def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then rename it to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file the usual permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _write_text(path: Path, text: str) -> None:
    _atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def _json_safe(v: Any) -> Any:
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    return _plain(v)


def csv_text(runs: Sequence[Run]) -> str:
    """``results.csv``: one row per run, columns :data:`CSV_COLUMNS`; NaN as an empty field."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in runs:
        row = r.row()
        w.writerow({k: ("" if isinstance(v, float) and not math.isfinite(v) else
                        ("" if v is None else v)) for k, v in row.items()})
    return buf.getvalue()


def json_text(runs: Sequence[Run], meta: dict[str, Any]) -> str:
    """``results.json``: ``{"meta": …, "runs": [one object per run, with its iteration history]}``; NaN as null."""
    return json.dumps(_json_safe({"meta": meta, "runs": [r.to_dict() for r in runs]}), indent=1) + "\n"


def slug(text: str) -> str:
    """A file-name-safe form of a mission label."""
    s = re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-.")
    return s or "mission"


# ------------------------------------------------------------------ figures


def _colors(backends: Sequence[str]) -> dict[str, Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if len(backends) <= 10 else "tab20"]
    return {b: cmap(i % cmap.N) for i, b in enumerate(backends)}


def _save(fig: Any, path: Path, dpi: int = 110) -> None:
    _atomic_write(path, lambda p: fig.savefig(p, dpi=dpi, format="png"))


def plot_convergence(summary: Summary, mission: str, path: Path, feasibility_tolerance: float | None = None) -> Path:
    """Merit and max violation vs SQP iteration for one mission, one line per backend (its first timed run)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    cells = [c for c in summary.cells if c.mission == mission]
    colors = _colors([b.backend for b in summary.backends])
    fig = Figure(figsize=(11, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax_m, ax_v = fig.subplots(1, 2)
    floor = 1e-10
    drawn = False
    styles = [("-", "o"), ("--", "s"), ("-.", "^"), (":", "D"), ("-", "v"), ("--", "P"), ("-.", "X")]
    for j, c in enumerate(cells):
        ls, marker = styles[j % len(styles)]
        style = dict(color=colors[c.backend], ls=ls, lw=2.4 - 1.2 * j / max(len(cells) - 1, 1), marker=marker,
                     ms=3.5, markevery=max(1, len(c.runs[0].history) // 12) if c.runs and c.runs[0].history else 1)
        run = next((r for r in c.runs if r.history), None)
        if run is None:
            continue
        h = run.history
        k = [it["k"] for it in h]
        merit = [it["merit"] for it in h]
        viol = [max(it["violation"], floor) for it in h]
        label = f"{c.backend} ({run.status}, {len(h)} it)"
        ax_m.plot(k, merit, label=label, **style)
        ax_v.plot(k, viol, label=label, **style)
        rej = [i for i, it in enumerate(h) if not it.get("accepted", True)]
        if rej:
            ax_m.plot([k[i] for i in rej], [merit[i] for i in rej], "x", color=colors[c.backend], ms=5, mew=1.2)
            ax_v.plot([k[i] for i in rej], [viol[i] for i in rej], "x", color=colors[c.backend], ms=5, mew=1.2)
        drawn = True
    if feasibility_tolerance:
        ax_v.axhline(feasibility_tolerance, color="0.4", ls="--", lw=1.0, label=f"feasibility tolerance {feasibility_tolerance:g} m")
    ms = [it["merit"] for c in cells for r in c.runs for it in r.history if math.isfinite(it["merit"])]
    if ms and min(ms) > 0 and max(ms) / min(ms) > 30:
        ax_m.set_yscale("log")
    ax_v.set_yscale("log")
    ax_m.set_title("merit  J + μ·Σ max(0, c)  (after each iteration)")
    ax_v.set_title(f"max constraint violation [m]  (values < {floor:g} drawn at {floor:g})")
    from matplotlib.ticker import MaxNLocator

    for ax in (ax_m, ax_v):
        ax.set_xlabel("SQP iteration")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(True, which="major", alpha=0.35)
        ax.grid(True, which="minor", alpha=0.12)
    if drawn:
        ax_v.legend(fontsize=8, loc="upper right")
    else:
        for ax in (ax_m, ax_v):
            ax.text(0.5, 0.5, "no iteration history (every backend failed before the SQP)", ha="center",
                    va="center", transform=ax.transAxes)
    fig.suptitle(f"{mission}: convergence per backend (× = rejected step)", fontsize=12)
    _save(fig, path)
    return path


def _wrap(label: str, width: int) -> str:
    """Break a long mission label at underscores, spaces or hyphens into lines of about ``width`` characters."""
    parts = re.split(r"(?<=[_\- ])", label)
    lines, cur = [], ""
    for p in parts:
        if cur and len(cur) + len(p) > width:
            lines.append(cur)
            cur = ""
        cur += p
    lines.append(cur)
    return "\n".join(lines)


def plot_runtime(summary: Summary, path: Path) -> Path:
    """Median wall time per (mission, backend) with min–max bars (log scale), and each cell's time split."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    missions = list(dict.fromkeys(c.mission for c in summary.cells))
    backends = [b.backend for b in summary.backends]
    colors = _colors(backends)
    n_cells = len(summary.cells)
    fig = Figure(figsize=(11, 4.2 + 0.26 * n_cells), layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(2, 1, height_ratios=[4.0, 0.6 + 0.26 * n_cells])
    ax = fig.add_subplot(gs[0])
    width = 0.8 / max(len(backends), 1)
    walls = [c.wall_median for c in summary.cells if math.isfinite(c.wall_median) and c.wall_median > 0]
    bottom = 10 ** math.floor(math.log10(min(walls))) if walls else 1e-3
    crowded = len(missions) * len(backends) > 8  # value labels upright would overlap
    for j, b in enumerate(backends):
        for i, m in enumerate(missions):
            try:
                c = summary.cell(m, b)
            except KeyError:
                continue
            x = i - 0.4 + width * (j + 0.5)
            if not (math.isfinite(c.wall_median) and c.wall_median > 0):
                ax.text(x, bottom * 1.15, c.status.split(":")[0], rotation=90, ha="center", va="bottom", fontsize=8,
                        color="firebrick")
                continue
            ax.bar(x, c.wall_median - bottom, width * 0.92, bottom=bottom, color=colors[b],
                   hatch=None if c.success else "///", edgecolor="firebrick" if not c.success else "none",
                   alpha=1.0 if c.success else 0.55)
            ax.errorbar(x, c.wall_median, yerr=[[c.wall_median - c.wall_min], [c.wall_max - c.wall_median]],
                        fmt="none", ecolor="0.15", capsize=3, lw=1)
            status = c.status.split(":")[0]
            if crowded:
                ax.text(x, c.wall_max * 1.1, f"{c.wall_median:.3g} s", ha="center", va="bottom", fontsize=7,
                        rotation=90, color="0.1" if c.success else "firebrick")
                if not c.success:  # the status inside the bar, half-way up on the log axis
                    ax.text(x, math.sqrt(bottom * c.wall_median), status, ha="center", va="center", fontsize=7,
                            rotation=90, color="firebrick", fontweight="bold")
            else:
                txt = f"{c.wall_median:.3g} s" if c.success else f"{c.wall_median:.3g} s\n{status}"
                ax.text(x, c.wall_max * 1.08, txt, ha="center", va="bottom", fontsize=7,
                        color="0.1" if c.success else "firebrick")
    if summary.time_limit:
        ax.axhline(summary.time_limit, color="firebrick", ls="--", lw=1, label=f"time limit {summary.time_limit:g} s")
    ax.set_yscale("log")
    ax.set_ylim(bottom=bottom)
    ax.set_xticks(range(len(missions)), [_wrap(m, max(12, int(90 / max(len(missions), 1)))) for m in missions])
    ax.set_ylabel("wall time per solve [s] (median, min–max)")
    ax.set_title("runtime per mission and backend (hatched: not every repeat succeeded)")
    ax.grid(True, axis="y", which="both", alpha=0.25)
    handles = [Patch(color=colors[b], label=b) for b in backends]
    if summary.time_limit:
        handles.append(ax.get_legend_handles_labels()[0][0])
    ax.legend(handles=handles, fontsize=8, ncols=min(len(handles), 5), loc="upper left")
    top = max([c.wall_max for c in summary.cells if math.isfinite(c.wall_max)] + [summary.time_limit or 0, bottom * 10])
    ax.set_ylim(top=top * (12 if crowded else 4))

    ax2 = fig.add_subplot(gs[1])
    parts = [("build/update QPs", "build", "#4c72b0"), ("QP solver", "qp", "#dd8452"),
             ("rest of the SQP", "rest", "#55a868"), ("before the SQP", "pre", "#8c8c8c")]
    labels = []
    for y, c in enumerate(summary.cells):
        labels.append(f"{c.mission} · {c.backend}" if len(missions) > 1 else c.backend)
        vals = [max(getattr(c, key), 0.0) if math.isfinite(getattr(c, key)) else 0.0 for _, key, _ in parts]
        total = sum(vals)
        left = 0.0
        if total <= 0:
            ax2.text(0.01, y, f"no timing ({c.status.split(':')[0]})", va="center", fontsize=8, color="firebrick")
            continue
        for (name, _, color), v in zip(parts, vals):
            share = v / total
            ax2.barh(y, share, left=left, color=color, height=0.7)
            if share > 0.07:
                ax2.text(left + share / 2, y, f"{share:.0%}", ha="center", va="center", fontsize=7, color="white")
            left += share
        ax2.text(1.01, y, f"{total * 1e3:.0f} ms" if total < 10 else f"{total:.1f} s", va="center", fontsize=8)
    ax2.set_yticks(range(len(labels)), labels, fontsize=8)
    ax2.invert_yaxis()
    ax2.set_xlim(0, 1.12)
    ax2.set_xticks([0, 0.25, 0.5, 0.75, 1.0], ["0", "25 %", "50 %", "75 %", "100 %"])
    ax2.set_title("where the time goes: share of each phase in the median times (total on the right)", fontsize=10)
    fig.legend(handles=[Patch(color=col, label=n) for n, _, col in parts], fontsize=8, ncols=4,
               loc="outside lower center", frameon=False)
    _save(fig, path)
    return path


# ------------------------------------------------------------------ markdown


def _f(v: float, fmt: str = ".3g", none: str = "—") -> str:
    return none if v is None or not math.isfinite(v) else format(v, fmt)


def _ms(v: float) -> str:
    if v is None or not math.isfinite(v):
        return "—"
    ms = v * 1e3
    return f"{ms:.0f}" if abs(ms) >= 100 else f"{ms:.1f}" if abs(ms) >= 1 else f"{ms:.2f}"


def _span(lo: float, hi: float) -> str:
    return "—" if not (math.isfinite(lo) and math.isfinite(hi)) else f"{_ms(lo)}–{_ms(hi)}"


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _gap(c: Cell) -> str:
    if not math.isfinite(c.gap):
        return "—"
    if c.gap == 0:
        return "0 (best)"
    return f"{c.gap:+.2e}"


def markdown(summary: Summary, meta: dict[str, Any], figures: dict[str, str]) -> str:
    """The text of ``report.md``; ``figures`` maps a mission label (or ``"runtime"``) to a PNG file name."""
    env = meta.get("environment", {})
    st = meta.get("settings", {})
    pk = env.get("packages", {})
    L: list[str] = ["# ntg solver comparison across QP backends", ""]
    L += ["| | |", "|---|---|",
          f"| date | {env.get('date', '')} |",
          f"| CPU | {_md_escape(str(env.get('cpu', '')))} ({env.get('cores', '?')} logical cores) |",
          f"| platform | {env.get('platform', '')} |",
          f"| Python | {env.get('python_implementation', '')} {env.get('python', '')} |",
          f"| packages | {', '.join(f'{k} {v}' for k, v in pk.items())} |",
          f"| ntg source | {env.get('source') or 'not a git checkout'} |",
          f"| command | `{st.get('command', '')}` |",
          f"| missions | {', '.join(f'`{s}`' for s in st.get('files', []))} |",
          f"| backends | {', '.join(st.get('backends', []))} |",
          f"| repeats | {st.get('repeats', '')} per (mission, backend), run one after the other; no untimed warm-up solve "
          "(the solver's modules are imported before timing) |",
          f"| time limit | {_f(st.get('time_limit'), 'g', 'none')} s per solve (the mission's `[solver] time_limit`, "
          "checked by the SQP between iterations)"
          + (f"; a worker process is killed after {_f(st.get('hard_limit'), 'g')} s |" if st.get("isolate")
             else "; solved in the calling process (no hard stop) |"),
          f"| elapsed | {_f(st.get('elapsed'), '.1f')} s for the whole comparison"
          + ("; **interrupted**: partial results |" if st.get("interrupted") else " |"),
          ""]
    L += ["## Summary per backend", "",
          "| backend | success rate | missions solved | shifted geo. mean [ms] | relative (shift 10 ms) | "
          "relative (shift 10 s, qpbenchmark) |",
          "|---|---:|---:|---:|---:|---:|"]
    order = sorted(summary.backends, key=lambda b: (b.sgm_normalised, b.backend))
    for b in order:
        L.append(f"| {b.backend} | {b.success_rate:.0%} ({b.successes}/{b.runs}) | {b.missions_solved}/{b.missions} | "
                 f"{b.sgm_ms:.1f} | {b.sgm_normalised:.2f} | {b.sgm_s10_normalised:.3f} |")
    L += ["",
          "*Success*: the SQP converged, the independent checker (`ntgdsl.verify`) passed, and the solve finished "
          "within the time limit. *Shifted geometric mean* (qpbenchmark's definition): "
          "exp(mean over missions of log(t + s)) − s, with t the median over the repeats of the wall time of one "
          f"solve in milliseconds, a failed run counting as the time limit, and shift s = {SHIFT_MS:g} ms; "
          "*relative* divides it by the best backend's (1.00 = fastest, 2.00 = twice as slow). qpbenchmark uses "
          "seconds with a 10 s shift, which for solves well under a second rates every backend close to 1.0; "
          "that variant is the last column.", ""]
    missions = list(dict.fromkeys(c.mission for c in summary.cells))
    solver_settings = meta.get("solver_settings", {})
    L += ["## Per mission", ""]
    for m in missions:
        cells = [c for c in summary.cells if c.mission == m]
        L += [f"### {m}", "", f"File `{cells[0].source}`. "
              + (f"Solver settings: {solver_settings[m]}. " if m in solver_settings else "")
              + (f"Best cost {summary.best_cost[m]:.10g}." if math.isfinite(summary.best_cost.get(m, math.nan))
                 else "No backend succeeded: no best cost."), ""]
        L += ["| backend | status | success | SQP it | QP it | median [ms] | min–max [ms] | IQR [ms] | build [ms] | "
              "QP [ms] | rest SQP [ms] | before SQP [ms] | cost | gap to best | max violation |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for c in cells:
            qp_it = "n/a" if c.qp_iterations == 0 and c.sqp_iterations > 0 else _f(c.qp_iterations, ".0f")
            L.append(f"| {c.backend} | {_md_escape(c.status)} | {c.successes}/{len(c.runs)} | {_f(c.sqp_iterations, '.0f')} | "
                     f"{qp_it} | {_ms(c.wall_median)} | {_span(c.wall_min, c.wall_max)} | "
                     f"{_span(c.wall_q1, c.wall_q3)} | {_ms(c.build)} | {_ms(c.qp)} | {_ms(c.rest)} | {_ms(c.pre)} | "
                     f"{_f(c.cost, '.8g')} | {_gap(c)} | {_f(c.max_violation, '.2g')} |")
        L.append("")
        if m in figures:
            L += [f"![convergence of {m}]({figures[m]})", ""]
    L += ["Columns: *SQP it*, *QP it* (solver iterations summed over the SQP; n/a when the backend does not report "
          "them) and times are medians over the timed repeats. *build*: screening, linearizing and assembling each "
          "QP plus the backend's setup or update; *QP*: inside the solver; *rest SQP*: merit evaluations and step "
          "acceptance; *before SQP*: backend creation, temporal check, transcription and initial guess. *gap to "
          "best*: (cost − best) / |best|, best = the lowest cost of a successful run of any backend on the mission. "
          "*max violation*: the checker's largest excess over a bound, in that check's unit (m, m/s, m/s², s; "
          "see the failures below), 0 when every check passes.", ""]
    if "runtime" in figures:
        L += ["## Runtime", "", f"![runtime per mission and backend]({figures['runtime']})", ""]
    failed = [c for c in summary.cells if not c.success]
    if failed:
        L += ["## Failures", ""]
        for c in failed:
            bad = [r for r in c.runs if not r.success and not r.skipped]
            msgs = list(dict.fromkeys(f"{r.status}: {r.message}" if r.message else r.status for r in bad))
            skipped = [r.repeat for r in c.runs if r.skipped]
            line = f"- **{c.mission} / {c.backend}** (repeat{'s' * (len(bad) != 1)} " \
                   f"{', '.join(str(r.repeat) for r in bad)}): " + "; ".join(_md_escape(_first_line(x, 400)) for x in msgs)
            if skipped:
                line += f" (repeat{'s' * (len(skipped) != 1)} {', '.join(map(str, skipped))} not run)"
            L.append(line)
        L.append("")
    L += ["## Files", "",
          "- `results.csv`: one row per run (" + ", ".join(f"`{c}`" for c in CSV_COLUMNS) + "); times in seconds.",
          "- `results.json`: the same runs with each SQP iteration's merit, violation, penalty, trust radius, "
          "QP status, iterations and times, and this header as `meta`.",
          "- `*.png`: the figures above.", ""]
    return "\n".join(L)


@dataclass
class ReportFiles:
    """Paths of what :func:`write_report` wrote."""

    directory: Path
    markdown: Path
    csv: Path
    json: Path
    figures: list[Path]


def write_report(runs: Sequence[Run], directory: Path, settings: dict[str, Any],
                 missions: Sequence[Mission] = (), env: dict[str, Any] | None = None) -> tuple[ReportFiles, Summary]:
    """Write report.md, results.csv, results.json and the figures into ``directory``.

    Parameters
    ----------
    runs
        From :func:`run_comparison`.
    directory
        Created if needed; existing report files in it are replaced.
    settings
        Shown in the header: ``command``, ``files``, ``backends``, ``repeats``, ``time_limit`` [s],
        ``hard_limit`` [s], ``isolate``, ``elapsed`` [s], ``interrupted``.
    missions
        The missions compared, for their solver settings and feasibility tolerance.
    env
        :func:`environment` as captured when the runs started (default: now).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    summary = summarise(runs, settings.get("time_limit"))
    labels = mission_labels(list(missions)) if missions else []
    by_label = dict(zip(labels, missions))
    solver_settings = {
        lab: (f"qp_tolerance {m.solver.qp_tolerance:g}, tolerance {m.solver.tolerance:g}, feasibility_tolerance "
              f"{m.solver.feasibility_tolerance:g} m, max_iterations {m.solver.max_iterations}")
        for lab, m in by_label.items()}
    meta = {"environment": env if env is not None else environment(), "settings": dict(settings), "solver_settings": solver_settings,
            "definitions": {"shift_ms": SHIFT_MS, "qpbenchmark_shift_s": QPBENCHMARK_SHIFT_S,
                            "success": "converged and verify ok and wall_time <= time_limit"}}
    figures: dict[str, str] = {}
    paths: list[Path] = []
    import matplotlib

    matplotlib.rcParams.update({"font.size": 9})
    used: set[str] = set()
    for m in dict.fromkeys(c.mission for c in summary.cells):
        name = f"convergence-{slug(m)}.png"
        while name in used:
            name = name.replace(".png", "-1.png")
        used.add(name)
        tol = by_label[m].solver.feasibility_tolerance if m in by_label else None
        paths.append(plot_convergence(summary, m, directory / name, tol))
        figures[m] = name
    if summary.cells:
        paths.append(plot_runtime(summary, directory / "runtime.png"))
        figures["runtime"] = "runtime.png"
    csv_path, json_path, md_path = directory / "results.csv", directory / "results.json", directory / "report.md"
    _write_text(csv_path, csv_text(runs))
    _write_text(json_path, json_text(runs, meta))
    _write_text(md_path, markdown(summary, meta, figures))
    return ReportFiles(directory, md_path, csv_path, json_path, paths), summary


def command_line(files: Sequence[str | Path], backends: Sequence[str], repeats: int, time_limit: float | None,
                 directory: Path, isolate: bool) -> str:
    """The ``ntg compare`` command that reproduces a comparison."""
    import shlex

    parts = ["ntg", "compare", *[str(f) for f in files], "--backends", ",".join(backends), "--repeats", str(repeats)]
    if time_limit is not None:
        parts += ["--time-limit", f"{time_limit:g}"]
    parts += ["-o", str(directory)]
    if not isolate:
        parts.append("--in-process")
    return " ".join(shlex.quote(p) for p in parts)


__all__ = [
    "CSV_COLUMNS",
    "SHIFT_MS",
    "BackendSummary",
    "Cell",
    "ReportFiles",
    "Run",
    "Summary",
    "Worker",
    "command_line",
    "cpu_model",
    "environment",
    "markdown",
    "normalised_by_best",
    "package_versions",
    "relative_gap",
    "run_comparison",
    "run_once",
    "shifted_geometric_mean",
    "summarise",
    "with_time_limit",
    "write_report",
]
