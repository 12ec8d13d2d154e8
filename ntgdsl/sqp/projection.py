"""The SQP's accurate side QPs: onto the linear rows (:meth:`Projection.project`), back onto them after an inexact
step (:meth:`~Projection.restore`), a converged plan exactly onto its near-active rows (:meth:`~Projection.polish`),
and the second-order correction of a step (:meth:`~Projection.second_order_step`).

Each is solved by the SQP's own backend, or a fresh one of its kind at a tighter tolerance
(:meth:`ntgdsl.sqp.backends.base.QPBackend.like`): whatever backend the user chose does all the work.
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp

from ntgdsl.errors import BackendError
from ntgdsl.sqp.backends.base import QPBackend
from ntgdsl.sqp.merit import Merit, Values
from ntgdsl.sqp.problem import Problem
from ntgdsl.sqp.qp import QP, QPResult, QPStatus
from ntgdsl.sqp.qp_model import QPModel, Rows

log = logging.getLogger(__name__)

RESTORE_TOLERANCE = 1e-9
"""QP tolerance of a restoration onto the linear rows after an inexact step."""
POLISH_TOLERANCE = 1e-10
"""QP tolerance of the final polish."""


NO_BACKEND = "the SQP was built without a QP backend: it can build QPs, not solve them"


class LinearInfeasible(Exception):
    """The linear rows alone admit no point."""


class Projection:
    """The side QPs of one SQP (see the module docstring): its problem, QP model, merit and backend."""

    def __init__(
        self, problem: Problem, model: QPModel, merit: Merit, backend: QPBackend | None, qp_tolerance: float | None
    ) -> None:
        self.problem, self.model, self.merit, self.backend = problem, model, merit, backend
        self.qp_tolerance = qp_tolerance

    def _backend(self, tolerance: float | None) -> QPBackend:
        """A fresh backend of the SQP's kind at ``tolerance`` (these QPs' patterns differ from the steps')."""
        if self.backend is None:
            raise BackendError(NO_BACKEND)
        return self.backend.like(tolerance)

    def project(self, v0: np.ndarray, backend: QPBackend | None = None) -> np.ndarray:
        """Closest point to v0 satisfying the linear rows (one QP), if v0 does not already.

        ``backend`` solves it (default: a fresh solver of the SQP's kind at its QP tolerance).
        """
        problem, model = self.problem, self.model
        if problem.linear_violation(v0) <= 1e-9:
            return v0
        n = problem.n
        b = backend or self._backend(self.qp_tolerance)
        Av = problem.A @ v0
        # nearest in the trust box's metric (a duration's second weighs as much as its speed's metres)
        qp = QP(
            sp.diags(1.0 / model.scale**2, format="csc"),
            np.zeros(n),
            problem.A.tocsc(),
            problem.lower - Av,
            problem.upper - Av,
            np.full(n, -np.inf),
            np.full(n, np.inf),
        )
        res, _ = self.model.solve(b, qp, None)
        if res.status is QPStatus.INFEASIBLE:
            kinds = self.conflict(v0, b)
            raise LinearInfeasible(
                "these linear constraints contradict each other: " + "; ".join(_kind_text(k) for k in kinds)
                if kinds
                else "the linear constraints cannot all hold together (start positions and velocities, continuity, "
                "input/speed bounds, target regions, formation offsets and distances, timing)"
            )
        if res.x is None:
            raise BackendError(
                f"projection of the initial guess onto the linear constraints failed: {res.status.value}"
            )
        log.info("initial guess projected onto the linear constraints (moved %.3g)", np.abs(res.x).max())
        return v0 + res.x

    def conflict(self, v0: np.ndarray, backend: QPBackend) -> list[str]:
        """The kinds of the linear rows that contradict each other, user rows first (empty if that is not found).

        The elastic problem ``min sum(s+ + s-)`` over ``l <= A v + s- - s+ <= u``, s >= 0 (one LP, with a small
        proximal term) is always feasible; its multipliers are a Farkas certificate of the original rows'
        infeasibility, nonzero exactly on rows that take part in a contradiction."""
        problem = self.problem
        A, m, n = problem.A.tocsc(), problem.A.shape[0], problem.n
        Av = problem.A @ v0
        eye = sp.identity(m, format="csc")
        qp = QP(
            sp.diags(np.concatenate([1e-6 / self.model.scale**2, np.zeros(2 * m)]), format="csc"),
            np.concatenate([np.zeros(n), np.ones(2 * m)]),
            sp.hstack([A, -eye, eye], format="csc"),
            problem.lower - Av,
            problem.upper - Av,
            np.concatenate([np.full(n, -np.inf), np.zeros(2 * m)]),
            np.full(n + 2 * m, np.inf),
        )
        res = backend.solve(qp)
        if res.y is None or not res.status.usable:
            return []
        rows = np.flatnonzero(np.abs(res.y) > 1e-3)
        known = problem.linear_kinds()
        kinds = sorted({str(known[r]) if r < len(known) else f"linear row {r}" for r in rows})
        return sorted(kinds, key=lambda k: not k.startswith("user:"))

    def restore(self, v: np.ndarray) -> np.ndarray:
        """v projected onto the linear rows accurately (:data:`RESTORE_TOLERANCE`); v if that fails."""
        try:
            return self.project(v, self._backend(RESTORE_TOLERANCE))
        except (BackendError, LinearInfeasible):
            return v

    def polish(self, v: np.ndarray, vals: Values) -> np.ndarray:
        """The point nearest v (in trust-box units) on every linear row and every near-active nonlinear row's
        linearization, by one accurate QP (:data:`POLISH_TOLERANCE`), if it is more feasible than v; else v.

        A converged iterate may miss rows by the QP backend's accuracy (OSQP, SCS: 1e-6 s on a minimum
        duration, 1e-6 rad/s on a turn rate), which the independent checker, stricter, refuses; from there
        one exact step lands on them to second order (|d|^2, about 1e-12).
        """
        problem, n = self.problem, self.problem.n
        rows, cols, data, cs = [], [], [], []
        off = 0
        for block, (ids, c) in zip(self.merit.blocks, vals, strict=True):
            sel = ids[c > -1e-3]
            if not len(sel):
                continue
            lin = block.linearize(v, sel, None)
            rows.append(lin.row + off)
            cols.append(lin.col)
            data.append(lin.val)
            cs.append(lin.row_values)
            off += len(lin.owner)
        Jn = (
            sp.csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(off, n))
            if off
            else sp.csr_matrix((0, n))
        )
        c = np.concatenate(cs) if off else np.zeros(0)
        Av = problem.A @ v
        w = 1.0 / self.model.scale**2
        qp = QP(
            sp.diags(w, format="csc"),
            np.zeros(n),
            sp.vstack([problem.A, Jn]).tocsc(),
            np.concatenate([problem.lower - Av, np.full(off, -np.inf)]),
            np.concatenate([problem.upper - Av, -c]),
            np.full(n, -np.inf),
            np.full(n, np.inf),
        )
        try:
            res, _ = self.model.solve(self._backend(POLISH_TOLERANCE), qp, None)
        except BackendError:
            return v
        if res.x is None or not res.status.usable:
            return v
        v2 = v + res.x
        before = max(self.merit.max_violation(vals), problem.linear_violation(v))
        after = max(self.merit.max_violation(self.merit.values(v2, 0.0)), problem.linear_violation(v2))
        if after < before:
            log.info("converged plan polished onto its rows (largest violation %.2g -> %.2g)", before, after)
            return v2
        return v

    def final(
        self, v: np.ndarray, converged: bool, tol: float, polish_above: float
    ) -> tuple[np.ndarray, float, list[str]]:
        """The plan an SQP returns at its last iterate v: polished if it ``converged`` but misses its rows by more
        than ``polish_above`` times ``tol``; with its largest violation and the descriptions of its worst rows."""
        vals = self.merit.values(v, 0.0)  # the rows near active: the polish's and the report's (usually cached)
        if converged and max(Merit.max_violation(vals), self.problem.linear_violation(v)) > polish_above * tol:
            v = self.polish(v, vals)
            vals = self.merit.values(v, 0.0)
        worst = self.merit.worst_rows(v, vals, tol)
        return v, max([w[0] for w in worst] + [0.0, self.problem.linear_violation(v)]), [w[1] for w in worst]

    def second_order_step(
        self, qp: QP, rows: Rows, v: np.ndarray, d: np.ndarray, x0: np.ndarray | None
    ) -> tuple[np.ndarray, QPResult, np.ndarray | None] | None:
        """The step of ``qp`` with the nonlinear rows' values taken at the trial ``v + d`` (Nocedal & Wright 18.3),
        which pulls a step back onto curved constraints; with its result and scaled solution, or None."""
        c_new = []
        for block, ids in rows.parts:
            all_ids, all_c = block.values_within(v + d, 0.0)  # the trial's merit evaluated them; the rest directly
            pos = np.searchsorted(all_ids, ids)
            found = (pos < len(all_ids)) & (all_ids[np.minimum(pos, len(all_ids) - 1)] == ids)
            c = np.empty(len(ids))
            c[found] = all_c[pos[found]]
            if not found.all():  # rows past the trial's horizon: evaluate them directly
                c[~found] = block.linearize(v + d, ids[~found]).value
            c_new.append(c)
        c_all = np.concatenate(c_new)
        m_lin = len(self.model.kept_linear)
        u = qp.u.copy()
        offset = 0.0 if rows.offset is None else rows.offset
        u[m_lin:] = -(c_all[rows.owner] + offset - rows.jac_dot(d))
        qp2 = QP(qp.P, qp.q, qp.A, qp.l, u, qp.lb, qp.ub)
        try:
            if self.backend is None:
                raise BackendError(NO_BACKEND)
            res, x_scaled = self.model.solve(self.backend, qp2, x0)
        except BackendError:
            return None
        if res.x is None or not res.status.usable:
            return None
        return res.x[: self.problem.n], res, x_scaled


KIND_TEXT = {
    "temporal": "the timing (durations, windows, relations)",
    "start": "the start positions and velocities",
    "continuity": "continuity",
    "target_region": "the target regions",
}
"""How the conflict message names a kind of linear row (others: the kind, its underscores as spaces)."""


def _kind_text(kind: str) -> str:
    """A kind of linear row as the message says it: a user constraint by its name."""
    if kind.startswith("user:"):
        return f"user constraint '{kind[5:]}'"
    return KIND_TEXT.get(kind, kind.replace("_", " "))
