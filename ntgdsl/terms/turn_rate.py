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


class MinSpeedTerm(TurnRateTerm):
    r"""``v_min T - |z'(tau)| <= 0`` at the turn-rate samples (keeps a unicycle moving).

    The linearization is the half-plane ``v_min T - n . z' <= 0`` with n the current direction
    of z': it implies the true row (convex inner approximation). Units [m] per tau.
    """

    kind: ClassVar[str] = "min_speed"

    def __init__(self, tr, robot_index: int) -> None:
        super().__init__(tr, robot_index)
        from ntgdsl.dynamics.unicycle import Unicycle

        robot = tr.mission.robots[robot_index]
        self.vmin = Unicycle.min_speed(robot)
        heading = robot.start_heading or 0.0
        self.fallback = np.array([np.cos(heading), np.sin(heading)])
        keep = self.s > 0  # one row per sample
        self.g, self.q, self.s = self.g[keep], self.q[keep], self.s[keep]
        self.ids = np.arange(len(self.g))

    def _speed(self, v, ids):
        g, B1, B2, x1, y1, x2, y2, T = self._parts(v, ids)
        sp = np.hypot(x1, y1)
        n = np.where(sp[:, None] > 1e-9, np.stack([x1, y1], axis=1) / np.maximum(sp, 1e-9)[:, None], self.fallback)
        return g, B1, T, sp, n

    def values(self, v):
        g, B1, T, sp, n = self._speed(v, self.ids)
        return self.ids, self.vmin * T - sp

    def linearize(self, v, ids):
        g, B1, T, sp, n = self._speed(v, ids)
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        K = len(ids)
        base = g * 2 * p
        cols = np.concatenate([base[:, None] + np.arange(2 * p)[None, :], (L.T_slice.start + g)[:, None]], axis=1)
        vals = np.concatenate([-n[:, :1] * B1, -n[:, 1:] * B1, np.full((K, 1), self.vmin)], axis=1)
        return Linearization(ids, self.vmin * T - sp, np.repeat(np.arange(K), 2 * p + 1), cols.ravel(), vals.ravel())

    def describe(self, v, row_id, value):
        seg = self.tr.timeline.segments[self.g[row_id]]
        return f"min speed: {seg.robot} slower than min_speed {self.vmin:g} m/s during {seg.name} (tau = {self.tau[self.q[row_id]]:.2f})"
