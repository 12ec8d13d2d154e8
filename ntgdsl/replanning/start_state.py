"""A robot's state when a re-solve starts: measured (:class:`RobotState`) or the plan's, made plannable.

The re-solve pins each robot's first control point to its position (and, by model, its velocity or
heading). A position the plan itself could not start from would make the whole re-solve infeasible,
so :func:`start_for_plan` moves it, by as little as needed, and says so:

* during an action, into the polygon the planner keeps the action in (the target circle's inscribed
  ``region_facets``-gon): a measured position a noise step outside it;
* out of each keep-out zone's sampling margin: the keep-out rows hold at samples, the first one at
  the start, with a margin ``v T / (2 (M - 1))`` that covers the motion between samples
  (:class:`~ntgdsl.transcription.terms.keep_out.KeepOutTerm`; M samples on a segment of duration T). A plan keeps
  out of the zone itself at all times, but between two samples it may pass closer than that margin,
  and a re-solve from there would start inside it.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline

from ntgdsl.mission import Mission, Robot, Target
from ntgdsl.replanning.replanned import PlanPiece
from ntgdsl.solution.solution import SegmentPlan
from ntgdsl.transcription.bspline import spline_basis
from ntgdsl.transcription.linear_rows import polygon_slabs


@dataclass(frozen=True)
class RobotState:
    """A robot's state at the time of a re-solve.

    Attributes
    ----------
    position
        [x, y] [m].
    velocity
        [vx, vy] [m/s]; the start velocity of a double integrator.
    heading
        [rad] from +x; the start heading of a unicycle (None: the velocity's direction).
    hold
        [s] The robot is held up: it stands still this long before it can move on (not for unicycles,
        which cannot stand still).
    """

    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    heading: float | None = None
    hold: float = 0.0


def plan_state(mission: Mission, pieces: list[PlanPiece], at: float) -> RobotState:
    """Where a plan has a robot at ``at`` [s] (its pieces): position, velocity, heading (the velocity's
    direction, None at rest), and what is left of a hold."""
    basis = spline_basis(mission.spline.order, mission.spline.intervals, mission.spline.smoothness)
    starts = [p.start for p in pieces]
    p = pieces[max(bisect_right(starts, at) - 1, 0)]
    tau = p.tau(min(at, p.until))
    # de Boor, as the models' ``state`` samples a plan: a re-solve starts exactly where the plan's samples have the
    # robot (the power-basis rows of collocation_dense differ by rounding: 1e-12 m at 150 m)
    curve = BSpline.construct_fast(basis.knots, np.stack([p.cx, p.cy], axis=1), basis.order - 1, extrapolate=False)
    x, y = curve(tau)
    pos = (float(x), float(y))
    if at >= pieces[-1].until:
        return RobotState(pos)
    vx, vy = curve(tau, 1)
    vel = (float(vx) / p.duration, float(vy) / p.duration)
    heading = math.atan2(vel[1], vel[0]) if math.hypot(*vel) > 1e-9 else None
    return RobotState(pos, vel, heading, p.until - at if p.hold else 0.0)


def inside_polygon(p: np.ndarray | tuple[float, float], target: Target, facets: int) -> bool:
    """Whether ``p`` [m] is in the target's inscribed polygon (to 1e-6 of its radius), where an action's rows
    hold its control points."""
    return bool(np.array_equal(into_polygon(np.asarray(p, dtype=float), target, facets), np.asarray(p, dtype=float)))


NUDGE = 0.1
"""Largest move [fraction of the target's radius] of a start into the region of its action under way: a noise
step; a robot further out is not moved (its target moved away, or it was pushed off)."""


def nudged_into(p: np.ndarray, target: Target, facets: int) -> np.ndarray | None:
    """``p`` [m] moved into the target's inscribed polygon if it is at most :data:`NUDGE` of the radius outside
    (``p`` itself when inside), else None."""
    p = np.asarray(p, dtype=float)
    q = into_polygon(p, target, facets)
    return q if float(np.hypot(*(q - p))) <= NUDGE * target.radius else None


def into_polygon(p: np.ndarray, target: Target, facets: int) -> np.ndarray:
    """``p`` [m] moved (little) into the target's inscribed polygon, if it is outside by more than 1e-6 of the
    radius (a plan's own positions, on the polygon to the QP's accuracy, stay as they are)."""
    normals, two_sided = polygon_slabs(facets)
    a = target.radius * math.cos(math.pi / facets)
    g = np.asarray(target.position, dtype=float)
    d = normals @ (p - g)
    if np.all(np.abs(d) <= a + 1e-6 * target.radius) if two_sided else np.all(d <= a + 1e-6 * target.radius):
        return p
    a *= 1.0 - 1e-4  # strictly inside: a start pinned on the edge made the QPs degenerate (primal infeasible)
    q = p.copy()
    for _ in range(50):
        d = normals @ (q - g)
        over = np.maximum(d - a, 0.0) - (np.maximum(-d - a, 0.0) if two_sided else 0.0)
        if not np.any(over):
            break
        q = q - normals.T @ over
    return q


def _keep_out_margin(robot: Robot, mission: Mission, seg: SegmentPlan, pos: np.ndarray, at: float) -> float:
    """The keep-out sampling margin [m] at the start of the re-solve's first segment, as
    :class:`~ntgdsl.transcription.terms.keep_out.KeepOutTerm` sizes it from the segment's lower bound, for the
    segment's planned remaining duration."""
    sv = mission.solver
    T = max(seg.end - at, 1e-3)
    if seg.kind == "transit":
        tgt = mission.target(seg.target)
        need = robot.min_travel_time(np.asarray(tgt.position) - pos, tgt.radius)
    else:
        need = next(a for a in robot.activities if a.name == seg.activity).min_duration
    lo = max(need, min(mission.mission.temporal_margin, T))
    M = max(sv.samples_per_segment, int(math.ceil(sv.separation_rate * 1.5 * lo)) + 1)
    return robot.speed_bound() * T / (2 * (M - 1))


def start_for_plan(
    robot: Robot,
    pieces: list[PlanPiece],
    seg: SegmentPlan,
    targets: dict[str, Target],
    mission: Mission,
    at: float,
    measured: RobotState | None,
) -> tuple[RobotState, list[str]]:
    """The state a re-solve starts ``robot`` from, and a sentence per move (see the module docstring).

    Parameters
    ----------
    robot
        The robot.
    pieces
        Its plan's pieces.
    seg
        Its segment under way at ``at``.
    targets
        The targets in effect, by name.
    mission
        The mission in effect.
    at
        Re-solve time [s].
    measured
        Its measured state; None: the plan's.
    """
    state = measured if measured is not None else plan_state(mission, pieces, at)
    if measured is None and at <= 0.0:  # the plan's start rows put it there (to the QP's accuracy)
        start = (robot.start[0], robot.start[1])
        state = RobotState(start, state.velocity, state.heading, state.hold)
    pos = np.asarray(state.position, dtype=float)
    notes = []
    if seg.kind == "action" and seg.target in targets:
        tgt = targets[seg.target]
        q = nudged_into(pos, tgt, mission.solver.region_facets)
        if q is not None and np.any(q != pos):
            notes.append(
                f"{robot.name} starts the re-solve at t = {at:.2f} s {np.hypot(*(q - pos)):.3g} m from where it "
                f"is, inside target '{seg.target}' (its action is under way)"
            )
            pos = q
    for z in mission.zones:
        R = robot.safety_radius  # the least clearance d [m] of the zone's own boundary
        d = float(z.clearance(pos[None, :])[0])
        need = R + _keep_out_margin(robot, mission, seg, pos, at) * 1.01 + 1e-6 * max(z.disc()[1] + R, 1.0)
        if R <= d < need:  # inside the zone itself: nothing to mend, the re-solve reports it
            q = pos + (need - d) * z.away(pos[None, :])[0]
            notes.append(
                f"{robot.name} starts the re-solve at t = {at:.2f} s {need - d:.3g} m further from zone "
                f"'{z.name}' than it is (out of the zone's sampling margin)"
            )
            pos = q
    vel = (float(state.velocity[0]), float(state.velocity[1]))
    heading = state.heading
    if heading is None:
        heading = math.atan2(vel[1], vel[0]) if math.hypot(*vel) > 1e-9 else 0.0
    return RobotState((float(pos[0]), float(pos[1])), vel, float(heading), float(state.hold)), notes
