"""The pipeline for one mission: temporal check -> transcription -> initial guess -> SQP."""

from __future__ import annotations

import functools
import logging
import time
from typing import TYPE_CHECKING, Callable

import numpy as np

from ntgdsl.backends import make_backend
from ntgdsl.initial_guess import initial_guess
from ntgdsl.mission import Mission
from ntgdsl.solution import Solution
from ntgdsl.sqp import Sqp
from ntgdsl.sqp_result import Iteration, SqpResult, Status
from ntgdsl.temporal import TemporalNetwork, check_temporal
from ntgdsl.transcription import transcribe

if TYPE_CHECKING:
    from ntgdsl.user_terms import UserTerms

log = logging.getLogger(__name__)


def solve(mission: Mission, backend: str | None = None,
          on_iteration: Callable[[Iteration], None] | None = None, user: UserTerms | None = None, *,
          v0: np.ndarray | None = None, network: TemporalNetwork | None = None, elapsed: np.ndarray | None = None,
          reference_durations: np.ndarray | None = None,
          on_iterate: Callable[[Iteration, Solution], None] | None = None,
          first_radius: float | None = None, first_radius_feasible: float | None = None) -> Solution:
    """Plan a validated mission.

    A mission with disjunctive relations (``relation = ["before", "after"]``) is planned by
    :func:`ntgdsl.branch_and_bound.branch_and_bound`: the best choice of one relation per such statement.

    Parameters
    ----------
    mission
        A validated mission (:func:`ntgdsl.load_mission`).
    backend
        QP backend name; default: the mission's ``[solver] backend``.
    on_iteration
        Called with each SQP :class:`ntgdsl.sqp_result.Iteration` as it ends (progress display).
    user
        Constraints and costs added in Python, compiled over this mission's variables
        (:meth:`ntgdsl.model.Model.solve` passes its own); the SQP holds them with the mission's.
    v0
        A warm start: NLP variables to start the SQP from, in the transcription's layout (coefficients,
        then durations [s]), e.g. the plan of a related mission with the same activities; default the
        initial guess. Not for disjunctive missions.
    network
        The mission's temporal network, if already built (default :func:`~ntgdsl.temporal.check_temporal`).
    elapsed
        Per segment, time it had already run before t = 0 [s] (a re-solve from mid-mission,
        :attr:`~ntgdsl.transcription.Transcription.elapsed`).
    reference_durations
        Segment durations [s] that scale the nonlinear rows and size their samples
        (:attr:`~ntgdsl.transcription.Transcription.reference_durations`); default the initial guess's. A
        re-solve passes the old problem's, so that with nothing changed it is the same problem.
    on_iterate
        Called after ``on_iteration`` with each iteration and the plan of its iterate (a :class:`Solution`
        whose ``result`` holds the iterate's variables, cost and violation; its status is meaningless until
        the end), e.g. to draw the paths converging on a live view. With disjunctive relations, for every
        node's SQP.
    first_radius
        Trust radius of the first QP [m] (:attr:`ntgdsl.sqp.Sqp.first_radius`) for a warm start ``v0`` known
        to be close to the solution; default the mission's trust radius. Not for disjunctive missions.
    first_radius_feasible
        Trust radius of the first QP [m] when ``v0`` already holds every row
        (:attr:`ntgdsl.sqp.Sqp.first_radius_feasible`); default ``first_radius``. Not for disjunctive missions.

    Raises
    ------
    TemporalInconsistency
        The timing statements contradict each other (nothing is solved).
    UnknownBackend
        The backend is not installed.
    """
    if mission.solver.mode == "distributed":
        from ntgdsl.distributed import solve_distributed

        return solve_distributed(mission, backend)
    if any(rel.disjunctive for rel in mission.relations):
        from ntgdsl.branch_and_bound import branch_and_bound

        return branch_and_bound(mission, backend, on_iteration,
                                solve_one=functools.partial(solve, user=user, on_iterate=on_iterate))
    name = backend or mission.solver.backend
    qp = make_backend(name, mission.solver.qp_tolerance, mission.solver.time_limit)
    t0 = time.perf_counter()
    network = network or check_temporal(mission)
    tr = transcribe(mission, network, user, elapsed=elapsed, reference_durations=reference_durations)
    sqp = Sqp(tr, qp)
    sqp.first_radius = first_radius
    sqp.first_radius_feasible = first_radius_feasible
    def both(it: Iteration) -> None:
        if on_iteration is not None:
            on_iteration(it)
        assert on_iterate is not None and sqp.iterate is not None
        now = SqpResult(status=Status.ITERATION_LIMIT, v=sqp.iterate.copy(), cost=it.cost, violation=it.violation,
                        history=[], violations=[], backend=name, solve_time=0.0, message=f"SQP iteration {it.k}")
        on_iterate(it, Solution(mission, tr, now, 0.0))

    result = sqp.solve(initial_guess(tr) if v0 is None else np.asarray(v0, dtype=float),
                       on_iteration if on_iterate is None else both)
    wall = time.perf_counter() - t0
    log.info("%s with %s: %s, cost %.6g, %d iterations, %.3f s", mission.name, name, result.status.value,
             result.cost, result.iterations, wall)
    return Solution(mission, tr, result, wall)
