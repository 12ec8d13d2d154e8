r"""The convex model of the NLP at one iterate: the QP one SQP iteration solves.

In the step d and slacks s >= 0, with the penalty weight mu and trust radius Delta:

.. math::

    \min_{d, s}\; \nabla J^T d + \tfrac12 d^T \nabla^2 J\, d + \mu\, w^T s
    \quad\text{s.t.}\quad l - A v \le A d \le u - A v,\;
    c(v) + \nabla c(v) d \le s,\; |d_j| \le \Delta\, \sigma_j

(w: row weights, 1 except where a row set changes with v; sigma_j is 1 [m] for coefficients and
2/v_ref [s] for durations). Linear rows are exact and hard; those with a single nonzero (minimum
durations, target slabs along x or y) enter as bounds on d_j, intersected with the trust box, and a
linear inequality that no step inside the box can reach is left out. Nonlinear rows enter when they
may become active (value above minus a screening distance, thinned by their term) or were violated
at a rejected trial ("sticky"); each term linearizes its own rows (its model may use the trust box,
:class:`~ntgdsl.transcription.terms.base.StepBox`), and only rows violated at v get a slack, shared by the QP rows
of one row id. Building needs no solver: ``ntg qp`` prints this QP.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ntgdsl.sqp.backends.base import QPBackend
from ntgdsl.sqp.problem import ConstraintBlock, Problem, StepBox, member
from ntgdsl.sqp.qp import QP, QPResult


def variable_bounds(
    A: sp.csr_matrix | sp.csc_matrix, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inequality rows with a single nonzero, ``l <= a x_j <= u``, as bounds on x_j.

    Returns (mask of those rows, lower and upper bound of every variable, +-inf where none).
    Interior-point backends treat bounds far more cheaply than rows; equalities stay rows.
    """
    A = A if isinstance(A, sp.csr_matrix) else sp.csr_matrix(A)
    nnz = np.diff(A.indptr)
    single = (nnz == 1) & (lower < upper)
    r = np.flatnonzero(single)
    j = A.indices[A.indptr[r]]
    a = A.data[A.indptr[r]]
    lo, hi = lower[r] / a, upper[r] / a
    lo, hi = np.where(a > 0, lo, hi), np.where(a > 0, hi, lo)
    xl = np.full(A.shape[1], -np.inf)
    xu = np.full(A.shape[1], np.inf)
    np.maximum.at(xl, j, lo)
    np.minimum.at(xu, j, hi)
    return single, xl, xu


@dataclass
class Rows:
    """Screened nonlinear rows at one iterate, linearized: the QP's model of them.

    A row id may have several QP rows (:attr:`ntgdsl.transcription.terms.base.Linearization.group`); ``c`` and the
    Jacobian are per QP row, ``owner`` maps each QP row to its id's position in the concatenated ``parts``.
    The Jacobian is kept as its entries (``jac_row``, ``jac_col``, ``jac_val``: a position may repeat, the
    entries add up), which is what the QP's matrix is assembled from; :attr:`J` builds the matrix.
    """

    jac_row: np.ndarray
    jac_col: np.ndarray
    jac_val: np.ndarray
    n: int
    """Number of NLP variables (the Jacobian's columns)."""
    c: np.ndarray
    owner: np.ndarray
    parts: list[tuple[ConstraintBlock, np.ndarray]]  # (term, ids) in row order
    qp_rows: list[int] = field(default_factory=list)  # QP rows of each part
    offset: np.ndarray | None = None
    """Per QP row, ``c`` minus its id's value (<= 0; :attr:`Linearization.offset`), None: all 0."""

    @property
    def J(self) -> sp.csr_matrix:
        """The Jacobian of the QP rows, (QP rows, n)."""
        return sp.csr_matrix((self.jac_val, (self.jac_row, self.jac_col)), shape=(len(self.c), self.n))

    def jac_dot(self, d: np.ndarray) -> np.ndarray:
        """J @ d, from the entries."""
        return np.bincount(self.jac_row, weights=self.jac_val * d[self.jac_col], minlength=len(self.c))

    @property
    def n_ids(self) -> int:
        """Number of row ids."""
        return sum(len(ids) for _, ids in self.parts)

    def id_values(self) -> np.ndarray:
        """c(v) of every id (each of its QP rows has it)."""
        out = np.zeros(self.n_ids)
        out[self.owner] = self.c if self.offset is None else self.c - self.offset
        return out

    def violation(self, lin: np.ndarray) -> np.ndarray:
        """Each id's modelled violation: the largest positive part of its QP rows' values ``lin``."""
        out = np.zeros(self.n_ids)
        np.maximum.at(out, self.owner, np.maximum(lin, 0.0))
        return out


