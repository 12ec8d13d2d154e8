r"""User terms compiled over ntg's variable layout: what :class:`ntgdsl.model.model.Model` hands the NLP.

A user constraint becomes linear rows :math:`l \le A v \le u` (:class:`UserRows`), which
:func:`ntgdsl.transcription.transcription.transcribe` adds to the mission's own linear rows with the label kind
``user:<name>``, so the SQP keeps them hard and exact in every QP like any other linear row. A
user cost becomes :math:`\tfrac12 v^T P v + q^T v + r` (:class:`QuadraticCost`), which
:class:`~ntgdsl.transcription.transcription.Transcription` adds to the mission's cost and to its exact Hessian.
:class:`UserTerms` carries both, with the CVXPY statements they came from: the independent checker
(:mod:`ntgdsl.verify.user`) evaluates those again at the plan.

Nothing here imports CVXPY: the compilation is :mod:`ntgdsl.model.compile`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from ntgdsl.transcription.dynamics import SegmentColumns


@dataclass(frozen=True)
class UserRows:
    """One user constraint (``Model.add_constraint(..., name=...)``) as linear rows ``lower <= A v <= upper``.

    Attributes
    ----------
    name
        The name given; the rows' label kind is ``user:<name>``.
    A
        (m, n) sparse rows over the NLP variables v (coefficients [m], durations [s]).
    lower, upper
        (m,) bounds, in the unit of the user's expression; equal for an equality, -inf for ``<=``.
    elements
        Per row, the constraint and element it comes from, e.g. ``"bridge[0][3, 1]"``.
    robots
        The robots whose variables the rows use, in mission order.
    segments
        The segments whose variables the rows use, as ``robot.segment``.
    constraints
        The CVXPY constraints compiled (for the independent checker).
    """

    name: str
    A: sp.csr_matrix
    lower: np.ndarray
    upper: np.ndarray
    elements: tuple[str, ...]
    robots: tuple[str, ...]
    segments: tuple[str, ...]
    constraints: tuple[Any, ...] = ()

    @property
    def kind(self) -> str:
        """The label kind of the rows: ``user:<name>``."""
        return f"user:{self.name}"

    @property
    def n_rows(self) -> int:
        """Number of rows."""
        return self.A.shape[0]


@dataclass(frozen=True)
class QuadraticCost:
    r"""A convex quadratic cost :math:`\tfrac12 v^T P v + q^T v + r` over the NLP variables.

    Attributes
    ----------
    P
        (n, n) symmetric positive semidefinite, sparse.
    q
        (n,) linear part.
    r
        Constant part (leaves the optimum unchanged, counts in the reported cost).
    """

    P: sp.csc_matrix
    q: np.ndarray
    r: float = 0.0

    @classmethod
    def zero(cls, n: int) -> QuadraticCost:
        """The zero cost over n variables."""
        return cls(sp.csc_matrix((n, n)), np.zeros(n), 0.0)

    def __add__(self, other: QuadraticCost) -> QuadraticCost:
        return QuadraticCost(sp.csc_matrix(self.P + other.P), self.q + other.q, self.r + other.r)

    def value(self, v: np.ndarray) -> float:
        """The cost at v."""
        return float(0.5 * v @ (self.P @ v) + self.q @ v + self.r)

    def gradient(self, v: np.ndarray) -> np.ndarray:
        """``P v + q`` at v."""
        return np.asarray(self.P @ v).ravel() + self.q

    @property
    def upper(self) -> sp.coo_matrix:
        """The upper triangle of P (the Hessian's stored half), canonical COO without explicit zeros."""
        U = sp.triu(self.P, format="csr")
        U.sum_duplicates()
        U.eliminate_zeros()
        return U.tocoo()


@dataclass
class UserTerms:
    """Everything a :class:`~ntgdsl.model.model.Model` adds to a mission's NLP.

    Attributes
    ----------
    variable
        The CVXPY variable of the NLP variables v (ntg's layout): the user's expressions are built on it.
    columns
        ``(robot, segment)`` -> the segment's columns in v (x and y coefficients, duration).
    n
        Number of NLP variables.
    constraints
        The compiled constraints, in the order added.
    cost
        The sum of the compiled costs (None: no user cost).
    """

    variable: Any
    columns: Mapping[tuple[str, str], SegmentColumns]
    n: int
    constraints: list[UserRows] = field(default_factory=list)
    cost: QuadraticCost | None = None
