"""The pipeline for one mission: temporal check -> transcription -> initial guess -> SQP."""

from __future__ import annotations

import logging
import time
from typing import Callable

from ntgdsl.backends import make_backend
from ntgdsl.initial_guess import initial_guess
from ntgdsl.mission import Mission
from ntgdsl.solution import Solution
from ntgdsl.sqp import Iteration, Sqp
from ntgdsl.temporal import check_temporal
from ntgdsl.transcription import transcribe

log = logging.getLogger(__name__)


def solve(mission: Mission, backend: str | None = None,
          on_iteration: Callable[[Iteration], None] | None = None) -> Solution:
    """Plan a validated mission.

    Parameters
    ----------
    mission
        A validated mission (:func:`ntgdsl.load_mission`).
    backend
        QP backend name; default: the mission's ``[solver] backend``.
    on_iteration
        Called with each SQP :class:`ntgdsl.sqp.Iteration` as it ends (progress display).

    Raises
    ------
    TemporalInconsistency
        The timing statements contradict each other (nothing is solved).
    UnknownBackend
        The backend is not installed.
    """
    name = backend or mission.solver.backend
    qp = make_backend(name, mission.solver.qp_tolerance, mission.solver.time_limit)
    t0 = time.perf_counter()
    network = check_temporal(mission)
    tr = transcribe(mission, network)
    result = Sqp(tr, qp).solve(initial_guess(tr), on_iteration)
    elapsed = time.perf_counter() - t0
    log.info("%s with %s: %s, cost %.6g, %d iterations, %.3f s", mission.name, name, result.status.value,
             result.cost, result.iterations, elapsed)
    return Solution(mission, tr, result, elapsed)
