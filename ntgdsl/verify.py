r"""An independent check of a solved mission against the mission's own statements.

:func:`verify` does not use the transcription's matrices, its constraint terms
or :meth:`~ntgdsl.transcription.Transcription.positions`. It rebuilds every
robot's trajectory from :meth:`ntgdsl.solution.Solution.spline_pieces` with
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
* activity ``min_duration``, ``max_duration``, ``earliest_start`` and ``latest_end``.

A check's ``worst`` is its largest signed excess over the bound, in the check's
unit (metres, metres per second, m/s^2, radians, radians per second or seconds):
positive means violated, zero or negative means satisfied with that much to spare.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from itertools import combinations
from typing import TYPE_CHECKING, Callable

import numpy as np
from scipy.interpolate import BSpline

if TYPE_CHECKING:
    from ntgdsl.mission import Mission, Robot
    from ntgdsl.solution import Solution

POSITION_TOL = 1e-5
"""Absolute tolerance on positions and distances [m]."""
SPEED_RTOL = 1e-6
"""Relative tolerance on input (speed) bounds [-]."""
TIME_TOL = 1e-6
"""Absolute tolerance on times and durations [s]."""
ACCEL_RTOL = 1e-6
"""Relative tolerance on the acceleration bound [-] (times max(max_accel, 1 m/s^2))."""
TURN_RATE_RTOL = 1e-6
"""Relative tolerance on the turn-rate bound [-] (times max_turn_rate). Strict on purpose: the
library imposes the turn rate at samples only, and this check is meant to show what happens between them."""
VELOCITY_TOL = 1e-3
"""Absolute tolerance on velocity equalities [m/s]: continuity across segments, start velocity, end at rest.

