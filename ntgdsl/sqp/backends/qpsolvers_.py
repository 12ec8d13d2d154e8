"""Any solver installed for qpsolvers (``qpsolvers:<name>``); a fresh solver every call."""

from __future__ import annotations

import logging
import time
import warnings
from typing import ClassVar

import numpy as np
import scipy.sparse as sp

from ntgdsl.errors import BackendError
from ntgdsl.sqp.backends.base import QPBackend
from ntgdsl.sqp.qp import QP, QPResult, QPStatus

log = logging.getLogger(__name__)


def installed() -> list[str]:
    """Sparse-capable solvers qpsolvers can use here."""
    try:
        import qpsolvers
    except ImportError:
        return []
    return sorted(set(qpsolvers.available_solvers) & set(qpsolvers.sparse_solvers))


class QpsolversBackend(QPBackend):
    """qpsolvers' unified ``solve_problem``: breadth, cold solves (no factorization reuse)."""

    name: ClassVar[str] = "qpsolvers"

    def __init__(self, solver: str, tolerance: float | None = None, time_limit: float | None = None) -> None:
        super().__init__(tolerance, time_limit)
        self.solver = solver

    def _fresh(self, tolerance: float | None) -> QPBackend:
        return type(self)(self.solver, tolerance)

    def _setup(self, qp: QP) -> None:
        pass

    def _options(self) -> dict:
        t = self.tolerance
        return {
            "osqp": dict(eps_abs=t, eps_rel=t, max_iter=20000, polishing=True),
            "piqp": dict(eps_abs=t, eps_rel=t),
            "clarabel": dict(tol_gap_abs=t, tol_gap_rel=t, tol_feas=t),
            "proxqp": dict(eps_abs=t, eps_rel=0.0),
            "scs": dict(eps_abs=t, eps_rel=t),
            "highs": {},
        }.get(self.solver, {})

    def _solve(self, qp: QP, fresh: bool, x0: np.ndarray | None, y0: np.ndarray | None) -> QPResult:
        import qpsolvers

        t0 = time.perf_counter()
        eq = qp.l == qp.u
        lo = (~eq) & np.isfinite(qp.l)
        hi = (~eq) & np.isfinite(qp.u)

        G = sp.csc_matrix(sp.vstack([qp.A[hi], -qp.A[lo]], format="csc"))
        h = np.concatenate([qp.u[hi], -qp.l[lo]])
        prob = qpsolvers.Problem(
            qp.P_full(),
            qp.q,
            G if G.shape[0] else None,
            h if G.shape[0] else None,
            sp.csc_matrix(qp.A[eq]) if eq.any() else None,
            qp.l[eq] if eq.any() else None,
            qp.lb,
            qp.ub,
        )
        setup = time.perf_counter() - t0
        t1 = time.perf_counter()
        try:
            # the library never prints: solvers' warnings ("OSQP exited with status ...") go to the log
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                sol = qpsolvers.solve_problem(prob, solver=self.solver, initvals=x0, verbose=False, **self._options())
        except (qpsolvers.QPError, ValueError, TypeError, RuntimeError, ArithmeticError) as e:
            raise BackendError(f"qpsolvers:{self.solver} failed: {e}") from e
        wall = time.perf_counter() - t1
        for w in caught:
            log.debug("qpsolvers:%s: %s", self.solver, w.message)
        x = None if sol.x is None else np.asarray(sol.x, dtype=float)
        if x is None or x.shape != (qp.n,) or not np.all(np.isfinite(x)):
            return QPResult(QPStatus.FAILED, None, setup_time=setup, solve_time=wall, raw_status="not found")
        # not "found" but a finite x (OSQP "solved inaccurate", an iteration limit): a step of reduced
        # accuracy, as the native backends report it; the SQP's ratio test judges it
        status = QPStatus.SOLVED if sol.found else QPStatus.INACCURATE
        y = np.zeros(qp.m)
        if sol.y is not None and eq.any():
            y[eq] = sol.y
        if sol.z is not None and G.shape[0]:
            nh = int(hi.sum())
            y[hi] += sol.z[:nh]
            y[lo] -= sol.z[nh:]
        # iteration counts: extras["info"].iter (osqp, piqp, proxqp) or extras["iter"] (scs); clarabel and highs give
        # none
        extras = sol.extras if isinstance(sol.extras, dict) else {}
        info = extras.get("info")
        iters = int(getattr(info, "iter", 0) or extras.get("iter", 0) or 0)
        return QPResult(
            status,
            x,
            y,
            sol.z_box,
            iterations=iters,
            setup_time=setup,
            solve_time=wall,
            raw_status="found" if sol.found else "not found (x returned)",
        )
