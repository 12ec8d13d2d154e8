"""Single integrator x' = u: the paper's eq. (14)-(15) model."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ntgdsl.mission import SingleIntegratorRobot
from ntgdsl.transcription.bspline import SplineBasis
from ntgdsl.transcription.dynamics.base import FlatModel, LinearRows, SegmentColumns


class SingleIntegrator(FlatModel[SingleIntegratorRobot]):
    """Planar single integrator, dx/dt = u_x, dy/dt = u_y, with |u_x| <= ux, |u_y| <= uy [m/s].

    The flat output is the position itself. In rescaled time the input bound is
    |z'(tau)| <= u_max T, linear in the coefficients and the duration; it is imposed
    on the control points of z' (a B-spline of order k-1), so by the convex-hull
    property it holds at *every* tau, not only at samples.
    """

    name: ClassVar[str] = "single_integrator"

    @classmethod
    def segment_constraints(
        cls, robot: SingleIntegratorRobot, basis: SplineBasis, cols: SegmentColumns, rows: LinearRows, facets: int
    ) -> None:
        assert robot.max_input is not None
        D = basis.derivative_control_coo(1)  # (p-1, p): control points of z'
        n = D.shape[0]
        tau = basis.derivative_greville(1)
        for axis, (c, umax) in enumerate(zip((cols.x, cols.y), robot.max_input, strict=True)):
            # d_i - umax T <= 0  and  d_i + umax T >= 0
            for sign, lo, hi in ((-1.0, -np.inf, 0.0), (1.0, 0.0, np.inf)):
                r = np.concatenate([D.row, np.arange(n)])
                cc = np.concatenate([c[D.col], np.full(n, cols.T)])
                v = np.concatenate([D.data, np.full(n, sign * umax)])
                rows.add(
                    r, cc, v, np.full(n, lo), np.full(n, hi), f"input_{'xy'[axis]}_{'max' if sign < 0 else 'min'}", tau
                )

    @classmethod
    def state(
        cls, robot: SingleIntegratorRobot, basis: SplineBasis, cx: np.ndarray, cy: np.ndarray, T: float, tau: np.ndarray
    ) -> dict[str, np.ndarray]:
        B0 = basis.collocation(tau, 0)
        B1 = basis.collocation(tau, 1)
        return {"x": B0 @ cx, "y": B0 @ cy, "vx": (B1 @ cx) / T, "vy": (B1 @ cy) / T}
