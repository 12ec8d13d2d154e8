"""Minimum separation and maximum communication range between every pair of robots."""

from __future__ import annotations

from itertools import combinations
from typing import ClassVar, NamedTuple

import numpy as np

from ntgdsl.terms.base import Linearization, Term

_BIG = 10_000_000  # row id = pair * _BIG + grid index


def thin_to_peaks(ids: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Of rows ``pair * _BIG + k`` (k: sample index), those where c is locally largest along k, and their
    two neighbours: consecutive rows at 20 Hz are nearly parallel, and a QP full of near-duplicate rows
    is degenerate (first-order solvers slow down by 10x and more)."""
    if len(ids) < 3:
        return ids
    if np.any(np.diff(ids) <= 0):  # screened ids of values() are increasing already
        order = np.argsort(ids)
        ids, values = ids[order], values[order]
    pair, k = ids // _BIG, ids % _BIG
    same_prev = np.r_[False, (pair[1:] == pair[:-1]) & (k[1:] == k[:-1] + 1)]
    same_next = np.r_[same_prev[1:], False]
    prev_v = np.r_[-np.inf, values[:-1]]
    next_v = np.r_[values[1:], -np.inf]
    # ties within rounding count as peaks, so a plateau (robots at rest) is kept whole whichever
    # way the positions were rounded: the row set must not depend on 1e-12 m of noise
    tol = 1e-9 * (1.0 + np.abs(values))
    peak = (~same_prev | (values >= prev_v - tol)) & (~same_next | (values >= next_v - tol))
    keep = peak.copy()
    keep[1:] |= peak[:-1] & same_prev[1:]
    keep[:-1] |= peak[1:] & same_next[:-1]
    return ids[keep]


class SeparationTerm(Term):
    r"""``d + delta - |p_i(t_k) - p_j(t_k)| <= 0`` on the absolute-time grid t_k = k dt.

    With ``sign = -1`` the term is the communication range ``|p_i - p_j| - (R - delta) <= 0``.

    The grid covers [0, horizon(v)]; a robot that has finished stays at its last
    position. Which segment and tau a grid time falls in depends on the durations,
    so the Jacobian has entries for the segment's coefficients *and* for every
    duration before it (t_k fixed, tau = (t_k - t_start) / T). Any time is within
    dt / 2 of a grid time and the distance changes at most at the sum of the two
    speed bounds, so the margin ``delta = (v_i + v_j) dt / 2`` makes the constraint
    hold between samples too.
    """

    kind: ClassVar[str] = "separation"

    def __init__(self, tr, distance: float, sign: float = 1.0) -> None:
        super().__init__(tr)
        self.sign = sign
        self.kind = "separation" if sign > 0 else "communication_range"
        self.dt = 1.0 / tr.mission.solver.separation_rate
        self.pairs = list(combinations(range(len(tr.mission.robots)), 2))
        sp = tr.speed
        self.delta = np.array([(sp[i] + sp[j]) * self.dt / 2 for i, j in self.pairs])
        self.distance = distance
        self._cache = None
        self._pi = np.array([i for i, _ in self.pairs], dtype=int)
        self._pj = np.array([j for _, j in self.pairs], dtype=int)

    def _horizon(self, v) -> float:
        T = v[self.tr.layout.T_slice]
        return max((float(T[list(g)].sum()) for g in self.tr.timeline.robot_segments), default=0.0)

    def _grid(self, v):
        K = int(np.floor(self._horizon(v) / self.dt)) + 2  # last grid time is past the horizon (all parked)
        return np.arange(K) * self.dt

    def weights(self, v, ids):
        """1, except the grid time past the horizon: (H - t_{K-2}) / dt, so the merit is continuous in H."""
        H = self._horizon(v)
        K = int(np.floor(H / self.dt)) + 2
        w = np.ones(len(ids))
        last = (ids % _BIG) == K - 1
        w[last] = (H - (K - 2) * self.dt) / self.dt
        return w

    def _bound(self):
        return self.distance + self.sign * self.delta  # per pair: d + delta, or R - delta

    def _at(self, v, K: int) -> list[dict]:
        """Every robot's :meth:`Transcription.positions` on the grid k dt, k < K (cached for the last v)."""
        c = self._cache
        if c is not None and c[1] >= K and np.array_equal(c[0], v):
            return c[2]
        t = np.arange(K) * self.dt
        info = self.tr.positions_all(v, t)
        self._cache = (v.copy(), K, info)
        return info

    def values(self, v):
        t = self._grid(v)
        if not self.pairs:
            return np.zeros(0, int), np.zeros(0)
        pos = np.stack([info["p"] for info in self._at(v, len(t))])  # (robots, K, 2)
        d = pos[self._pi] - pos[self._pj]  # (pairs, K, 2), all pairs at once
        dist = np.hypot(d[..., 0], d[..., 1])
        vals = self.sign * (self._bound()[:, None] - dist)
        ids = np.arange(len(self.pairs))[:, None] * _BIG + np.arange(len(t))[None, :]
        return ids.ravel(), vals.ravel()

    def thin(self, ids, values):
        """Per pair, the grid times where the distance is locally smallest and their neighbours
        (:func:`thin_to_peaks`)."""
        return thin_to_peaks(ids, values)

    def linearize(self, v, ids):
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        ids = np.asarray(ids, dtype=int)
        pair_of, k_of = ids // _BIG, ids % _BIG
        n = len(ids)
        if not n:
            return Linearization(ids, np.zeros(0), np.zeros(0, int), np.zeros(0, int), np.zeros(0))
        grid = self._at(v, max(len(self._grid(v)), int(k_of.max()) + 1))
        # every robot's samples stacked (robots, K, ...), its durations padded to the longest schedule
        P, DP = (np.stack([g[key] for g in grid]) for key in ("p", "dp"))
        SEG, LOC, TAU, PARK = (np.stack([g[key] for g in grid]) for key in ("seg", "local", "tau", "parked"))
        nl = np.array([len(g["gids"]) for g in grid])
        GID = np.zeros((len(grid), nl.max()), dtype=int)
        for r, g in enumerate(grid):
            GID[r, : nl[r]] = g["gids"]
        ri, rj = self._pi[pair_of], self._pj[pair_of]
        d = P[ri, k_of] - P[rj, k_of]
        dist = np.hypot(d[:, 0], d[:, 1])
        nrm = np.where(dist[:, None] > 1e-12, d / np.maximum(dist, 1e-12)[:, None], np.array([1.0, 0.0]))
        value = self.sign * (self._bound()[pair_of] - dist)
        T = v[L.T_slice]
        lidx = np.arange(nl.max())[None, :]
        rows, cols, vals = [], [], []
        # d(c)/d(p_i) = -sign * n,  d(c)/d(p_j) = +sign * n
        for ro, s in ((ri, -self.sign), (rj, self.sign)):
            seg, loc, tau, parked = SEG[ro, k_of], LOC[ro, k_of], TAU[ro, k_of], PARK[ro, k_of]
            B0 = self.tr.basis.collocation_dense(tau, 0)
            c_cols = (seg * 2 * p)[:, None] + np.arange(2 * p)[None, :]
            c_vals = s * np.concatenate([nrm[:, :1] * B0, nrm[:, 1:] * B0], axis=1)
            # durations of this robot: l < local -> -dp/T, l == local -> -tau dp/T, later -> 0
            ndp = np.einsum("ka,ka->k", nrm, DP[ro, k_of]) / T[seg]  # n . dp / T
            coef = np.where(lidx < loc[:, None], -1.0, np.where(lidx == loc[:, None], -tau[:, None], 0.0))
            t_vals = s * coef * ndp[:, None]
            t_cols = L.T_slice.start + GID[ro]
            # only the k basis functions alive at tau carry entries; durations up to the segment (none parked)
            t_keep = (lidx <= loc[:, None]) & (lidx < nl[ro][:, None]) & ~parked[:, None]
            keep = np.concatenate([B0 != 0, B0 != 0, t_keep], axis=1)
            rr = np.broadcast_to(np.arange(n)[:, None], keep.shape)
            rows.append(rr[keep])
            cols.append(np.concatenate([c_cols, t_cols], axis=1)[keep])
            vals.append(np.concatenate([c_vals, t_vals], axis=1)[keep])
        return Linearization(ids, value, np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))

    def describe(self, v, row_id, value):
        pk, k = divmod(int(row_id), _BIG)
        i, j = self.pairs[pk]
        t = k * self.dt
        names = [self.tr.mission.robots[r].name for r in (i, j)]
        where = []
        for r in (i, j):
            info = self.tr.positions(v, r, np.array([t]))
            s = self.tr.timeline.segments[int(info["seg"][0])]
            where.append(f"{s.robot} {'parked after ' if info['parked'][0] else 'in '}{s.name}")
        dist = self.distance + self.sign * self.delta[pk] - self.sign * value
        if self.sign > 0:
            return (f"separation: {names[0]} and {names[1]} at t = {t:.2f} s ({', '.join(where)}): "
                    f"distance {dist:.3g} m < {self.distance:g} m + {self.delta[pk]:.2g} m sampling margin")
        return (f"communication range: {names[0]} and {names[1]} at t = {t:.2f} s ({', '.join(where)}): "
                f"distance {dist:.3g} m > {self.distance:g} m - {self.delta[pk]:.2g} m sampling margin")


