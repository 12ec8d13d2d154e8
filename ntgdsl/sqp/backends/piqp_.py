"""PIQP through its native API (interior point): one setup, then ``update`` of values."""

from __future__ import annotations

import time
from typing import ClassVar

import numpy as np
import piqp

from ntgdsl.errors import BackendError
from ntgdsl.sqp.backends.base import QPBackend
from ntgdsl.sqp.qp import QP, QPResult, QPStatus

STATUS_MAP = {
    piqp.PIQP_SOLVED: QPStatus.SOLVED,
    piqp.PIQP_PRIMAL_INFEASIBLE: QPStatus.INFEASIBLE,
    piqp.PIQP_DUAL_INFEASIBLE: QPStatus.UNBOUNDED,
    piqp.PIQP_MAX_ITER_REACHED: QPStatus.MAX_ITER,
    piqp.PIQP_NUMERICS: QPStatus.FAILED,
}


class PiqpBackend(QPBackend):
    """PIQP (proximal interior point): accurate, iteration count independent of warm start."""

    name: ClassVar[str] = "piqp"
    preconditioner_iter: ClassVar[int] = 0
    """PIQP's own Ruiz equilibration passes (its default 10). The SQP hands it a QP already scaled (steps in
    trust-box units, rows divided by their largest entry: :meth:`ntgdsl.sqp.qp.QP.scaled`), so none: its set-up
    costs 20 % less (0.2-0.35 ms of 0.7-1.8 ms on the paper mission's QPs) for the same interior-point
    iterations on every shipped mission and every ``bench_scale`` row but one (crossings 32: 28 -> 29 SQP
    iterations, cost -0.01 %)."""

    def _split(self, qp: QP) -> dict:
        eq = qp.l == qp.u
        A = qp.A[eq].tocsc() if eq.any() else None
        G = qp.A[~eq].tocsc() if (~eq).any() else None
        for M in (A, G):
            if M is not None:
                M.sort_indices()
        return dict(
            P=qp.P,
            c=qp.q,
            A=A,
            b=qp.l[eq] if eq.any() else None,
            G=G,
            h_l=qp.l[~eq] if G is not None else None,
            h_u=qp.u[~eq] if G is not None else None,
            x_l=qp.lb,
            x_u=qp.ub,
        )

    def _setup(self, qp: QP) -> None:
        self._solver = piqp.SparseSolver()
        s = self._solver.settings
        s.verbose = False
        s.compute_timings = True
        s.eps_abs = self.tolerance
        s.eps_rel = self.tolerance
        # the duality-gap test defaults to 1e-8 / 1e-9 whatever eps_abs says: make it agree
        s.eps_duality_gap_abs = self.tolerance
        s.eps_duality_gap_rel = self.tolerance
        s.max_iter = 500
        # PIQP lets its regularization fall to 1e-13 by default; near-degenerate SQP QPs (two rows of one
        # separation sample, nearly parallel) then stalled at a dual residual of 1e-2 for 500 iterations,
        # while a floor of 1e-10 solved them in ~30
        s.reg_finetune_lower_limit = 1e-10
        s.preconditioner_iter = self.preconditioner_iter
        t0 = time.perf_counter()
        try:
            self._solver.setup(**self._split(qp))
        except (ValueError, TypeError, RuntimeError) as e:  # pybind11 maps the C++ errors to these
            raise BackendError(f"piqp setup failed: {e}") from e
        self._setup_time = time.perf_counter() - t0
        self._eq = qp.l == qp.u

    def _solve(self, qp: QP, fresh: bool, x0: np.ndarray | None, y0: np.ndarray | None) -> QPResult:
        t0 = time.perf_counter()
        if not fresh:
            self._solver.update(**self._split(qp))
        setup = (self._setup_time if fresh else 0.0) + time.perf_counter() - t0
        t1 = time.perf_counter()
        status = STATUS_MAP.get(self._solver.solve(), QPStatus.FAILED)
        wall = time.perf_counter() - t1
        r = self._solver.result
        x = np.array(r.x, copy=True) if status.usable else None
        y = z = None
        if x is not None:
            # rows: equality duals y, inequality duals z_u - z_l; box z_bu - z_bl (Px + q + A'y + z = 0)
            y = np.zeros(qp.m)
            y[self._eq] = np.array(r.y)
            y[~self._eq] = np.asarray(r.z_u) - np.asarray(r.z_l)
            z = np.array(r.z_bu) - np.array(r.z_bl)
        return QPResult(
            status,
            x,
            y,
            z,
            iterations=int(r.info.iter),
            setup_time=setup,
            solve_time=wall,
            raw_status=str(r.info.status),
        )
