"""The pipeline for one mission: temporal check -> transcription -> initial guess -> SQP."""

from __future__ import annotations

import functools
import logging
import os
import time
from collections.abc import Callable

import numpy as np

from ntgdsl.distributed.planner import solve_distributed
from ntgdsl.errors import Interrupted, ModelError
from ntgdsl.mission import Mission
from ntgdsl.mission.loading import as_mission
from ntgdsl.solution.branch_and_bound import branch_and_bound
from ntgdsl.solution.solution import Solution
from ntgdsl.sqp.backends import make_backend
from ntgdsl.sqp.result import Iteration, SqpResult, Status
from ntgdsl.sqp.trust_region import Sqp
from ntgdsl.temporal.network import TemporalNetwork, check_temporal
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.transcription import Transcription, transcribe
from ntgdsl.transcription.user_terms import UserTerms

log = logging.getLogger(__name__)


def solve(
    mission: Mission | str | os.PathLike[str],
    backend: str | None = None,
    on_iteration: Callable[[Iteration], None] | None = None,
    user: UserTerms | None = None,
    *,
    v0: np.ndarray | None = None,
    network: TemporalNetwork | None = None,
    elapsed: np.ndarray | None = None,
    reference_durations: np.ndarray | None = None,
    on_iterate: Callable[[Iteration, Solution], None] | None = None,
    first_radius: float | None = None,
    first_radius_feasible: float | None = None,
    validate: bool = True,
) -> Solution:
    """Plan a mission.

    A mission with disjunctive relations (``relation = ["before", "after"]``) is planned by
    :func:`ntgdsl.solution.branch_and_bound.branch_and_bound`: the best choice of one relation per such statement.

    Parameters
    ----------
    mission
        A mission (:func:`ntgdsl.load_mission`, or built in Python), or the path of a mission .toml file. It is
        validated as a mission file is (:func:`ntgdsl.validate_mission`).
    backend
        QP backend name; default: the mission's ``[solver] backend``.
    on_iteration
        Called with each SQP :class:`ntgdsl.sqp.result.Iteration` as it ends (progress display).
    user
        Constraints and costs added in Python, compiled over this mission's variables
        (:meth:`ntgdsl.model.model.Model.solve` passes its own); the SQP holds them with the mission's.
    v0
        A warm start in the transcription's layout (coefficients, then durations [s]); default the initial guess.
    network, elapsed, reference_durations
        A re-solve's: the temporal network if built; per segment, the time run before t = 0 [s]; the durations [s]
        that scale and size the rows (:class:`~ntgdsl.transcription.transcription.Transcription`).
    on_iterate
        Called after ``on_iteration`` with each iteration and its iterate's plan (e.g. a live view's paths).
    first_radius, first_radius_feasible
        Trust radius of the first QP [m] for a ``v0`` close to the solution, and for one that holds every row
        (:class:`~ntgdsl.sqp.trust_region.Sqp`); default the mission's. ``v0`` and these: not for disjunctions.
    validate
        False for a mission built from a valid one, which may hold what a file may not (a re-solve's pinned robot).

    Raises
    ------
    MissionError
        The mission is invalid, or its file cannot be read (every problem, with its key path).
    TypeError
        ``mission`` is neither a Mission nor a path.
    TemporalInconsistency
        The timing statements contradict each other (nothing is solved).
    UnknownBackend
        The backend is not installed.

    Examples
    --------
    >>> plan = ntgdsl.solve("missions/lian_murray_2003.toml")
    >>> plan.converged, plan.result.iterations
    (True, 6)
    """
    mission = as_mission(mission, "ntgdsl.solve", validate)
    if mission.solver.mode == "distributed":
        _refuse_user_terms_distributed(user)
        return solve_distributed(mission, backend)
    if any(rel.disjunctive for rel in mission.relations):
        solve_one = functools.partial(solve, user=user, on_iterate=on_iterate, validate=False)
        return branch_and_bound(mission, backend, on_iteration, solve_one=solve_one)
    name = backend or mission.solver.backend
    qp, t0 = make_backend(name, mission.solver.qp_tolerance, mission.solver.time_limit), time.perf_counter()
    network = network or check_temporal(mission)
    tr = transcribe(mission, network, user, elapsed=elapsed, reference_durations=reference_durations)
    sqp = Sqp(tr, qp)
    sqp.first_radius, sqp.first_radius_feasible = first_radius, first_radius_feasible
    start = initial_guess(tr) if v0 is None else np.asarray(v0, dtype=float)
    tell = on_iteration if on_iterate is None else _with_iterates(sqp, tr, name, on_iteration, on_iterate)
    solution = _planned(mission, tr, sqp, start, tell, t0)
    _log_solved(solution, name)
    return solution


def _planned(
    mission: Mission,
    tr: Transcription,
    sqp: Sqp,
    start: np.ndarray,
    tell: Callable[[Iteration], None] | None,
    t0: float,
) -> Solution:
    """The SQP's plan; an interrupt (:class:`~ntgdsl.errors.Interrupted`) carries the plan of its last accepted
    iterate up instead."""
    try:
        return Solution(mission, tr, sqp.solve(start, tell), time.perf_counter() - t0)
    except Interrupted as e:
        assert isinstance(e.partial, SqpResult)
        raise Interrupted(Solution(mission, tr, e.partial, time.perf_counter() - t0)) from None


def _refuse_user_terms_distributed(user: UserTerms | None) -> None:
    """Distributed planning gives each robot a module of its own, which cannot hold terms added in Python (they may
    tie any robots' variables together): say so, naming them, rather than plan without them."""
    if user is None or (not user.constraints and user.cost is None):
        return
    names = [f"constraint '{c.name}' ({', '.join(c.robots)})" for c in user.constraints]
    names += ["a cost"] if user.cost is not None else []
    raise ModelError(
        f"solver.mode = 'distributed' plans each robot in a module of its own and cannot hold the terms added in "
        f"Python ({'; '.join(names)}): solve with solver.mode = 'centralized', or drop them"
    )


def _log_solved(solution: Solution, backend: str) -> None:
    """One line in the log: the mission, the backend and how the SQP ended."""
    r = solution.result
    log.info(
        "%s with %s: %s, cost %.6g, %d iterations, %.3f s",
        solution.mission.name,
        backend,
        r.status.value,
        r.cost,
        r.iterations,
        solution.solve_time,
    )


def _with_iterates(
    sqp: Sqp,
    tr: Transcription,
    backend: str,
    on_iteration: Callable[[Iteration], None] | None,
    on_iterate: Callable[[Iteration, Solution], None],
) -> Callable[[Iteration], None]:
    """A callback that tells ``on_iteration`` of each iteration, then ``on_iterate`` of it and its iterate's plan."""

    def both(it: Iteration) -> None:
        if on_iteration is not None:
            on_iteration(it)
        assert sqp.iterate is not None
        now = SqpResult(
            status=Status.ITERATION_LIMIT,
            v=sqp.iterate.copy(),
            cost=it.cost,
            violation=it.violation,
            history=[],
            violations=[],
            backend=backend,
            solve_time=0.0,
            message=f"SQP iteration {it.k}",
        )
        on_iterate(it, Solution(tr.mission, tr, now, 0.0))

    return both
