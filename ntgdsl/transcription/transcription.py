r"""Transcription of a validated mission into one NLP over coefficients and durations.

Variables ``v``: for every segment g (see :mod:`ntgdsl.temporal.timeline`) the p x- and
p y-coefficients of its flat output, then all durations ``T`` [s]:

``v = [c_0^x, c_0^y, c_1^x, c_1^y, ..., T_0, ..., T_{G-1}]``.

The NLP is

.. math::

    \min_v \; \alpha_T \sum_g T_g^2 + \alpha_u \sum_g \frac{C_g^{x\,T} G C_g^x + C_g^{y\,T} G C_g^y}{T_g}
    \quad \text{s.t.} \quad l \le A v \le u, \quad c(v) \le 0

where the effort term is :math:`\int |dz/dt|^2 dt = \int_0^1 |z'(\tau)|^2 / T \, d\tau`
evaluated exactly with the Gram matrix G (:attr:`ntgdsl.transcription.bspline.SplineBasis.gram1`).
It is jointly convex in (C, T) for T > 0, so its exact Hessian is the SQP's
quadratic model. Linear rows: start positions, position continuity, model
rows (input bounds on derivative control points) and the temporal network.
Nonlinear rows ``c(v) <= 0`` come from the terms in :mod:`ntgdsl.transcription.terms`.

User terms of the Python modeling API (:class:`ntgdsl.model.model.Model`, compiled by CVXPY into
:class:`ntgdsl.transcription.user_terms.UserTerms`) enter as more of the same: their constraints as linear rows
built with the mission's own (label kind ``user:<name>``), their cost
:math:`\tfrac12 v^T P v + q^T v + r` added to the objective and to its exact Hessian.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ntgdsl.mission import Mission
from ntgdsl.mission.margin import with_margin
from ntgdsl.sqp.problem import ConstraintBlock, SqpSettings
from ntgdsl.temporal.network import TemporalNetwork, check_temporal
from ntgdsl.transcription.bspline import SplineBasis, spline_basis  # noqa: F401  (the inherited field's type)
from ntgdsl.transcription.discretization import Discretization, Layout
from ntgdsl.transcription.hessian_pattern import HessianPattern, build_hessian_pattern, effort_pattern
from ntgdsl.transcription.initial_guess import initial_durations, initial_guess
from ntgdsl.transcription.linear_rows import LinearRowBuilder
from ntgdsl.transcription.row_labels import RowLabels
from ntgdsl.transcription.terms import Term, build_terms
from ntgdsl.transcription.user_terms import QuadraticCost, UserTerms

log = logging.getLogger(__name__)

PENALTY_FLOOR = 10.0
"""The default penalty is at least this times the cost's largest gradient on a coefficient at the first guess
[cost per m that moving one control point can save] (:attr:`Transcription.penalty_floor`)."""


@dataclass(kw_only=True)
class Transcription(Discretization):
    """The NLP of one mission (:class:`ntgdsl.sqp.problem.Problem`): cost, linear rows and the nonlinear terms
    of :mod:`ntgdsl.transcription.terms`, over its :class:`Discretization`."""

    A: sp.csr_matrix
    lower: np.ndarray
    upper: np.ndarray
    labels: RowLabels
    terms: list[Term] = field(default_factory=list)
    user: UserTerms | None = None
    """Terms added in Python (:class:`ntgdsl.model.model.Model`): their rows are in ``A``, their cost in
    :meth:`cost`."""

    # ------------------------------------------------------------------ the SQP's problem interface
    @property
    def n(self) -> int:
        """Number of NLP variables."""
        return self.layout.n

    @property
    def blocks(self) -> list[ConstraintBlock]:
        """The nonlinear terms, as the SQP's constraint blocks."""
        return list(self.terms)

    @cached_property
    def step_scale(self) -> np.ndarray:
        """sigma_j of the trust box: 1 [m] for coefficients, 2 / v_ref [s] for durations (v_ref: the robots' mean
        speed bound [m/s]), so a radius of 1 m lets a duration move by the time to fly 0.5 m."""
        v_ref = float(self.speed.sum() / len(self.speed)) if len(self.speed) else 1.0
        scale = np.ones(self.layout.n)
        scale[self.layout.T_slice] = 1.0 / max(v_ref, 1e-6) * 2.0
        scale.flags.writeable = False
        return scale

    @cached_property
    def penalty_floor(self) -> float:
        """The least default penalty [cost per unit length]: :data:`PENALTY_FLOOR` times the cost's largest gradient
        on a coefficient at the first guess. The default, 100 per m for 100 m legs, follows the mission's length but
        not its cost, which its weights set: the paper mission drawn 1 000 times larger with the same weights costs
        10^6 times more, and its 0.1 per m is 0.004 times that gradient. Every shipped mission and scale-benchmark
        instance has 11-272 times it (the floor leaves them as they were)."""
        g = self.cost_derivatives(initial_guess(self))[1][: self.layout.T_slice.start]
        return PENALTY_FLOOR * float(np.max(np.abs(g), initial=0.0))

    @property
    def sqp_settings(self) -> SqpSettings:
        """The mission's ``[solver]`` settings for the SQP, its lengths resolved (:attr:`Mission.solver_scales`)."""
        s, scales = self.mission.solver, self.mission.solver_scales
        return SqpSettings(
            trust_radius=scales.trust_radius,
            penalty=scales.penalty if s.penalty is not None else max(scales.penalty, self.penalty_floor),
            feasibility_tolerance=scales.feasibility_tolerance,
            max_iterations=s.max_iterations,
            tolerance=s.tolerance,
            stall_tolerance=s.stall_tolerance,
            time_limit=s.time_limit,
            qp_tolerance=s.qp_tolerance,
        )

    def linear_kinds(self) -> np.ndarray:
        """The kind of every linear row (:meth:`RowLabels.kinds`)."""
        return self.labels.kinds()

    # ------------------------------------------------------------------ cost
    def cost(self, v: np.ndarray) -> float:
        """Objective value."""
        C = self.layout.coefficients(v)
        T = v[self.layout.T_slice]
        G = self.basis.gram1
        quad = np.einsum("gap,pq,gaq->g", C, G, C)
        w = self.mission.cost
        extra = self._user_cost.value(v) if self._user_cost is not None else 0.0
        return float(w.time * np.sum(self._whole(T) ** 2) + w.effort * np.sum(quad / T)) + extra

    @property
    def _user_cost(self) -> QuadraticCost | None:
        return self.user.cost if self.user is not None else None

    def _whole(self, T: np.ndarray) -> np.ndarray:
        """Whole segment durations [s]: T plus :attr:`elapsed`."""
        return T + self.elapsed if len(self.elapsed) else T

    def cost_derivatives(self, v: np.ndarray) -> tuple[float, np.ndarray, sp.csc_matrix]:
        """Cost, gradient and (exact, positive semidefinite) Hessian, upper triangle CSC.

        The Hessian's sparsity pattern is the same at every v (dense blocks per segment).
        """
        L, p = self.layout, self.basis.n_coefficients
        C = L.coefficients(v)
        T = v[L.T_slice]
        G = self.basis.gram1
        aT, au = self.mission.cost.time, self.mission.cost.effort
        GC = np.einsum("pq,gaq->gap", G, C)  # (G, 2, p)
        quad = np.einsum("gap,gap->g", C, GC)
        f = float(aT * np.sum(self._whole(T) ** 2) + au * np.sum(quad / T))
        grad = np.empty(L.n)
        grad[: L.n_segments * 2 * p] = (2 * au * GC / T[:, None, None]).ravel()
        grad[L.T_slice] = 2 * aT * self._whole(T) - au * quad / T**2
        if self._user_cost is not None:
            f += self._user_cost.value(v)
            grad += self._user_cost.gradient(v)
        # per segment block over [cx, cy, T]: [[2G/T, 0, -2Gcx/T^2], [0, 2G/T, -2Gcy/T^2], [., ., 2aT + 2q/T^3]]
        hp = self._hess_pattern()
        vals = np.zeros(hp.H.nnz)
        vals[hp.cc] = 2 * au * G[hp.pq[0], hp.pq[1]] / T[hp.cc_g]
        vals[hp.cT] = -2 * au * GC.reshape(L.n_segments, 2 * p)[hp.cT_g, hp.cT_i] / T[hp.cT_g] ** 2
        vals[hp.TT] = 2 * aT + 2 * au * quad / T**3
        if hp.user_val is not None:
            vals[hp.user] += hp.user_val  # the user's P on the same fixed pattern
        H = sp.csc_matrix((vals, hp.H.indices.copy(), hp.H.indptr.copy()), shape=hp.H.shape)
        return f, grad, H

    @property
    def hessian_pattern(self) -> sp.csc_matrix:
        """The (fixed) sparsity pattern of :meth:`cost_derivatives`' Hessian, upper triangle CSC, sorted indices."""
        return self._hess_pattern().H

    def _hess_pattern(self) -> HessianPattern:
        if not hasattr(self, "_H"):
            L, p = self.layout, self.basis.n_coefficients
            self._H = (
                effort_pattern(L.n_segments, p)
                if self._user_cost is None
                else build_hessian_pattern(L.n_segments, p, self._user_cost.upper)
            )
        return self._H

    def linear_violation(self, v: np.ndarray) -> float:
        """Largest violation of the linear rows."""
        Av = self.A @ v
        return float(max(np.max(self.lower - Av, initial=0.0), np.max(Av - self.upper, initial=0.0)))


