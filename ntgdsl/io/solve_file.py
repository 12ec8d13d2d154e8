"""One mission file solved into a small record that can cross process boundaries: :func:`solve_file`.

This is the task of ``ntg solve FILES...`` (:mod:`ntgdsl.batch.tasks` runs it here, in worker processes or on
Dask workers). The worker reads and writes no file: the caller sends the file's text and gets back
the ``--json`` object of the plan and, if asked, its MCAP log as bytes, which the caller writes
(atomically) where it wants it; so a cluster needs no shared file system.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ntgdsl.errors import Interrupted, MissionError, NtgError, TemporalInconsistency

if TYPE_CHECKING:
    from ntgdsl.solution.solution import Solution
    from ntgdsl.sqp.result import Iteration

INVALID, ERROR = "invalid", "error"
"""The ``status`` of a file that cannot be planned (its problems are listed) and of one whose solve failed."""


@dataclass
class FileResult:
    """What solving one mission file gave.

    Attributes
    ----------
    file
        The file as given.
    record
        The ``ntg solve --json`` object: :meth:`ntgdsl.solution.solution.Solution.to_dict` plus ``file``, or an
        :func:`invalid_record` / :func:`error_record`.
    error
        The error's text (one problem per line) when the file could not be planned; else "".
    log
        The MCAP log (:func:`ntgdsl.io.mcap_.write_mcap`) when one was asked for and the file was planned.
    """

    file: str
    record: dict[str, Any]
    error: str = ""
    log: bytes | None = None

    @property
    def status(self) -> str:
        """The SQP's status value, or :data:`INVALID` / :data:`ERROR`."""
        return str(self.record.get("status", ERROR))

    @property
    def converged(self) -> bool:
        """A plan was found."""
        return self.status == "converged"


def invalid_record(path: str, e: MissionError | TemporalInconsistency) -> dict[str, Any]:
    """The ``--json`` object of a file that cannot be planned: its problems (key path and message), or the
    timing statements that contradict each other (also as ``cycle``)."""
    d: dict[str, Any] = {"mission": str(path), "file": str(path), "status": INVALID}
    if isinstance(e, MissionError):
        d["problems"] = [{"path": p.path, "message": p.message} for p in e.problems]
    else:
        # the whole contradiction first (at its first statement's key path), then each statement at its own
        d["problems"] = [
            {
                "path": e.paths[0] if e.paths else "",
                "message": "inconsistent timing, these statements cannot all hold: " + "; ".join(e.cycle),
            }
        ] + [{"path": p, "message": c} for c, p in zip(e.cycle, e.paths, strict=True)]
        d["cycle"] = list(e.cycle)
        d["paths"] = list(e.paths)
    return d


def error_record(path: str, message: str) -> dict[str, Any]:
    """The ``--json`` object of a file whose solve failed (a backend error, a crash, a lost worker)."""
    return {"mission": str(path), "file": str(path), "status": ERROR, "message": message}


def read_text(path: str | Path) -> str | None:
    """The file's text, or None when it cannot be read (:func:`solve_file` then loads it by name and
    reports why, in the words of :func:`ntgdsl.mission.load_mission`)."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def logged_solve_time(log: str | Path) -> float | None:
    """The solve time [s] recorded in an ntg MCAP log (its ``result`` metadata), or None when there is no
    readable log there. A batch uses the previous log of a file as its expected duration
    (:attr:`ntgdsl.batch.tasks.Task.estimate`), so that long missions start first. Reads the log's summary
    with the ``mcap`` package alone (not :mod:`ntgdsl.io.mcap_`, which loads the solver's modules)."""
    path = Path(log)
    if not path.is_file():
        return None
    try:
        from mcap.reader import make_reader

        with path.open("rb") as f:
            for record in make_reader(f).iter_metadata():
                if record.name == "result":
                    return float(record.metadata["solve_time"])
    # only a hint for the order of the tasks: a log that cannot be read, whatever the reason (damaged, another
    # writer's, no such record; the reader and its decompressors raise many types), gives no estimate, never an error
    except Exception:
        return None
    return None


def solve_file(
    path: str,
    text: str | None,
    backend: str | None = None,
    log_rate: float | None = None,
    on_iteration: Callable[[Iteration], None] | None = None,
    on_iterate: Callable[[Iteration, Solution], None] | None = None,
    mode: str | None = None,
    runner: Any = None,
) -> FileResult:
    """Load, plan and (optionally) log one mission; never raises for the mission's sake.

    Parameters
    ----------
    path
        The file's name, for messages and as the mission's ``source``.
    text
        Its TOML text (:func:`read_text`); None to read ``path`` here.
    backend
        QP backend; default: the mission's.
    log_rate
        When given, the MCAP log is made with robot states at this rate [Hz] and returned as bytes.
    on_iteration
        Called with each SQP iteration (progress display; in the calling process only).
    on_iterate
        Called with each SQP iteration and the plan of its iterate (a live view; in the calling process only;
        see :func:`ntgdsl.solve.solve`).
    mode
        ``centralized`` or ``distributed``: overrides the mission's ``[solver] mode``.
    runner
        Distributed mode: where each round's modules run (:class:`~ntgdsl.distributed.runners.ExecutorRunner`);
        default this process. Only in the calling process (it holds an open executor).

    Returns
    -------
    FileResult
        Planned (any SQP status), ``invalid`` (mission or timing problems) or ``error`` (another
        :class:`~ntgdsl.errors.NtgError`, e.g. a backend failure). Other exceptions propagate: the
        batch reports them as the task's failure.
    """
    from ntgdsl.mission import load_mission, loads_mission
    from ntgdsl.solution.solution import Solution
    from ntgdsl.solve import solve

    sol: Solution  # distributed: a DistributedSolution
    try:
        mission = loads_mission(text, source=str(path)) if text is not None else load_mission(path)
        if mode is not None:
            mission = mission.model_copy(update={"solver": mission.solver.model_copy(update={"mode": mode})})
        if mission.solver.mode == "distributed" and runner is not None:
            from ntgdsl.distributed.planner import solve_distributed

            sol = solve_distributed(mission, backend, runner=runner)
        else:
            sol = solve(mission, backend, on_iteration=on_iteration, on_iterate=on_iterate)
    except (MissionError, TemporalInconsistency) as e:
        return FileResult(str(path), invalid_record(path, e), error=str(e))
    except NtgError as e:
        return FileResult(str(path), error_record(path, str(e)), error=str(e))
    except Interrupted as e:  # Ctrl-C in the SQP: the plan of its last iterate, logged, goes up with the interrupt
        if not isinstance(e.partial, Solution):
            raise
        raise Interrupted(_planned(path, e.partial, log_rate)) from None
    return _planned(path, sol, log_rate)


def _planned(path: str, sol: Solution, log_rate: float | None) -> FileResult:
    """A plan's result: its record, and its MCAP log as bytes when ``log_rate`` [Hz] is given."""
    d = sol.to_dict()
    d["file"] = str(path)
    log = None
    if log_rate is not None:
        from ntgdsl.io.mcap_ import write_mcap

        with tempfile.TemporaryDirectory(prefix="ntg-log-") as tmp:
            log = write_mcap(sol, Path(tmp) / "plan.mcap", rate=log_rate).read_bytes()
    return FileResult(str(path), d, log=log)
