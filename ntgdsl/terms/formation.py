"""Formation distances between member robots during a shared activity."""

from __future__ import annotations

from itertools import combinations
from typing import ClassVar

import numpy as np

from ntgdsl.terms.base import Linearization, Term


def formation_segments(tr, formation) -> list[list[int]]:
    """Per member robot, the segment gids the formation holds in (same order for every member)."""
    out = []
    for rn in formation.robots:
        ri = next(i for i, r in enumerate(tr.mission.robots) if r.name == rn)
        gids = [g for g in tr.timeline.robot_segments[ri]
                if tr.timeline.segments[g].activity == formation.activity
                and formation.phase in ("both", tr.timeline.segments[g].kind)]
        out.append(gids)
    return out


class FormationDistanceTerm(Term):
    r"""``d_min + kappa T - |p_i - p_j| <= 0`` and ``|p_i - p_j| - d_max + kappa T <= 0`` at samples.

    Members' formation segments start and end together (temporal network), so equal tau is equal
    time. ``kappa = (v_i + v_j) / (2 (M - 1))`` covers the time between samples.
    """

    kind: ClassVar[str] = "formation"

    def __init__(self, tr, formation) -> None:
        super().__init__(tr)
        self.f = formation
        M = tr.mission.solver.samples_per_segment
        self.tau = np.linspace(0.0, 1.0, M)
        self.B = tr.basis.collocation(self.tau, 0).toarray()
        segs = formation_segments(tr, formation)
        idx = {r.name: i for i, r in enumerate(tr.mission.robots)}
        dmin = formation.min_distance if formation.min_distance is not None else tr.mission.mission.separation
        rows = []  # (g_i, g_j, q, sign, bound, kappa)
        for a, b in combinations(range(len(formation.robots)), 2):
            vi, vj = tr.speed[idx[formation.robots[a]]], tr.speed[idx[formation.robots[b]]]
            kappa = (vi + vj) / (2 * (M - 1))
            for gi, gj in zip(segs[a], segs[b]):
                for q in range(M):
                    if dmin > 0:
                        rows.append((gi, gj, q, 1.0, dmin, kappa))
                    if formation.max_distance is not None:
                        rows.append((gi, gj, q, -1.0, formation.max_distance, kappa))
        arr = np.array(rows, dtype=float).reshape(-1, 6)
        self.gi, self.gj, self.q = arr[:, 0].astype(int), arr[:, 1].astype(int), arr[:, 2].astype(int)
        self.sign, self.bound, self.kappa = arr[:, 3], arr[:, 4], arr[:, 5]
        self.ids = np.arange(len(arr))

    def _geom(self, v, ids):
        C = self.tr.layout.coefficients(v)
        B = self.B[self.q[ids]]
        pi = np.einsum("kp,kap->ka", B, C[self.gi[ids]])
        pj = np.einsum("kp,kap->ka", B, C[self.gj[ids]])
        d = pi - pj
        dist = np.hypot(d[:, 0], d[:, 1])
        T = v[self.tr.layout.T_slice][self.gi[ids]]
        s = self.sign[ids]
        val = s * (self.bound[ids] - dist) + self.kappa[ids] * T
        nrm = np.where(dist[:, None] > 1e-12, d / np.maximum(dist, 1e-12)[:, None], np.array([1.0, 0.0]))
        return B, val, nrm, s

    def values(self, v):
        if not len(self.ids):
            return self.ids, np.zeros(0)
        return self.ids, self._geom(v, self.ids)[1]

    def linearize(self, v, ids):
        B, val, nrm, s = self._geom(v, ids)
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        K = len(ids)
        rows, cols, vals = [], [], []
        for g, sg in ((self.gi[ids], -1.0), (self.gj[ids], 1.0)):
            base = g * 2 * p
            cols.append(np.concatenate([base[:, None] + np.arange(2 * p)[None, :]], axis=1).ravel())
            vals.append((sg * s[:, None] * np.concatenate([nrm[:, :1] * B, nrm[:, 1:] * B], axis=1)).ravel())
            rows.append(np.repeat(np.arange(K), 2 * p))
        rows.append(np.arange(K)); cols.append(L.T_slice.start + self.gi[ids]); vals.append(self.kappa[ids])
        return Linearization(ids, val, np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))

    def describe(self, v, row_id, value):
        si, sj = self.tr.timeline.segments[self.gi[row_id]], self.tr.timeline.segments[self.gj[row_id]]
        what = "closer than min_distance" if self.sign[row_id] > 0 else "farther than max_distance"
        return (f"formation '{self.f.name}': {si.robot} and {sj.robot} {what} {self.bound[row_id]:g} m "
                f"during {si.name} (tau = {self.tau[self.q[row_id]]:.2f}, by {value:.3g} m)")