def transcribe(
    mission: Mission,
    network: TemporalNetwork | None = None,
    user: UserTerms | None = None,
    *,
    elapsed: np.ndarray | None = None,
    reference_durations: np.ndarray | None = None,
) -> Transcription:
    """Build the NLP of a validated, temporally consistent mission (no solver involved).

    Parameters
    ----------
    mission
        The mission (its limits tightened by its ``[solver] margin``, :func:`ntgdsl.mission.margin.with_margin`).
    network
        Its temporal network (default :func:`~ntgdsl.temporal.network.check_temporal` of the mission).
    user
        Terms compiled by :class:`ntgdsl.model.model.Model` over this mission's variable layout; their
        constraints become linear rows like the mission's own (kind ``user:<name>``), their cost is added.
    elapsed
        Per segment, time it had already run before t = 0 [s] (:attr:`Transcription.elapsed`); default none.
    reference_durations
        Segment durations [s] that scale the nonlinear rows (:attr:`Transcription.reference_durations`);
        default those of the initial guess (a re-solve passes the old problem's).
    """
    mission = with_margin(mission)  # the plan keeps the limits tightened by [solver] margin
    network = network or check_temporal(mission)
    sp_ = mission.spline
    basis = spline_basis(sp_.order, sp_.intervals, sp_.smoothness)
    L = Layout(basis.n_coefficients, network.timeline.n_segments)
    A, lower, upper, labels = LinearRowBuilder(mission, network, basis, L).build(user)
    speed = np.array([r.speed_bound() for r in mission.robots])
    tr = Transcription(
        mission,
        network,
        basis,
        L,
        speed=speed,
        A=A,
        lower=lower,
        upper=upper,
        labels=labels,
        user=user,
        elapsed=np.zeros(0) if elapsed is None else np.asarray(elapsed, dtype=float),
    )
    tr.reference_durations = (
        initial_durations(tr) if reference_durations is None else np.asarray(reference_durations, dtype=float).copy()
    )
    tr.terms = build_terms(tr)
    log.debug("transcribed %s: %d variables, %d linear rows, %d terms", mission.name, L.n, A.shape[0], len(tr.terms))
    return tr
