"""Formation distances between member robots during a shared activity.

Members' formation segments start and end together (the temporal network enforces it), so
on those segments the relative position r(tau) = p_i(tau) - p_j(tau) is itself a B-spline on
the same knots, with control points R_k = C_i,k - C_j,k. Both bounds are imposed on those
control points, so they hold at every tau by the convex-hull property:

* max distance: every R_k inside a regular polygon inscribed in the circle of radius d_max
  (linear rows, built in :mod:`ntgdsl.transcription`);
* min distance: on each knot interval, the hull of that interval's control points lies in
  the half-plane ``n . r >= d_min`` whose normal n is the direction of their mean (rows of
  :class:`FormationDistanceTerm`); the disc of radius d_min lies outside it.
"""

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


def interval_supports(basis) -> list[np.ndarray]:
    """Indices of the control points whose basis functions live on each knot interval."""
    mids = (np.arange(basis.intervals) + 0.5) / basis.intervals
    B = basis.collocation(mids).toarray()
    return [np.flatnonzero(B[j]) for j in range(basis.intervals)]


class FormationDistanceTerm(Term):
    r"""``d_min - n_j . R_k <= 0`` for every knot interval j and control point k on it.

    ``n_j = m_j / |m_j|`` with ``m_j`` the mean of interval j's relative control points, a
    smooth function of the coefficients wherever ``m_j != 0``. Rows [m].
    """

    kind: ClassVar[str] = "formation"

    def __init__(self, tr, formation) -> None:
        super().__init__(tr)
        self.f = formation
        segs = formation_segments(tr, formation)
        self.dmin = formation.min_distance if formation.min_distance is not None else tr.mission.mission.separation
        sup = interval_supports(tr.basis)
        rows = []  # (g_i, g_j, interval, k)
        self.names = []
        if self.dmin > 0:
            for a, b in combinations(range(len(formation.robots)), 2):
                for gi, gj in zip(segs[a], segs[b]):
                    for j, ks in enumerate(sup):
                        for k in ks:
                            rows.append((gi, gj, j, k))
        arr = np.array(rows, dtype=int).reshape(-1, 4)
        self.gi, self.gj, self.j, self.k = arr.T
        self.sup = sup
        self.sup_arr = np.array(sup, dtype=int)  # (l, order): a clamped B-spline has k functions per interval
        self.ids = np.arange(len(arr))

    def _geom(self, v, ids):
        C = self.tr.layout.coefficients(v)
        R = C[self.gi[ids]] - C[self.gj[ids]]  # (K, 2, p)
        Rk = R[np.arange(len(ids)), :, self.k[ids]]  # (K, 2)
        S = self.sup_arr[self.j[ids]]  # (K, order): the control points alive on each row's interval
        m = np.take_along_axis(R, S[:, None, :], axis=2).mean(axis=2)  # (K, 2)
        mn = np.hypot(m[:, 0], m[:, 1])
        n = np.where(mn[:, None] > 1e-12, m / np.maximum(mn, 1e-12)[:, None], np.array([1.0, 0.0]))
        val = self.dmin - np.einsum("ka,ka->k", n, Rk)
        return Rk, S, mn, n, val

    def values(self, v):
        if not len(self.ids):
            return self.ids, np.zeros(0)
        return self.ids, self._geom(v, self.ids)[4]

    def linearize(self, v, ids):
        ids = np.asarray(ids, dtype=int)
        Rk, S, mn, n, val = self._geom(v, ids)
        p = self.tr.basis.n_coefficients
        # d(n.R_k)/dR_k = n ;  d(n.R_k)/dR_l (l on the interval) += (I - n n^T) R_k / (K |m|)
        proj = Rk - np.einsum("ka,ka->k", n, Rk)[:, None] * n  # (I - n n^T) R_k
        g_mean = proj / (S.shape[1] * np.maximum(mn, 1e-12))[:, None]
        grad = g_mean[:, None, :] + (S == self.k[ids][:, None])[:, :, None] * n[:, None, :]  # (K, order, 2)
        axes = np.arange(2)[None, None, :]
        # value = dmin - n.R_k with R_l = C_i,l - C_j,l: -grad on robot i's coefficients, +grad on robot j's
        col_i = self.gi[ids][:, None, None] * 2 * p + axes * p + S[:, :, None]
        col_j = self.gj[ids][:, None, None] * 2 * p + axes * p + S[:, :, None]
        rows = np.broadcast_to(np.arange(len(ids))[:, None, None], grad.shape)
        return Linearization(ids, val, np.concatenate([rows.ravel(), rows.ravel()]),
                             np.concatenate([col_i.ravel(), col_j.ravel()]), np.concatenate([-grad.ravel(), grad.ravel()]))

    def describe(self, v, row_id, value):
        si, sj = self.tr.timeline.segments[self.gi[row_id]], self.tr.timeline.segments[self.gj[row_id]]
        j = self.j[row_id]
        return (f"formation '{self.f.name}': {si.robot} and {sj.robot} may come closer than min_distance "
                f"{self.dmin:g} m during {si.name} (knot interval {j}, by {value:.3g} m)")
