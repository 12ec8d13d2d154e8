"""Formation distances between member robots during a shared activity.

Members' formation segments start and end together (the temporal network enforces it), so
on those segments the relative position r(tau) = p_i(tau) - p_j(tau) compares the robots at
the same instant for every tau, whatever the durations:

* max distance: r is itself a B-spline on the same knots with control points
  R_k = C_i,k - C_j,k; every R_k inside a regular polygon inscribed in the circle of radius
  d_max (linear rows, built in :mod:`ntgdsl.transcription.transcription`) keeps r in the circle at every tau;
* min distance: ``d_min + max(delta, beta T) - |r(tau_k)| <= 0`` at fixed samples tau_k, with a
  margin that covers the motion between samples (:class:`FormationDistanceTerm`, the rows of
  :class:`SimultaneousDistanceTerm`); its half-plane linearization is a convex inner approximation.
"""

from __future__ import annotations

from itertools import combinations
from typing import NamedTuple

import numpy as np

from ntgdsl.mission import Formation, Mission
from ntgdsl.temporal.timeline import Timeline
from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.terms.base import Linearization, StepBox, Term
from ntgdsl.transcription.terms.pair_samples import PAIR_STRIDE, thin_to_peaks


def formation_segments(mission: Mission, timeline: Timeline, formation: Formation) -> list[list[int]]:
    """Per member robot, the segment gids the formation holds in (same order for every member)."""
    out = []
    for rn in formation.robots:
        ri = next(i for i, r in enumerate(mission.robots) if r.name == rn)
        gids = [
            g
            for g in timeline.robot_segments[ri]
            if timeline.segments[g].activity == formation.activity
            and formation.phase in ("both", timeline.segments[g].kind)
        ]
        out.append(gids)
    return out


def member_pairs(tr: Discretization, formation: Formation) -> list[tuple[int, int, int, int]]:
    """(robot i, robot j, segment of i, segment of j), i < j, for every two members on each formation segment."""
    segs = formation_segments(tr.mission, tr.timeline, formation)
    index = {r.name: i for i, r in enumerate(tr.mission.robots)}
    pairs = []
    for a, b in combinations(range(len(formation.robots)), 2):
        ri, rj = index[formation.robots[a]], index[formation.robots[b]]
        for gi, gj in zip(segs[a], segs[b], strict=True):
            pairs.append((ri, rj, gi, gj) if ri < rj else (rj, ri, gj, gi))
    return pairs


class _Together(NamedTuple):
    """Two robots' simultaneous segments and the samples of their distance rows."""

    ri: int  # robot i < robot j
    rj: int
    gi: int  # segment of robot i
    gj: int  # segment of robot j
    tau: np.ndarray  # samples
    B: np.ndarray  # (len(tau), p) basis rows there
    beta: float  # [m/s] margin per second of the segment's duration
    delta: float  # [m] the absolute-time grid's margin, the least one


