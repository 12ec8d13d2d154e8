"""The trust-region SQP on textbook NLPs, with no mission: the problem interface is all it needs.

Each problem has a known optimum; the tests check the point, the cost and the KKT conditions at the
result (stationarity with non-negative multipliers on the active rows, complementarity), and that every
QP of the solve, the final polish included, went to the backend the SQP was given.

The convexified QP carries the cost's Hessian only (no constraint curvature), so along a curved active row
the iterates converge linearly: the cost to about 1e-8, the point to about the square root of that.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls

from ntgdsl.errors import BackendError
from ntgdsl.sqp.backends import make_backend
from ntgdsl.sqp.backends.base import QPBackend
from ntgdsl.sqp.problem import ConstraintBlock, Linearization, SqpSettings, StepBox
from ntgdsl.sqp.qp import QP, QPResult
from ntgdsl.sqp.result import Status
from ntgdsl.sqp.trust_region import Sqp

Fn = Callable[[np.ndarray], float]
Grad = Callable[[np.ndarray], np.ndarray]


class Smooth(ConstraintBlock):
    """One smooth row ``c(v) <= 0`` with its gradient (row id 0)."""

    kind = "textbook"

    def __init__(self, c: Fn, grad: Grad) -> None:
        super().__init__()
        self.c, self.grad = c, grad

    def screen_distance(self, radius: float) -> float:
        return np.inf  # two variables: every row enters every QP

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.array([0]), np.array([self.c(v)])

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        ids = np.asarray(ids, dtype=int)
        g = self.grad(v)
        rows = np.repeat(np.arange(len(ids)), len(v))
        cols = np.tile(np.arange(len(v)), len(ids))
        return Linearization(ids, np.full(len(ids), self.c(v)), rows, cols, np.tile(g, len(ids)))

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        return f"textbook row {row_id} violated by {value:.3g}"


class QuadraticNlp:
    """``min |v - target|^2`` (a diagonal quadratic) s.t. ``lower <= v <= upper`` and smooth rows."""

    def __init__(
        self, target: np.ndarray, blocks: list[ConstraintBlock], lower: float, upper: float, tolerance: float = 1e-10
    ) -> None:
        self.target = np.asarray(target, dtype=float)
        self.tolerance = tolerance
        n = len(self.target)
        self.A = sp.identity(n, format="csr")
        self.lower, self.upper = np.full(n, lower), np.full(n, upper)
        self._blocks = blocks

    @property
    def n(self) -> int:
        return len(self.target)

    @property
    def blocks(self) -> list[ConstraintBlock]:
        return self._blocks

    @property
    def step_scale(self) -> np.ndarray:
        return np.ones(self.n)

    @property
    def length_scale(self) -> float:
        return 1.0

    @property
    def hessian_pattern(self) -> sp.csc_matrix:
        return sp.csc_matrix(sp.identity(self.n))

    @property
    def sqp_settings(self) -> SqpSettings:
        # no stall test: a two-variable NLP converges to its optimum, not to within the stall test of a mission
        return SqpSettings(0.5, 10.0, feasibility_tolerance=1e-9, tolerance=self.tolerance, stall_tolerance=0.0)

    def cost(self, v: np.ndarray) -> float:
        return float(np.sum((v - self.target) ** 2))

    def cost_derivatives(self, v: np.ndarray) -> tuple[float, np.ndarray, sp.csc_matrix]:
        return self.cost(v), 2.0 * (v - self.target), sp.csc_matrix(2.0 * sp.identity(self.n))

    def linear_violation(self, v: np.ndarray) -> float:
        Av = self.A @ v
        return float(max(np.max(self.lower - Av, initial=0.0), np.max(Av - self.upper, initial=0.0)))

    def linear_kinds(self) -> np.ndarray:
        return np.array(["bound"] * self.n, dtype=object)


class Counting(QPBackend):
    """PIQP, counting its QPs; its ``like`` copies count into the same list (the polish and the projections)."""

    name = "counting"

    def __init__(self, tolerance: float | None = None, time_limit: float | None = None) -> None:
        super().__init__(tolerance, time_limit)
        self.inner = make_backend("piqp", tolerance)
        self.calls: list[float | None] = []

    def _fresh(self, tolerance: float | None) -> QPBackend:
        out = Counting(tolerance)
        out.calls = self.calls
        return out

    def solve(self, qp: QP, x0: np.ndarray | None = None, y0: np.ndarray | None = None) -> QPResult:
        self.calls.append(self.tolerance)
        return self.inner.solve(qp, x0, y0)

    def _setup(self, qp: QP) -> None:  # pragma: no cover - solve() is overridden
        raise AssertionError

    def _solve(self, qp: QP, fresh: bool, x0: np.ndarray | None, y0: np.ndarray | None) -> QPResult:
        raise AssertionError  # pragma: no cover


def kkt_residual(nlp: QuadraticNlp, v: np.ndarray, tol: float = 1e-4) -> tuple[float, np.ndarray]:
    """(stationarity residual, multipliers) at v: multipliers of the active rows by non-negative least squares."""
    grads, active = [], []
    for b in nlp.blocks:
        assert isinstance(b, Smooth)
        if b.c(v) > -tol:
            grads.append(b.grad(v))
            active.append(b.c(v))
    for j in range(nlp.n):  # active bounds: -v_j + lower <= 0, v_j - upper <= 0
        e = np.eye(nlp.n)[j]
        if v[j] - nlp.lower[j] < tol:
            grads.append(-e)
        if nlp.upper[j] - v[j] < tol:
            grads.append(e)
    g = nlp.cost_derivatives(v)[1]
    if not grads:
        return float(np.linalg.norm(g)), np.zeros(0)
    G = np.array(grads).T
    lam, res = nnls(G, -g)
    return float(res), lam


def disc() -> QuadraticNlp:
    """Closest point of the unit disc to (2, 1): (2, 1) / sqrt(5), multiplier sqrt(5) - 1."""
    row = Smooth(lambda v: float(v @ v - 1.0), lambda v: 2.0 * v)
    return QuadraticNlp(np.array([2.0, 1.0]), [row], -10.0, 10.0)


def hyperbola() -> QuadraticNlp:
    """Closest point to the origin with x y >= 1, x, y >= 0: (1, 1), multiplier 2 (a non-convex feasible set)."""
    row = Smooth(lambda v: float(1.0 - v[0] * v[1]), lambda v: np.array([-v[1], -v[0]]))
    return QuadraticNlp(np.zeros(2), [row], 0.0, 10.0)


@pytest.mark.parametrize(
    ("make", "start", "optimum", "multiplier"),
    [
        (disc, np.array([0.0, 0.0]), np.array([2.0, 1.0]) / np.sqrt(5.0), np.sqrt(5.0) - 1.0),
        (disc, np.array([-3.0, 4.0]), np.array([2.0, 1.0]) / np.sqrt(5.0), np.sqrt(5.0) - 1.0),
        (hyperbola, np.array([3.0, 0.5]), np.array([1.0, 1.0]), 2.0),
    ],
)
def test_reaches_the_textbook_optimum_with_its_multiplier(
    make: Callable[[], QuadraticNlp], start: np.ndarray, optimum: np.ndarray, multiplier: float
) -> None:
    nlp = make()
    res = Sqp(nlp, make_backend("piqp")).solve(start)
    assert res.status is Status.CONVERGED, res.message
    np.testing.assert_allclose(res.v, optimum, atol=1e-4)
    assert res.cost == pytest.approx(nlp.cost(optimum), rel=1e-7)
    assert res.violation <= 1e-9
    stationarity, lam = kkt_residual(nlp, res.v)
    assert stationarity < 1e-3
    assert lam == pytest.approx([multiplier], abs=1e-3)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    target=st.tuples(st.floats(-3, 3), st.floats(-3, 3)).filter(lambda t: np.hypot(*t) > 1.2),
    start=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
)
@pytest.mark.slow
def test_projection_onto_the_disc_from_anywhere(target: tuple[float, float], start: tuple[float, float]) -> None:
    """From any start, the SQP ends at target / |target| (to 1e-3) with the KKT conditions holding (the cost to 1e-4:
    see :func:`test_the_final_polish_keeps_the_optimum`), from the origin's neighbourhood too, where the row's
    gradient vanishes (:func:`test_a_start_where_the_row_gradient_vanishes`)."""
    t = np.array(target)
    nlp = QuadraticNlp(t, [Smooth(lambda v: float(v @ v - 1.0), lambda v: 2.0 * v)], -10.0, 10.0)
    res = Sqp(nlp, make_backend("piqp")).solve(np.array(start))
    assert res.status is Status.CONVERGED, res.message
    np.testing.assert_allclose(res.v, t / np.linalg.norm(t), atol=1e-3)
    assert res.cost == pytest.approx((np.linalg.norm(t) - 1.0) ** 2, rel=1e-4, abs=1e-10)
    stationarity, lam = kkt_residual(nlp, res.v)
    assert stationarity < 1e-3 and np.all(lam >= 0)
    assert lam == pytest.approx([np.linalg.norm(t) - 1.0], abs=1e-3)


@pytest.mark.xfail(strict=True, reason="known: the polish QP's absolute tolerance lets a 1e-11 correction move 5e-6")
def test_the_final_polish_keeps_the_optimum() -> None:
    """The last iterate misses the disc by 7e-12, above the polish threshold (1e-12); the polish QP, solved to
    an absolute 1e-10, then moves the point 5e-6 inside the disc and the cost up by 6e-6 (relative). The
    correction it needs is 3.5e-12: a polish that solves its QP relative to the violation keeps the optimum."""
    t = np.array([2.5, 0.0])
    nlp = QuadraticNlp(t, [Smooth(lambda v: float(v @ v - 1.0), lambda v: 2.0 * v)], -10.0, 10.0)
    res = Sqp(nlp, make_backend("piqp")).solve(np.array([0.0, 2.0]))
    assert res.status is Status.CONVERGED
    assert res.cost == pytest.approx(2.25, rel=1e-7)


def test_a_start_where_the_row_gradient_vanishes() -> None:
    """At (0, 2.4e-24) the disc row's gradient is 5e-24. Divided by it (the row scaling), the row's bounds
    grew to 1e23, every QP stopped at PIQP's iteration limit with a step of 2e-14, and the SQP took that for a
    negligible step: "converged" at the start, cost 4 (the optimum is 1). Such entries are zeros in the QP now,
    and a QP stopped at its limit certifies nothing."""
    nlp = QuadraticNlp(np.array([0.0, 2.0]), [Smooth(lambda v: float(v @ v - 1.0), lambda v: 2.0 * v)], -10.0, 10.0)
    res = Sqp(nlp, make_backend("piqp")).solve(np.array([0.0, 2.3908414730079592e-24]))
    np.testing.assert_allclose(res.v, [0.0, 1.0], atol=1e-3)


def test_an_infeasible_nlp_is_reported_infeasible() -> None:
    """|v|^2 <= 1 inside bounds 2 <= v_j: no feasible point; the SQP says so (it does not claim a solution)."""
    row = Smooth(lambda v: float(v @ v - 1.0), lambda v: 2.0 * v)
    nlp = QuadraticNlp(np.zeros(2), [row], 2.0, 10.0, tolerance=1e-6)
    res = Sqp(nlp, make_backend("piqp")).solve(np.array([3.0, 3.0]))
    assert res.status is Status.INFEASIBLE
    assert res.violation > 1.0
    assert res.violations and "textbook row 0 violated by" in res.violations[0]


def test_every_qp_goes_to_the_backend_it_was_given() -> None:
    """Every QP of the solve (iterations, projections, the final polish) goes to the given backend or a fresh
    one of its kind (``like``): none falls back to another solver."""
    backend = Counting()
    res = Sqp(hyperbola(), backend).solve(np.array([30.0, -20.0]))  # off the bounds
    assert res.status is Status.CONVERGED, res.message
    assert len(backend.calls) >= res.iterations
    assert res.backend == "counting"


def test_without_a_backend_the_sqp_builds_qps_but_does_not_solve() -> None:
    sqp = Sqp(disc())
    qp, kinds = sqp.build_qp(np.zeros(2))
    assert qp.n >= 2 and "textbook" in kinds
    with pytest.raises(BackendError, match="backend"):
        sqp.solve(np.zeros(2))


@pytest.mark.parametrize(
    ("make", "start", "optimum", "radius"),
    [
        (disc, (0.0, 0.0), np.array([2.0, 1.0]) / np.sqrt(5.0), 2.0),
        (disc, (0.0, 0.0), np.array([2.0, 1.0]) / np.sqrt(5.0), 0.5),
        (hyperbola, (3.0, 0.5), np.array([1.0, 1.0]), 2.0),
        (hyperbola, (6.0, 0.2), np.array([1.0, 1.0]), 0.5),
        (hyperbola, (0.2, 8.0), np.array([1.0, 1.0]), 0.5),
    ],
)
def test_half_a_rejected_step_is_tried_before_another_qp(make, start, optimum, radius) -> None:
    """A step whose merit does not fall enough is tried at half its length (a merit evaluation, no QP) before the
    trust region shrinks: the same optimum in far fewer QPs than with that turned off, and every accepted step,
    halved ones included, decreased the merit by more than ``eta_accept`` of its model's prediction."""
    qps = {}
    for backtrack in (0.5, 0.0):
        nlp = make()
        backend = Counting()
        settings = SqpSettings(radius, 10.0, feasibility_tolerance=1e-9, tolerance=1e-10, stall_tolerance=0.0)
        sqp = Sqp(nlp, backend, settings)
        sqp.backtrack = backtrack
        res = sqp.solve(np.array(start))
        assert res.status is Status.CONVERGED
        np.testing.assert_allclose(res.v, optimum, atol=1e-4)
        for it in res.history:
            if it.accepted:
                assert it.actual >= 0 and it.ratio > sqp.eta_accept
        qps[backtrack] = len(backend.calls)
    assert qps[0.5] <= 0.7 * qps[0.0], qps
