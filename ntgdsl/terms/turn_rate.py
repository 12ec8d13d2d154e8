"""Turn-rate bound of a unicycle."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ntgdsl.terms.base import Linearization, Term


class TurnRateTerm(Term):
    r"""``+-(x' y'' - y' x'') - omega_max T (x'^2 + y'^2) <= 0`` at samples of every segment.

    With x' = dx/dtau etc., :math:`\dot\theta = (x'y'' - y'x'') / (T |z'|^2)`, so the rows are
    :math:`|\dot\theta| \le \omega_{max}` multiplied by the positive :math:`T |z'|^2`.
    Samples: 8 per knot interval. Units [m^2] per tau^3.
    """

    kind: ClassVar[str] = "turn_rate"
    screened: ClassVar[bool] = False

    def __init__(self, tr, robot_index: int) -> None:
        super().__init__(tr)
        robot = tr.mission.robots[robot_index]
        self.omega = float(robot.max_turn_rate)
        M = max(tr.mission.solver.samples_per_segment, 8 * tr.basis.intervals + 1)
        self.tau = np.linspace(0.0, 1.0, M)
        self.B1 = tr.basis.collocation(self.tau, 1).toarray()
        self.B2 = tr.basis.collocation(self.tau, 2).toarray()
        gids = np.asarray(tr.timeline.robot_segments[robot_index])
        g, q, s = (a.ravel() for a in np.meshgrid(gids, np.arange(M), np.array([1.0, -1.0]), indexing="ij"))
        self.g, self.q, self.s = g, q, s
        self.ids = np.arange(len(g))

    def _parts(self, v, ids):
        C = self.tr.layout.coefficients(v)
        g, q = self.g[ids], self.q[ids]
        B1, B2 = self.B1[q], self.B2[q]
        x1 = np.einsum("kp,kp->k", B1, C[g, 0]); y1 = np.einsum("kp,kp->k", B1, C[g, 1])
        x2 = np.einsum("kp,kp->k", B2, C[g, 0]); y2 = np.einsum("kp,kp->k", B2, C[g, 1])
        T = v[self.tr.layout.T_slice][g]
        return g, B1, B2, x1, y1, x2, y2, T

    def values(self, v):
        g, B1, B2, x1, y1, x2, y2, T = self._parts(v, self.ids)
        return self.ids, self.s * (x1 * y2 - y1 * x2) - self.omega * T * (x1**2 + y1**2)

    def linearize(self, v, ids):
        g, B1, B2, x1, y1, x2, y2, T = self._parts(v, ids)
        s = self.s[ids]
        val = s * (x1 * y2 - y1 * x2) - self.omega * T * (x1**2 + y1**2)
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        dx = (s * y2 - 2 * self.omega * T * x1)[:, None] * B1 - (s * y1)[:, None] * B2
        dy = (s * x1)[:, None] * B2 - (s * x2 + 2 * self.omega * T * y1)[:, None] * B1
        dT = -self.omega * (x1**2 + y1**2)
        K = len(ids)
        base = g * 2 * p
        cols = np.concatenate([base[:, None] + np.arange(2 * p)[None, :], (L.T_slice.start + g)[:, None]], axis=1)
        vals = np.concatenate([dx, dy, dT[:, None]], axis=1)
        return Linearization(ids, val, np.repeat(np.arange(K), 2 * p + 1), cols.ravel(), vals.ravel())

    def describe(self, v, row_id, value):
        seg = self.tr.timeline.segments[self.g[row_id]]
        return f"turn rate: {seg.robot} turns faster than max_turn_rate during {seg.name} (tau = {self.tau[self.q[row_id]]:.2f})"
