"""Re-solving a plan from mid-mission when the world changes: :func:`replan`.

Plain functions, in order: :func:`~ntgdsl.mission.change.check_change` (what may differ in the new
mission), :func:`~ntgdsl.replanning.remaining.remaining_mission` (the mission left at ``at``, with the past fixed,
and the warm start from the old plan), :func:`~ntgdsl.solve.solve` of it (warm), and :func:`stitch`
(history and the re-solve as one :class:`~ntgdsl.replanning.replanned.ReplannedSolution`).

With nothing changed, the old plan's remainder is a solution of the remaining mission (history is
fixed, the cost of whole segments kept, the remainder of a cut segment re-parameterized), so the warm
start is at an optimum and the SQP stops after one iteration.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from typing import NamedTuple

import numpy as np

from ntgdsl.errors import ReplanError
from ntgdsl.mission import Mission
from ntgdsl.mission.change import Change, check_change
from ntgdsl.mission.checks import validate_mission
from ntgdsl.mission.loading import as_mission
from ntgdsl.replanning.remaining import Remaining, kept_places, remaining_mission
from ntgdsl.replanning.replanned import AnySolution, PlanPiece, ReplannedSolution, joined, plan_pieces, plan_references
from ntgdsl.replanning.start_state import RobotState, plan_state
from ntgdsl.solution.solution import RobotPlan, SegmentPlan, Solution, action_schedule
from ntgdsl.solve import solve
from ntgdsl.sqp.result import Iteration, SqpResult, Status
from ntgdsl.temporal.choices import Choice, carried_choices, resolved_mission

log = logging.getLogger(__name__)


def replan(
    solution: AnySolution,
    at: float,
    mission: Mission | None = None,
    states: Mapping[str, RobotState] | None = None,
    *,
    backend: str | None = None,
    warm: bool = True,
    on_iteration: Callable[[Iteration], None] | None = None,
) -> ReplannedSolution:
    """Re-solve a plan from time ``at`` on, history before it fixed.

    Parameters
    ----------
    solution
        The plan: from :func:`ntgdsl.solve` or an earlier :func:`replan`.
    at
        Re-solve time [s], >= 0 (past the horizon: every robot has finished, nothing is solved).
    mission
        The mission from ``at`` on; default the plan's. It may differ in zones and targets, activity
        windows and durations and removed robots (see :mod:`ntgdsl.mission.change`).
    states
        Measured states by robot name (:class:`~ntgdsl.replanning.start_state.RobotState`: position, velocity, heading,
        how long it is held up); a robot left out starts where the plan has it.
    backend
        QP backend; default the mission's.
    warm
        Start the SQP from the old plan (default); False: from the remaining mission's initial guess.
    on_iteration
        Called with each SQP iteration.

    Returns
    -------
    ReplannedSolution
        History and re-solve as one plan; ``status`` is the re-solve's (check ``converged`` before using it).

    Raises
    ------
    ReplanError
        ``at`` is not a finite time >= 0, a state names an unknown robot, the mission changed in a way a
        re-solve cannot follow (the message names each change), or the plan holds terms added in Python
        (:class:`ntgdsl.model.model.Model`), which a re-solve cannot carry.
    TemporalInconsistency
        What is left cannot meet the timing any more (a simultaneous start one robot has missed, a window
        gone by): the message lists the statements, with the time points already past.
    """
    t0 = time.perf_counter()
    at, mission, change = _checked(solution, at, mission, states)
    pieces = dict(zip([r.name for r in solution.mission.robots], plan_pieces(solution), strict=True))
    choices, rem = _remaining(solution, mission, pieces, at, states)
    future, result = _solve_rest(solution, mission, rem, pieces, at, states, backend, warm, on_iteration)
    seg_out, pieces_out = stitch(mission, rem, future, at)
    for n in rem.notes:
        log.info("%s", n)
    out = ReplannedSolution(
        mission,
        at,
        seg_out,
        pieces_out,
        future,
        result,
        time.perf_counter() - t0,
        warm,
        change.dropped + rem.notes,
        _references(rem, future),
        choices,
        dict(rem.kept),
    )
    log.info(
        "%s: re-solved at t = %.2f s (%s): %s, %d iterations, %.1f ms",
        mission.name,
        at,
        "warm" if warm else "cold",
        result.status.value,
        result.iterations,
        1e3 * out.solve_time,
    )
    return out


def _remaining(
    solution: AnySolution,
    mission: Mission,
    pieces: dict[str, list[PlanPiece]],
    at: float,
    states: Mapping[str, RobotState] | None,
) -> tuple[tuple[Choice, ...], Remaining]:
    """The disjunctions' choices the re-solve keeps, and the remaining mission at ``at``.

    A disjunctive statement keeps the relation the plan chose: the re-solve plans the remaining mission with it
    written in (re-deciding the order is a new branch and bound, not a real-time re-solve)."""
    segments = {rp.name: rp for rp in solution.robots()}
    schedule = action_schedule(segments.values())
    choices = carried_choices(solution.choices, mission, schedule, mission.mission.temporal_margin)
    planned = resolved_mission(mission, {c.index: c.relation for c in choices}) if choices else mission
    rem = remaining_mission(
        planned,
        segments,
        pieces,
        at,
        dict(states or {}),
        solution.mission,
        plan_references(solution),
        kept_places(solution),
    )
    return choices, rem


def _checked(
    solution: AnySolution, at: float, mission: Mission | None, states: Mapping[str, RobotState] | None
) -> tuple[float, Mission, Change]:
    """The re-solve time, the mission in effect from then on and how it changed (see :func:`replan`'s Raises)."""
    if isinstance(at, bool) or not isinstance(at, (int, float)) or not math.isfinite(at) or at < 0:
        raise ReplanError(f"at: the re-solve time must be a finite number >= 0 [s], got {at!r}")
    changed = mission is not None and mission is not solution.mission
    mission = solution.mission if mission is None else as_mission(mission, "ntgdsl.replan", validate=False)
    _refuse_user_terms(solution)
    change = check_change(solution.mission, mission)
    if changed:
        validate_mission(mission)  # a mission changed in Python is checked as a file is
    names = [r.name for r in mission.robots]
    unknown = sorted(set(states or {}) - set(names))
    if unknown:
        raise ReplanError(f"states: unknown robot {', '.join(map(repr, unknown))} (robots: {', '.join(names)})")
    return float(at), mission, change


def _solve_rest(
    solution: AnySolution,
    mission: Mission,
    rem: Remaining,
    pieces: dict[str, list[PlanPiece]],
    at: float,
    states: Mapping[str, RobotState] | None,
    backend: str | None,
    warm: bool,
    on_iteration: Callable[[Iteration], None] | None,
) -> tuple[Solution | None, SqpResult]:
    """The re-solve of the remaining mission (warm: from the old plan), and its SQP result; nothing to solve when
    every robot has finished."""
    if rem.mission is None:
        label = backend or mission.solver.backend
        message = f"nothing left to plan: every robot has finished by t = {at:.2f} s"
        return None, SqpResult(Status.CONVERGED, np.zeros(0), 0.0, 0.0, [], [], label, 0.0, message=message)
    radii = near_radius(solution.mission, mission, dict(states or {}), pieces, at) if warm else None
    future = solve(
        rem.mission,
        backend,
        on_iteration,
        network=rem.network,
        elapsed=rem.elapsed,
        v0=rem.v0 if warm else None,
        reference_durations=rem.reference if warm else None,
        first_radius=radii.near if radii else None,
        first_radius_feasible=radii.feasible if radii else None,
        validate=False,  # the remaining mission of a valid one (a held-up robot waits on a target of radius 0)
    )
    return future, future.result


def _refuse_user_terms(solution: AnySolution) -> None:
    """A plan with terms added in Python (:class:`ntgdsl.model.model.Model`) cannot be re-solved: its constraints and
    costs are expressions over the whole plan's variables (a segment's coefficients at tau of the uncut
    segment, sums of its durations), which the remaining mission re-parameterizes; dropping them would plan
    what the user ruled out."""
    # a ReplannedSolution's terms are those of its last solve: the original plan itself when it was only wrapped
    # (as_replanned, postponed), a remaining mission (which never has any) after a re-solve
    last = solution.future if isinstance(solution, ReplannedSolution) else solution
    user = getattr(getattr(last, "transcription", None), "user", None)
    if user is None or not (user.constraints or user.cost is not None):
        return
    what = [f"constraint '{c.name}'" for c in user.constraints] + (["a cost"] if user.cost is not None else [])
    raise ReplanError(
        f"{solution.mission.source}: the plan holds terms added in Python ({', '.join(what)}); a "
        "re-solve cannot carry them to the remaining mission and will not drop them: re-plan with "
        "the Model on the new mission instead"
    )


NEAR = 0.05
"""Fraction of the mission's trust radius a warm re-solve with nothing changed starts from (:func:`near_radius`)."""
NEAR_FEASIBLE = 0.01
"""The same, for a warm start that already holds every row (a straight transit re-parameterized exactly)."""


class NearRadii(NamedTuple):
    """First trust radii [m] of a warm re-solve whose world has not changed (:func:`near_radius`)."""

    near: float
    """For the warm start as it is (:data:`NEAR` of the mission's, plus 4x the measured offset)."""
    feasible: float
    """For a warm start that holds every row to the feasibility tolerance (:data:`NEAR_FEASIBLE` of the
    mission's, plus 4x the measured offset): the step left is the re-parameterization's rounding."""


def near_radius(
    plan_mission: Mission,
    mission: Mission,
    states: Mapping[str, RobotState],
    pieces: Mapping[str, list[PlanPiece]],
    at: float,
) -> NearRadii | None:
    """First trust radii [m] of a warm re-solve whose world has not changed, or None (the mission's own).

    With the same mission and the robots where the plan has them, the warm start is the old optimum, a step
    of millimetres from the new one (the cut segment re-parameterized): a small trust box leaves out the
    rows no such step can reach (paper mission: 1 461 rows in the first QP with the mission's 20 m, 649 with
    1 m, 176–226 with 0.2 m). The radius is :data:`NEAR` of the mission's (:data:`NEAR_FEASIBLE` where the warm
    start holds every row: the SQP picks, :attr:`ntgdsl.sqp.trust_region.Sqp.first_radius_feasible`), plus 4 times the
    largest distance between a measured position and the plan's. A curved transit's remainder is a
    least-squares fit that misses its input bounds a little and moves further to a new optimum (formation:
    the tiny box cost it 14 % more iterations). A held-up robot, or a measured velocity or heading of a robot
    whose model has one that differs from the plan's, keeps the mission's radius (timing and turns may have
    to move far).
    """
    if mission != plan_mission:
        return None
    default = mission.solver_scales.trust_radius
    off = 0.0
    robots = {r.name: r for r in mission.robots}
    for name, state in states.items():
        if state.hold > 0.0:
            return None
        plan = plan_state(plan_mission, list(pieces[name]), at)
        off = max(off, math.hypot(state.position[0] - plan.position[0], state.position[1] - plan.position[1]))
        if robots[name].dynamics != "single_integrator" and (
            math.hypot(state.velocity[0] - plan.velocity[0], state.velocity[1] - plan.velocity[1]) > 1e-6
            or (
                state.heading is not None
                and (plan.heading is None or abs(math.remainder(state.heading - plan.heading, math.tau)) > 1e-6)
            )
        ):
            return None
    radius = NEAR * default + 4.0 * off
    return NearRadii(radius, NEAR_FEASIBLE * default + 4.0 * off) if radius < default else None


def _references(rem: Remaining, future: Solution | None) -> dict[str, dict[str, tuple[float, float]]]:
    """Per robot and segment of the re-solve (holds left out): (reference duration, duration) [s]."""
    out: dict[str, dict[str, tuple[float, float]]] = {}
    if future is None:
        return out
    tr, T = future.transcription, future.durations
    for g, o in enumerate(rem.origins):
        if not o.hold:
            out.setdefault(o.robot, {})[o.segment.name] = (float(tr.reference_durations[g]), float(T[g]))
    return out


def stitch(
    mission: Mission, rem: Remaining, future: Solution | None, at: float
) -> tuple[list[RobotPlan], list[list[PlanPiece]]]:
    """History until ``at`` and the re-solve after it, per robot of ``mission``: segments and pieces.

    The segment under way at ``at`` keeps its start and ends when the re-solve ends it; the re-solve's
    segments and pieces move to the mission's clock (t = at + t').
    """
    active = [] if future is None else [r.name for r in future.mission.robots]
    seg_out, pieces_out = [], []
    for ri, robot in enumerate(mission.robots):
        done, hist = rem.done[ri], list(rem.history[ri])
        if robot.name not in active:
            seg_out.append(RobotPlan(robot.name, tuple(done)))
            pieces_out.append(hist)
            continue
        assert future is not None
        fi = active.index(robot.name)
        gids = future.transcription.timeline.robot_segments[fi]
        segs: list[SegmentPlan] = list(done[:-1])
        cut: SegmentPlan | None = done[-1]
        cut_end = done[-1].start
        for g, (_, start, T, cx, cy) in zip(gids, future.spline_pieces(fi), strict=True):
            o = rem.origins[g]
            hist.append(PlanPiece(o.segment.name, at + start, T, at + start + T, cx, cy, o.hold))
            if o.cut:
                cut_end = at + start + T
            else:
                if cut is not None:
                    segs.append(joined(cut, end=cut_end))
                    cut = None
                segs.append(joined(o.segment, start=at + start, end=at + start + T))
        if cut is not None:
            segs.append(joined(cut, end=cut_end))
        seg_out.append(RobotPlan(robot.name, tuple(segs)))
        pieces_out.append(hist)
    return seg_out, pieces_out