class SimultaneousDistanceTerm(Term):
    r"""A distance bound between two robots on segments that share their timing, at common tau.

    Two segments of different robots that start and end together (a formation's segments,
    :func:`member_pairs`) map tau to the same absolute time whatever the durations, so the bound is
    sampled at fixed tau_k, twice ``separation_rate`` per second of the segment's reference
    duration T_ref:

    .. math::

        \mathrm{sign}\,(d - |p_i(\tau_k) - p_j(\tau_k)|) + \max(\delta, \beta T) \le 0, \qquad
        \beta = (v_i + v_j)\,h / 2

    (h: the tau step). ``|p_i - p_j|`` changes at most at (v_i + v_j) T per unit tau, so a
    margin of beta T makes the bound hold between samples too; it is never below
    delta = (v_i + v_j) / (2 rate), the separation's own margin at its reference sampling. The rows
    depend on the two segments' coefficients and, through the margin, on T (linearly on either side
    of T = 2 T_ref). For a minimum distance the half-plane of the linearization is an inner
    approximation in the coefficients (for a range, as always for ``|r| <= R``, an outer one).
    """

    kind: str = "separation"

    def __init__(
        self,
        tr: Discretization,
        pairs: list[tuple[int, int, int, int]],
        distance: float,
        sign: float = 1.0,
        kind: str | None = None,
    ) -> None:
        super().__init__(tr)
        self.sign = sign
        # the rows' kind depends on the instance (separation, range or formation)
        self.kind = kind or ("separation" if sign > 0 else "communication_range")
        self.distance = distance
        rate = tr.mission.solver.separation_rate
        speed = tr.speed
        self.items: list[_Together] = []
        for ri, rj, gi, gj in pairs:
            K = max(2, int(np.ceil(2.0 * tr.reference_durations[gi] * rate))) + 1
            tau = np.linspace(0.0, 1.0, K)
            beta = (speed[ri] + speed[rj]) / (K - 1) / 2
            delta = (speed[ri] + speed[rj]) / rate / 2
            self.items.append(_Together(ri, rj, gi, gj, tau, tr.basis.collocation_dense(tau, 0), beta, delta))

    def margin(self, v: np.ndarray, q: int) -> tuple[float, float]:
        """Item q's sampling margin max(delta, beta T) [m] at v, and its derivative in T [m/s]."""
        it = self.items[q]
        bT = it.beta * float(v[self.tr.layout.T_slice.start + it.gi])
        return (bT, it.beta) if bT > it.delta else (it.delta, 0.0)

    def _diff(self, v: np.ndarray, q: int, k: np.ndarray | slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """p_i - p_j (K, 2) [m] at item q's samples k, and the basis rows there."""
        it = self.items[q]
        C = self.tr.layout.coefficients(v)
        Bk = it.B[k]
        return Bk @ (C[it.gi] - C[it.gj]).T, Bk

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ids, vals = [], []
        for q in range(len(self.items)):
            d, _ = self._diff(v, q)
            vals.append(self.sign * (self.distance - np.hypot(d[:, 0], d[:, 1])) + self.margin(v, q)[0])
            ids.append(q * PAIR_STRIDE + np.arange(len(d)))
        if not ids:
            return np.zeros(0, int), np.zeros(0)
        return np.concatenate(ids), np.concatenate(vals)

    def thin(self, ids: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Per pair of segments, the samples where the distance is locally smallest and their neighbours."""
        return thin_to_peaks(ids, values)

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        q_of, k_of = ids // PAIR_STRIDE, ids % PAIR_STRIDE
        value = np.empty(len(ids))
        rows, cols, vals = [], [], []
        for q in np.unique(q_of):
            sel = np.flatnonzero(q_of == q)
            gi, gj = self.items[q].gi, self.items[q].gj
            mq, dm = self.margin(v, int(q))
            d, Bk = self._diff(v, int(q), k_of[sel])
            dist = np.hypot(d[:, 0], d[:, 1])
            nrm = np.where(dist[:, None] > 1e-12, d / np.maximum(dist, 1e-12)[:, None], np.array([1.0, 0.0]))
            value[sel] = self.sign * (self.distance - dist) + mq
            alive = np.concatenate([Bk != 0, Bk != 0], axis=1)
            rr = np.broadcast_to(sel[:, None], alive.shape)
            for g, s in ((gi, -self.sign), (gj, self.sign)):  # d(c)/d(p_i) = -sign n, d(c)/d(p_j) = +sign n
                cc = np.broadcast_to(g * 2 * p + np.arange(2 * p), alive.shape)
                vv = s * np.concatenate([nrm[:, :1] * Bk, nrm[:, 1:] * Bk], axis=1)
                rows.append(rr[alive])
                cols.append(cc[alive])
                vals.append(vv[alive])
            if dm:  # the margin grows with T once beta T exceeds delta
                rows.append(sel)
                cols.append(np.full(len(sel), L.T_slice.start + gi))
                vals.append(np.full(len(sel), dm))
        if not rows:
            return Linearization(ids, value, np.zeros(0, int), np.zeros(0, int), np.zeros(0))
        return Linearization(ids, value, np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))

    def where(self, v: np.ndarray, row_id: int) -> tuple[str, str, float, float, float]:
        """(robot names, the two segments, time t [s], distance [m], sampling margin [m]) of a row."""
        q, k = divmod(int(row_id), PAIR_STRIDE)
        it = self.items[q]
        tl, T = self.tr.timeline, v[self.tr.layout.T_slice]
        t = float(tl.boundaries(T)[it.ri][tl.segments[it.gi].index] + it.tau[k] * T[it.gi])
        d, _ = self._diff(v, q, np.array([k]))
        names = " and ".join(self.tr.mission.robots[r].name for r in (it.ri, it.rj))
        a, b = tl.segments[it.gi], tl.segments[it.gj]
        segs = f"{a.robot} in {a.name}, {b.robot} in {b.name}"
        return names, segs, t, float(np.hypot(*d[0])), self.margin(v, q)[0]

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        names, segs, t, dist, margin = self.where(v, row_id)
        if self.sign > 0:
            return (
                f"separation: {names} at t = {t:.2f} s ({segs}, together): "
                f"distance {dist:.3g} m < {self.distance:g} m + {margin:.2g} m sampling margin"
            )
        return (
            f"communication range: {names} at t = {t:.2f} s ({segs}, together): "
            f"distance {dist:.3g} m > {self.distance:g} m - {margin:.2g} m sampling margin"
        )


class FormationDistanceTerm(SimultaneousDistanceTerm):
    r"""``d_min + margin - |p_i(tau_k) - p_j(tau_k)| <= 0`` for every two members on their formation segments.

    Rows [m]; see :class:`SimultaneousDistanceTerm` for the sampling and
    the margin.
    """

    kind: str = "formation"

    def __init__(self, tr: Discretization, formation: Formation) -> None:
        self.f = formation
        self.dmin = formation.min_distance if formation.min_distance is not None else tr.mission.mission.separation
        super().__init__(tr, member_pairs(tr, formation) if self.dmin > 0 else [], self.dmin, 1.0, kind="formation")

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        names, segs, t, dist, margin = self.where(v, row_id)
        return (
            f"formation '{self.f.name}': {names} at t = {t:.2f} s ({segs}): distance {dist:.3g} m "
            f"< min_distance {self.dmin:g} m + {margin:.2g} m sampling margin"
        )
