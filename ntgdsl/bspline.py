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

from functools import cached_property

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
        breaks = np.linspace(0.0, 1.0, intervals + 1)
        mult = order - smoothness
        self.knots = np.concatenate(
            [np.zeros(order), np.repeat(breaks[1:-1], mult), np.ones(order)]
        )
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

    @cached_property
    def _dmaps(self) -> list[sp.csr_matrix]:
        p, k, t = self.n_coefficients, self.order, self.knots
        maps = [sp.identity(p, format="csr")]
        M = sp.identity(p, format="csr")
        for d in range(1, k):
            kk = k - d  # order of the derivative spline
            n = p - d
            tt = t[d:len(t) - d]
            # coefficient i of derivative: (kk) (c_{i+1} - c_i) / (t_{i+kk+1}... ) on previous-level knots
            prev = t[d - 1:len(t) - d + 1]
            denom = prev[kk + 1 : kk + 1 + n] - prev[1 : 1 + n]
            scale = np.where(denom > 0, kk / np.where(denom > 0, denom, 1.0), 0.0)
            Dd = sp.diags([-scale, scale], [0, 1], shape=(n, n + 1), format="csr")
            M = (Dd @ M).tocsr()
            maps.append(M)
            assert len(tt) == n + kk
        return maps

    def derivative_greville(self, d: int) -> np.ndarray:
        """Greville abscissae of the d-th derivative spline (a tau per derivative control point)."""
        kk = self.order - d
        t = self.knots[d:len(self.knots) - d]
        n = self.n_coefficients - d
        if kk == 1:
            return 0.5 * (t[:n] + t[1 : n + 1])
        return np.array([t[i + 1 : i + kk].mean() for i in range(n)])

    @cached_property
    def greville(self) -> np.ndarray:
        """Greville abscissae: coefficients ``a + b * greville`` reproduce the line a + b tau."""
        return self.derivative_greville(0)

    def collocation(self, tau: np.ndarray | float, d: int = 0) -> sp.csr_matrix:
        """Sparse (len(tau), p) matrix of the d-th tau-derivatives of the basis at ``tau``.

        ``tau`` is clipped to [0, 1]; at most k entries per row are nonzero.
        """
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        if d >= self.order:
            return sp.csr_matrix((len(tau), self.n_coefficients))
        t = self.knots[d:len(self.knots) - d] if d else self.knots
        B = BSpline.design_matrix(tau, t, self.order - 1 - d, extrapolate=False)
        # design_matrix puts tau == 1 in the last nonempty interval already
        if d == 0:
            return B.tocsr()
        return (B @ self._dmaps[d]).tocsr()

    def collocation_dense(self, tau: np.ndarray, d: int = 0) -> np.ndarray:
        """Dense (len(tau), p) version of :meth:`collocation` (faster for many points and small p)."""
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        if d >= self.order:
            return np.zeros((len(tau), self.n_coefficients))
        t = self.knots[d:len(self.knots) - d] if d else self.knots
        B = BSpline.design_matrix(tau, t, self.order - 1 - d, extrapolate=False).toarray()
        return B if d == 0 else B @ self._dense_maps[d]

    @cached_property
    def _dense_maps(self) -> list[np.ndarray]:
        return [m.toarray() for m in self._dmaps]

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
        br = np.linspace(0.0, 1.0, self.intervals + 1)
        a, b = br[:-1, None], br[1:, None]
        tq = (0.5 * (b - a) * xg[None, :] + 0.5 * (a + b)).ravel()
        wq = (0.5 * (b - a) * wg[None, :]).ravel()
        B1 = self.collocation(tq, 1).toarray()
        return (B1.T * wq) @ B1
