"""Every installed QP backend on a small random convex QP: status, KKT residuals, agreement, updates, errors."""

from __future__ import annotations

import time

import numpy as np
import pytest
import scipy.sparse as sp

import missions as small
import ntgdsl
from ntgdsl.errors import UnknownBackend
from ntgdsl.sqp.backends import NATIVE, available_backends, make_backend
from ntgdsl.sqp.qp import QP, QPStatus

BACKENDS = available_backends()
TOL = 1e-9
"""Tolerance asked of the solvers; the checks below allow 1e-5 (scaled)."""
SLOW = 5.0
"""Backends whose first solve takes longer than this [s] are skipped."""


def random_qp(seed: int, n: int = 12, m: int = 9, n_eq: int = 3, pattern_from: QP | None = None) -> QP:
    """A feasible, strictly convex QP in canonical form with ``n_eq`` equality rows, some one-sided rows
    and some free variables. With ``pattern_from``, the same sparsity patterns with new values."""
    rng = np.random.default_rng(seed)
    if pattern_from is None:
        A = sp.random(m, n, density=0.5, random_state=rng, data_rvs=lambda k: rng.normal(0, 1, k)).tocsc()
        A = (A + sp.csc_matrix((np.full(m, 1.0), (np.arange(m), np.arange(m) % n)), shape=(m, n))).tocsc()
    else:
        A = pattern_from.A.copy()
        A.data = A.data + rng.normal(0, 0.3, A.nnz)
    A.sort_indices()
    M = rng.normal(0, 1, (n, n))
    P = sp.triu(sp.csc_matrix(M @ M.T + 0.5 * np.eye(n)), format="csc")
    P.sort_indices()
    q = rng.normal(0, 3, n)
    x_feas = rng.normal(0, 1, n)
    Ax = A @ x_feas
    l = Ax - rng.uniform(0.1, 1.0, m)
    u = Ax + rng.uniform(0.1, 1.0, m)
    l[:n_eq] = u[:n_eq] = Ax[:n_eq]
    l[n_eq] = -np.inf  # one-sided rows
    u[n_eq + 1] = np.inf
    lb = x_feas - rng.uniform(0.05, 0.5, n)
    ub = x_feas + rng.uniform(0.05, 0.5, n)
    lb[:2], ub[:2] = -np.inf, np.inf  # free variables
    if pattern_from is not None:
        for a, b in ((l, pattern_from.l), (u, pattern_from.u), (lb, pattern_from.lb), (ub, pattern_from.ub)):
            a[~np.isfinite(b)] = b[~np.isfinite(b)]
        assert P.nnz == pattern_from.P.nnz
    return QP(P, q, A, l, u, lb, ub)


def scale_of(qp: QP) -> float:
    finite = np.concatenate([v[np.isfinite(v)] for v in (qp.l, qp.u, qp.lb, qp.ub)] + [qp.q])
    return max(1.0, float(np.abs(finite).max()))


@pytest.fixture(scope="module")
def qp() -> QP:
    return random_qp(0)


@pytest.fixture(scope="module")
def reference(qp):
    """piqp's solution at a tight tolerance."""
    res = make_backend("piqp", 1e-10).solve(qp)
    assert res.status is QPStatus.SOLVED
    return res


def _solve_or_skip(name: str, qp: QP):
    backend = make_backend(name, TOL)
    t0 = time.perf_counter()
    res = backend.solve(qp)
    if time.perf_counter() - t0 > SLOW:
        pytest.skip(f"{name} took more than {SLOW:g} s")
    return backend, res


def test_random_qp_is_well_formed(qp):
    assert qp.n == 12 and qp.m == 9
    assert (qp.l == qp.u).sum() == 3
    assert np.allclose(sp.tril(qp.P, -1).toarray(), 0.0)
    assert np.linalg.eigvalsh(qp.P_full().toarray()).min() > 0
    assert qp.P.format == "csc" and qp.A.format == "csc"


@pytest.mark.parametrize("name", BACKENDS)
def test_backend_solves_and_satisfies_kkt(name, qp, reference):
    backend, res = _solve_or_skip(name, qp)
    assert res.status is QPStatus.SOLVED, (name, res.status, res.raw_status)
    assert res.x is not None and res.x.shape == (qp.n,)
    s = scale_of(qp)
    assert qp.primal_residual(res.x) <= 1e-5 * s, qp.primal_residual(res.x)
    if res.y is not None and res.z is not None:
        assert res.y.shape == (qp.m,) and res.z.shape == (qp.n,)
        dual = qp.dual_residual(res.x, res.y, res.z)
        assert dual <= 1e-5 * max(s, float(np.abs(qp.P_full() @ res.x).max())), dual
    assert qp.objective(res.x) == pytest.approx(qp.objective(reference.x), rel=1e-5, abs=1e-5)
    np.testing.assert_allclose(res.x, reference.x, atol=1e-4 * s)
    assert backend.setups == 1
    assert res.solve_time >= 0 and res.setup_time >= 0