The SQP accepts a violation of 1e-4 in its own row units; velocity continuity is the bilinear row
``z'_g(1) T_h - z'_h(0) T_g = 0`` [m s], so a row error e is a velocity jump e / (T_g T_h), 1e-4 m/s
for one-second segments. 1e-3 m/s leaves room for that and still catches any physical jump."""
HEADING_TOL = 1e-3
"""Absolute tolerance on heading equalities [rad]: heading continuity and start heading."""
MOVING_SPEED = 1e-3
"""Speed [m/s] above which a heading is defined, for heading continuity."""
MOVING_FRACTION = 1e-3
"""Fraction of max_speed above which the turn rate is checked [-] (below it the heading is ill-defined)."""
MIN_SPEED_FRACTION = 0.2
"""A unicycle's ``min_speed`` when the mission does not set it, as a fraction of its max_speed [-]
(the schema's documented default)."""
DENSE_PER_INTERVAL = 64
"""Points per knot interval of every segment added to the time grid for the dynamics checks."""


# --------------------------------------------------------------------------- report


@dataclass(frozen=True)
class Check:
    """The outcome of one kind of check over the whole solution.

    Attributes
    ----------
    name
        What was checked, e.g. ``"separation"``.
    ok
        Whether it holds within its tolerance.
    worst
        Largest signed excess over the bound, in ``unit``; positive means violated.
        ``-inf`` when there was nothing to compare.
    detail
        The worst case in mission terms: robot(s), segment or activity, time.
    unit
        Unit of ``worst``: ``"m"``, ``"m/s"``, ``"m/s^2"``, ``"rad"``, ``"rad/s"`` or ``"s"``.
    robots
        The robot(s) of the worst case.
    where
        Segment, activity or relation of the worst case.
    time
        Absolute time of the worst case [s], when it has one.
    skipped
        True when the check could not be carried out (e.g. dynamics without a checker).
    """

    name: str
    ok: bool
    worst: float
    detail: str
    unit: str = "m"
    robots: tuple[str, ...] = ()
    where: str = ""
    time: float | None = None
    skipped: bool = False


@dataclass
class Report:
    """All checks of one solution.

    Attributes
    ----------
    mission
        Name of the mission.
    checks
        One :class:`Check` per kind of check (and per robot for skipped input checks).
    """

    mission: str
    checks: list[Check] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether every check passed."""
        return all(c.ok for c in self.checks)

    @property
    def max_violation(self) -> float:
        """Largest excess of a failed check (in that check's unit); 0 when all pass."""
        return max([c.worst for c in self.checks if not c.ok] + [0.0])

    @property
    def failed(self) -> list[Check]:
        """The checks that did not pass."""
        return [c for c in self.checks if not c.ok]

    def check(self, name: str) -> Check:
        """The check called ``name`` (the first one, if several robots skipped it).

        Raises
        ------
        KeyError
            No check of that name was run (e.g. ``keep_out`` without zones).
        """
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check '{name}' (ran: {', '.join(c.name for c in self.checks)})")

    def __getitem__(self, name: str) -> Check:
        return self.check(name)

    def __contains__(self, name: object) -> bool:
        return any(c.name == name for c in self.checks)

    def __str__(self) -> str:
        head = (f"verify {self.mission}: {'OK' if self.ok else 'FAILED'} "
                f"({len(self.checks) - len(self.failed)}/{len(self.checks)} checks passed"
                + ("" if self.ok else f", max violation {self.max_violation:.3g}") + ")")
        lines = [head]
        for c in self.checks:
            mark = "skip" if c.skipped else ("ok" if c.ok else "FAIL")
            worst = "" if c.skipped or not math.isfinite(c.worst) else f" worst {c.worst:+.3g} {c.unit}:"
            lines.append(f"  [{mark:>4}] {c.name}:{worst} {c.detail}")
        return "\n".join(lines)


# --------------------------------------------------------------------------- trajectories


def clamped_knots(order: int, intervals: int, smoothness: int) -> np.ndarray:
    """Clamped knot vector on [0, 1]: ends of multiplicity k, interior breakpoints of multiplicity k - m.

    Parameters
    ----------
    order
        k, the B-spline order (degree k - 1).
    intervals
        l, uniform knot intervals.
    smoothness
        m, continuity conditions at interior breakpoints.
    """
    inner = [i / intervals for i in range(1, intervals)]
    return np.array([0.0] * order + [b for b in inner for _ in range(order - smoothness)] + [1.0] * order)


def derivative(spline: BSpline, nu: int = 1) -> BSpline:
    """The ``nu``-th derivative of a spline, also where it is discontinuous.

    :meth:`scipy.interpolate.BSpline.derivative` refuses splines whose interior knots repeat more
    often than their degree allows (smoothness m = 1 makes z' discontinuous, m <= 2 z''); then
    the textbook rule c'_i = k (c_{i+1} - c_i) / (t_{i+k+1} - t_{i+1}) on knots t[1:-1] is
    applied, with zero where a basis function has empty support, which is the derivative on
    every knot interval (the jumps themselves, Dirac masses, are left out).
    """
    for _ in range(nu):
        try:
            spline = spline.derivative()
        except ValueError:
            t, c, k = spline.t, np.asarray(spline.c, dtype=float), spline.k
            n = len(t) - k - 1
            den = t[k + 1 : k + 1 + n - 1] - t[1 : n]
            dc = np.where(den > 0, k * np.diff(c[:n]) / np.where(den > 0, den, 1.0), 0.0)
            spline = BSpline(t[1:-1], dc, k - 1, extrapolate=False)
    return spline


@dataclass(frozen=True)
class Piece:
    """One segment of a robot's trajectory as scipy B-splines on tau in [0, 1].

    Attributes
    ----------
    name
        Segment name (``<activity>`` for an action, ``to_<activity>`` for a transit).
    start, duration
        Absolute start time and duration [s].
    x, y
        Position splines of tau [m].
    dx, dy
        Their tau-derivatives [m] (divide by ``duration`` for velocity [m/s]).
    kind, activity
        ``"transit"`` or ``"action"``, and the activity it performs or leads to.
    ddx, ddy
        Second tau-derivatives [m] (divide by ``duration**2`` for acceleration [m/s^2]);
        ``None`` for splines of degree < 2 (then z'' is zero inside every knot interval).
    intervals
        Knot intervals l of the splines (their interior breakpoints are i / l).
    """

    name: str
    start: float
    duration: float
    x: BSpline
    y: BSpline
    dx: BSpline
    dy: BSpline
    kind: str = ""
    activity: str = ""
    ddx: BSpline | None = None
    ddy: BSpline | None = None
    intervals: int = 1

    @property
    def end(self) -> float:
        """End time [s]."""
        return self.start + self.duration

    def tau(self, t: np.ndarray) -> np.ndarray:
        """Rescaled time of absolute times ``t`` [s], clipped to [0, 1]."""
        if self.duration <= 0:
            return np.ones_like(np.asarray(t, dtype=float))
        return np.clip((np.asarray(t, dtype=float) - self.start) / self.duration, 0.0, 1.0)

    def position(self, tau: np.ndarray) -> np.ndarray:
        """(K, 2) positions [m] at rescaled times ``tau``."""
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        return np.stack([self.x(tau), self.y(tau)], axis=1)

    def velocity(self, tau: np.ndarray) -> np.ndarray:
        """(K, 2) velocities [m/s] at rescaled times ``tau``."""
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        T = self.duration if self.duration > 0 else math.inf
        return np.stack([self.dx(tau), self.dy(tau)], axis=1) / T

    def derivatives(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 2) first and (K, 2) second tau-derivatives [m] at rescaled times ``tau``."""
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        d1 = np.stack([self.dx(tau), self.dy(tau)], axis=1)
        if self.ddx is None or self.ddy is None:
            return d1, np.zeros_like(d1)
        return d1, np.stack([self.ddx(tau), self.ddy(tau)], axis=1)

    def acceleration(self, tau: np.ndarray) -> np.ndarray:
        """(K, 2) accelerations [m/s^2] at rescaled times ``tau``."""
        T = self.duration if self.duration > 0 else math.inf
        return self.derivatives(tau)[1] / T**2

    def velocity_limits(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """At each interior breakpoint: (tau, velocity from the left, velocity from the right) [m/s].

        scipy evaluates a spline right-continuously at a knot; the left limit is the right limit
        of the spline reflected in tau (knots 1 - t reversed, coefficients reversed).
        """
        T = self.duration if self.duration > 0 else math.inf
        rx, ry = (derivative(BSpline(1.0 - b.t[::-1], b.c[::-1], b.k, extrapolate=False)) for b in (self.x, self.y))
        out = []
        for i in range(1, self.intervals):
            tau = i / self.intervals
            left = -np.array([float(rx(1.0 - tau)), float(ry(1.0 - tau))]) / T
            right = np.array([float(self.dx(tau)), float(self.dy(tau))]) / T
            out.append((tau, left, right))
        return out


@dataclass(frozen=True)
class Trajectory:
    """A robot's whole trajectory; before t = 0 it is at its start, after its last segment it stays put."""

    robot: str
    pieces: tuple[Piece, ...]

    @property
    def end(self) -> float:
        """When the robot finishes its last segment [s]."""
        return self.pieces[-1].end

    def _locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.array([p.start for p in self.pieces])
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        parked = t >= self.end
        return t, k, parked

    def position(self, t: np.ndarray) -> np.ndarray:
        """(K, 2) positions [m] at absolute times ``t`` [s]."""
        t, k, _ = self._locate(t)
        out = np.empty((len(t), 2))
        for i, piece in enumerate(self.pieces):
            sel = k == i
            if sel.any():
                out[sel] = piece.position(piece.tau(t[sel]))
        return out

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """(K, 2) velocities [m/s] at absolute times ``t`` [s] (zero once parked)."""
        t, k, parked = self._locate(t)
        out = np.zeros((len(t), 2))
        for i, piece in enumerate(self.pieces):
            sel = (k == i) & ~parked
            if sel.any():
                out[sel] = piece.velocity(piece.tau(t[sel]))
        return out

    def segment_at(self, t: float) -> str:
        """Name of the segment at time ``t`` [s] (``parked after <last>`` once finished)."""
        _, k, parked = self._locate(np.array([t]))
        name = self.pieces[int(k[0])].name
        return f"parked after {name}" if parked[0] else name


def trajectories(solution: Solution) -> list[Trajectory]:
    """Every robot's trajectory rebuilt from :meth:`~ntgdsl.solution.Solution.spline_pieces` with scipy."""
    sp = solution.mission.spline
    knots = clamped_knots(sp.order, sp.intervals, sp.smoothness)
    degree = sp.order - 1
    out = []
    plans = solution.robots()
    for ri, robot in enumerate(solution.mission.robots):
        pieces = []
        for (name, start, duration, cx, cy), plan in zip(solution.spline_pieces(ri), plans[ri].segments):
            assert plan.name == name, (plan.name, name)
            bx = BSpline(knots, np.asarray(cx, dtype=float), degree, extrapolate=False)
            by = BSpline(knots, np.asarray(cy, dtype=float), degree, extrapolate=False)
            dx, dy = derivative(bx), derivative(by)
            ddx, ddy = (derivative(dx), derivative(dy)) if degree >= 2 else (None, None)
            pieces.append(Piece(name, float(start), float(duration), bx, by, dx, dy, plan.kind, plan.activity,
                                ddx, ddy, sp.intervals))
        out.append(Trajectory(robot.name, tuple(pieces)))
    return out


def time_grid(trajs: list[Trajectory], rate: float) -> np.ndarray:
    """Sorted absolute times [s] from 0 to the last finish, >= ``rate`` per second, with every boundary."""
    horizon = max((tr.end for tr in trajs), default=0.0)
    n = max(int(math.ceil(horizon * rate)), 1) + 1
    bounds = [p.start for tr in trajs for p in tr.pieces] + [p.end for tr in trajs for p in tr.pieces]
    return np.unique(np.concatenate([np.linspace(0.0, horizon, n), bounds]))


# --------------------------------------------------------------------------- input checkers


@dataclass(frozen=True)
class Excess:
    """The worst excess of one robot over one bound of its dynamics, and where.

    Attributes
    ----------
    worst
        Largest signed excess, in ``unit``; positive means violated, ``-inf`` when nothing was compared.
    segment, time, detail
        Where and what, in mission terms.
    check
        Name of the :class:`Check` it feeds (one check per name over all robots).
    unit
        Unit of ``worst``.
    tol
        Accepted excess; ``None``: the robot's input tolerance (relative to its ``max_input``).
    """

    worst: float
    segment: str
    time: float | None
    detail: str
    check: str = "input_bounds"
    unit: str = "m/s"
    tol: float | None = None


InputChecker = Callable[["Robot", Trajectory, np.ndarray], "Excess | list[Excess]"]
"""(robot, trajectory, absolute times [s]) -> the worst excess over each of the model's bounds."""


class _Best:
    """The worst :class:`Excess` of one check of one robot."""

    def __init__(self, check: str, unit: str, tol: float | None) -> None:
        self.ex = Excess(-math.inf, "", None, "nothing to check", check, unit, tol)

    def offer(self, worst: float, segment: str, time: float | None, detail: str) -> None:
        if math.isnan(worst):
            worst = math.inf
        if worst > self.ex.worst:
            self.ex = dataclasses.replace(self.ex, worst=float(worst), segment=segment, time=time, detail=detail)


def _dense_times(grid: np.ndarray, piece: Piece) -> np.ndarray:
    """Grid times inside the piece, its ends, and :data:`DENSE_PER_INTERVAL` points per knot interval [s]."""
    t = grid[(grid >= piece.start) & (grid <= piece.end)]
    tau = np.linspace(0.0, 1.0, DENSE_PER_INTERVAL * max(piece.intervals, 1) + 1)
    return np.unique(np.concatenate([t, [piece.start, piece.end], piece.start + piece.duration * tau]))


def _single_integrator(robot: Robot, traj: Trajectory, grid: np.ndarray) -> list[Excess]:
    """|vx| <= max_input[0], |vy| <= max_input[1] [m/s] during every segment."""
    umax = np.asarray(robot.max_input, dtype=float)
    best = _Best("input_bounds", "m/s", _input_tolerance(robot))
    for piece in traj.pieces:
        t = grid[(grid >= piece.start) & (grid <= piece.end)]
        t = np.unique(np.concatenate([t, [piece.start, piece.end]]))
        vel = piece.velocity(piece.tau(t))
        excess = np.abs(vel) - umax[None, :]
        k, ax = np.unravel_index(int(np.argmax(excess)), excess.shape)
        best.offer(float(excess[k, ax]), piece.name, float(t[k]),
                   f"|v{'xy'[ax]}| = {abs(vel[k, ax]):.6g} m/s vs max_input[{ax}] = {umax[ax]:g} m/s")
    return [best.ex]


def _speed(robot: Robot, traj: Trajectory, grid: np.ndarray) -> Excess:
    """|v| <= max_speed [m/s] during every segment."""
    vmax = float(robot.max_speed)  # type: ignore[arg-type]
    best = _Best("speed", "m/s", SPEED_RTOL * max(vmax, 1.0))
    for piece in traj.pieces:
        t = _dense_times(grid, piece)
        speed = np.hypot(*piece.velocity(piece.tau(t)).T)
        k = int(np.argmax(speed))
        best.offer(float(speed[k] - vmax), piece.name, float(t[k]),
                   f"|v| = {speed[k]:.6g} m/s vs max_speed = {vmax:g} m/s")
    return best.ex


def _heading(vec: np.ndarray) -> float:
    return math.atan2(float(vec[1]), float(vec[0]))


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two planar vectors [rad], in [0, pi]."""
    return math.atan2(abs(float(a[0] * b[1] - a[1] * b[0])), float(a @ b))


def _boundaries(traj: Trajectory) -> list[tuple[str, float, np.ndarray, np.ndarray]]:
    """Every place the velocity may jump: (where, time [s], velocity before, velocity after) [m/s].

    Consecutive segments (end of one, start of the next) and the interior breakpoints of each segment.
    """
    out = []
    for piece in traj.pieces:
        for tau, left, right in piece.velocity_limits():
            out.append((f"{piece.name} at tau = {tau:g}", piece.start + tau * piece.duration, left, right))
    for a, b in zip(traj.pieces[:-1], traj.pieces[1:]):
        out.append((f"{a.name}->{b.name}", a.end, a.velocity(np.array([1.0]))[0], b.velocity(np.array([0.0]))[0]))
    return sorted(out, key=lambda x: x[1])


def _double_integrator(robot: Robot, traj: Trajectory, grid: np.ndarray) -> list[Excess]:
    """Speed, acceleration, velocity continuity, start velocity and end at rest of a double integrator."""
    amax = float(robot.max_accel)  # type: ignore[arg-type]
    acc = _Best("acceleration", "m/s^2", ACCEL_RTOL * max(amax, 1.0))
    for piece in traj.pieces:
        t = _dense_times(grid, piece)
        a = np.hypot(*piece.acceleration(piece.tau(t)).T)
        k = int(np.argmax(a))
        acc.offer(float(a[k] - amax), piece.name, float(t[k]),
                  f"|a| = {a[k]:.6g} m/s^2 vs max_accel = {amax:g} m/s^2")
    cont = _Best("velocity_continuity", "m/s", VELOCITY_TOL)
    for where, t, before, after in _boundaries(traj):
        e = float(np.hypot(*(after - before)))
        cont.offer(e, where, t, f"velocity jumps by {e:.3g} m/s from {_xy(before)} to {_xy(after)} m/s")
    out = [_speed(robot, traj, grid), acc.ex, cont.ex]
    first, last = traj.pieces[0], traj.pieces[-1]
    v0 = np.asarray(robot.start_velocity or (0.0, 0.0), dtype=float)
    vs = first.velocity(np.array([0.0]))[0]
    e = float(np.hypot(*(vs - v0)))
    out.append(Excess(e, first.name, 0.0, f"v(0) = {_xy(vs)} m/s, start_velocity {_xy(v0)} m/s ({e:.3g} m/s off)",
                      "start_velocity", "m/s", VELOCITY_TOL))
    if robot.end_at_rest is not False:
        ve = last.velocity(np.array([1.0]))[0]
        e = float(np.hypot(*ve))
        out.append(Excess(e, last.name, last.end, f"ends with velocity {_xy(ve)} m/s ({e:.3g} m/s), not at rest",
                          "end_at_rest", "m/s", VELOCITY_TOL))
    return out


def _start_direction(piece: Piece) -> tuple[np.ndarray | None, str]:
    """The direction a robot sets off in at the start of ``piece``, and from which derivative.

    The limit of the heading as t -> 0+ is the direction of the first non-vanishing tau-derivative
    of the position at tau = 0 (z' when the robot is moving, else z'', z''', ...).
    """
    T = piece.duration if piece.duration > 0 else math.inf
    v = piece.velocity(np.array([0.0]))[0]
    if np.hypot(*v) > MOVING_SPEED:
        return v, "velocity"
    for d in range(2, piece.x.k + 1):
        dx, dy = derivative(piece.x, d), derivative(piece.y, d)
        w = np.array([float(dx(0.0)), float(dy(0.0))]) / T**d
        if np.hypot(*w) > 1e-9:
            return w, f"derivative {d} (at rest at t = 0)"
    return None, ""


def _unicycle(robot: Robot, traj: Trajectory, grid: np.ndarray) -> list[Excess]:
    """Speed (max and min), turn rate, heading continuity, heading at rest and start heading of a kinematic unicycle."""
    vmax, wmax = float(robot.max_speed), float(robot.max_turn_rate)  # type: ignore[arg-type]
    turn = _Best("turn_rate", "rad/s", TURN_RATE_RTOL * wmax)
    for piece in traj.pieces:
        t = _dense_times(grid, piece)
        tau = piece.tau(t)
        d1, d2 = piece.derivatives(tau)
        sq = d1[:, 0] ** 2 + d1[:, 1] ** 2
        speed = np.sqrt(sq) / piece.duration
        moving = speed > MOVING_FRACTION * vmax
        if not moving.any():
            continue
        omega = np.zeros(len(t))
        omega[moving] = (d1[moving, 0] * d2[moving, 1] - d1[moving, 1] * d2[moving, 0]) / sq[moving] / piece.duration
        k = int(np.argmax(np.where(moving, np.abs(omega), -np.inf)))
        turn.offer(float(abs(omega[k]) - wmax), piece.name, float(t[k]),
                   f"|turn rate| = {abs(omega[k]):.6g} rad/s vs max_turn_rate = {wmax:g} rad/s "
                   f"(tau = {tau[k]:.4f}, speed {speed[k]:.3g} m/s)")
    head = _Best("heading_continuity", "rad", HEADING_TOL)
    for where, t, before, after in _boundaries(traj):
        sb, sa = float(np.hypot(*before)), float(np.hypot(*after))
        if sb > MOVING_SPEED and sa > MOVING_SPEED:
            e = _angle(before, after)
            head.offer(e, where, t, f"heading jumps by {e:.3g} rad from {_heading(before):.6g} to "
                       f"{_heading(after):.6g} rad (speeds {sb:.3g}, {sa:.3g} m/s)")
    vmin = getattr(robot, "min_speed", None)
    vmin = float(vmin) if vmin is not None else MIN_SPEED_FRACTION * vmax
    slow = _Best("min_speed", "m/s", SPEED_RTOL * max(vmax, 1.0))
    for piece in traj.pieces:
        t = _dense_times(grid, piece)
        speed = np.hypot(*piece.velocity(piece.tau(t)).T)
        k = int(np.argmin(speed))
        slow.offer(float(vmin - speed[k]), piece.name, float(t[k]),
                   f"|v| = {speed[k]:.6g} m/s vs min_speed = {vmin:g} m/s")
    out = [_speed(robot, traj, grid), slow.ex, turn.ex, head.ex, _heading_at_rest(robot, traj, grid)]
    th0 = float(robot.start_heading or 0.0)
    direction, how = _start_direction(traj.pieces[0])
    if direction is not None:
        e = _angle(direction, np.array([math.cos(th0), math.sin(th0)]))
        out.append(Excess(e, traj.pieces[0].name, 0.0, f"sets off at heading {_heading(direction):.6g} rad "
                          f"(from its {how}), start_heading {th0:g} rad", "start_heading", "rad", HEADING_TOL))
    else:
        out.append(Excess(-math.inf, traj.pieces[0].name, 0.0, "does not move in its first segment: no heading",
                          "start_heading", "rad", HEADING_TOL))
    return out


def _heading_at_rest(robot: Robot, traj: Trajectory, grid: np.ndarray) -> Excess:
    """A unicycle turns in place no faster than max_turn_rate.

    Where the robot is (nearly) at rest its heading is not given by the flat output. Whatever it
    does there, between the last sample where it moves before a stop and the first one after, the
    heading can change by at most max_turn_rate times the time between them (either way round); the
    same from t = 0 (heading start_heading) to the first moving sample. "Moving" is the turn-rate
    check's speed > :data:`MOVING_FRACTION` max_speed, so the two checks cover every stretch of time
    between them. Every segment boundary contributes its two one-sided velocities (end of one, start
    of the next).
    """
    wmax = float(robot.max_turn_rate)  # type: ignore[arg-type]
    slow = MOVING_FRACTION * float(robot.max_speed)  # type: ignore[arg-type]
    th0 = float(robot.start_heading or 0.0)
    best = _Best("heading_at_rest", "rad", HEADING_TOL)
    times, vels, names = [], [], []
    for piece in traj.pieces:
        t = _dense_times(grid, piece)
        times.append(t)
        vels.append(piece.velocity(piece.tau(t)))
        names += [piece.name] * len(t)
    t = np.concatenate(times)
    vel = np.concatenate(vels)
    moving = np.hypot(*vel.T) > slow
    prev_t, prev_v, prev_what = 0.0, np.array([math.cos(th0), math.sin(th0)]), "start_heading at t = 0"
    resting = not moving[0]
    for i in range(len(t)):
        if not moving[i]:
            resting = True
            continue
        if resting:
            turn = _angle(prev_v, vel[i])
            allowed = wmax * (t[i] - prev_t)
            best.offer(turn - allowed, names[i], float(t[i]),
                       f"heading turns by {turn:.6g} rad at rest, from {_heading(prev_v):.6g} rad ({prev_what}) to "
                       f"{_heading(vel[i]):.6g} rad at t = {t[i]:.3f} s; max_turn_rate allows {allowed:.3g} rad")
            resting = False
        prev_t, prev_v, prev_what = float(t[i]), vel[i], f"moving at t = {t[i]:.3f} s"
    return best.ex


INPUT_CHECKERS: dict[str, InputChecker] = {
    "single_integrator": _single_integrator,
    "double_integrator": _double_integrator,
    "unicycle": _unicycle,
}
"""Checkers of the dynamics' bounds and boundary conditions, by dynamics name; add an entry to check
another model. A checker returns one :class:`Excess` per check (a single one is accepted too)."""


def _input_tolerance(robot: Robot) -> float:
    bound = max((abs(u) for u in (robot.max_input or ())), default=1.0)
    return SPEED_RTOL * max(bound, 1.0)


# --------------------------------------------------------------------------- Allen relations

# X relation Y as conditions on the endpoints xs, xe, ys, ye; ("lt", a, b) is a < b, ("eq", a, b) a = b.
_ALLEN: dict[str, tuple[tuple[str, str, str], ...]] = {
    "before": (("lt", "xe", "ys"),),
    "after": (("lt", "ye", "xs"),),
    "meets": (("eq", "xe", "ys"),),
    "met_by": (("eq", "ye", "xs"),),
    "overlaps": (("lt", "xs", "ys"), ("lt", "ys", "xe"), ("lt", "xe", "ye")),
    "overlapped_by": (("lt", "ys", "xs"), ("lt", "xs", "ye"), ("lt", "ye", "xe")),
    "starts": (("eq", "xs", "ys"), ("lt", "xe", "ye")),
    "started_by": (("eq", "xs", "ys"), ("lt", "ye", "xe")),
    "during": (("lt", "ys", "xs"), ("lt", "xe", "ye")),
    "contains": (("lt", "xs", "ys"), ("lt", "ye", "xe")),
    "finishes": (("eq", "xe", "ye"), ("lt", "ys", "xs")),
    "finished_by": (("eq", "xe", "ye"), ("lt", "xs", "ys")),
    "equals": (("eq", "xs", "ys"), ("eq", "xe", "ye")),
}


def allen_excess(relation: str, x: tuple[float, float], y: tuple[float, float], margin: float,
                 min_gap: float | None = None) -> tuple[float, str]:
    """Worst excess [s] of ``X relation Y`` for intervals x = (start, end), y = (start, end) [s].

    A strict ``a < b`` needs ``b - a >= margin`` (``min_gap`` instead, for before/after,
    when given): excess ``margin - (b - a)``. An equality ``a = b`` has excess ``|a - b|``.
    :func:`verify` accepts an excess up to :data:`TIME_TOL`.

    Returns
    -------
    (excess, condition)
        The worst condition's excess [s] and the condition as text.
    """
    pts = {"xs": x[0], "xe": x[1], "ys": y[0], "ye": y[1]}
    names = {"xs": "X.start", "xe": "X.end", "ys": "Y.start", "ye": "Y.end"}
    gap = min_gap if (min_gap is not None and relation in ("before", "after")) else margin
    worst, what = -math.inf, ""
    for op, a, b in _ALLEN[relation]:
        if op == "eq":
            e = abs(pts[a] - pts[b])
            txt = f"{names[a]} = {names[b]} ({pts[a]:.6g} vs {pts[b]:.6g} s)"
        else:
            e = gap - (pts[b] - pts[a])
            txt = f"{names[a]} + {gap:g} s <= {names[b]} ({pts[a]:.6g} vs {pts[b]:.6g} s)"
        if e > worst:
            worst, what = e, txt
    return worst, what


# --------------------------------------------------------------------------- verify


class _Worst:
    """Keeps the largest excess seen, its description, and whether any excess passed its tolerance."""

    def __init__(self, name: str, unit: str, tol: float) -> None:
        self.name, self.unit, self.tol = name, unit, tol
        self.worst = -math.inf
        self.bad = False
        self.detail = "nothing to check"
        self.robots: tuple[str, ...] = ()
        self.where = ""
        self.time: float | None = None

    def offer(self, excess: float, detail: str, robots: tuple[str, ...] = (), where: str = "",
              time: float | None = None, tol: float | None = None) -> None:
        if math.isnan(excess):
            excess = math.inf
        self.bad |= excess > (self.tol if tol is None else tol)
        if excess > self.worst:
            self.worst, self.detail, self.robots, self.where, self.time = excess, detail, robots, where, time

    def check(self) -> Check:
        return Check(self.name, not self.bad, float(self.worst), self.detail, self.unit, self.robots, self.where,
                     self.time)


def verify(solution: Solution, rate: float = 50.0) -> Report:
    """Check a solution against its mission, independently of the transcription.

    Parameters
    ----------
    solution
        A solved mission (any status).
    rate
        Sample rate of the absolute-time grid [Hz]; every segment boundary is
        added to the grid as well.

    Returns
    -------
    Report
        One :class:`Check` per kind of check; ``report.ok`` when all pass.
    """
    mission: Mission = solution.mission
    trajs = trajectories(solution)
    grid = time_grid(trajs, rate)
    report = Report(mission.name)
    add = report.checks.append
    hdr = mission.mission

    # durations
    w = _Worst("durations", "s", 0.0)
    for traj in trajs:
        for piece in traj.pieces:
            w.offer(-piece.duration, f"{traj.robot} {piece.name} lasts {piece.duration:.6g} s",
                    (traj.robot,), piece.name, piece.start)
    add(w.check())

    # start positions
    w = _Worst("start", "m", POSITION_TOL)
    for robot, traj in zip(mission.robots, trajs):
        p0 = traj.pieces[0].position(np.array([0.0]))[0]
        e = float(np.hypot(*(p0 - np.asarray(robot.start))))
        w.offer(e, f"{robot.name} starts at {_xy(p0)}, {e:.3g} m from its start {_xy(robot.start)}",
                (robot.name,), traj.pieces[0].name, 0.0)
    add(w.check())

    # continuity between consecutive segments
    w = _Worst("continuity", "m", POSITION_TOL)
    for traj in trajs:
        for a, b in zip(traj.pieces[:-1], traj.pieces[1:]):
            pa, pb = a.position(np.array([1.0]))[0], b.position(np.array([0.0]))[0]
            e = float(np.hypot(*(pa - pb)))
            w.offer(e, f"{traj.robot} jumps {e:.3g} m from {a.name} to {b.name} at t = {a.end:.3f} s",
                    (traj.robot,), f"{a.name}->{b.name}", a.end)
    add(w.check())

    # bounds and boundary conditions of the dynamics: one check per name over all robots
    dyn: dict[str, _Worst] = {}
    for robot, traj in zip(mission.robots, trajs):
        checker = INPUT_CHECKERS.get(robot.dynamics)
        if checker is None:
            add(Check("input_bounds", True, -math.inf,
                      f"skipped for {robot.name}: no input checker for dynamics '{robot.dynamics}'",
                      "m/s", (robot.name,), skipped=True))
            continue
        found = checker(robot, traj, grid)
        for ex in ([found] if isinstance(found, Excess) else found):
            w = dyn.setdefault(ex.check, _Worst(ex.check, ex.unit, 0.0))
            w.offer(ex.worst, f"{robot.name} in {ex.segment} at t = {_t(ex.time)}: {ex.detail}",
                    (robot.name,), ex.segment, ex.time, tol=_input_tolerance(robot) if ex.tol is None else ex.tol)
    for w in dyn.values():
        add(w.check())

    # target regions during actions
    targets = {t.name: t for t in mission.targets}
    w = _Worst("target_region", "m", POSITION_TOL)
    for robot, traj in zip(mission.robots, trajs):
        acts = {a.name: a for a in robot.activities}
        for piece in traj.pieces:
            if piece.kind != "action":
                continue
            tgt = targets[acts[piece.activity].target]
            t = _piece_times(grid, piece)
            d = np.hypot(*(piece.position(piece.tau(t)) - np.asarray(tgt.position)).T) - tgt.radius
            k = int(np.argmax(d))
            w.offer(float(d[k]), f"{robot.name}.{piece.name} at t = {t[k]:.3f} s is {d[k] + tgt.radius:.6g} m "
                    f"from target '{tgt.name}' (radius {tgt.radius:g} m)", (robot.name,), piece.name, float(t[k]))
    add(w.check())

    # keep-out zones inflated by the robot's safety radius, all robots at all times
    # (parked robots sit at their last point, which is sampled)
    if mission.zones:
        w = _Worst("keep_out", "m", POSITION_TOL)
        for robot, traj in zip(mission.robots, trajs):
            r_s = robot.safety_radius
            for piece in traj.pieces:
                t = _piece_times(grid, piece)
                pos = piece.position(piece.tau(t))
                for zone in mission.zones:
                    R = zone.radius + r_s
                    d = R - np.hypot(*(pos - np.asarray(zone.center)).T)
                    k = int(np.argmax(d))
                    w.offer(float(d[k]), f"{traj.robot} in {piece.name} at t = {t[k]:.3f} s is "
                            f"{R - d[k]:.6g} m from the centre of zone '{zone.name}' (radius {zone.radius:g} m "
                            f"+ safety radius {r_s:g} m)", (traj.robot,), piece.name, float(t[k]))
        add(w.check())

    # separation and communication range, every pair at every grid time
    if len(trajs) > 1:
        pos = [traj.position(grid) for traj in trajs]
        checks = []
        if hdr.separation > 0:
            checks.append(("separation", 1.0, hdr.separation))
        if hdr.communication_range is not None:
            checks.append(("communication_range", -1.0, hdr.communication_range))
        for name, sign, bound in checks:
            what = "separation" if sign > 0 else "communication range"
            w = _Worst(name, "m", POSITION_TOL)
            for i, j in combinations(range(len(trajs)), 2):
                dist = np.hypot(*(pos[i] - pos[j]).T)
                e = sign * (bound - dist)
                k = int(np.argmax(e))
                a, b = trajs[i], trajs[j]
                tk = float(grid[k])
                w.offer(float(e[k]), f"{a.robot} ({a.segment_at(tk)}) and {b.robot} ({b.segment_at(tk)}) at "
                        f"t = {tk:.3f} s are {dist[k]:.6g} m apart ({what} {bound:g} m)",
                        (a.robot, b.robot), f"{a.segment_at(tk)} / {b.segment_at(tk)}", tk)
            add(w.check())

    # formations
    if mission.formations:
        report.checks.extend(_formation_checks(mission, trajs, grid))

    # activity timing
    sched = _schedule(solution)
    w_min = _Worst("min_duration", "s", TIME_TOL)
    w_max = _Worst("max_duration", "s", TIME_TOL)
    w_es = _Worst("earliest_start", "s", TIME_TOL)
    w_le = _Worst("latest_end", "s", TIME_TOL)
    for robot in mission.robots:
        for act in robot.activities:
            ref = f"{robot.name}.{act.name}"
            s, e = sched[ref]
            w_min.offer(act.min_duration - (e - s), f"{ref} lasts {e - s:.6g} s, min_duration {act.min_duration:g} s",
                        (robot.name,), act.name, s)
            if act.max_duration is not None:
                w_max.offer((e - s) - act.max_duration, f"{ref} lasts {e - s:.6g} s, max_duration {act.max_duration:g} s",
                            (robot.name,), act.name, s)
            if act.earliest_start is not None:
                w_es.offer(act.earliest_start - s, f"{ref} starts at {s:.6g} s, earliest_start {act.earliest_start:g} s",
                           (robot.name,), act.name, s)
            if act.latest_end is not None:
                w_le.offer(e - act.latest_end, f"{ref} ends at {e:.6g} s, latest_end {act.latest_end:g} s",
                           (robot.name,), act.name, e)
    add(w_min.check())
    for w in (w_max, w_es, w_le):
        if math.isfinite(w.worst):
            add(w.check())

    # Allen relations and gaps
    if mission.relations:
        w = _Worst("relations", "s", TIME_TOL)
        wg = _Worst("relation_gaps", "s", TIME_TOL)
        margin = hdr.temporal_margin
        for rel in mission.relations:
            x, y = sched[rel.first], sched[rel.second]
            e, what = allen_excess(rel.relation, x, y, margin, rel.min_gap)
            robots = (rel.first.partition(".")[0], rel.second.partition(".")[0])
            text = f"{rel.first} {rel.relation} {rel.second}"
            w.offer(e, f"{text}: {what}", robots, text, None)
            if rel.relation in ("before", "after"):
                gap = y[0] - x[1] if rel.relation == "before" else x[0] - y[1]
                if rel.min_gap is not None:
                    wg.offer(rel.min_gap - gap, f"{text}: gap {gap:.6g} s, min_gap {rel.min_gap:g} s", robots, text)
                if rel.max_gap is not None:
                    wg.offer(gap - rel.max_gap, f"{text}: gap {gap:.6g} s, max_gap {rel.max_gap:g} s", robots, text)
        add(w.check())
        if math.isfinite(wg.worst):
            add(wg.check())
    return report


def _formation_pieces(traj: Trajectory, formation) -> list[Piece]:
    """The pieces of one member that a formation holds in: its activity's segments in its phase."""
    return [p for p in traj.pieces if p.activity == formation.activity and formation.phase in ("both", p.kind)]


def _formation_checks(mission: Mission, trajs: list[Trajectory], grid: np.ndarray) -> list[Check]:
    """formation_timing, and formation_distance / formation_offsets when some formation has them."""
    by_name = {tr.robot: tr for tr in trajs}
    sep = mission.mission.separation
    wt = _Worst("formation_timing", "s", TIME_TOL)
    wd = _Worst("formation_distance", "m", POSITION_TOL)
    wo = _Worst("formation_offsets", "m", POSITION_TOL)
    any_distance = any_offsets = False
    for f in mission.formations:
        members = [by_name[rn] for rn in f.robots]
        pieces = [_formation_pieces(tr, f) for tr in members]
        ref = members[0]
        for j in range(1, len(members)):
            if len(pieces[j]) != len(pieces[0]):
                wt.offer(math.inf, f"formation '{f.name}': {ref.robot} has {len(pieces[0])} formation segments, "
                         f"{members[j].robot} {len(pieces[j])}", (ref.robot, members[j].robot), f.name)
            for a, b in zip(pieces[0], pieces[j]):
                for what, ta, tb in (("starts", a.start, b.start), ("ends", a.end, b.end)):
                    e = abs(ta - tb)
                    wt.offer(e, f"formation '{f.name}': {members[j].robot}.{b.name} {what} at {tb:.6g} s, "
                             f"{ref.robot}.{a.name} at {ta:.6g} s", (ref.robot, members[j].robot), f"{f.name}: {a.name}", ta)
        # the times of the formation's segments (the union of the members' windows)
        windows = [(min(p.start for p in col), max(p.end for p in col)) for col in zip(*pieces)]
        if not windows:
            continue
        t = np.unique(np.concatenate([grid[(grid >= s) & (grid <= e)] for s, e in windows]
                                     + [np.array([x for w in windows for x in w])]))
        pos = [tr.position(t) for tr in members]
        if f.offsets is not None:
            any_offsets = True
            o = np.asarray(f.offsets, dtype=float)
            for j in range(1, len(members)):
                err = np.hypot(*(pos[j] - pos[0] - (o[j] - o[0])).T)
                k = int(np.argmax(err))
                tk = float(t[k])
                rel = pos[j][k] - pos[0][k]
                wo.offer(float(err[k]), f"formation '{f.name}': at t = {tk:.3f} s {members[j].robot} is at "
                         f"{_xy(rel)} from {ref.robot}, offset {_xy(o[j] - o[0])} ({err[k]:.3g} m off)",
                         (ref.robot, members[j].robot), f"{f.name}: {members[j].segment_at(tk)}", tk)
            continue
        dmin = f.min_distance if f.min_distance is not None else sep
        for i, j in combinations(range(len(members)), 2):
            dist = np.hypot(*(pos[i] - pos[j]).T)
            for bound, e, what in ((dmin, dmin - dist, "min_distance"),
                                   (f.max_distance, None if f.max_distance is None else dist - f.max_distance,
                                    "max_distance")):
                if e is None or (what == "min_distance" and bound <= 0):
                    continue
                any_distance = True
                k = int(np.argmax(e))
                tk = float(t[k])
                a, b = members[i], members[j]
                wd.offer(float(e[k]), f"formation '{f.name}': {a.robot} and {b.robot} at t = {tk:.3f} s "
                         f"({a.segment_at(tk)}) are {dist[k]:.6g} m apart ({what} {bound:g} m)",
                         (a.robot, b.robot), f"{f.name}: {a.segment_at(tk)}", tk)
    out = [wt.check()]
    if any_distance:
        out.append(wd.check())
    if any_offsets:
        out.append(wo.check())
    return out


def _schedule(solution: Solution) -> dict[str, tuple[float, float]]:
    """'robot.activity' -> (start, end) [s] of its action segment."""
    out = {}
    for rp in solution.robots():
        for s in rp.segments:
            if s.kind == "action":
                out[f"{rp.name}.{s.activity}"] = (float(s.start), float(s.end))
    return out


def _piece_times(grid: np.ndarray, piece: Piece) -> np.ndarray:
    t = grid[(grid >= piece.start) & (grid <= piece.end)]
    return np.unique(np.concatenate([t, [piece.start, piece.end]]))


def _xy(p) -> str:
    return f"({float(p[0]):.6g}, {float(p[1]):.6g})"


def _t(t: float | None) -> str:
    return "?" if t is None else f"{t:.3f} s"


__all__ = ["Check", "INPUT_CHECKERS", "Piece", "Report", "Trajectory", "allen_excess", "clamped_knots",
           "time_grid", "trajectories", "verify"]
