"""Checks of each robot model's bounds and boundary conditions on its rebuilt trajectory, by dynamics
name (:data:`INPUT_CHECKERS`): single integrator, double integrator, unicycle."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ntgdsl.mission import DoubleIntegratorRobot, Robot, SingleIntegratorRobot, SpeedBoundedRobot, UnicycleRobot
from ntgdsl.verify.report import xy
from ntgdsl.verify.tolerances import (
    ACCEL_RTOL,
    DENSE_PER_INTERVAL,
    HEADING_TOL,
    MIN_SPEED_FRACTION,
    MOVING_FRACTION,
    MOVING_SPEED,
    SPEED_RTOL,
    TURN_RATE_RTOL,
    VELOCITY_TOL,
)
from ntgdsl.verify.trajectory import Piece, Trajectory, derivative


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


InputChecker = Callable[[Robot, Trajectory, np.ndarray], "Excess | list[Excess]"]
"""(robot, trajectory, absolute times [s]) -> the worst excess over each of the model's bounds. The checker of a
dynamics name (:data:`INPUT_CHECKERS`) is given robots of that name only: of its class in
:data:`ntgdsl.mission.ROBOT_CLASSES`."""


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
    assert isinstance(robot, SingleIntegratorRobot)  # INPUT_CHECKERS["single_integrator"]
    umax = np.asarray(robot.max_input, dtype=float)
    best = _Best("input_bounds", "m/s", input_tolerance(robot))
    for piece in traj.pieces:
        t = grid[(grid >= piece.start) & (grid <= piece.end)]
        t = np.unique(np.concatenate([t, [piece.start, piece.end]]))
        vel = piece.velocity(piece.tau(t))
        excess = np.abs(vel) - umax[None, :]
        k, ax = np.unravel_index(int(np.argmax(excess)), excess.shape)
        best.offer(
            float(excess[k, ax]),
            piece.name,
            float(t[k]),
            f"|v{'xy'[ax]}| = {abs(vel[k, ax]):.6g} m/s vs max_input[{ax}] = {umax[ax]:g} m/s",
        )
    return [best.ex]


def _speed(robot: SpeedBoundedRobot, traj: Trajectory, grid: np.ndarray) -> Excess:
    """|v| <= max_speed [m/s] during every segment."""
    vmax = robot.speed_bound()
    best = _Best("speed", "m/s", SPEED_RTOL * max(vmax, 1.0))
    for piece in traj.pieces:
        t = _dense_times(grid, piece)
        speed = np.hypot(*piece.velocity(piece.tau(t)).T)
        k = int(np.argmax(speed))
        best.offer(
            float(speed[k] - vmax), piece.name, float(t[k]), f"|v| = {speed[k]:.6g} m/s vs max_speed = {vmax:g} m/s"
        )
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
    for a, b in zip(traj.pieces[:-1], traj.pieces[1:], strict=True):
        out.append((f"{a.name}->{b.name}", a.end, a.velocity(np.array([1.0]))[0], b.velocity(np.array([0.0]))[0]))
    return sorted(out, key=lambda x: x[1])


def _double_integrator(robot: Robot, traj: Trajectory, grid: np.ndarray) -> list[Excess]:
    """Speed, acceleration, velocity continuity, start velocity and end at rest of a double integrator."""
    assert isinstance(robot, DoubleIntegratorRobot)  # INPUT_CHECKERS["double_integrator"]
    assert robot.max_accel is not None  # a required key of the model (validate_mission)
    amax = float(robot.max_accel)
    acc = _Best("acceleration", "m/s^2", ACCEL_RTOL * max(amax, 1.0))
    for piece in traj.pieces:
        t = _dense_times(grid, piece)
        a = np.hypot(*piece.acceleration(piece.tau(t)).T)
        k = int(np.argmax(a))
        acc.offer(float(a[k] - amax), piece.name, float(t[k]), f"|a| = {a[k]:.6g} m/s^2 vs max_accel = {amax:g} m/s^2")
    cont = _Best("velocity_continuity", "m/s", VELOCITY_TOL)
    for where, at, before, after in _boundaries(traj):
        e = float(np.hypot(*(after - before)))
        cont.offer(e, where, at, f"velocity jumps by {e:.3g} m/s from {xy(before)} to {xy(after)} m/s")
    out = [_speed(robot, traj, grid), acc.ex, cont.ex]
    first, last = traj.pieces[0], traj.pieces[-1]
    v0 = np.asarray(robot.start_velocity or (0.0, 0.0), dtype=float)
    vs = first.velocity(np.array([0.0]))[0]
    e = float(np.hypot(*(vs - v0)))
    out.append(
        Excess(
            e,
            first.name,
            0.0,
            f"v(0) = {xy(vs)} m/s, start_velocity {xy(v0)} m/s ({e:.3g} m/s off)",
            "start_velocity",
            "m/s",
            VELOCITY_TOL,
        )
    )
    if robot.end_at_rest is not False:
        ve = last.velocity(np.array([1.0]))[0]
        e = float(np.hypot(*ve))
        out.append(
            Excess(
                e,
                last.name,
                last.end,
                f"ends with velocity {xy(ve)} m/s ({e:.3g} m/s), not at rest",
                "end_at_rest",
                "m/s",
                VELOCITY_TOL,
            )
        )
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
    assert isinstance(robot, UnicycleRobot)  # INPUT_CHECKERS["unicycle"]
    assert robot.max_turn_rate is not None  # a required key of the model (validate_mission)
    vmax, wmax = robot.speed_bound(), float(robot.max_turn_rate)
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
        turn.offer(
            float(abs(omega[k]) - wmax),
            piece.name,
            float(t[k]),
            f"|turn rate| = {abs(omega[k]):.6g} rad/s vs max_turn_rate = {wmax:g} rad/s "
            f"(tau = {tau[k]:.4f}, speed {speed[k]:.3g} m/s)",
        )
    head = _Best("heading_continuity", "rad", HEADING_TOL)
    for where, at, before, after in _boundaries(traj):
        sb, sa = float(np.hypot(*before)), float(np.hypot(*after))
        if sb > MOVING_SPEED and sa > MOVING_SPEED:
            e = _angle(before, after)
            head.offer(
                e,
                where,
                at,
                f"heading jumps by {e:.3g} rad from {_heading(before):.6g} to "
                f"{_heading(after):.6g} rad (speeds {sb:.3g}, {sa:.3g} m/s)",
            )
    vmin = getattr(robot, "min_speed", None)
    vmin = float(vmin) if vmin is not None else MIN_SPEED_FRACTION * vmax
    slow = _Best("min_speed", "m/s", SPEED_RTOL * max(vmax, 1.0))
    for piece in traj.pieces:
        t = _dense_times(grid, piece)
        speed = np.hypot(*piece.velocity(piece.tau(t)).T)
        k = int(np.argmin(speed))
        slow.offer(
            float(vmin - speed[k]), piece.name, float(t[k]), f"|v| = {speed[k]:.6g} m/s vs min_speed = {vmin:g} m/s"
        )
    out = [_speed(robot, traj, grid), slow.ex, turn.ex, head.ex, _heading_at_rest(robot, traj, grid)]
    th0 = float(robot.start_heading or 0.0)
    direction, how = _start_direction(traj.pieces[0])
    if direction is not None:
        e = _angle(direction, np.array([math.cos(th0), math.sin(th0)]))
        out.append(
            Excess(
                e,
                traj.pieces[0].name,
                0.0,
                f"sets off at heading {_heading(direction):.6g} rad (from its {how}), start_heading {th0:g} rad",
                "start_heading",
                "rad",
                HEADING_TOL,
            )
        )
    else:
        out.append(
            Excess(
                -math.inf,
                traj.pieces[0].name,
                0.0,
                "does not move in its first segment: no heading",
                "start_heading",
                "rad",
                HEADING_TOL,
            )
        )
    return out


def _heading_at_rest(robot: UnicycleRobot, traj: Trajectory, grid: np.ndarray) -> Excess:
    """A unicycle turns in place no faster than max_turn_rate.

    Where the robot is (nearly) at rest its heading is not given by the flat output. Whatever it
    does there, between the last sample where it moves before a stop and the first one after, the
    heading can change by at most max_turn_rate times the time between them (either way round); the
    same from t = 0 (heading start_heading) to the first moving sample. "Moving" is the turn-rate
    check's speed > :data:`MOVING_FRACTION` max_speed, so the two checks cover every stretch of time
    between them. Every segment boundary contributes its two one-sided velocities (end of one, start
    of the next).
    """
    assert robot.max_turn_rate is not None  # a required key of the model (validate_mission)
    wmax = float(robot.max_turn_rate)
    slow = MOVING_FRACTION * robot.speed_bound()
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
            best.offer(
                turn - allowed,
                names[i],
                float(t[i]),
                f"heading turns by {turn:.6g} rad at rest, from {_heading(prev_v):.6g} rad ({prev_what}) to "
                f"{_heading(vel[i]):.6g} rad at t = {t[i]:.3f} s; max_turn_rate allows {allowed:.3g} rad",
            )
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


def input_tolerance(robot: Robot) -> float:
    """The accepted excess [m/s] over a single integrator's input bounds: :data:`SPEED_RTOL` of its largest
    ``max_input`` (of 1 m/s, when it has none or a smaller one)."""
    assert isinstance(robot, SingleIntegratorRobot), "only a single integrator has input bounds (max_input)"
    bound = max((abs(u) for u in (robot.max_input or ())), default=1.0)
    return SPEED_RTOL * max(bound, 1.0)
