"""Keep-out zones, for every robot at all times."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ntgdsl.terms.base import Linearization, Term


class KeepOutTerm(Term):
    r"""``R_z + kappa T_g - |p_g(tau_q) - z| <= 0`` at M samples tau_q of every segment g.

    Samples are T_g / (M - 1) apart in time and the robot moves at most at its speed
    bound v, so ``kappa = v / (2 (M - 1))`` makes the constraint hold *between*
    samples as well. The linearization is the half-plane tangent to the inflated
    circle through the current point's direction (a convex inner approximation).
    A parked robot sits at tau = 1 of its last segment, which is a sample.
    """

    kind: ClassVar[str] = "keep_out"

    def __init__(self, tr) -> None:
        super().__init__(tr)
        M = tr.mission.solver.samples_per_segment
        self.tau = np.linspace(0.0, 1.0, M)
        self.B = tr.basis.collocation(self.tau, 0).toarray()  # (M, p)
        zones = tr.mission.zones
        G = tr.timeline.n_segments
        # row id = ((g * M) + q) * Z + z
        g, q, z = np.meshgrid(np.arange(G), np.arange(M), np.arange(len(zones)), indexing="ij")
        self.g, self.q, self.z = g.ravel(), q.ravel(), z.ravel()
        self.center = np.array([zn.center for zn in zones]).reshape(-1, 2)
        # each robot keeps its own safety radius r_S from the zone boundary
        r_s = np.array([tr.mission.robots[s.robot_index].safety_radius for s in tr.timeline.segments])
        self.R = np.array([zn.radius for zn in zones])[self.z] + r_s[self.g]
        speed = tr.speed[[s.robot_index for s in tr.timeline.segments]] if G else np.zeros(0)
        self.kappa = speed / (2 * (M - 1))
        self.ids = np.arange(len(self.g))

    def _geom(self, v, ids):
        C = self.tr.layout.coefficients(v)
        g, q, z = self.g[ids], self.q[ids], self.z[ids]
        pos = np.einsum("kp,kap->ka", self.B[q], C[g])
        d = pos - self.center[z]
        dist = np.hypot(d[:, 0], d[:, 1])
        T = v[self.tr.layout.T_slice][g]
        val = self.R[ids] + self.kappa[g] * T - dist
        nrm = np.where(dist[:, None] > 1e-12, d / np.maximum(dist, 1e-12)[:, None], np.array([1.0, 0.0]))
        return g, q, val, nrm

    def values(self, v):
        if not len(self.ids):
            return self.ids, np.zeros(0)
        return self.ids, self._geom(v, self.ids)[2]

    def linearize(self, v, ids):
        g, q, val, nrm = self._geom(v, ids)
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        n = len(ids)
        base = g * 2 * p
        rows = np.repeat(np.arange(n), 2 * p + 1)
        cols = np.concatenate([base[:, None] + np.arange(2 * p)[None, :], (L.T_slice.start + g)[:, None]], axis=1)
        vals = np.concatenate([-nrm[:, :1] * self.B[q], -nrm[:, 1:] * self.B[q], self.kappa[g][:, None]], axis=1)
        return Linearization(ids, val, rows, cols.ravel(), vals.ravel())

    def describe(self, v, row_id, value):
        s = self.tr.timeline.segments[self.g[row_id]]
        zone = self.tr.mission.zones[self.z[row_id]]
        t0 = self.tr.timeline.boundaries(v[self.tr.layout.T_slice])[s.robot_index][s.index]
        t = t0 + self.tau[self.q[row_id]] * v[self.tr.layout.T_slice][s.gid]
        return (f"keep-out: {s.robot} enters zone '{zone.name}' during {s.name} at t = {t:.2f} s "
                f"({value:.3g} m inside its radius {zone.radius:g} m plus safety radius and sampling margin)")
