"""Conditions that tie consecutive segments of one robot together in physical time."""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

import numpy as np

from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.terms.base import Linearization, StepBox, Term, segment_time


class _BoundaryTerm(Term):
    """Rows on z'_g(1) (last derivative control point) and z'_h(0) (first) of consecutive segments g, h.

    Values and Jacobians are computed for all pairs at once (no Python loop per row).
    """

    screened: ClassVar[bool] = False

    def __init__(self, tr: Discretization, robot_index: int) -> None:
        super().__init__(tr)
        gids = list(tr.timeline.robot_segments[robot_index])
        self.pairs = list(zip(gids[:-1], gids[1:], strict=True))
        self.g = np.array([g for g, _ in self.pairs], dtype=int)
        self.h = np.array([h for _, h in self.pairs], dtype=int)
        D = tr.basis.derivative_control_map(1).toarray()
        self.d_last, self.d_first = D[-1], D[0]
        self.nz_last, self.nz_first = np.flatnonzero(D[-1]), np.flatnonzero(D[0])
        Tref = tr.reference_durations
        # per pair sqrt(T_g T_h) [s] of the initial guess: rows scale like v T_g T_h (velocity) or
        # (v T)^2 (heading), and dividing by it expresses them as a position mismatch [m]
        self.t_ref = np.sqrt(Tref[self.g] * Tref[self.h]) if self.pairs else np.zeros(0)
        self.v_ref = float(tr.speed[robot_index])

    def _ends(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """z'_g(1) and z'_h(0) (P, 2) [m per unit tau] and the durations T_g, T_h (P,) of every pair."""
        C = self.tr.layout.coefficients(v)
        T = v[self.tr.layout.T_slice]
        return C[self.g] @ self.d_last, C[self.h] @ self.d_first, T[self.g], T[self.h]

    rows_per_pair: ClassVar[int]

    def _entries(
        self, k: np.ndarray, axis: np.ndarray, w_g: np.ndarray, w_h: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Entries of rows 0..R-1 (pair k, axis): w_g * d z'_g(1)/dC on segment g's coefficients of that
        axis and w_h * d z'_h(0)/dC on segment h's; returns (rows, cols, vals)."""
        p = self.tr.basis.n_coefficients
        R = len(k)
        base_g = (self.g[k] * 2 * p + axis * p)[:, None]
        base_h = (self.h[k] * 2 * p + axis * p)[:, None]
        cols = np.concatenate([base_g + self.nz_last[None, :], base_h + self.nz_first[None, :]], axis=1)
        vals = np.concatenate(
            [w_g[:, None] * self.d_last[self.nz_last][None, :], w_h[:, None] * self.d_first[self.nz_first][None, :]],
            axis=1,
        )
        rows = np.broadcast_to(np.arange(R)[:, None], cols.shape)
        return rows.ravel(), cols.ravel(), vals.ravel()

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        k = int(row_id) // self.rows_per_pair
        g, h = self.pairs[k]
        sg, sh = self.tr.timeline.segments[g], self.tr.timeline.segments[h]
        t = float(segment_time(self.tr, v, g, 1.0))
        a, b, Tg, Th = self._ends(v)
        va, vb = a[k] / max(Tg[k], 1e-12), b[k] / max(Th[k], 1e-12)  # velocities [m/s] either side
        return (
            f"{self.kind.replace('_', ' ')}: {sg.robot} at t = {t:.2f} s, from {sg.name} into {sh.name}: "
            f"{self.jump(va, vb)}; it must be continuous"
        )

    @abstractmethod
    def jump(self, va: np.ndarray, vb: np.ndarray) -> str:
        """The jump from velocity ``va`` to ``vb`` [m/s] across the boundary, in words with units."""


class VelocityContinuityTerm(_BoundaryTerm):
    r"""``(z'_g(1) T_h - z'_h(0) T_g) / sqrt(T_g^ref T_h^ref) = 0`` per axis (two rows each: <= 0 and
    >= 0): a velocity jump times the segment time, in metres."""

    kind: str = "velocity_continuity"
    rows_per_pair: ClassVar[int] = 4

    def jump(self, va: np.ndarray, vb: np.ndarray) -> str:
        return (
            f"velocity jumps by {float(np.hypot(*(vb - va))):.3g} m/s, from [{va[0]:.3g}, {va[1]:.3g}] to "
            f"[{vb[0]:.3g}, {vb[1]:.3g}] m/s"
        )

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b, Tg, Th = self._ends(v)
        e = (a * Th[:, None] - b * Tg[:, None]) / self.t_ref[:, None]  # (P, 2)
        vals = np.stack([e[:, 0], -e[:, 0], e[:, 1], -e[:, 1]], axis=1).ravel()
        return np.arange(len(vals)), vals

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        ids = np.asarray(ids, dtype=int)
        a, b, Tg, Th = self._ends(v)
        allv = self.values(v)[1]
        k, rem = np.divmod(ids, 4)
        axis, neg = np.divmod(rem, 2)
        sign = np.where(neg == 1, -1.0, 1.0) / self.t_ref[k]
        r, c, w = self._entries(k, axis, sign * Th[k], -sign * Tg[k])
        Ts = self.tr.layout.T_slice.start
        R = np.arange(len(ids))
        # durations: d/dT_h = sign z'_g(1), d/dT_g = -sign z'_h(0)
        rows = np.concatenate([r, R, R])
        cols = np.concatenate([c, Ts + self.h[k], Ts + self.g[k]])
        vals = np.concatenate([w, sign * a[k, axis], -sign * b[k, axis]])
        return Linearization(ids, allv[ids], rows, cols, vals)


class HeadingContinuityTerm(_BoundaryTerm):
    r"""Heading continuity of a unicycle: ``cross(z'_g(1), z'_h(0)) = 0`` (two rows) and ``-dot <= 0``,
    divided by ``v_max sqrt(T_g^ref T_h^ref)`` (~ |z'|): a heading jump times the distance flown, in metres."""

    kind: str = "heading_continuity"
    rows_per_pair: ClassVar[int] = 3

    def jump(self, va: np.ndarray, vb: np.ndarray) -> str:
        turn = float(np.arctan2(va[0] * vb[1] - va[1] * vb[0], va @ vb))
        return (
            f"heading jumps by {abs(turn):.3g} rad, from {float(np.arctan2(va[1], va[0])):.3g} to "
            f"{float(np.arctan2(vb[1], vb[0])):.3g} rad, at speeds {float(np.hypot(*va)):.3g} and "
            f"{float(np.hypot(*vb)):.3g} m/s"
        )

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b, _, _ = self._ends(v)
        s = self.v_ref * self.t_ref
        cr = (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]) / s
        vals = np.stack([cr, -cr, -np.einsum("pa,pa->p", a, b) / s], axis=1).ravel()
        return np.arange(len(vals)), vals

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        ids = np.asarray(ids, dtype=int)
        a, b, _, _ = self._ends(v)
        allv = self.values(v)[1]
        k, kind = np.divmod(ids, 3)
        s = np.where(kind == 1, -1.0, 1.0)[:, None]
        # cross rows: d cross / d a = (b1, -b0), d cross / d b = (-a1, a0); dot row: d(-dot)/da = -b, /db = -a
        ga = np.where((kind < 2)[:, None], s * np.stack([b[k, 1], -b[k, 0]], axis=1), -b[k])
        gb = np.where((kind < 2)[:, None], s * np.stack([-a[k, 1], a[k, 0]], axis=1), -a[k])
        scale = (self.v_ref * self.t_ref[k])[:, None]
        ga, gb = ga / scale, gb / scale
        parts = [self._entries(k, np.full(len(ids), ax), ga[:, ax], gb[:, ax]) for ax in (0, 1)]
        rows, cols, vals = (np.concatenate([pt[i] for pt in parts]) for i in range(3))
        return Linearization(ids, allv[ids], rows, cols, vals)
