"""Every robot's trajectory rebuilt independently from the solution's spline coefficients, with scipy.

:func:`trajectories` does not use the transcription's matrices, its constraint terms or
:meth:`~ntgdsl.transcription.transcription.Transcription.positions`: it builds a clamped knot vector itself
(order k, l uniform intervals, interior breakpoints of multiplicity k - m, :func:`clamped_knots`)
and evaluates :class:`scipy.interpolate.BSpline` pieces of
:meth:`ntgdsl.solution.solution.Solution.spline_pieces`; :func:`time_grid` is the absolute-time grid the
checks sample on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline

from ntgdsl.verify.plan import VerifiablePlan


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
            den = t[k + 1 : k + 1 + n - 1] - t[1:n]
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


def trajectories(solution: VerifiablePlan) -> list[Trajectory]:
    """Every robot's trajectory rebuilt from :meth:`~ntgdsl.solution.solution.Solution.spline_pieces` with scipy."""
    sp = solution.mission.spline
    knots = clamped_knots(sp.order, sp.intervals, sp.smoothness)
    degree = sp.order - 1
    out = []
    plans = solution.robots()
    for ri, robot in enumerate(solution.mission.robots):
        pieces = []
        for (name, start, duration, cx, cy), plan in zip(solution.spline_pieces(ri), plans[ri].segments, strict=True):
            assert plan.name == name, (plan.name, name)
            bx = BSpline(knots, np.asarray(cx, dtype=float), degree, extrapolate=False)
            by = BSpline(knots, np.asarray(cy, dtype=float), degree, extrapolate=False)
            dx, dy = derivative(bx), derivative(by)
            ddx, ddy = (derivative(dx), derivative(dy)) if degree >= 2 else (None, None)
            pieces.append(
                Piece(
                    name,
                    float(start),
                    float(duration),
                    bx,
                    by,
                    dx,
                    dy,
                    plan.kind,
                    plan.activity,
                    ddx,
                    ddy,
                    sp.intervals,
                )
            )
        out.append(Trajectory(robot.name, tuple(pieces)))
    return out


def time_grid(trajs: list[Trajectory], rate: float) -> np.ndarray:
    """Sorted absolute times [s] from 0 to the last finish, >= ``rate`` per second, with every boundary."""
    horizon = max((tr.end for tr in trajs), default=0.0)
    n = max(int(math.ceil(horizon * rate)), 1) + 1
    bounds = [p.start for tr in trajs for p in tr.pieces] + [p.end for tr in trajs for p in tr.pieces]
    return np.unique(np.concatenate([np.linspace(0.0, horizon, n), bounds]))
