"""Conditions that tie consecutive segments of one robot together in physical time."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ntgdsl.terms.base import Linearization, Term


class _BoundaryTerm(Term):
    """Rows on z'_g(1) (last derivative control point) and z'_h(0) (first) of consecutive segments g, h."""

    screened: ClassVar[bool] = False

    def __init__(self, tr, robot_index: int) -> None:
        super().__init__(tr)
        gids = list(tr.timeline.robot_segments[robot_index])
        self.pairs = list(zip(gids[:-1], gids[1:]))
        D = tr.basis.derivative_control_map(1).toarray()
        self.d_last, self.d_first = D[-1], D[0]
        self.nz_last, self.nz_first = np.flatnonzero(D[-1]), np.flatnonzero(D[0])
        Tref = tr.reference_durations
        # per pair sqrt(T_g T_h) [s] of the initial guess: rows scale like v T_g T_h (velocity) or
        # (v T)^2 (heading), and dividing by it expresses them as a position mismatch [m]
        self.t_ref = np.array([np.sqrt(Tref[g] * Tref[h]) for g, h in self.pairs])
        self.v_ref = float(tr.speed[robot_index])

    def _ends(self, v):
        C = self.tr.layout.coefficients(v)
        T = v[self.tr.layout.T_slice]
        out = []
        for g, h in self.pairs:
            out.append((C[g] @ self.d_last, C[h] @ self.d_first, T[g], T[h]))
        return out

    rows_per_pair: ClassVar[int]
    what: ClassVar[str]

    def _cols(self, g, h):
        L = self.tr.layout
        return L.cols(g), L.cols(h)

    def _emit(self, out: tuple[list, list, list], r: int, col_g, col_h, w_g: float, w_h: float) -> None:
        """Append row r's entries w_g * d z'_g(1)/dC on col_g and w_h * d z'_h(0)/dC on col_h."""
        cs = list(col_g[self.nz_last]) + list(col_h[self.nz_first])
        vs = list(w_g * self.d_last[self.nz_last]) + list(w_h * self.d_first[self.nz_first])
        out[0].extend([r] * len(cs))
        out[1].extend(cs)
        out[2].extend(vs)

    def describe(self, v, row_id, value):
        g, h = self.pairs[int(row_id) // self.rows_per_pair]
        sg, sh = self.tr.timeline.segments[g], self.tr.timeline.segments[h]
        return f"{self.kind.replace('_', ' ')}: {sg.robot} {self.what} jumps between {sg.name} and {sh.name}"


class VelocityContinuityTerm(_BoundaryTerm):
    r"""``(z'_g(1) T_h - z'_h(0) T_g) / sqrt(T_g^ref T_h^ref) = 0`` per axis (two rows each: <= 0 and
    >= 0): a velocity jump times the segment time, in metres."""

    kind: ClassVar[str] = "velocity_continuity"
    rows_per_pair: ClassVar[int] = 4
    what: ClassVar[str] = "velocity"

    def values(self, v):
        vals = []
        for (a, b, Tg, Th), s in zip(self._ends(v), self.t_ref):
            e = (a * Th - b * Tg) / s
            vals += [e[0], -e[0], e[1], -e[1]]
        return np.arange(len(vals)), np.array(vals)

    def linearize(self, v, ids):
        ends = self._ends(v)
        allv = self.values(v)[1]
        out: tuple[list, list, list] = ([], [], [])
        for r, rid in enumerate(ids):
            k, rem = divmod(int(rid), 4)
            ax, neg = divmod(rem, 2)
            sign = -1.0 if neg else 1.0
            g, h = self.pairs[k]
            a, b, Tg, Th = ends[k]
            cg, ch = self._cols(g, h)
            xg, xh = (cg.x, ch.x) if ax == 0 else (cg.y, ch.y)
            sign = sign / self.t_ref[k]
            self._emit(out, r, xg, xh, sign * Th, -sign * Tg)
            out[0].extend([r, r])
            out[1].extend([ch.T, cg.T])
            out[2].extend([sign * a[ax], -sign * b[ax]])
        return Linearization(ids, allv[ids], np.array(out[0], int), np.array(out[1], int), np.array(out[2]))


class HeadingContinuityTerm(_BoundaryTerm):
    r"""Heading continuity of a unicycle: ``cross(z'_g(1), z'_h(0)) = 0`` (two rows) and ``-dot <= 0``,
    divided by ``v_max sqrt(T_g^ref T_h^ref)`` (~ |z'|): a heading jump times the distance flown, in metres."""

    kind: ClassVar[str] = "heading_continuity"
    rows_per_pair: ClassVar[int] = 3
    what: ClassVar[str] = "heading"

    def values(self, v):
        vals = []
        for (a, b, _, _), s in zip(self._ends(v), self.v_ref * self.t_ref):
            cr = (a[0] * b[1] - a[1] * b[0]) / s
            vals += [cr, -cr, -(a @ b) / s]
        return np.arange(len(vals)), np.array(vals)

    def linearize(self, v, ids):
        ends = self._ends(v)
        allv = self.values(v)[1]
        out: tuple[list, list, list] = ([], [], [])
        for r, rid in enumerate(ids):
            k, kind = divmod(int(rid), 3)
            g, h = self.pairs[k]
            a, b, _, _ = ends[k]
            cg, ch = self._cols(g, h)
            if kind < 2:
                s = 1.0 if kind == 0 else -1.0
                # d cross / d a = (b1, -b0), d cross / d b = (-a1, a0)
                ga, gb = s * np.array([b[1], -b[0]]), s * np.array([-a[1], a[0]])
            else:
                ga, gb = -b, -a
            ga, gb = ga / (self.v_ref * self.t_ref[k]), gb / (self.v_ref * self.t_ref[k])
            for axis, (colg, colh) in enumerate(((cg.x, ch.x), (cg.y, ch.y))):
                self._emit(out, r, colg, colh, ga[axis], gb[axis])
        return Linearization(ids, allv[ids], np.array(out[0], int), np.array(out[1], int), np.array(out[2]))
