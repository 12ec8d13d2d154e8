r"""The SQP's merit function: ``phi(v) = J(v) + mu * sum_i w_i max(0, c_i(v))`` over every row of every block,
plus the linear rows' violation (:class:`Merit`)."""

from __future__ import annotations

import numpy as np

from ntgdsl.sqp.problem import ConstraintBlock, Problem

Values = list[tuple[np.ndarray, np.ndarray]]
"""Per constraint block, (row ids, values) at one point."""


class Merit:
    """The l1 merit of one problem, and the row values it is made of."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.blocks: list[ConstraintBlock] = problem.blocks

    def values(self, v: np.ndarray, radius: float | None = None) -> Values:
        """(ids, values) of every nonlinear row of every block; with ``radius``, a block may leave out rows too
        far from active for the screen of a QP at up to twice that radius (the next QP's at most)."""
        if radius is None:
            return [b.values(v) for b in self.blocks]
        return [b.values_within(v, 1.1 * b.screen_distance(2.0 * radius)) for b in self.blocks]

    def __call__(self, v: np.ndarray, mu: float, radius: float | None = None) -> tuple[float, float, float, Values]:
        """(merit, cost, l1 violation, per-block values) at v (``radius``: :meth:`values`)."""
        J = self.problem.cost(v)
        vals = self.values(v, radius)
        V = sum(float(np.maximum(c, 0) @ b.weights(v, ids)) for b, (ids, c) in zip(self.blocks, vals, strict=True))
        V += self.problem.linear_violation(v)
        return J + mu * V, J, V, vals

    @staticmethod
    def max_violation(vals: Values) -> float:
        """Largest single-row violation."""
        return max([float(np.max(c, initial=0.0)) for _, c in vals] + [0.0])

    def worst_rows(self, v: np.ndarray, vals: Values, tol: float) -> list[tuple[float, str]]:
        """(violation, description) of the worst row of every contiguous run of rows violated by more than
        ``tol``, worst first (the result's ``violations``)."""
        worst: list[tuple[float, str]] = []
        for block, (ids, c) in zip(self.blocks, vals, strict=True):
            bad = np.flatnonzero(c > tol)
            if len(bad):
                for run in np.split(bad, np.flatnonzero(np.diff(ids[bad]) > 1) + 1):
                    i = run[np.argmax(c[run])]
                    worst.append((float(c[i]), block.describe(v, int(ids[i]), float(c[i]))))
        worst.sort(key=lambda w: -w[0])
        return worst
