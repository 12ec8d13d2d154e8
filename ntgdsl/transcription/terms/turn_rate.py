"""Turn-rate and minimum-speed rows of a unicycle."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from scipy.special import comb

from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.terms.base import Linearization, StepBox, Term, segment_rows, segment_time


def _bernstein_vandermonde(d: int, s: np.ndarray) -> np.ndarray:
    """V[i, k] = b_k^d(s_i), the Bernstein basis of degree d on [0, 1] at points s."""
    k = np.arange(d + 1)
    return comb(d, k)[None, :] * s[:, None] ** k[None, :] * (1 - s[:, None]) ** (d - k)[None, :]


def _product_weights(m: int, n: int) -> np.ndarray:
    """W[k, i, l] with (sum_i a_i b^m_i)(sum_l c_l b^n_l) = sum_k (sum_il W[k,i,l] a_i c_l) b^(m+n)_k."""
    W = np.zeros((m + n + 1, m + 1, n + 1))
    for i in range(m + 1):
        for l in range(n + 1):
            W[i + l, i, l] = comb(m, i) * comb(n, l) / comb(m + n, i + l)
    return W


def _elevation(n: int) -> np.ndarray:
    """E (n+2, n+1): Bernstein coefficients of degree n as degree n + 1."""
    E = np.zeros((n + 2, n + 1))
    for k in range(n + 2):
        if k >= 1:
            E[k, k - 1] = k / (n + 1)
        if k <= n:
            E[k, k] = 1 - k / (n + 1)
    return E


class TurnRateTerm(Term):
    r"""Turn rate ``|theta_dot| <= omega_max`` on every knot interval, at every tau (not at samples).

    With x' = dx/dtau etc., :math:`\dot\theta = (x'y'' - y'x'') / (T |z'|^2)`, so the bound is
    :math:`f_\pm = \omega_{max} T (x'^2 + y'^2) \mp (x'y'' - y'x'') \ge 0`. On a knot interval both
    terms are polynomials in tau of degree 2(k - 2); their Bernstein coefficients are bilinear in
    the spline coefficients (product formula), and requiring every Bernstein coefficient of
    :math:`f_\pm` to be >= 0 makes :math:`f_\pm \ge 0` on the whole interval (Bernstein polynomials
    are nonnegative and sum to one). Rows: ``-F_k / (v_max T_ref) <= 0`` in metres (T_ref: the
    segment's duration in the initial guess; a fixed positive scale, so the constraint is unchanged,
    but its violation weighs like the others' in the l1 merit: with unscaled [m^2] rows the SQP took
    227 iterations on ``unicycle_patrol`` and OSQP did not converge in 300).

    ``max_turn_rate`` [rad/s] is given by the robot's model (:meth:`ntgdsl.transcription.dynamics.Unicycle.terms`).
    """

    kind: str = "turn_rate"
    screened: ClassVar[bool] = False

    def __init__(self, tr: Discretization, robot_index: int, max_turn_rate: float) -> None:
        super().__init__(tr)
        self.omega = float(max_turn_rate)
        basis = tr.basis
        k, L = basis.order, basis.intervals
        d1, d2 = k - 2, k - 3  # degrees of z' and z'' on a knot interval
        self.d1, self.d2 = d1, d2
        # per interval i: M1[i] (d1+1, p) and M2[i] (d2+1, p) map coefficients to Bernstein coefficients
        M1, M2 = [], []
        for i in range(L):
            a, b = i / L, (i + 1) / L
            s1 = np.linspace(0.0, 1.0, d1 + 1)
            s1[0], s1[-1] = 1e-12, 1 - 1e-12  # stay inside the interval (one-sided derivatives at knots)
            M1.append(np.linalg.solve(_bernstein_vandermonde(d1, s1), basis.collocation(a + (b - a) * s1, 1).toarray()))
            if d2 >= 0:
                s2 = np.linspace(0.0, 1.0, d2 + 1) if d2 > 0 else np.array([0.5])
                s2 = np.clip(s2, 1e-12, 1 - 1e-12)
                M2.append(
                    np.linalg.solve(_bernstein_vandermonde(d2, s2), basis.collocation(a + (b - a) * s2, 2).toarray())
                )
        self.M1 = np.array(M1)  # (L, d1+1, p)
        self.M2 = np.array(M2)  # (L, d2+1, p)
        # the k coefficients alive on each knot interval: the only columns a row of it can have
        alive = (np.abs(self.M1).sum(axis=1) > 0) | (np.abs(self.M2).sum(axis=1) > 0 if d2 >= 0 else False)
        self.alive = alive  # (L, p)
        # cross (degree d1 + d2) elevated to degree 2 d1; square (degree 2 d1)
        self.Wc = np.einsum("kn,nil->kil", _elevation(d1 + d2), _product_weights(d1, d2))
        self.Ws = _product_weights(d1, d1)
        nK = 2 * d1 + 1
        gids = np.asarray(tr.timeline.robot_segments[robot_index])
        g, j, sgn, kk = (
            a.ravel() for a in np.meshgrid(gids, np.arange(L), np.array([1.0, -1.0]), np.arange(nK), indexing="ij")
        )
        self.g, self.j, self.s, self.k = g, j, sgn, kk
        self.ids = np.arange(len(g))
        self.speed_ref = float(tr.speed[robot_index])

    def _unit(self, g: np.ndarray) -> np.ndarray:
        """Per row 1 / (v_max T_ref): F ~ T |z'|^2 (omega_max - theta_dot) with |z'| ~ v T, so F / (v T)
        ~ v T^2 (omega_max - theta_dot) is the lateral drift [m] a turn-rate excess would cause."""
        return 1.0 / (self.speed_ref * self.tr.reference_durations[g])

    def _coeffs(
        self, v: np.ndarray, ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        C = self.tr.layout.coefficients(v)
        g, j = self.g[ids], self.j[ids]
        M1, M2 = self.M1[j], self.M2[j]  # (K, d1+1, p), (K, d2+1, p)
        ax = np.einsum("kip,kp->ki", M1, C[g, 0])
        ay = np.einsum("kip,kp->ki", M1, C[g, 1])
        bx = np.einsum("kip,kp->ki", M2, C[g, 0])
        by = np.einsum("kip,kp->ki", M2, C[g, 1])
        T = v[self.tr.layout.T_slice][g]
        return g, M1, M2, ax, ay, bx, by, T

    def _value(
        self, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray, T: np.ndarray, ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        Wc, Ws, s = self.Wc[self.k[ids]], self.Ws[self.k[ids]], self.s[ids]
        cross = np.einsum("kil,ki,kl->k", Wc, ax, by) - np.einsum("kil,ki,kl->k", Wc, ay, bx)
        sq = np.einsum("kil,ki,kl->k", Ws, ax, ax) + np.einsum("kil,ki,kl->k", Ws, ay, ay)
        return s * cross - self.omega * T * sq, Wc, Ws, s, sq

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g, M1, M2, ax, ay, bx, by, T = self._coeffs(v, self.ids)
        return self.ids, self._value(ax, ay, bx, by, T, self.ids)[0] * self._unit(g)

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        g, M1, M2, ax, ay, bx, by, T = self._coeffs(v, ids)
        val, Wc, Ws, s, sq = self._value(ax, ay, bx, by, T, ids)
        # d cross / d cx = sum_il Wc (M1_i by_l) - sum_il Wc (ay_i M2_l); d cross / d cy = sum Wc ax_i M2_l - sum Wc
        # M1_i bx_l
        dcross_x = np.einsum("kil,kip,kl->kp", Wc, M1, by) - np.einsum("kil,ki,klp->kp", Wc, ay, M2)
        dcross_y = np.einsum("kil,ki,klp->kp", Wc, ax, M2) - np.einsum("kil,kip,kl->kp", Wc, M1, bx)
        dsq_x = np.einsum("kil,kip,kl->kp", Ws, M1, ax) + np.einsum("kil,ki,klp->kp", Ws, ax, M1)
        dsq_y = np.einsum("kil,kip,kl->kp", Ws, M1, ay) + np.einsum("kil,ki,klp->kp", Ws, ay, M1)
        wT = (self.omega * T)[:, None]
        dx = s[:, None] * dcross_x - wT * dsq_x
        dy = s[:, None] * dcross_y - wT * dsq_y
        dT = -self.omega * sq
        u = self._unit(g)[:, None]
        return segment_rows(self.tr, ids, val * u[:, 0], g, dx * u, dy * u, dT * u[:, 0], self.alive[self.j[ids]])

    def _interval(self, v: np.ndarray, row_id: int, n: int = 17) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times t [s], speeds [m/s] and turn rates |theta_dot| [rad/s] at n points of the knot interval
        that row ``row_id`` bounds (a row holds on a whole knot interval, not at one instant)."""
        g, j = int(self.g[row_id]), int(self.j[row_id])
        L = self.tr.basis.intervals
        tau = np.linspace(j / L, (j + 1) / L, n)
        C = self.tr.layout.coefficients(v)[g]  # (2, p)
        T = max(float(v[self.tr.layout.T_slice][g]), 1e-12)
        d1 = self.tr.basis.collocation(tau, 1) @ C.T  # z' (n, 2) [m per unit tau]
        d2 = self.tr.basis.collocation(tau, 2) @ C.T
        sq = np.einsum("na,na->n", d1, d1)
        cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        return segment_time(self.tr, v, g, tau), np.sqrt(sq) / T, np.abs(cross) / np.maximum(T * sq, 1e-300)

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        seg = self.tr.timeline.segments[self.g[row_id]]
        t, _, rate = self._interval(v, row_id)
        i = int(np.argmax(rate))
        head = f"turn rate: {seg.robot} in {seg.name} at t = {t[i]:.2f} s: turns at {rate[i]:.3g} rad/s"
        if rate[i] > self.omega:
            return f"{head} > max_turn_rate {self.omega:g} rad/s (the fastest between t = {t[0]:.2f} and {t[-1]:.2f} s)"
        return (
            f"{head}, within max_turn_rate {self.omega:g} rad/s, but the bound's conservative form between "
            f"t = {t[0]:.2f} and {t[-1]:.2f} s is violated"
        )


class MinSpeedTerm(TurnRateTerm):
    r"""Least speed ``|z'(tau)| >= v_min T`` on every knot interval, at every tau.

    Sufficient condition: every Bernstein coefficient S_k of ``x'^2 + y'^2`` (degree 2(k - 2)) is at
    least ``(v_min T)^2`` (Bernstein polynomials are nonnegative and sum to one). Rows
    ``((v_min T)^2 - S_k) / (v_max T_ref) <= 0`` in metres; nonconvex, linearized by the SQP.
    ``min_speed`` [m/s] is given by the robot's model (:meth:`ntgdsl.transcription.dynamics.Unicycle.min_speed`).
    """

    kind: str = "min_speed"

    def __init__(self, tr: Discretization, robot_index: int, min_speed: float) -> None:
        super().__init__(tr, robot_index, max_turn_rate=math.nan)  # the turn-rate rows' geometry; not their bound
        self.vmin = float(min_speed)
        keep = self.s > 0  # one row per Bernstein coefficient
        self.g, self.j, self.s, self.k = self.g[keep], self.j[keep], self.s[keep], self.k[keep]
        self.ids = np.arange(len(self.g))

    def _sq(
        self, v: np.ndarray, ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        g, M1, M2, ax, ay, bx, by, T = self._coeffs(v, ids)
        Ws = self.Ws[self.k[ids]]
        sq = np.einsum("kil,ki,kl->k", Ws, ax, ax) + np.einsum("kil,ki,kl->k", Ws, ay, ay)
        return g, M1, ax, ay, T, Ws, sq

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g, M1, ax, ay, T, Ws, sq = self._sq(v, self.ids)
        return self.ids, ((self.vmin * T) ** 2 - sq) * self._unit(g)

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        g, M1, ax, ay, T, Ws, sq = self._sq(v, ids)
        dsq_x = np.einsum("kil,kip,kl->kp", Ws, M1, ax) + np.einsum("kil,ki,klp->kp", Ws, ax, M1)
        dsq_y = np.einsum("kil,kip,kl->kp", Ws, M1, ay) + np.einsum("kil,ki,klp->kp", Ws, ay, M1)
        u = self._unit(g)
        return segment_rows(
            self.tr,
            ids,
            ((self.vmin * T) ** 2 - sq) * u,
            g,
            -dsq_x * u[:, None],
            -dsq_y * u[:, None],
            2 * self.vmin**2 * T * u,
            self.alive[self.j[ids]],
        )

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        seg = self.tr.timeline.segments[self.g[row_id]]
        t, speed, _ = self._interval(v, row_id)
        i = int(np.argmin(speed))
        head = f"min speed: {seg.robot} in {seg.name} at t = {t[i]:.2f} s: speed {speed[i]:.3g} m/s"
        if speed[i] < self.vmin:
            return f"{head} < min_speed {self.vmin:g} m/s (the slowest between t = {t[0]:.2f} and {t[-1]:.2f} s)"
        return (
            f"{head}, above min_speed {self.vmin:g} m/s, but the bound's conservative form between "
            f"t = {t[0]:.2f} and {t[-1]:.2f} s is violated"
        )
