"""Acceleration bound of a double integrator on the control points of z''."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.terms.base import Linearization, StepBox, Term, segment_time


class AccelerationTerm(Term):
    r"""``n_f . (D2 C_g)_i - a_max cos(pi/N) T_g^2 <= 0`` for every segment g of one robot.

    |z''(tau)| <= a_max T^2 is |d^2z/dt^2| <= a_max; imposing it on the control points of z''
    inside an inscribed N-gon makes it hold at every tau. The linearization replaces T^2 by
    its tangent, which lies below it, so the linearized row implies the true one (inner).
    Units: [m] per tau^2. ``max_accel`` [m/s^2] is given by the robot's model
    (:meth:`ntgdsl.transcription.dynamics.DoubleIntegrator.terms`).
    """

    kind: str = "acceleration"
    screened: ClassVar[bool] = False

    def __init__(self, tr: Discretization, robot_index: int, max_accel: float) -> None:
        super().__init__(tr)
        N = tr.mission.solver.region_facets
        D2 = tr.basis.derivative_control_map(2).toarray()  # (p-2, p)
        self.D2 = D2
        self.max_accel = float(max_accel)
        self.amax = self.max_accel * np.cos(np.pi / N)
        ang = 2 * np.pi * (np.arange(N) + 0.5) / N
        self.nrm = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        gids = np.asarray(tr.timeline.robot_segments[robot_index])
        g, i, f = (a.ravel() for a in np.meshgrid(gids, np.arange(D2.shape[0]), np.arange(N), indexing="ij"))
        self.g, self.i, self.f = g, i, f
        self.ids = np.arange(len(g))
        self.nzc = [np.flatnonzero(D2[r]) for r in range(D2.shape[0])]
        self.width = max(len(z) for z in self.nzc)

    def _acc(self, v: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        C = self.tr.layout.coefficients(v)
        a = np.einsum("kp,kap->ka", self.D2[self.i[ids]], C[self.g[ids]])  # (K, 2)
        T = v[self.tr.layout.T_slice][self.g[ids]]
        return a, T

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, T = self._acc(v, self.ids)
        n = self.nrm[self.f]
        return self.ids, np.einsum("ka,ka->k", n, a) - self.amax * T**2

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        a, T = self._acc(v, ids)
        n = self.nrm[self.f[ids]]
        val = np.einsum("ka,ka->k", n, a) - self.amax * T**2
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        g, i = self.g[ids], self.i[ids]
        K = len(ids)
        # full rows of D2 (p columns, mostly zero) keep the code simple; only nonzeros are emitted
        cols_x = g[:, None] * 2 * p + np.arange(p)[None, :]
        vals_x = n[:, :1] * self.D2[i]
        vals_y = n[:, 1:] * self.D2[i]
        mask = self.D2[i] != 0
        rows = np.concatenate(
            [np.repeat(np.arange(K), mask.sum(1)), np.repeat(np.arange(K), mask.sum(1)), np.arange(K)]
        )
        cols = np.concatenate([cols_x[mask], (cols_x + p)[mask], L.T_slice.start + g])
        vals = np.concatenate([vals_x[mask], vals_y[mask], -2 * self.amax * T])
        return Linearization(ids, val, rows, cols, vals)

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        s = self.tr.timeline.segments[self.g[row_id]]
        T = max(float(v[self.tr.layout.T_slice][s.gid]), 1e-12)
        # the row bounds one control point of z'', which shapes the curve around its Greville abscissa:
        # report the largest |a| within half a knot interval of it
        L = self.tr.basis.intervals
        c = float(self.tr.basis.derivative_greville(2)[self.i[row_id]])
        tau = np.linspace(max(c - 0.5 / L, 0.0), min(c + 0.5 / L, 1.0), 9)
        acc = self.tr.basis.collocation(tau, 2) @ self.tr.layout.coefficients(v)[s.gid].T / T**2  # (9, 2) [m/s^2]
        norm = np.hypot(acc[:, 0], acc[:, 1])
        k = int(np.argmax(norm))
        t = float(segment_time(self.tr, v, s.gid, tau[k]))
        head = f"acceleration: {s.robot} in {s.name} at t = {t:.2f} s: |a| = {norm[k]:.3g} m/s^2"
        over = f"over by {value / T**2:.3g} m/s^2"
        if norm[k] > self.max_accel:
            return f"{head} > max_accel {self.max_accel:g} m/s^2 (its conservative bound is {over})"
        return f"{head}, within max_accel {self.max_accel:g} m/s^2, but the bound's conservative form is {over}"
