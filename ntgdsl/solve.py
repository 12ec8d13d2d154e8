"""The pipeline for one mission: temporal check -> transcription -> initial guess -> SQP."""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable

import numpy as np

from ntgdsl.distributed.planner import solve_distributed
from ntgdsl.mission import Mission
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
    mission: Mission,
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
) -> Solution:
    """Plan a validated mission.

    A mission with disjunctive relations (``relation = ["before", "after"]``) is planned by
    :func:`ntgdsl.solution.branch_and_bound.branch_and_bound`: the best choice of one relation per such statement.

    Parameters
    ----------
    mission
        A validated mission (:func:`ntgdsl.load_mission`).
    backend
        QP backend name; default: the mission's ``[solver] backend``.
    on_iteration
        Called with each SQP :class:`ntgdsl.sqp.result.Iteration` as it ends (progress display).
    user
        Constraints and costs added in Python, compiled over this mission's variables
        (:meth:`ntgdsl.model.model.Model.solve` passes its own); the SQP holds them with the mission's.
    v0
        A warm start: NLP variables to start the SQP from, in the transcription's layout (coefficients,
        then durations [s]), e.g. the plan of a related mission with the same activities; default the
        initial guess. Not for disjunctive missions.
    network
        The mission's temporal network, if already built (default :func:`~ntgdsl.temporal.network.check_temporal`).
    elapsed
        Per segment, time it had already run before t = 0 [s] (a re-solve from mid-mission,
        :attr:`~ntgdsl.transcription.transcription.Transcription.elapsed`).
    reference_durations
        Segment durations [s] that scale the nonlinear rows and size their samples
        (:attr:`~ntgdsl.transcription.transcription.Transcription.reference_durations`); default the initial guess's. A
        re-solve passes the old problem's, so that with nothing changed it is the same problem.
    on_iterate
        Called after ``on_iteration`` with each iteration and the plan of its iterate (a :class:`Solution`
        whose ``result`` holds the iterate's variables, cost and violation; its status is meaningless until
        the end), e.g. to draw the paths converging on a live view. With disjunctive relations, for every
        node's SQP.
    first_radius
        Trust radius of the first QP [m] (:attr:`ntgdsl.sqp.trust_region.Sqp.first_radius`) for a warm start ``v0``
        known to be close to the solution; default the mission's trust radius. Not for disjunctive missions.
    first_radius_feasible
        Trust radius of the first QP [m] when ``v0`` already holds every row
        (:attr:`ntgdsl.sqp.trust_region.Sqp.first_radius_feasible`); default ``first_radius``. Not for
        disjunctive missions.

    Raises
    ------
    TemporalInconsistency
        The timing statements contradict each other (nothing is solved).
    UnknownBackend
        The backend is not installed.
    """
    if mission.solver.mode == "distributed":
        return solve_distributed(mission, backend)
    if any(rel.disjunctive for rel in mission.relations):
        solve_one = functools.partial(solve, user=user, on_iterate=on_iterate)
        return branch_and_bound(mission, backend, on_iteration, solve_one=solve_one)
    name = backend or mission.solver.backend
    qp, t0 = make_backend(name, mission.solver.qp_tolerance, mission.solver.time_limit), time.perf_counter()
    network = network or check_temporal(mission)
    tr = transcribe(mission, network, user, elapsed=elapsed, reference_durations=reference_durations)
    sqp = Sqp(tr, qp)
    sqp.first_radius, sqp.first_radius_feasible = first_radius, first_radius_feasible
    start = initial_guess(tr) if v0 is None else np.asarray(v0, dtype=float)
    tell = on_iteration if on_iterate is None else _with_iterates(sqp, tr, name, on_iteration, on_iterate)
    result = sqp.solve(start, tell)
    solution = Solution(mission, tr, result, time.perf_counter() - t0)
    _log_solved(solution, name)
    return solution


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