@pytest.mark.parametrize("name", [b for b in BACKENDS if b in NATIVE])
def test_native_backends_return_duals(name, qp):
    _, res = _solve_or_skip(name, qp)
    assert res.y is not None and res.z is not None
    # equality rows and active bounds carry multipliers; inactive inequality rows none
    Ax = qp.A @ res.x
    inactive = (Ax > qp.l + 1e-4) & (Ax < qp.u - 1e-4)
    assert np.abs(res.y[inactive]).max(initial=0.0) <= 1e-5


@pytest.mark.parametrize("name", BACKENDS)
def test_update_with_same_pattern(name, qp):
    """A second QP with the same patterns and new values: solved right, without a new setup."""
    qp2 = random_qp(1, pattern_from=qp)
    assert qp2.pattern_key() == qp.pattern_key()
    backend, res1 = _solve_or_skip(name, qp)
    res2 = backend.solve(qp2, res1.x if res1.x is not None else None)
    assert backend.setups == 1, "same pattern must not set the solver up again"
    assert res2.status is QPStatus.SOLVED
    fresh = make_backend("piqp", 1e-10).solve(qp2)
    s = scale_of(qp2)
    assert qp2.primal_residual(res2.x) <= 1e-5 * s
    assert qp2.objective(res2.x) == pytest.approx(qp2.objective(fresh.x), rel=1e-5, abs=1e-5)
    np.testing.assert_allclose(res2.x, fresh.x, atol=1e-4 * s)
    # a different pattern sets up again
    qp3 = random_qp(2, n=8, m=5, n_eq=2)
    res3 = backend.solve(qp3)
    assert res3.status is QPStatus.SOLVED
    assert backend.setups == 2


@pytest.mark.parametrize("name", BACKENDS)
def test_results_survive_the_next_solve(name, qp):
    """A QPResult keeps its values after the backend solves another QP (no views into solver memory).

    Regression: piqp's result.x used to be returned as a view of the solver's buffer.
    """
    qp2 = random_qp(1, pattern_from=qp)
    backend, res1 = _solve_or_skip(name, qp)
    x1 = res1.x.copy()
    y1 = None if res1.y is None else res1.y.copy()
    z1 = None if res1.z is None else res1.z.copy()
    backend.solve(qp2)
    np.testing.assert_array_equal(res1.x, x1)
    if y1 is not None:
        np.testing.assert_array_equal(res1.y, y1)
    if z1 is not None:
        np.testing.assert_array_equal(res1.z, z1)


@pytest.mark.parametrize("name", [b for b in BACKENDS if b in NATIVE])
def test_native_infeasible_qp(name):
    n = 3
    A = sp.csc_matrix(np.array([[1.0, 0, 0], [1.0, 0, 0]]))
    qp = QP(
        sp.identity(n, format="csc"),
        np.zeros(n),
        A,
        np.array([1.0, -np.inf]),
        np.array([np.inf, 0.0]),
        np.full(n, -10.0),
        np.full(n, 10.0),
    )
    res = make_backend(name, 1e-8).solve(qp)
    assert res.status in (QPStatus.INFEASIBLE, QPStatus.FAILED, QPStatus.MAX_ITER)
    assert res.status is not QPStatus.SOLVED


def test_native_backends_installed():
    assert "osqp" in BACKENDS and "piqp" in BACKENDS


@pytest.mark.parametrize("bad", ["nope", "qpsolvers:nope", "cvxpy:NOPE", "OSQP", ""])
def test_unknown_backend_lists_installed(bad):
    with pytest.raises(UnknownBackend) as e:
        make_backend(bad)
    msg = str(e.value)
    assert f"'{bad}'" in msg
    for name in BACKENDS:
        assert name in msg


def test_solve_with_unknown_backend_raises_before_solving():
    with pytest.raises(UnknownBackend, match="installed: .*piqp"):
        ntgdsl.solve(small.load("one_robot_one_target"), backend="nope")


def test_qpsolvers_inaccurate_step_is_usable_and_quiet(qp, reference):
    """qpsolvers reports found = False when OSQP stops short ("solved inaccurate", iteration limit) but
    still returns its x: that is a step of reduced accuracy, as the native backends report it (the SQP's
    ratio test judges it), not a failure, and the solver's warning goes to the log, not to the user."""
    import warnings

    if "qpsolvers:osqp" not in available_backends():
        pytest.skip("qpsolvers has no osqp here")
    backend = make_backend("qpsolvers:osqp", 1e-12)
    backend._options = lambda: dict(eps_abs=1e-12, eps_rel=1e-12, max_iter=5, polishing=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = backend.solve(qp)
    assert not [w for w in caught if "OSQP" in str(w.message)]
    assert res.status is QPStatus.INACCURATE and res.status.usable
    assert res.x is not None and np.all(np.isfinite(res.x)) and res.x.shape == (qp.n,)
    assert np.abs(res.x - reference.x).max() > 1e-9  # really stopped short
    # with the usual settings the same backend solves it
    assert make_backend("qpsolvers:osqp", 1e-9).solve(qp).status is QPStatus.SOLVED
