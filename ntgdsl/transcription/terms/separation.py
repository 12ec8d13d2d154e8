"""Minimum separation and maximum communication range between every pair of robots."""

from __future__ import annotations

from itertools import combinations

import numpy as np

from ntgdsl.sqp.problem import StepBox
from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.terms.base import REFINE, Linearization, Term, duration_step
from ntgdsl.transcription.terms.pair_rows import pair_rows
from ntgdsl.transcription.terms.pair_samples import (
    PAIR_STRIDE,
    all_samples,
    parked_count,
    parked_offsets,
    thin_to_peaks,
)


class SeparationTerm(Term):
    r"""``d + margin - |p_i(t) - p_j(t)| <= 0`` at the sample times of one robot of each pair.

    With ``sign = -1`` the term is the communication range ``|p_i - p_j| - (R - margin) <= 0``.

    Each pair is sampled on the fixed tau grid
    (:func:`~ntgdsl.transcription.terms.pair_samples.all_samples`) of its *primary* robot p,
    the one whose schedule is longer at the reference durations: a sample of p's segment g is at
    ``t = s_g + tau T_g``, and the other robot q is evaluated where it is at t (its segment and tau
    there, or its final position once it has finished). Once p has finished, rows continue at
    ``H_p + parked_offsets(m)`` while q still moves (their count changes with the durations: the
    last one's merit weight is the fraction of its gap it covers, so the merit stays continuous).

    The margin covers the motion between samples: the distance changes at most at v_p + v_q (v_q
    alone once p is parked), and any time is within half a gap of a sample. The grid is refined
    next to t = 0 and to p's end, where positions are fixed: starts 5.5 m apart with a separation
    of 5 m are feasible (a regular 20 Hz grid would demand 5 + 0.7 m there). Samples at fixed tau
    move with the durations, so no fixed row slides through segments as durations change, and
    :meth:`linearize` models the time dependence through the clocks of the two samples.
    """

    kind: str = "separation"

    dense_pairs = 6.0
    """Pairs per robot with rows in one QP above which it is dense (each coupled pair joins two robots' KKT blocks;
    32 robots crossing the centre: 386 pairs, a factorization 30x the uncoupled one's)."""
    chunk = 20_000
    """Rows whose geometry is computed at once (:meth:`_near_rows`): bounds the memory of the broad phase's rows."""
    couple_within = 2.0
    """In a dense QP, rows further from active than this [m for 100 m legs] are split robot by robot
    (:func:`~ntgdsl.transcription.terms.pair_rows.pair_rows`)."""

    def __init__(self, tr: Discretization, distance: float, sign: float = 1.0) -> None:
        super().__init__(tr)
        self.sign = sign
        self.kind = "separation" if sign > 0 else "communication_range"
        rate = tr.mission.solver.separation_rate
        self.dt = 1.0 / rate
        self.distance = distance
        self.pairs = list(combinations(range(len(tr.mission.robots)), 2))
        tl = tr.timeline
        # every robot's samples in one table; robot r's start at _offs[r]
        samples, self._offs = all_samples(tr, rate)
        self._seg, self._loc, self._tau, self._mseg, self._mcoef, self._mconst = samples
        H_ref = np.array([tr.reference_durations[list(g)].sum() for g in tl.robot_segments])
        # primary p and other robot q of each pair
        self._p = np.array([i if H_ref[i] >= H_ref[j] else j for i, j in self.pairs], dtype=int)
        self._q = np.array([j if H_ref[i] >= H_ref[j] else i for i, j in self.pairs], dtype=int)
        self._KA = np.diff(self._offs)[self._p].astype(int)  # fixed rows per pair
        # robots' segments: gid of (robot, local), count, and where each robot's run starts in the flat list
        self._nseg = np.array([len(g) for g in tl.robot_segments], dtype=int)
        self._first = np.cumsum(self._nseg) - self._nseg
        self._gids = np.concatenate([list(g) for g in tl.robot_segments]).astype(int)
        self._GID = np.zeros((len(self._nseg), max(self._nseg, default=1)), dtype=int)
        for r, g in enumerate(tl.robot_segments):
            self._GID[r, : len(g)] = g
        self._dmap = tr.basis.derivative_control_map(1).toarray()  # coefficients -> the velocity's, in tau
        self.far = self.screen_distance(np.inf) * 1.1
        """Rows below minus this [m] are left out of :meth:`values` (never violated, never screened in)."""
        self._cache: list[tuple[np.ndarray, float, np.ndarray, np.ndarray]] | None = None

    def screen_distance(self, radius: float) -> float:
        """2 m, widened by a quarter of the radius up to 10 m more (for 100 m legs; they scale with the
        mission's length): tighter than other terms' screens, since
        every pair with rows in the QP couples two robots in its factorization (32 crossing robots: 46 SQP
        iterations and 32 s with 5 m + radius / 2, 51 and 18 s with this)."""
        f = self.tr.length_scale / 100.0
        return 2.0 * f + min(0.25 * radius, 10.0 * f)

    # ------------------------------------------------------------------ geometry of rows
    def _horizons(self, T: np.ndarray) -> np.ndarray:
        return np.add.reduceat(T[self._gids], self._first) if len(self._gids) else np.zeros(0)

    def _row_counts(self, H: np.ndarray) -> np.ndarray:
        """Rows of each pair at the robots' horizons H [s]: the primary's samples, then parked rows while q moves."""
        return self._KA + parked_count(H[self._q] - H[self._p], self.dt)

    def _segment_starts(self, T: np.ndarray) -> np.ndarray:
        """Start time [s] of every segment (by gid) at durations T."""
        seg_T = T[self._gids]
        ends = np.cumsum(seg_T)
        start = np.empty(len(T))
        start[self._gids] = ends - seg_T - np.repeat(np.r_[0.0, ends[self._first[1:] - 1]], self._nseg)
        return start

    def _gaps(self, T: np.ndarray, idx: slice | np.ndarray = slice(None)) -> np.ndarray:
        """The sampling gap [s] of samples ``idx`` (of the table of every robot's samples) at durations T."""
        mseg = self._mseg[idx]
        return (self._mcoef[idx] * np.where(mseg >= 0, T[np.maximum(mseg, 0)], 0.0)).sum(axis=1) + self._mconst[idx]

    def _all_ids(self, v: np.ndarray, far: float) -> np.ndarray:
        """Ids of every row not known to be below -far [m] (the broad phase, :meth:`_near`), :attr:`chunk` rows of
        the near pairs at a time."""
        T = v[self.tr.layout.T_slice]
        H = self._horizons(T)
        counts = self._row_counts(H)
        near, dc = self._near(v, T, H, far)
        if near is None:
            pair = np.repeat(np.arange(len(self.pairs)), counts)
            return pair * PAIR_STRIDE + np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        pairs = np.flatnonzero(near.any(axis=1))
        # each row's time: a fixed sample of p (every robot's samples timed once), or p's end plus a parked offset
        seg_start = self._segment_starts(T)
        cell_s = np.clip(((seg_start[self._seg] + self._tau * T[self._seg]) / dc).astype(int), 0, near.shape[1] - 1)
        group = np.cumsum(counts[pairs]) // self.chunk
        out = [self._near_ids(pairs[group == g], counts, near, dc, H, cell_s) for g in np.unique(group)]
        return np.concatenate(out) if out else np.zeros(0, int)

    def _near_ids(
        self, pairs: np.ndarray, counts: np.ndarray, near: np.ndarray, dc: float, H: np.ndarray, cell_s: np.ndarray
    ) -> np.ndarray:
        """The rows of ``pairs`` in a near cell of theirs (:meth:`_all_ids`): ``counts`` rows per pair, ``near``
        (pairs, cells of dc [s]), horizons H [s], the cell of every robot's sample ``cell_s``."""
        counts = counts[pairs]
        pair = np.repeat(pairs, counts)
        k = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        p = self._p[pair]
        KA = self._KA[pair]
        fixed = k < KA
        t_parked = H[p] + parked_offsets(np.maximum(k - KA + 1, 0), self.dt)
        cell = np.where(
            fixed,
            cell_s[self._offs[p] + np.minimum(k, KA - 1)],
            np.clip((t_parked / dc).astype(int), 0, near.shape[1] - 1),
        )
        return (pair * PAIR_STRIDE + k)[near[pair, cell]]

    def _near(self, v: np.ndarray, T: np.ndarray, H: np.ndarray, far: float) -> tuple[np.ndarray | None, float]:
        """Broad phase: per pair and coarse time cell of length dc [s], whether a row there may be above
        -far. All robots on a coarse grid t_c = c dc; on [t_c, t_c+1] the distance is at least
        (D_c + D_c+1 - (v_p + v_q) dc) / 2 and at most (D_c + D_c+1 + (v_p + v_q) dc) / 2, with v_r the
        robot's speed bound, or its speed at v where v breaks it (each robot's largest velocity control
        point). None when every cell would be kept anyway."""
        if len(self.pairs) < 2:
            return None, 0.0
        dc = 10.0 * self.dt
        horizon = float(max(H.max(initial=0.0) + parked_offsets(np.array(REFINE + 1), self.dt), 0.0))
        tc = np.arange(int(np.ceil(horizon / dc)) + 2) * dc
        pos = np.stack([info["p"] for info in self.tr.positions_all(v, tc)])  # (robots, C, 2)
        d = pos[self._p] - pos[self._q]
        D = np.hypot(d[..., 0], d[..., 1])
        # each robot's speed at v, bounded by its velocity's control points (the speed bound unless v breaks it:
        # a start that the first QP has yet to put on its linear rows)
        vel = np.einsum("qp,gap->gaq", self._dmap, self.tr.layout.coefficients(v))
        seg_speed = np.hypot(vel[:, 0], vel[:, 1]).max(axis=1) / np.maximum(T, 1e-300)
        speed = np.maximum(self.tr.speed, np.maximum.reduceat(seg_speed[self._gids], self._first))
        vmove = (speed[self._p] + speed[self._q])[:, None]
        lo, hi = (D[:, :-1] + D[:, 1:] - vmove * dc) / 2, (D[:, :-1] + D[:, 1:] + vmove * dc) / 2
        vpq = (self.tr.speed[self._p] + self.tr.speed[self._q])[:, None]  # the rows' sampling margins use the bounds
        # the largest sampling margin of any row at these durations: half of v_p + v_q times the longest gap of
        # a fixed sample, or of v_q times a parked step (at most dt)
        margin = 0.5 * vpq * max(float(self._gaps(T).max(initial=0.0)), self.dt)
        if self.sign > 0:  # c = d + margin - dist > -far needs dist < d + margin + far
            return lo < self.distance + margin + far, dc
        return hi > self.distance - margin - far, dc  # range: c = dist - (R - margin) > -far

    def _geometry(self, v: np.ndarray, ids: np.ndarray) -> dict[str, np.ndarray]:
        """Everything about rows ``ids`` at v: both robots' segment, tau and position, the time, the margin."""
        tr, L = self.tr, self.tr.layout
        T = v[L.T_slice]
        pair, k = ids // PAIR_STRIDE, ids % PAIR_STRIDE
        p, q = self._p[pair], self._q[pair]
        fixed = k < self._KA[pair]
        m = k - self._KA[pair] + 1  # parked sample of p (<= 0 on fixed rows)
        seg_start = self._segment_starts(T)
        H = self._horizons(T)
        # the primary: a fixed sample, or its final position while parked
        idx = self._offs[p] + np.where(fixed, k, self._KA[pair] - 1)
        seg_p, loc_p, tau_p = self._seg[idx], self._loc[idx], self._tau[idx]
        t = np.where(fixed, seg_start[seg_p] + tau_p * T[seg_p], H[p] + parked_offsets(m, self.dt))
        # the other robot at time t: its segment by one search over all robots' shifted boundaries
        span = float(max(H.max(initial=0.0), t.max(initial=0.0))) + 1.0
        keys = np.repeat(np.arange(len(self._nseg)) * span, self._nseg) + seg_start[self._gids]
        loc_q = np.clip(np.searchsorted(keys, q * span + t, side="right") - 1 - self._first[q], 0, self._nseg[q] - 1)
        seg_q = self._gids[self._first[q] + loc_q]
        parked_q = t >= H[q]
        tau_q = np.minimum(np.maximum(np.where(parked_q, 1.0, (t - seg_start[seg_q]) / T[seg_q]), 0.0), 1.0)
        both, dboth = tr.basis.evaluate_pieces(
            tr.curve_pieces(v), np.concatenate([seg_p, seg_q]), np.concatenate([tau_p, tau_q])
        )
        pp, pq, dq = both[: len(ids)], both[len(ids) :], dboth[len(ids) :]
        speed = tr.speed
        vpq = speed[p] + speed[q]
        margin = np.where(
            fixed,
            0.5 * vpq * self._gaps(T, idx),
            0.5 * speed[q] * (parked_offsets(m + 1, self.dt) - parked_offsets(m, self.dt)),
        )
        return dict(
            pair=pair,
            p=p,
            q=q,
            fixed=fixed,
            idx=idx,
            seg_p=seg_p,
            loc_p=loc_p,
            tau_p=tau_p,
            t=t,
            seg_q=seg_q,
            loc_q=loc_q,
            tau_q=tau_q,
            parked_q=parked_q,
            d=pp - pq,
            uq=np.where(parked_q[:, None], 0.0, dq / T[seg_q][:, None]),
            margin=margin,
            vpq=vpq,
        )

    def _at(self, v: np.ndarray, far: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Ids of the rows not known to be below -far [m] (None: any the cache has at v, else :attr:`far`), and their
        values; the last two calls' are kept (the iterate's outlives a trial's: a rejected step ends at it)."""
        for c in self._cache or ():
            if np.array_equal(c[0], v) and (far is None or c[1] >= min(far, self.far)):
                return c[2], c[3]
        far = self.far if far is None else min(far, self.far)
        ids, values = self._near_rows(v, self._all_ids(v, far), far)
        self._cache = [(v.copy(), far, ids, values), *(self._cache or [])[:1]]
        return ids, values

    def _near_rows(self, v: np.ndarray, ids: np.ndarray, far: float) -> tuple[np.ndarray, np.ndarray]:
        """Of the broad phase's rows ``ids``, those above -far [m] at v and their values, the geometry computed
        :attr:`chunk` rows at a time and not kept (a QP's rows get theirs anew): the broad phase keeps every row of
        a coarse cell that may come near, which for robots that all cross one point is most rows of most pairs (a
        128-robot swap held 2.6 GB of geometry at once, nearly all of it for rows far from active)."""
        kept_ids, kept = [np.zeros(0, int)], [np.zeros(0)]
        for start in range(0, len(ids), self.chunk):
            part = ids[start : start + self.chunk]
            value = self._value(self._geometry(v, part))
            near = value > -far
            kept_ids.append(part[near])
            kept.append(value[near])
        return np.concatenate(kept_ids), np.concatenate(kept)

    def _value(self, geo: dict[str, np.ndarray]) -> np.ndarray:
        dist = np.hypot(geo["d"][:, 0], geo["d"][:, 1])
        return self.sign * (self.distance - dist) + geo["margin"]

    # ------------------------------------------------------------------ Term interface
    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.values_within(v, self.far)

    def has_rows(self, v: np.ndarray, ids: np.ndarray) -> np.ndarray:
        ids = np.asarray(ids, dtype=int)
        counts = self._row_counts(self._horizons(v[self.tr.layout.T_slice]))
        pair, k = ids // PAIR_STRIDE, ids % PAIR_STRIDE
        ok = (pair >= 0) & (pair < len(self.pairs))
        return ok & (k < counts[np.where(ok, pair, 0)] if len(self.pairs) else ok)

    def values_within(self, v: np.ndarray, within: float) -> tuple[np.ndarray, np.ndarray]:
        if not self.pairs:
            return np.zeros(0, int), np.zeros(0)
        return self._at(v, within)

    def weights(self, v: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """1, except the last parked row of a pair: the fraction of its gap it covers (0 past it), so the
        merit stays continuous as the horizons move."""
        ids = np.asarray(ids, dtype=int)
        pair, k = ids // PAIR_STRIDE, ids % PAIR_STRIDE
        m = k - self._KA[pair] + 1  # parked sample index, <= 0 for fixed rows
        H = self._horizons(v[self.tr.layout.T_slice])
        gap = H[self._q[pair]] - H[self._p[pair]]
        lo, hi = parked_offsets(m - 1, self.dt), parked_offsets(m, self.dt)
        return np.where(m <= 0, 1.0, np.clip((gap - lo) / np.maximum(hi - lo, 1e-300), 0.0, 1.0))

    def thin(self, ids: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Per pair, the samples where the distance is locally smallest and their neighbours
        (:func:`~ntgdsl.transcription.terms.pair_samples.thin_to_peaks`)."""
        return thin_to_peaks(ids, values)

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        r"""The QP's model of rows ``ids``: both robots at fixed tau, their clocks linear in T.

        At the iterate, a row puts the primary p at tau_a of its segment (time t) and q at tau_b of
        its own. After a step the two samples ``B(tau_a) C_p`` and ``B(tau_b) C_q`` are at the times
        ``t_a' = s_p + tau_a T_p`` and ``t_b' = s_q + tau_b T_q`` (``H_p + offset`` and ``H_q`` when
        parked), both linear in the durations and equal to t at the iterate. The row's own time is
        t_a'; q gets there from its sample by moving for ``dt = t_a' - t_b'``, at most at its speed
        bound v_q, at a velocity that differs from its velocity u_q at the iterate by at most eps.
        With n the unit direction at the iterate,

        .. math::

            c \le c(v) + \nabla_C c\,\Delta C + \nabla_T \mathrm{margin}\,\Delta T
              + \max(s_+\,\mathrm{dt},\; s_-\,\mathrm{dt}), \qquad
            s_\pm = \mathrm{clip}(\mathrm{sign}\; n \cdot u_q \pm \varepsilon,\; -v_q,\; v_q)

        — two QP rows per id where they differ (:attr:`Linearization.group`), one value at the
        iterate. ``eps = 2 v_q box.timing``: with timing 1 (or no box) the model uses the speed bound
        alone and, for a minimum distance, bounds the row from above for *every* step that keeps the
        speed bounds (a convex inner approximation in the coefficients and the durations): a large
        step cannot collide two robots whose crossing time it moved, which the exact derivative of
        the grid let happen. With timing 0 it is the exact first-order model, whose contacts do not
        resist changes of timing (the speed bound alone made them: a long tail). The SQP lowers the
        timing after good steps and raises it after a bad one. A parked q stays where it is: only
        ``v_q max(0, H_q' - t_a')`` counts, which is 0 at the iterate when q has been parked for g = t - H_q
        already: the second row starts ``v_q g`` below the first (its offset), so a row on a robot long at rest
        does not hold the clocks (with that branch at the row's value, every such row held both clocks to v_q
        metres per second of drift: 32 crossing robots, median 32 -> 23 SQP iterations, costs 0.1-1.4 % lower).
        In a dense QP, rows far from active are split robot by robot (:meth:`_split_rows`,
        :func:`~ntgdsl.transcription.terms.pair_rows.pair_rows`).
        """
        ids = np.asarray(ids, dtype=int)
        n = len(ids)
        if not n:
            return Linearization(ids, np.zeros(0), np.zeros(0, int), np.zeros(0, int), np.zeros(0))
        geo = self._geometry(v, ids)
        d = geo["d"]
        dist = np.hypot(d[:, 0], d[:, 1])
        nrm = np.where(dist[:, None] > 1e-12, d / np.maximum(dist, 1e-12)[:, None], np.array([1.0, 0.0]))
        value = self._value(geo)
        base = self._coefficient_entries(geo, nrm)
        clocks = self._clock_entries(geo)
        s_plus, s_minus = self._slopes(geo, nrm, box)
        # how long q has been parked at the row's time [s]: its end may move that much later before q moves there
        H = self._horizons(v[self.tr.layout.T_slice])
        idle = np.where(geo["parked_q"], np.maximum(geo["t"] - H[geo["q"]], 0.0), 0.0)
        has_B = self._second_rows(s_plus, s_minus, clocks, idle, box)
        split = self._split_rows(ids, value, box)
        share = self._shares(base, n, split, box)
        return pair_rows(ids, value, base, clocks, s_plus, s_minus, has_B, split, share, s_minus * idle)

    def _coefficient_entries(
        self, geo: dict[str, np.ndarray], nrm: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(row, column, value, is q's) of the entries every QP row of an id has: both robots' coefficients
        (d(c)/d(p_p) = -sign n, d(c)/d(p_q) = +sign n) and the sampling margin's durations."""
        L, p = self.tr.layout, self.tr.basis.n_coefficients
        n = len(nrm)
        T0 = L.T_slice.start
        rr, cc, vv = [], [], []
        B_pq = self.tr.basis.collocation_dense(np.concatenate([geo["tau_p"], geo["tau_q"]]), 0)
        for seg, B0, s in ((geo["seg_p"], B_pq[:n], -self.sign), (geo["seg_q"], B_pq[n:], self.sign)):
            cols = (seg * 2 * p)[:, None] + np.arange(2 * p)[None, :]
            vals = s * np.concatenate([nrm[:, :1] * B0, nrm[:, 1:] * B0], axis=1)
            alive = np.concatenate([B0 != 0, B0 != 0], axis=1)  # only the k basis functions alive at tau
            rr.append(np.nonzero(alive)[0])
            cc.append(cols[alive])
            vv.append(vals[alive])
        mseg, mcoef = self._mseg[geo["idx"]], self._mcoef[geo["idx"]]
        for side in (0, 1):  # the sampling margin of a fixed row grows with its gaps' durations
            on = geo["fixed"] & (mseg[:, side] >= 0)
            rr.append(np.flatnonzero(on))
            cc.append(T0 + mseg[on, side])
            vv.append((0.5 * geo["vpq"] * mcoef[:, side])[on])
        base_r = np.concatenate(rr)
        is_q = np.zeros(len(base_r), bool)  # the second block of entries: q's coefficients
        is_q[len(rr[0]) : len(rr[0]) + len(rr[1])] = True
        return base_r, np.concatenate(cc), np.concatenate(vv), is_q

    def _clock_entries(self, geo: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, column, value) of the gradient of dt = t_a' - t_b' on the durations: + p's clock (H_p when
        parked), - q's (H_q when parked)."""
        T0 = self.tr.layout.T_slice.start
        lidx = np.arange(self._GID.shape[1])[None, :]
        cr, ccol, cv = [], [], []
        for robot, loc, tau, sgn, full in (
            (geo["p"], geo["loc_p"], geo["tau_p"], 1.0, ~geo["fixed"]),
            (geo["q"], geo["loc_q"], geo["tau_q"], -1.0, geo["parked_q"]),
        ):
            loc_eff = np.where(full, self._nseg[robot] - 1, loc)
            tau_eff = np.where(full, 1.0, tau)
            coef = np.where(lidx < loc_eff[:, None], 1.0, np.where(lidx == loc_eff[:, None], tau_eff[:, None], 0.0))
            keep = coef != 0
            cr.append(np.nonzero(keep)[0])
            ccol.append(T0 + self._GID[robot][keep])
            cv.append(sgn * coef[keep])
        return np.concatenate(cr), np.concatenate(ccol), np.concatenate(cv)

    def _slopes(
        self, geo: dict[str, np.ndarray], nrm: np.ndarray, box: StepBox | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The slopes (s_+, s_-) of the rows on dt (row A, row B) under the box's timing allowance."""
        vq = self.tr.speed[geo["q"]]
        parked = geo["parked_q"]
        timing = 1.0 if box is None else box.timing
        centre = self.sign * np.einsum("ka,ka->k", nrm, geo["uq"])
        s_plus = np.where(parked, 0.0, np.minimum(centre + 2.0 * vq * timing, vq))
        s_minus = np.where(parked, -vq, np.maximum(centre - 2.0 * vq * timing, -vq))
        return s_plus, s_minus

    def _second_rows(
        self,
        s_plus: np.ndarray,
        s_minus: np.ndarray,
        clocks: tuple[np.ndarray, np.ndarray, np.ndarray],
        idle: np.ndarray,
        box: StepBox | None,
    ) -> np.ndarray:
        """Ids that get a second row (s_-): where the branches differ by more than a millimetre over the box
        (near-copies of rows make the QP degenerate), and, for a q parked for ``idle`` [s] at the row's time, where
        the box lets the clocks drift apart by more than that (else q is still parked after any step)."""
        cr, _, cv = clocks
        reach = np.zeros(len(idle))  # largest |dt| per second of duration step
        np.add.at(reach, cr, np.abs(cv))
        spread = (s_plus - s_minus) * reach
        tiny = 1e-5 * self.tr.length_scale  # 1 mm for 100 m legs
        durations = None if box is None else duration_step(self.tr, box)
        if durations is None or not np.isfinite(durations):
            return spread > 0.0
        return (spread > tiny / max(durations, 1e-300)) & (reach * durations > idle)

    def _shares(
        self,
        base: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        n: int,
        split: np.ndarray,
        box: StepBox | None,
    ) -> np.ndarray:
        """p's share theta of the clearance of each id: as the two robots moved along the line between them
        in the last step (0.5 without one, or where neither moved)."""
        share = np.full(n, 0.5)
        if split.any() and box is not None and box.last_step is not None:
            base_r, base_c, base_v, is_q = base
            T0 = self.tr.layout.T_slice.start
            moved = base_v * box.last_step[base_c] * (base_c < T0)
            mp = np.abs(np.bincount(base_r[~is_q], moved[~is_q], minlength=n))
            mq = np.abs(np.bincount(base_r[is_q], moved[is_q], minlength=n))
            share = np.where(mp + mq > 1e-9, np.clip(mp / np.maximum(mp + mq, 1e-300), 0.1, 0.9), 0.5)
        return share

    def _split_rows(self, ids: np.ndarray, value: np.ndarray, box: StepBox | None) -> np.ndarray:
        """Rows to split robot by robot: in a dense QP (:attr:`dense_pairs`), those further than :attr:`couple_within`
        from active (a split contact could not slide); none otherwise, nor without a box (polish, checker)."""
        if (
            box is None
            or len(ids) <= self.dense_pairs * len(self._nseg)
            or (len(np.unique(ids // PAIR_STRIDE)) <= self.dense_pairs * len(self._nseg))
        ):
            return np.zeros(len(ids), bool)
        return value < -self.couple_within * self.tr.length_scale / 100.0

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        ids = np.array([int(row_id)])
        geo = self._geometry(v, ids)
        i, j = self.pairs[int(geo["pair"][0])]
        names = [self.tr.mission.robots[r].name for r in (i, j)]
        t = float(geo["t"][0])
        where = []
        for r in (i, j):
            info = self.tr.positions(v, r, np.array([t]))
            s = self.tr.timeline.segments[int(info["seg"][0])]
            where.append(f"{s.robot} {'parked after ' if info['parked'][0] else 'in '}{s.name}")
        dist = float(np.hypot(*geo["d"][0]))
        margin = float(geo["margin"][0])
        if self.sign > 0:
            return (
                f"separation: {names[0]} and {names[1]} at t = {t:.2f} s ({', '.join(where)}): "
                f"distance {dist:.3g} m < {self.distance:g} m + {margin:.2g} m sampling margin"
            )
        return (
            f"communication range: {names[0]} and {names[1]} at t = {t:.2f} s ({', '.join(where)}): "
            f"distance {dist:.3g} m > {self.distance:g} m - {margin:.2g} m sampling margin"
        )
