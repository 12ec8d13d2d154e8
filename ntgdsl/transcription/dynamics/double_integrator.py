"""Double integrator x'' = u: position and velocity states, acceleration input."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ntgdsl.mission import DoubleIntegratorRobot
from ntgdsl.transcription.bspline import SplineBasis
from ntgdsl.transcription.dynamics.base import Bound, LinearRows, NonlinearBound, SegmentColumns, SpeedBoundedModel


class DoubleIntegrator(SpeedBoundedModel[DoubleIntegratorRobot]):
    r"""Planar double integrator: state (position, velocity), input acceleration.

    Flat output: position. Bounds |v| <= ``max_speed`` [m/s] (linear, on the control points of
    z' against ``max_speed * T``) and |a| <= ``max_accel`` [m/s^2] (on the control points of z''
    against ``max_accel * T^2``: nonlinear in T, see :class:`ntgdsl.transcription.terms.acceleration.AccelerationTerm`),
    both as regular polygons inscribed in the circles, so they hold at every tau.
    Velocity is continuous across segments in physical time,
    :math:`z'_g(1) / T_g = z'_{g+1}(0) / T_{g+1}` (bilinear;
    :class:`ntgdsl.transcription.terms.boundary.VelocityContinuityTerm`).
    Starts with ``start_velocity`` (default at rest) and ends at rest unless ``end_at_rest = false``.
    """

    name: ClassVar[str] = "double_integrator"
    continuous_derivatives: ClassVar[int] = 1

    @classmethod
    def robot_constraints(
        cls, robot: DoubleIntegratorRobot, basis: SplineBasis, cols: list[SegmentColumns], rows: LinearRows
    ) -> None:
        D = basis.derivative_control_map(1).toarray()
        v0 = robot.start_velocity or (0.0, 0.0)
        first, last = cols[0], cols[-1]
        for ax, c in enumerate(("x", "y")):
            cf = getattr(first, c)
            # z'(0) - v0 T_0 = 0  (z'(0) is the first derivative control point)
            nz = np.flatnonzero(D[0])
            rows.add(
                np.zeros(len(nz) + 1, int),
                np.concatenate([cf[nz], [first.T]]),
                np.concatenate([D[0, nz], [-v0[ax]]]),
                np.zeros(1),
                np.zeros(1),
                "start_velocity",
                np.zeros(1),
            )
            if robot.end_at_rest is not False:
                cl = getattr(last, c)
                nz = np.flatnonzero(D[-1])
                rows.add(np.zeros(len(nz), int), cl[nz], D[-1, nz], np.zeros(1), np.zeros(1), "end_at_rest", np.ones(1))

    @classmethod
    def nonlinear_bounds(cls, robot: DoubleIntegratorRobot, n_segments: int) -> tuple[NonlinearBound, ...]:
        assert robot.max_accel is not None
        out = (NonlinearBound(Bound.ACCELERATION, float(robot.max_accel)),)
        return out + ((NonlinearBound(Bound.VELOCITY_CONTINUITY),) if n_segments > 1 else ())

    @classmethod
    def state(
        cls, robot: DoubleIntegratorRobot, basis: SplineBasis, cx: np.ndarray, cy: np.ndarray, T: float, tau: np.ndarray
    ) -> dict[str, np.ndarray]:
        B0, B1, B2 = (basis.collocation(tau, d) for d in range(3))
        return {
            "x": B0 @ cx,
            "y": B0 @ cy,
            "vx": (B1 @ cx) / T,
            "vy": (B1 @ cy) / T,
            "ax": (B2 @ cx) / T**2,
            "ay": (B2 @ cy) / T**2,
        }
