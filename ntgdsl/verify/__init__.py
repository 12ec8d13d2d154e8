r"""An independent check of a solved mission against the mission's own statements.

:func:`verify` does not use the transcription's matrices, its constraint terms
or :meth:`~ntgdsl.transcription.transcription.Transcription.positions`. It rebuilds every
robot's trajectory from :meth:`ntgdsl.solution.solution.Solution.spline_pieces` with
:class:`scipy.interpolate.BSpline` on a clamped knot vector it builds itself
(order k, l uniform intervals, interior breakpoints of multiplicity k - m),
evaluates it on a fine absolute-time grid and checks, each reporting the worst
value and where it occurs:

* segment durations are positive;
* every robot starts at its ``start`` at t = 0;
* position is continuous between consecutive segments;
* the bounds and boundary conditions of the robot's dynamics (dispatched on
  ``robot.dynamics`` through :data:`INPUT_CHECKERS`; dynamics without a checker
  are reported as skipped):

  - ``single_integrator``: ``input_bounds`` |v_x| <= max_input[0], |v_y| <= max_input[1];
  - ``double_integrator``: ``speed`` |v| <= max_speed, ``acceleration`` |a| <= max_accel
    (a = z''(tau) / T^2), ``velocity_continuity`` (velocity in physical time continuous
    between consecutive segments and at the interior breakpoints of each segment),
    ``start_velocity`` v(0) = start_velocity (default 0) and ``end_at_rest`` v = 0 at the
    end of the last segment unless ``end_at_rest = false``;
  - ``unicycle``: ``speed`` |v| <= max_speed, ``min_speed`` |v| >= min_speed (default
    :data:`MIN_SPEED_FRACTION` max_speed), ``turn_rate``
    |x' y'' - y' x''| / |z'|^2 <= max_turn_rate wherever the speed exceeds
    :data:`MOVING_FRACTION` max_speed, ``heading_continuity`` (the angle between the
    velocities either side of every segment boundary and interior breakpoint, where both
    speeds exceed :data:`MOVING_SPEED`), ``heading_at_rest`` (across a stop the heading turns
    no faster than max_turn_rate: the flat output does not carry the heading at rest, so an
    instant pivot would otherwise go unseen) and ``start_heading`` (the direction the robot sets
    off in at t = 0, from rest the direction of its first non-vanishing derivative;
    start_heading by default 0);

  these are evaluated on the absolute-time grid plus :data:`DENSE_PER_INTERVAL` points
  per knot interval of each segment, because the library imposes the turn rate only at
  samples;
* during every action the robot is within the target's radius;
* no robot is ever within a keep-out zone's radius plus the robot's ``safety_radius``;
* every pair of robots keeps the mission's separation and, when set, stays
  within the communication range (a finished robot stays at its last position);
* formations: during the formation's segments (those of its activity, in its phase)
  every member's segment starts and ends with the first member's (``formation_timing``),
  and either the pairwise distances stay in [min_distance (default: the mission's
  separation), max_distance] (``formation_distance``) or, with offsets, every member
  sits at its offset from the first member (``formation_offsets``);
* every Allen relation, written here from the textbook definitions, with the
  mission's ``temporal_margin`` making strict inequalities strict, and the
  relations' ``min_gap`` / ``max_gap``;
* activity ``min_duration``, ``max_duration``, ``earliest_start`` and ``latest_end``;
* every constraint added in Python (:meth:`ntgdsl.model.model.Model.add_constraint`), one check
  ``user:<name>`` each: CVXPY evaluates its expression at the variables rebuilt from the plan's
  spline pieces (:mod:`~ntgdsl.verify.user`).

A check's ``worst`` is its largest signed excess over the bound, in the check's
unit (metres, metres per second, m/s^2, radians, radians per second or seconds):
positive means violated, zero or negative means satisfied with that much to spare.

The parts: :mod:`~ntgdsl.verify.trajectory` rebuilds the trajectories, :mod:`~ntgdsl.verify.dynamics`
checks each robot model's bounds, :mod:`~ntgdsl.verify.allen` the Allen relations,
:mod:`~ntgdsl.verify.formations` the formations; :mod:`~ntgdsl.verify.checks` runs every check
(:func:`verify`) and :mod:`~ntgdsl.verify.report` holds the outcome; the tolerances are in
:mod:`~ntgdsl.verify.tolerances`.
"""

from ntgdsl.verify.allen import allen_excess
from ntgdsl.verify.checks import verify
from ntgdsl.verify.dynamics import INPUT_CHECKERS, Excess, InputChecker
from ntgdsl.verify.report import Check, Report
from ntgdsl.verify.tolerances import (
    ACCEL_RTOL,
    DENSE_PER_INTERVAL,
    HEADING_TOL,
    MIN_SPEED_FRACTION,
    MOVING_FRACTION,
    MOVING_SPEED,
    POSITION_TOL,
    SPEED_RTOL,
    TIME_TOL,
    TURN_RATE_RTOL,
    VELOCITY_TOL,
)
from ntgdsl.verify.trajectory import Piece, Trajectory, clamped_knots, derivative, time_grid, trajectories

__all__ = [
    "ACCEL_RTOL",
    "Check",
    "DENSE_PER_INTERVAL",
    "Excess",
    "HEADING_TOL",
    "INPUT_CHECKERS",
    "InputChecker",
    "MIN_SPEED_FRACTION",
    "MOVING_FRACTION",
    "MOVING_SPEED",
    "POSITION_TOL",
    "Piece",
    "Report",
    "SPEED_RTOL",
    "TIME_TOL",
    "TURN_RATE_RTOL",
    "Trajectory",
    "VELOCITY_TOL",
    "allen_excess",
    "clamped_knots",
    "derivative",
    "time_grid",
    "trajectories",
    "verify",
]
