"""Distributed planning (:func:`solve_distributed`): the coordinator's rounds over one NTG module per robot
(:mod:`ntgdsl.distributed.coordinator` holds the method and the coordinator)."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import numpy as np

from ntgdsl.distributed.coordinator import AGREEMENT, ROUND_TOLERANCE, Coordinator, Runner
from ntgdsl.distributed.modules import ModuleOutcome
from ntgdsl.distributed.pinning import STALL_ROUNDS, PinWatch
from ntgdsl.distributed.result import DistributedSolution, Round
from ntgdsl.distributed.runners import serial
from ntgdsl.mission import Mission
from ntgdsl.mission.loading import as_mission
from ntgdsl.solution.solution import Solution, action_schedule
from ntgdsl.sqp.result import SqpResult, Status
from ntgdsl.temporal.choices import Choice, carried_choices, resolved_mission
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.transcription import Transcription, transcribe

log = logging.getLogger(__name__)


def solve_distributed(
    mission: Mission,
    backend: str | None = None,
    *,
    runner: Runner | None = None,
    on_round: Callable[[Round], None] | None = None,
) -> DistributedSolution:
    """Plan a mission with one NTG module per robot (see the module docstring).

    Parameters
    ----------
    mission
        A validated mission; ``[solver] max_rounds`` bounds the rounds.
    backend
        QP backend of every module; default the mission's.
    runner
        Runs a round's modules (e.g. in worker processes); default one after another in this process.
    on_round
        Called with each :class:`Round` as it ends.

    Raises
    ------
    MissionError
        The mission is invalid (:func:`ntgdsl.mission.checks.validate_mission`).
    TemporalInconsistency
        The timing statements contradict each other (nothing is solved).
    """
    t_start = time.perf_counter()
    mission = as_mission(mission, "ntgdsl.solve_distributed")
    if mission.solver.mode != "distributed":
        mission = mission.model_copy(update={"solver": mission.solver.model_copy(update={"mode": "distributed"})})
    backend = backend or mission.solver.backend
    choices, planned = _decided(mission, backend)
    state = Coordinator(planned, backend, runner or serial)
    status, message, outcomes, rounds = _negotiate(state, mission.solver.max_rounds, on_round)
    v = state.joint(outcomes)
    result = state.result(v, status, message, outcomes, rounds)
    wall = time.perf_counter() - t_start
    result.solve_time = wall
    log.info(
        "%s distributed: %s, cost %.6g, %d rounds, %.3f s",
        mission.name,
        status.value,
        result.cost,
        len(rounds) - 1,
        wall,
    )
    return DistributedSolution(
        planned, state.tr, result, wall, choices, None, rounds, tuple(m.name for m in state.modules)
    )


def _decided(mission: Mission, backend: str) -> tuple[tuple[Choice, ...], Mission]:
    """The choices of the disjunctive statements, and the mission with them written in.

    The coordinator decides them from the initial guess of their relaxation (the relation its schedule breaks
    least), as the upper layer of the paper's architecture orders the activities."""
    if not any(r.disjunctive for r in mission.relations):
        return (), mission
    relaxed = resolved_mission(mission, {})
    tr = transcribe(relaxed)
    guess = Solution(relaxed, tr, _guess_result(tr, initial_guess(tr), backend), 0.0)
    choices = carried_choices((), mission, action_schedule(guess.robots()), mission.mission.temporal_margin)
    return choices, resolved_mission(mission, {c.index: c.relation for c in choices})


def _negotiate(
    state: Coordinator, max_rounds: int, on_round: Callable[[Round], None] | None
) -> tuple[Status, str, list[ModuleOutcome], list[Round]]:
    """The rounds: negotiate the coupled times, pin them, and re-plan until the modules agree (or
    ``max_rounds``); the status, its message, the last outcomes and every round."""
    outcomes = state.round0()
    rounds = [state.record(outcomes, 0, pinned=False)]
    if on_round:
        on_round(rounds[-1])
    status, message = Status.ITERATION_LIMIT, ""
    pinned = not len(state.coupled)
    watch = PinWatch()
    for k in range(1, max_rounds + 1):
        outcomes = state.step(outcomes, state.planes(outcomes), pinned, free=k == 1)
        rounds.append(state.record(outcomes, k, pinned))
        if on_round:
            on_round(rounds[-1])
        r = rounds[-1]
        agreed = r.converged == len(state.modules) and r.disagreement <= AGREEMENT
        moved = abs(r.cost - rounds[-2].cost) / max(abs(r.cost), 1e-12)
        if (
            pinned
            and agreed
            and r.separation <= state.tr_tol
            and moved <= ROUND_TOLERANCE
            and state.verify(outcomes).ok
        ):
            status, message = Status.CONVERGED, f"distributed: {len(state.modules)} modules agree after {k} rounds"
            break
        if pinned and not agreed:
            # a module cannot meet the pinned times: pin the nearest ones it can (or, if none, negotiate again)
            mended = state.cut(outcomes)
            pinned = mended is not None
            outcomes = mended or outcomes
            if not pinned:
                watch = PinWatch(k)  # negotiating again
        elif not pinned:
            pinned = watch.pin(k, r.disagreement, state.drift, r.separation <= state.tr_tol)
            if watch.stalled:
                log.info(
                    "round %d: no new low of the disagreement (%.3g s) or the drift (%.3g s) in %d rounds: "
                    "pinning the proposal",
                    k,
                    r.disagreement,
                    state.drift,
                    STALL_ROUNDS,
                )
    if status is not Status.CONVERGED:
        message = state.unmet(outcomes, max_rounds)
    return status, message, outcomes, rounds


def _guess_result(tr: Transcription, v: np.ndarray, backend: str) -> SqpResult:
    """The initial guess ``v`` as a result (to read its schedule)."""
    return SqpResult(Status.ITERATION_LIMIT, v, tr.cost(v), 0.0, [], [], backend, 0.0, message="initial guess")