def simultaneous_segments(tr) -> list[tuple[int, int, int, int]]:
    """(robot i, robot j, segment of i, segment of j), i < j, for every two segments of different robots
    whose starts and ends the temporal network makes equal (``equals`` relations, formations)."""
    D, segs = tr.network.distance, tr.timeline.segments
    if not segs:
        return []
    S = np.array([s.start_node for s in segs])
    E = np.array([s.end_node for s in segs])
    robot = np.array([s.robot_index for s in segs])
    same = np.ones((len(segs), len(segs)), bool)
    for N in (S, E):  # d(a, b) = 0 = d(b, a): the two time points coincide in every schedule
        Dn = np.abs(D[np.ix_(N, N)])
        same &= (Dn <= 1e-9) & (Dn.T <= 1e-9)
    gi, gj = np.nonzero(same & (robot[:, None] < robot[None, :]))
    return [(int(robot[a]), int(robot[b]), int(a), int(b)) for a, b in zip(gi, gj)]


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

    Two segments of different robots that start and end together (:func:`simultaneous_segments`)
    map tau to the same absolute time whatever the durations, so the bound is sampled at fixed
    tau_k, twice ``separation_rate`` per second of the segment's reference duration T_ref:

    .. math::

        \mathrm{sign}\,(d - |p_i(\tau_k) - p_j(\tau_k)|) + \max(\delta, \beta T) \le 0, \qquad
        \beta = (v_i + v_j)\,h / 2

    (h: the tau step). ``|p_i - p_j|`` changes at most at (v_i + v_j) T per unit tau, so a
    margin of beta T makes the bound hold between samples too; it is never below the
    absolute-time grid's delta = (v_i + v_j) / (2 rate) (and equals it up to T = 2 T_ref), so
    on simultaneous segments these rows, not the absolute-time ones, are the binding ones. They
    depend on the two segments' coefficients and, through the margin, on T (linearly on either side
    of T = 2 T_ref). For a minimum distance the half-plane of the linearization is an inner
    approximation in the coefficients (for a range, as always for ``|r| <= R``, an outer one), and
    a change of durations does not move the samples: absolute-time rows (:class:`SeparationTerm`)
    slide through the segments as durations change and, linearized, let large steps collide (two
    robots that strike one target together).
    """

    kind: ClassVar[str] = "separation"

    def __init__(self, tr, pairs: list[tuple[int, int, int, int]], distance: float, sign: float = 1.0,
                 kind: str | None = None) -> None:
        super().__init__(tr)
        self.sign = sign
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

    def margin(self, v, q: int) -> tuple[float, float]:
        """Item q's sampling margin max(delta, beta T) [m] at v, and its derivative in T [m/s]."""
        it = self.items[q]
        bT = it.beta * float(v[self.tr.layout.T_slice.start + it.gi])
        return (bT, it.beta) if bT > it.delta else (it.delta, 0.0)

    def _diff(self, v, q: int, k=slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """p_i - p_j (K, 2) [m] at item q's samples k, and the basis rows there."""
        it = self.items[q]
        C = self.tr.layout.coefficients(v)
        Bk = it.B[k]
        return Bk @ (C[it.gi] - C[it.gj]).T, Bk

    def values(self, v):
        ids, vals = [], []
        for q in range(len(self.items)):
            d, _ = self._diff(v, q)
            vals.append(self.sign * (self.distance - np.hypot(d[:, 0], d[:, 1])) + self.margin(v, q)[0])
            ids.append(q * _BIG + np.arange(len(d)))
        if not ids:
            return np.zeros(0, int), np.zeros(0)
        return np.concatenate(ids), np.concatenate(vals)

    def thin(self, ids, values):
        """Per pair of segments, the samples where the distance is locally smallest and their neighbours."""
        return thin_to_peaks(ids, values)

    def linearize(self, v, ids):
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        q_of, k_of = ids // _BIG, ids % _BIG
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

    def where(self, v, row_id: int) -> tuple[str, str, float, float, float]:
        """(robot names, the two segments, time t [s], distance [m], sampling margin [m]) of a row."""
        q, k = divmod(int(row_id), _BIG)
        it = self.items[q]
        tl, T = self.tr.timeline, v[self.tr.layout.T_slice]
        t = float(tl.boundaries(T)[it.ri][tl.segments[it.gi].index] + it.tau[k] * T[it.gi])
        d, _ = self._diff(v, q, np.array([k]))
        names = " and ".join(self.tr.mission.robots[r].name for r in (it.ri, it.rj))
        a, b = tl.segments[it.gi], tl.segments[it.gj]
        segs = f"{a.robot} in {a.name}, {b.robot} in {b.name}"
        return names, segs, t, float(np.hypot(*d[0])), self.margin(v, q)[0]

    def describe(self, v, row_id, value):
        names, segs, t, dist, margin = self.where(v, row_id)
        if self.sign > 0:
            return (f"separation: {names} at t = {t:.2f} s ({segs}, together): "
                    f"distance {dist:.3g} m < {self.distance:g} m + {margin:.2g} m sampling margin")
        return (f"communication range: {names} at t = {t:.2f} s ({segs}, together): "
                f"distance {dist:.3g} m > {self.distance:g} m - {margin:.2g} m sampling margin")
