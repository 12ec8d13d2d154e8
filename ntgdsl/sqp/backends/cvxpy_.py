"""The same QP stated declaratively in CVXPY (``cvxpy`` or ``cvxpy:<SOLVER>``).

The problem is restated every call (values change every SQP iteration and a
DPP-parameterised A compiles slowly at this size), so this backend measures
CVXPY's modelling overhead as well as the solver.
"""

from __future__ import annotations

import time
from typing import ClassVar

import numpy as np

from ntgdsl.errors import BackendError
from ntgdsl.sqp.backends.base import QPBackend
from ntgdsl.sqp.qp import QP, QPResult, QPStatus


def installed() -> list[str]:
    """CVXPY solvers installed here."""
    try:
        import cvxpy as cp
    except ImportError:
        return []
    return sorted(cp.installed_solvers())


def default_solver() -> str:
    """Clarabel (accurate interior point) when installed, else CVXPY's own choice."""
    return "CLARABEL" if "CLARABEL" in installed() else ""


class CvxpyBackend(QPBackend):
    """CVXPY modelling layer over any of its installed solvers."""

    name: ClassVar[str] = "cvxpy"

    def __init__(self, solver: str = "", tolerance: float | None = None, time_limit: float | None = None) -> None:
        super().__init__(tolerance, time_limit)
        self.solver = solver or default_solver()

    def _fresh(self, tolerance: float | None) -> QPBackend:
        return type(self)(self.solver, tolerance)

    def _setup(self, qp: QP) -> None:
        pass

    def _options(self) -> dict:
        t = self.tolerance
        return {
            "OSQP": dict(eps_abs=t, eps_rel=t, max_iter=20000, polishing=True),
            "CLARABEL": dict(tol_gap_abs=t, tol_gap_rel=t, tol_feas=t),
            "PIQP": dict(eps_abs=t, eps_rel=t),
            "SCS": dict(eps_abs=t, eps_rel=t),
        }.get(self.solver, {})

    def _solve(self, qp: QP, fresh: bool, x0: np.ndarray | None, y0: np.ndarray | None) -> QPResult:
        import cvxpy as cp

        t0 = time.perf_counter()
        x = cp.Variable(qp.n)
        eq = qp.l == qp.u
        lo = (~eq) & np.isfinite(qp.l)
        hi = (~eq) & np.isfinite(qp.u)
        A = qp.A.tocsr()
        cons = []
        if eq.any():
            cons.append(A[eq] @ x == qp.l[eq])
        if hi.any():
            cons.append(A[hi] @ x <= qp.u[hi])
        if lo.any():
            cons.append(A[lo] @ x >= qp.l[lo])
        fb_lo, fb_hi = np.isfinite(qp.lb), np.isfinite(qp.ub)
        if fb_lo.any():
            cons.append(x[np.flatnonzero(fb_lo)] >= qp.lb[fb_lo])
        if fb_hi.any():
            cons.append(x[np.flatnonzero(fb_hi)] <= qp.ub[fb_hi])
        P = qp.P_full()
        prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(x, cp.psd_wrap(P)) + qp.q @ x), cons)
        setup = time.perf_counter() - t0
        t1 = time.perf_counter()
        try:
            prob.solve(solver=self.solver or None, **self._options())
        except cp.error.SolverError as e:
            return QPResult(
                QPStatus.FAILED, None, setup_time=setup, solve_time=time.perf_counter() - t1, raw_status=str(e)
            )
        except (cp.error.DCPError, cp.error.ParameterError, ValueError, TypeError, RuntimeError) as e:
            raise BackendError(f"cvxpy:{self.solver} failed: {e}") from e
        wall = time.perf_counter() - t1
        status = {
            cp.OPTIMAL: QPStatus.SOLVED,
            cp.OPTIMAL_INACCURATE: QPStatus.INACCURATE,
            cp.INFEASIBLE: QPStatus.INFEASIBLE,
            cp.INFEASIBLE_INACCURATE: QPStatus.INFEASIBLE,
            cp.UNBOUNDED: QPStatus.UNBOUNDED,
            cp.USER_LIMIT: QPStatus.MAX_ITER,
        }.get(prob.status, QPStatus.FAILED)
        xv = None if x.value is None else np.asarray(x.value)
        if xv is None and status.usable:
            status = QPStatus.FAILED
        stats = prob.solver_stats
        solve_time = stats.solve_time if stats and stats.solve_time else wall
        return QPResult(
            status,
            xv,
            iterations=int(getattr(stats, "num_iters", 0) or 0),
            setup_time=setup + (wall - solve_time),
            solve_time=solve_time,
            raw_status=str(prob.status),
        )
