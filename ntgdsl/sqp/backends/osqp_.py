"""OSQP through its native API: one setup, then ``update`` of values and warm starts."""

from __future__ import annotations

import time
from typing import ClassVar

import numpy as np
import osqp
import scipy.sparse as sp

from ntgdsl.errors import BackendError
from ntgdsl.sqp.backends.base import QPBackend
from ntgdsl.sqp.qp import QP, QPResult, QPStatus

_S = osqp.SolverStatus
STATUS_MAP = {
    _S.OSQP_SOLVED: QPStatus.SOLVED,
    _S.OSQP_SOLVED_INACCURATE: QPStatus.INACCURATE,
    _S.OSQP_PRIMAL_INFEASIBLE: QPStatus.INFEASIBLE,
    _S.OSQP_PRIMAL_INFEASIBLE_INACCURATE: QPStatus.INFEASIBLE,
    _S.OSQP_DUAL_INFEASIBLE: QPStatus.UNBOUNDED,
    _S.OSQP_DUAL_INFEASIBLE_INACCURATE: QPStatus.UNBOUNDED,
    _S.OSQP_MAX_ITER_REACHED: QPStatus.MAX_ITER,
    _S.OSQP_TIME_LIMIT_REACHED: QPStatus.MAX_ITER,
}


def _stack(qp: QP) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
    """OSQP has no separate box: append identity rows for lb <= x <= ub."""
    A = sp.vstack([qp.A, sp.identity(qp.n, format="csc")], format="csc")
    A.sort_indices()
    return A, np.concatenate([qp.l, qp.lb]), np.concatenate([qp.u, qp.ub])


class OsqpBackend(QPBackend):
    """OSQP 1.x (ADMM): cheap updates, warm starts, moderate accuracy."""

    name: ClassVar[str] = "osqp"
    warm_starts: ClassVar[bool] = True
    default_tolerance: ClassVar[float] = 1e-5
    """ADMM's iterations grow fast with accuracy: unicycle_patrol took 25 s at 1e-6, 12 s at 1e-5 and 4 s at
    1e-4 (27-29 SQP iterations each), the double integrator 25, 19 and 15 s; the SQP's final polish puts a
    converged plan on its rows exactly either way. 1e-4 found a worse local optimum on a mixed mission."""

    def _settings(self) -> dict:
        s = dict(
            verbose=False,
            eps_abs=self.tolerance,
            eps_rel=self.tolerance,
            max_iter=20000,
            polishing=True,
            warm_starting=True,
            adaptive_rho=True,
        )
        if self.time_limit:
            s["time_limit"] = self.time_limit
        return s

    def _setup(self, qp: QP) -> None:
        A, l, u = _stack(qp)
        self._solver = osqp.OSQP()
        t0 = time.perf_counter()
        try:
            # copies: OSQP's update() was seen to overwrite the arrays passed to setup()
            self._solver.setup(P=qp.P.copy(), q=qp.q.copy(), A=A.copy(), l=l, u=u, **self._settings())
        except (osqp.OSQPException, ValueError, TypeError, RuntimeError) as e:  # native errors become ours
            raise BackendError(f"osqp setup failed: {e}") from e
        self._setup_time = time.perf_counter() - t0

    def _solve(self, qp: QP, fresh: bool, x0: np.ndarray | None, y0: np.ndarray | None) -> QPResult:
        t0 = time.perf_counter()
        if not fresh:
            A, l, u = _stack(qp)
            self._solver.update(q=qp.q.copy(), l=l, u=u, Px=qp.P.data.copy(), Ax=A.data.copy())
        if x0 is not None:
            if y0 is not None and len(y0) == qp.m + qp.n:
                self._solver.warm_start(x=x0, y=y0)
            else:
                self._solver.warm_start(x=x0)
        setup = (self._setup_time if fresh else 0.0) + time.perf_counter() - t0
        t1 = time.perf_counter()
        res = self._solver.solve(raise_error=False)
        wall = time.perf_counter() - t1
        status = STATUS_MAP.get(res.info.status_val, QPStatus.FAILED)
        x = None if res.x is None or not np.all(np.isfinite(res.x)) else np.array(res.x, copy=True)
        y = None if res.y is None else np.array(res.y, copy=True)
        if x is None and status.usable:
            status = QPStatus.FAILED
        return QPResult(
            status,
            x,
            None if y is None else y[: qp.m],
            None if y is None else y[qp.m :],
            iterations=int(res.info.iter),
            setup_time=setup,
            solve_time=wall,
            raw_status=str(res.info.status),
            extras={"y_full": y},
        )
