r"""The paper's B-spline parameterization of one flat output on one segment.

Order k (degree k - 1), l uniform knot intervals on :math:`\tau \in [0, 1]`,
m smoothness conditions at each interior breakpoint (continuity of the value
and its first m - 1 derivatives, so interior knots have multiplicity k - m),
clamped ends (multiplicity k). That gives

.. math:: p = l (k - m) + m

coefficients, and :math:`z(\tau) = \sum_i B_{i,k}(\tau) C_i`. Clamped ends
make :math:`z(0) = C_0` and :math:`z(1) = C_{p-1}`.
"""

from __future__ import annotations

from functools import cached_property, lru_cache

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline


class SplineBasis:
    """B-spline basis of order ``order`` with ``intervals`` knot intervals on [0, 1].

    Parameters
    ----------
    order
        k, the order (degree + 1), >= 2.
    intervals
        l, the number of uniform knot intervals, >= 1.
    smoothness
        m, the smoothness conditions at interior breakpoints, 1 <= m < k.
    """

    def __init__(self, order: int = 6, intervals: int = 4, smoothness: int = 3) -> None:
        if order < 2:
            raise ValueError(f"order must be >= 2, got {order}")
        if intervals < 1:
            raise ValueError(f"intervals must be >= 1, got {intervals}")
        if not 1 <= smoothness < order:
            raise ValueError(f"smoothness must be in [1, order) = [1, {order}), got {smoothness}")
        self.order = order
        self.intervals = intervals
        self.smoothness = smoothness
        self.n_coefficients = intervals * (order - smoothness) + smoothness
        # breakpoints j / l as doubles; every evaluation locates tau against these same values, so that
        # at a breakpoint (where derivatives of order >= smoothness jump) all paths pick the same side
        self.breaks = np.arange(intervals + 1) / intervals
        mult = order - smoothness
        self.knots = np.concatenate([np.zeros(order), np.repeat(self.breaks[1:-1], mult), np.ones(order)])
        assert len(self.knots) == self.n_coefficients + order

    @property
    def degree(self) -> int:
        """Polynomial degree k - 1."""
        return self.order - 1

    def derivative_control_map(self, d: int) -> sp.csr_matrix:
        """Sparse (p - d, p) matrix mapping coefficients to those of the d-th derivative.

        The d-th derivative is a B-spline of order k - d on ``knots[d:-d]``.
        """
        return self._dmaps[d]

    def derivative_control_coo(self, d: int) -> sp.coo_matrix:
        """:meth:`derivative_control_map` as COO (row, col, data), built once: transcription reads it per segment."""
        return self._dmaps_coo[d]

    @cached_property
    def _dmaps_coo(self) -> list[sp.coo_matrix]:
        return [M.tocoo() for M in self._dmaps]

    @cached_property
    def _dmaps(self) -> list[sp.csr_matrix]:
        p, k, t = self.n_coefficients, self.order, self.knots
        maps = [sp.identity(p, format="csr")]
        M = sp.identity(p, format="csr")
        for d in range(1, k):
            kk = k - d  # order of the derivative spline
            n = p - d
            tt = t[d : len(t) - d]
            # coefficient i of derivative: (kk) (c_{i+1} - c_i) / (t_{i+kk+1}... ) on previous-level knots
            prev = t[d - 1 : len(t) - d + 1]
            denom = prev[kk + 1 : kk + 1 + n] - prev[1 : 1 + n]
            scale = np.where(denom > 0, kk / np.where(denom > 0, denom, 1.0), 0.0)
            # scipy-stubs type the diagonals as a 2-D array or nested scalar sequences, not scipy's list of 1-D arrays
            Dd = sp.diags([-scale, scale], [0, 1], shape=(n, n + 1), format="csr")  # type: ignore[call-overload]
            M = (Dd @ M).tocsr()
            maps.append(M)
            assert len(tt) == n + kk
        return maps

    def derivative_greville(self, d: int) -> np.ndarray:
        """Greville abscissae of the d-th derivative spline (a tau per derivative control point)."""
        return self._grevilles[d].copy()

    @cached_property
    def _grevilles(self) -> list[np.ndarray]:
        return [self._derivative_greville(d) for d in range(self.order)]

    def _derivative_greville(self, d: int) -> np.ndarray:
        kk = self.order - d
        t = self.knots[d : len(self.knots) - d]
        n = self.n_coefficients - d
        if kk == 1:
            return 0.5 * (t[:n] + t[1 : n + 1])
        return np.array([t[i + 1 : i + kk].mean() for i in range(n)])

    @cached_property
    def greville(self) -> np.ndarray:
        """Greville abscissae: coefficients ``a + b * greville`` reproduce the line a + b tau."""
        return self.derivative_greville(0)

    def collocation(self, tau: np.ndarray | float, d: int = 0) -> sp.csr_array | sp.csr_matrix:
        """Sparse (len(tau), p) matrix of the d-th tau-derivatives of the basis at ``tau``.

        ``tau`` is clipped to [0, 1]; at most k entries per row are nonzero. A CSR array (scipy's design
        matrix), or an all-zero CSR matrix for d >= k.
        """
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        if d >= self.order:
            return sp.csr_matrix((len(tau), self.n_coefficients))
        t = self.knots[d : len(self.knots) - d] if d else self.knots
        B = BSpline.design_matrix(tau, t, self.order - 1 - d, extrapolate=False)
        # design_matrix puts tau == 1 in the last nonempty interval already
        if d == 0:
            return B.tocsr()
        return (B @ self._dmaps[d]).tocsr()

    def collocation_dense(self, tau: np.ndarray, d: int = 0) -> np.ndarray:
        """Dense (len(tau), p) version of :meth:`collocation`, from the polynomial pieces.

        Each knot interval j carries a (k - d, p) matrix of power-basis coefficients in
        u = tau - breaks[j] (:attr:`_pieces`): a row costs one small matrix product (no de Boor
        recursion), the fast path for sampling many points.
        """
        tau = np.minimum(np.maximum(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0), 1.0)
        l, k, p = self.intervals, self.order, self.n_coefficients
        if d >= k:
            return np.zeros((len(tau), p))
        j = self._interval(tau)
        U = np.power((tau - self.breaks[j])[:, None], self._powers[: k - d])
        # all intervals at once, then each row picks its own: cheaper than masking for small l
        full = (U @ self._pieces_flat[d]).reshape(len(tau), l, p)
        return full[np.arange(len(tau)), j]

    def curve_pieces(self, coefficients: np.ndarray) -> np.ndarray:
        """Power-basis coefficients of splines: (..., p) coefficients -> (..., l, k) per knot interval,
        in u = tau - breaks[j] (lowest power first)."""
        return np.einsum("jrp,...p->...jr", self._pieces[0], coefficients)

    def evaluate_pieces(self, pieces: np.ndarray, seg: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Value and first tau-derivative of curves given by :meth:`curve_pieces`.

        ``pieces`` is (G, ..., l, k); sample i evaluates curve ``seg[i]`` at ``tau[i]`` (clipped to
        [0, 1]), which costs O(k) per point and axis instead of the O(k p) of a basis row.
        Returns two (K, ...) arrays.
        """
        tau = np.minimum(np.maximum(np.asarray(tau, dtype=float), 0.0), 1.0)
        l, k = self.intervals, self.order
        j = self._interval(tau)
        u = tau - self.breaks[j]
        # (G l, ..., k) rows, gathered with take (fancy indexing of a strided view is ~8x slower)
        flat = np.moveaxis(pieces, -2, 1).reshape((-1,) + pieces.shape[1:-2] + (k,))
        sel = np.take(flat, np.asarray(seg) * l + j, axis=0)  # (K, ..., k)
        # Horner for the value and the derivative together
        val = sel[..., k - 1].copy()
        der = np.zeros_like(val)
        uu = u.reshape((len(u),) + (1,) * (val.ndim - 1))
        for r in range(k - 2, -1, -1):
            der = der * uu + val
            val = val * uu + sel[..., r]
        return val, der

    def _interval(self, tau: np.ndarray) -> np.ndarray:
        """Knot interval of each tau in [0, 1]: j with breaks[j] <= tau < breaks[j + 1] (tau = 1 in the last),
        as scipy's de Boor evaluation locates it."""
        return np.minimum(np.maximum(np.searchsorted(self.breaks, tau, side="right") - 1, 0), self.intervals - 1)

    @cached_property
    def _powers(self) -> np.ndarray:
        """0, 1, ..., k - 1 (float: a power of a float array by float exponents needs no casting)."""
        return np.arange(self.order, dtype=float)

    @cached_property
    def _pieces_flat(self) -> list[np.ndarray]:
        """(k - d, l p) views of :attr:`_pieces` for one product over all intervals."""
        return [M.transpose(1, 0, 2).reshape(M.shape[1], -1).copy() for M in self._pieces]

    @cached_property
    def _pieces(self) -> list[np.ndarray]:
        """Per derivative d: (l, k - d, p) power-basis coefficients of every basis function on every interval."""
        l, k = self.intervals, self.order
        base = np.empty((l, k, self.n_coefficients))
        for j in range(l):
            # k interior nodes determine the degree k - 1 piece exactly
            u = (np.arange(k) + 0.5) / (k * l)
            B = BSpline.design_matrix(self.breaks[j] + u, self.knots, k - 1, extrapolate=False).toarray()
            base[j] = np.linalg.solve(np.vander(u, k, increasing=True), B)
        pieces = [base]
        for _ in range(1, k):
            prev = pieces[-1]
            r = np.arange(1, prev.shape[1])
            pieces.append(prev[:, 1:, :] * r[None, :, None])
        return pieces

    def restriction(self, tau0: float, tau1: float = 1.0) -> np.ndarray:
        r"""(p, p) matrix R: coefficients ``R @ c`` of the curve :math:`z(\tau_0 + (\tau_1 - \tau_0) s)`,
        s in [0, 1], in this basis, for a spline z with coefficients c (one flat output).

        The restriction is the same polynomial pieces re-parameterized, but its breakpoints
        :math:`(j / l - \tau_0) / (\tau_1 - \tau_0)` are this basis's only for some cuts (tau0 = 0,
        tau1 = 1: R is the identity). Otherwise R is the least-squares fit on a fine grid (16 points per
        knot interval) that keeps the value and the first min(m - 1, 2) derivatives at both ends exactly
        (scaled by (tau1 - tau0)^d), so a re-solve starts where and as the old curve was; a curve that is
        one polynomial on [tau0, tau1], or whose breakpoints there map onto this basis's (a straight
        transit, a robot at rest, a cut at a breakpoint), is reproduced exactly.

        Parameters
        ----------
        tau0, tau1
            The part of [0, 1] to keep, tau0 < tau1.
        """
        return self.restrictions(np.array([tau0]), np.array([tau1]))[0]

    def restrictions(self, tau0: np.ndarray, tau1: np.ndarray | float = 1.0) -> np.ndarray:
        """(n, p, p): :meth:`restriction` of every ``(tau0[i], tau1[i])`` at once (one basis evaluation for all:
        a re-solve cuts one segment of every robot)."""
        tau0 = np.asarray(tau0, dtype=float)
        tau1 = np.broadcast_to(np.asarray(tau1, dtype=float), tau0.shape)
        bad = ~((0.0 <= tau0) & (tau0 < tau1) & (tau1 <= 1.0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"need 0 <= tau0 < tau1 <= 1, got tau0 = {tau0[i]}, tau1 = {tau1[i]}")
        n, p = len(tau0), self.n_coefficients
        s, M_fit, M_ends, D = self._restriction_system
        h = tau1 - tau0
        B_old = self.collocation_dense((tau0[:, None] + h[:, None] * s).ravel()).reshape(n, len(s), p)
        ends = np.stack([tau0, tau1], axis=1).ravel()
        E_old = np.stack(
            [h[:, None, None] ** d * self.collocation_dense(ends, d).reshape(n, 2, p) for d in range(D + 1)], axis=1
        ).reshape(n, 2 * (D + 1), p)
        R = M_fit @ B_old + M_ends @ E_old
        R[(tau0 == 0.0) & (tau1 == 1.0)] = np.eye(p)
        return R

    @cached_property
    def _restriction_system(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """The fixed part of :meth:`restriction`: its grid s, the maps from samples and from end derivatives
        to coefficients (the first p rows of the KKT system's inverse), the number of end derivatives kept."""
        p = self.n_coefficients
        s = np.unique(
            np.concatenate([np.linspace(a, b, 17) for a, b in zip(self.breaks[:-1], self.breaks[1:], strict=True)])
        )
        B_new = self.collocation_dense(s)
        D = min(self.smoothness - 1, 2, (p - 2) // 2)
        E_new = np.vstack([self.collocation_dense(np.array([0.0, 1.0]), d) for d in range(D + 1)])
        nc = E_new.shape[0]
        K_inv = np.linalg.inv(np.block([[B_new.T @ B_new, E_new.T], [E_new, np.zeros((nc, nc))]]))
        return s, K_inv[:p, :p] @ B_new.T, K_inv[:p, p:], D

    def evaluate(self, coefficients: np.ndarray, tau: np.ndarray | float, d: int = 0) -> np.ndarray:
        """d-th derivative of the spline with ``coefficients`` at ``tau``."""
        return self.collocation(tau, d) @ np.asarray(coefficients, dtype=float)

    def to_scipy(self, coefficients: np.ndarray) -> BSpline:
        """The same curve as a :class:`scipy.interpolate.BSpline` (independent evaluation)."""
        return BSpline(self.knots, np.asarray(coefficients, dtype=float), self.order - 1, extrapolate=False)

    @cached_property
    def gram1(self) -> np.ndarray:
        r"""Dense (p, p) Gram matrix G of first derivatives: :math:`\int_0^1 z'(\tau)^2 d\tau = C^T G C`.

        Exact: Gauss-Legendre with enough nodes per knot interval for degree 2(k - 2).
        """
        nq = max(self.order - 1, 1)
        xg, wg = np.polynomial.legendre.leggauss(nq)
        a, b = self.breaks[:-1, None], self.breaks[1:, None]
        tq = (0.5 * (b - a) * xg[None, :] + 0.5 * (a + b)).ravel()
        wq = (0.5 * (b - a) * wg[None, :]).ravel()
        B1 = self.collocation(tq, 1).toarray()
        return (B1.T * wq) @ B1


@lru_cache(maxsize=32)
def spline_basis(order: int = 6, intervals: int = 4, smoothness: int = 3) -> SplineBasis:
    """The shared :class:`SplineBasis` of these parameters (its matrices are computed once per process).

    Shared means read-only: its arrays refuse writes.
    """
    b = SplineBasis(order, intervals, smoothness)
    for a in [b.knots, b.breaks, b.greville, b.gram1, *b._grevilles, *b._pieces, *b._pieces_flat]:
        a.flags.writeable = False
    maps: list[sp.csr_matrix | sp.coo_matrix] = [*b._dmaps, *b._dmaps_coo]
    for M in maps:
        M.sum_duplicates()  # canonical first: sorting or summing later would write to (or replace) the data
        for a in (M.data, *((M.indices, M.indptr) if isinstance(M, sp.csr_matrix) else (M.row, M.col))):
            a.flags.writeable = False
    return b