class QPModel:
    """Builds the QP of each SQP iteration for one problem (state: the sticky rows)."""

    eps_prox = 1e-6
    """Proximal weight added to the Hessian's diagonal (the effort term is singular along translations), in
    the trust box's units (so 1e-6 per m^2 of coefficient step for 100 m legs)."""

    def __init__(self, problem: Problem) -> None:
        self.problem = tr = problem
        self.blocks = problem.blocks
        """The problem's constraint blocks, in the order of every ``vals`` list."""
        self.scale = problem.step_scale
        """sigma_j of the trust box (:attr:`Problem.step_scale`)."""
        f = tr.length_scale / 100.0
        self._prox = self.eps_prox / (f * self.scale) ** 2  # per variable: eps in units of the trust box
        self.sticky: dict[int, set[int]] = {i: set() for i in range(len(self.blocks))}
        A = tr.A if isinstance(tr.A, sp.csr_matrix) else sp.csr_matrix(tr.A)
        self._A = A if A.has_canonical_format else A.copy()
        self._A.sum_duplicates()  # canonical (as transcribe builds it): the QP takes its entries as they stand
        self._A_row = np.repeat(np.arange(A.shape[0]), np.diff(self._A.indptr))  # row of each entry
        self._abs_data = np.abs(self._A.data)
        self._eq = tr.lower == tr.upper
        self.kept_linear = np.arange(len(tr.lower))
        """The linear rows (of ``tr.A``) in the last QP built."""
        self.box: StepBox | None = None
        """The trust box of the last :meth:`rows`."""
        self.row_penalty = np.zeros(0)
        """The l1 weight of every nonlinear row id in the last QP built."""
        self.bound_rows, self._xl, self._xu = variable_bounds(tr.A, tr.lower, tr.upper)
        self.bounds_contradict = bool(np.any(self._xl > self._xu + 1e-9 * (1.0 + np.abs(self._xu))))
        """Whether two single-variable rows of one variable admit no value (a QP then holds one of them)."""
        H = tr.hessian_pattern
        # position of every diagonal entry in the data of the (fixed-pattern, sorted) upper-triangle Hessian
        self._diag = H.indptr[1:] - 1
        assert np.array_equal(H.indices[self._diag], np.arange(tr.n)), "Hessian pattern lacks its diagonal"

    def rows(
        self, v: np.ndarray, vals: list, radius: float, timing: float = 1.0, last_step: np.ndarray | None = None
    ) -> Rows:
        """Screened (and thinned) nonlinear rows at v, linearized; the screen widens with the trust radius.

        ``vals`` are every term's (ids, values) at v; ``timing`` the separation's timing allowance; ``last_step``
        the step that led to v (:attr:`StepBox.last_step`).
        """
        box = StepBox(radius, self.scale, timing, last_step)
        self.box = box
        rows, cols, data, cs, offsets, owners, parts, counts = [], [], [], [], [], [], [], []
        off = n_ids = 0
        for ti, (term, (ids, c)) in enumerate(zip(self.blocks, vals, strict=True)):
            keep = c > -term.screen_distance(radius) if term.screened else np.ones(len(c), bool)
            sel = term.thin(ids[keep], c[keep])
            if self.sticky[ti]:
                sel = np.union1d(sel, np.fromiter(self.sticky[ti], int))
                # a row once violated stays however far from active it is now (the values at v may leave it out),
                # but not past the current horizon, where it would repeat the last row
                known = member(sel, ids)
                known[~known] = term.has_rows(v, sel[~known])
                sel = sel[known]
            if not len(sel):
                continue
            lin = term.linearize(v, sel, box)
            owner = lin.owner
            rows.append(lin.row + off)
            cols.append(lin.col)
            data.append(lin.val)
            cs.append(lin.row_values)
            offsets.append(np.zeros(len(owner)) if lin.offset is None else lin.offset)
            owners.append(owner + n_ids)
            parts.append((term, sel))
            counts.append(len(owner))
            off += len(owner)
            n_ids += len(sel)
        n = self.problem.n
        if not parts:
            return Rows(np.zeros(0, int), np.zeros(0, int), np.zeros(0), n, np.zeros(0), np.zeros(0, int), [])
        return Rows(
            np.concatenate(rows),
            np.concatenate(cols),
            np.concatenate(data),
            n,
            np.concatenate(cs),
            np.concatenate(owners),
            parts,
            counts,
            np.concatenate(offsets),
        )

    def assemble(self, v: np.ndarray, mu: float, radius: float, rows: Rows) -> tuple[QP, float, np.ndarray]:
        """The QP at v (penalty mu, trust radius [m]) with the nonlinear rows ``rows``; also the cost and
        its gradient at v. Sets :attr:`kept_linear` and :attr:`row_penalty` for this QP."""
        tr = self.problem
        # only rows violated at v need a slack: the others hold at d = 0, so the QP stays feasible,
        # and the LP-like slack block is what slows first-order solvers (OSQP) most
        # (one slack per violated row id, shared by its QP rows)
        slacked = np.flatnonzero(rows.id_values() > 0)
        slack_of = np.full(rows.n_ids, -1)
        slack_of[slacked] = np.arange(len(slacked))
        slack_rows = np.flatnonzero(slack_of[rows.owner] >= 0)
        n, ns, mr = tr.n, len(slacked), len(rows.c)
        J0, g, H = tr.cost_derivatives(v)
        # the Hessian's upper-triangle pattern holds the diagonal: add the proximal term in place,
        # and give the slack columns empty columns
        H.data[self._diag] += self._prox
        P = sp.csc_matrix(
            (H.data, H.indices, np.concatenate([H.indptr, np.full(ns, H.indptr[-1])])), shape=(n + ns, n + ns)
        )
        w = np.concatenate([term.weights(v, ids) for term, ids in rows.parts]) if rows.parts else np.zeros(0)
        self.row_penalty = mu * w  # l1 weight of every nonlinear row in the model merit
        q = np.concatenate([g, self.row_penalty[slacked]])
        box = radius * self.scale
        Av = tr.A @ v
        # single-variable rows (duration minima, target slabs along x or y) tighten the trust box; like
        # the rows they stand for they are hard, so a step also restores a bound an inexact QP left
        # violated at v (beyond the box if it must)
        lo, hi = self._xl - v, self._xu - v
        lbx, ubx = np.maximum(-box, lo), np.minimum(box, hi)
        out = lbx > ubx
        lbx[out] = ubx[out] = np.where(lo[out] > 0, lo[out], hi[out])
        # a linear inequality row that no step inside those bounds can reach is redundant: leave it out
        reach = np.bincount(
            self._A_row, weights=self._abs_data * np.maximum(-lbx, ubx)[self._A.indices], minlength=len(tr.lower)
        )  # |A| @ the largest step of each variable
        keep = ~self.bound_rows & (
            self._eq | (Av - tr.lower <= reach * (1 + 1e-9) + 1e-9) | (tr.upper - Av <= reach * (1 + 1e-9) + 1e-9)
        )
        self.kept_linear = np.flatnonzero(keep)
        ml = len(self.kept_linear)
        on = keep[self._A_row]  # the kept rows' entries of tr.A, renumbered
        lin_rows = (np.cumsum(keep) - 1)[self._A_row[on]]
        A = sp.csc_matrix(
            (
                np.concatenate([self._A.data[on], rows.jac_val, -np.ones(len(slack_rows))]),
                (
                    np.concatenate([lin_rows, rows.jac_row + ml, slack_rows + ml]),
                    np.concatenate([self._A.indices[on], rows.jac_col, n + slack_of[rows.owner[slack_rows]]]),
                ),
            ),
            shape=(ml + mr, n + ns),
        )
        A.sort_indices()
        l = np.concatenate([(tr.lower - Av)[keep], np.full(mr, -np.inf)])
        u = np.concatenate([(tr.upper - Av)[keep], -rows.c])
        lb = np.concatenate([lbx, np.zeros(ns)])
        ub = np.concatenate([ubx, np.full(ns, np.inf)])
        return QP(P, q, A, l, u, lb, ub), J0, g

    def merit(self, qp: QP, rows: Rows, g: np.ndarray, d: np.ndarray, J: float, nonlinear_penalty: float) -> float:
        """The model of the merit at the step d of the last QP built, ``qp`` with its ``rows``: the cost's quadratic
        model (J and g at v) plus the penalty of the rows' linearizations, plus the penalty of the nonlinear rows
        the QP leaves out at their value at v (``nonlinear_penalty``: mu times the l1 violation of every nonlinear
        row at v). The QP's linear rows are hard: d mends them."""
        n = self.problem.n
        Pd = qp.P[:n, :n]
        dHd = 2.0 * d @ (Pd @ d) - float(Pd.diagonal() @ d**2)  # d' P d from the upper triangle
        lin = rows.c + rows.jac_dot(d) if len(rows.c) else np.zeros(0)
        # rows the QP leaves out (thinned or screened, violated or not) keep their violation in the model:
        # at d = 0 the model is the merit (else a thinned-out violated stretch promises a decrease no
        # step gives: the 64-robot swap then shrank its radius to nothing at a predicted 1 100)
        kept = float(self.row_penalty @ rows.violation(rows.c)) if len(rows.c) else 0.0
        rest = nonlinear_penalty - kept
        return float(J + g @ d + 0.5 * dHd + float(self.row_penalty @ rows.violation(lin)) + max(rest, 0.0))

    def grow_sticky(self, v: np.ndarray, rows: Rows, vals_t: list, d: np.ndarray | None = None) -> bool:
        """Watch rows violated at the trial point that the QP at v did not contain; True if any can enter it and,
        given the QP's step ``d``, d breaks the linearization of one of them. (If d keeps them all, the QP with
        them has the same solution, as they only cut off other points; exactly so unless they change how their
        term models its other rows, as a separation QP that turns dense splits its far rows.)"""
        grew = False
        for ti, (ids, c) in enumerate(vals_t):
            # of the rows violated at the trial, the ones the term would keep (for separation: the
            # worst sample of each violated stretch and its neighbours, not the whole stretch)
            viol = c > 0
            bad = self.blocks[ti].thin(ids[viol], c[viol])
            if not len(bad):
                continue
            present = next((sel for term, sel in rows.parts if term is self.blocks[ti]), np.zeros(0, int))
            missing = np.setdiff1d(bad, present)
            missing = missing[self.blocks[ti].has_rows(v, missing)] if len(missing) else missing
            if len(missing):
                self.sticky[ti].update(int(i) for i in missing)
                grew = grew or d is None or self._breaks(self.blocks[ti], v, missing, d)
        return grew

    def _breaks(self, term: ConstraintBlock, v: np.ndarray, ids: np.ndarray, d: np.ndarray) -> bool:
        """Whether the step d breaks the linearization at v (in the last trust box) of rows ``ids``."""
        lin = term.linearize(v, ids, self.box)
        J = sp.csr_matrix((lin.val, (lin.row, lin.col)), shape=(len(lin.owner), len(v)))
        return bool(np.any(lin.row_values + J @ d > 0.0))

    def columns(self, nq: int) -> np.ndarray:
        """Units of the ``nq`` variables of a QP over the step (and slacks after it): the trust box times
        the mission's length scale for steps, that length for slacks (:meth:`ntgdsl.sqp.qp.QP.scaled`)."""
        f = self.problem.length_scale / 100.0
        n = self.problem.n
        return np.concatenate([f * self.scale, np.full(nq - n, f)])

    def solve(self, backend: QPBackend, qp: QP, x0: np.ndarray | None) -> tuple[QPResult, np.ndarray | None]:
        """Solve ``qp`` in scaled variables (:meth:`columns`: steps in trust-box units times the problem's length
        scale, slacks in that length; rows equilibrated): the backend sees the same QP whatever unit the problem is
        drawn in. Returns the result in the original variables and its scaled x (the next warm start)."""
        col = self.columns(qp.n)
        scaled, row = qp.scaled(col)
        res = backend.solve(scaled, x0 if x0 is not None and len(x0) == qp.n else None, None)
        return res.unscaled(col, row), res.x

    def kinds(self, rows: Rows) -> list[str]:
        """The kind of every row of the last QP built with ``rows`` (linear rows first)."""
        kinds = list(self.problem.linear_kinds()[self.kept_linear])
        for (term, _), count in zip(rows.parts, rows.qp_rows, strict=True):
            kinds += [term.kind] * count
        return kinds
