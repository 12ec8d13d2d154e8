"""A sweep: copies of one mission (:func:`ntgdsl.mission.variants.variant`), each solved and independently verified.

:func:`solve_variant` is one copy as a small record (:class:`VariantRun`), the task that
:func:`run_sweep` hands to :func:`ntgdsl.batch.tasks.run_tasks`: here, on worker processes or on Dask.
Copy ``k`` of a sweep from seed ``S`` has seed ``S + k`` (:func:`seeds`), and a copy depends on its
seed alone, so any one can be solved again by itself. The report is written by
:func:`ntgdsl.report.sweep_files.write_sweep_report`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

from ntgdsl.batch.tasks import Executor, Outcome, Task, TaskStatus, run_tasks
from ntgdsl.errors import MissionError, TemporalInconsistency
from ntgdsl.mission import Mission
from ntgdsl.mission.variants import rotation_of, variant
from ntgdsl.solve import solve
from ntgdsl.verify import verify

INVALID = "invalid"
"""Status of a copy that could not be made or fails the load-time checks."""


@dataclass
class VariantRun:
    """One copy of the mission, solved and checked.

    Attributes
    ----------
    seed
        The copy's seed (:func:`ntgdsl.mission.variants.variant`).
    angle
        Its rotation [deg]; None when the scene is not rotated.
    status
        The SQP's status value, ``invalid`` (no valid copy, a timing contradiction), or the batch's
        failure (``crashed: …``, ``lost``, ``timed_out``).
    success
        Converged and verified.
    converged, verified
        The SQP converged; :func:`ntgdsl.verify.verify` passed (None without a solution).
    iterations
        SQP iterations.
    cost
        Final cost; NaN without a solution.
    solve_time
        Wall time of :func:`ntgdsl.solve` [s].
    max_violation
        Largest excess of a failed independent check [m], [m/s] or [s]; 0 when all pass.
    message
        The SQP's message, the failed checks, or the error.
    """

    seed: int
    angle: float | None = None
    status: str = ""
    success: bool = False
    converged: bool = False
    verified: bool | None = None
    iterations: int = 0
    cost: float = math.nan
    solve_time: float = math.nan
    max_violation: float = math.nan
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The record of ``results.json`` and a row of ``results.csv``."""
        return asdict(self)


CSV_COLUMNS = [f.name for f in fields(VariantRun)]
"""Columns of a sweep's ``results.csv``, in order."""


def seeds(seed: int, variants: int) -> list[int]:
    """The seeds of a sweep's copies: ``seed``, ``seed + 1``, …, ``seed + variants - 1``."""
    if variants < 1:
        raise ValueError(f"variants must be >= 1, got {variants}")
    return list(range(seed, seed + variants))


def solve_variant(
    base: Mission, seed: int, shift: float = 0.0, rotate: bool = False, backend: str | None = None
) -> VariantRun:
    """Make copy ``seed`` of ``base``, solve it and verify the result; never raises for the copy's sake
    (an invalid copy or a timing contradiction is an ``invalid`` run)."""
    run = VariantRun(seed)
    try:
        mission, run.angle = variant(base, seed, shift, rotate)
        t0 = time.perf_counter()
        sol = solve(mission, backend)
        run.solve_time = time.perf_counter() - t0
    except (MissionError, TemporalInconsistency, ValueError) as e:
        run.status, run.message = INVALID, str(e).replace("\n", "; ")
        return run
    r = sol.result
    run.status, run.message = r.status.value, r.message
    run.converged = sol.converged
    run.iterations, run.cost = int(r.iterations), float(r.cost)
    rep = verify(sol)
    run.verified, run.max_violation = bool(rep.ok), float(rep.max_violation)
    if not rep.ok:
        run.message += "; verify: " + "; ".join(f"{c.name} {c.worst:+.3g} {c.unit}" for c in rep.failed)
    run.success = run.converged and run.verified
    return run


def _failed(seed: int, rotate: bool, o: Outcome) -> VariantRun:

    status = (
        f"crashed: {o.message.splitlines()[0] if o.message else ''}"
        if o.status is TaskStatus.RAISED
        else o.status.value
    )
    return VariantRun(
        seed, rotation_of(seed) if rotate else None, status=status, message=f"the solve {o.status.message}: {o.message}"
    )


def run_sweep(
    base: Mission,
    seed_list: Sequence[int],
    shift: float = 0.0,
    rotate: bool = False,
    backend: str | None = None,
    executor: Executor | None = None,
    *,
    on_start: Callable[[int, int], None] | None = None,
    on_done: Callable[[VariantRun], None] | None = None,
) -> list[VariantRun]:
    """Solve and verify copy ``s`` of ``base`` for every seed ``s``; one :class:`VariantRun` per seed, in order.

    Parameters
    ----------
    base
        The validated mission.
    seed_list
        Seeds of the copies (:func:`seeds`, or one seed to solve one copy again).
    shift, rotate
        How the copies differ (:func:`ntgdsl.mission.variants.variant`).
    backend
        QP backend; default: the mission's.
    executor
        Where to solve (:func:`ntgdsl.batch.tasks.make_executor`); default: in this process.
    on_start
        ``on_start(seed, attempt)`` when a copy is handed to a worker.
    on_done
        ``on_done(run)`` when a copy ends, in the order they end.

    Raises
    ------
    ValueError
        Nothing varies, or a negative shift.
    """

    if shift < 0:
        raise ValueError(f"shift must be >= 0 [m], got {shift:g}")
    if shift == 0 and not rotate:
        raise ValueError("nothing varies: give a shift > 0 [m] and/or rotate")
    seed_list = list(seed_list)
    tasks = [Task(solve_variant, (base, s, shift, rotate, backend), label=f"seed {s}") for s in seed_list]

    def as_run(o: Outcome) -> VariantRun:
        return o.value if o.ok else _failed(seed_list[o.index], rotate, o)

    outcomes = run_tasks(
        tasks,
        executor,
        on_start=(lambda i, k: on_start(seed_list[i], k)) if on_start else None,
        on_done=(lambda o: on_done(as_run(o))) if on_done else None,
    )
    return [as_run(o) for o in outcomes]
