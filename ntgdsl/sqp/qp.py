r"""The canonical QP every backend solves.

.. math::

    \min_x \tfrac12 x^T P x + q^T x
    \quad \text{s.t.} \quad l \le A x \le u, \quad lb \le x \le ub

``P`` is stored as its upper triangle (CSC), ``A`` as CSC; rows with
``l == u`` are equalities. Within one SQP solve the sparsity patterns of ``P``
and ``A`` stay fixed, so backends can set up once and update values.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
import scipy.sparse as sp


@dataclass
class QP:
    """A QP in canonical form (see module docstring)."""

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray

    @property
    def n(self) -> int:
        """Number of variables."""
        return len(self.q)

    @property
    def m(self) -> int:
        """Number of constraint rows."""
        return self.A.shape[0]

    def P_full(self) -> sp.csc_matrix:
        """The symmetric P from its upper triangle."""
        return (self.P + sp.triu(self.P, 1).T).tocsc()

    def objective(self, x: np.ndarray) -> float:
        """1/2 x'Px + q'x."""
        return float(0.5 * x @ (self.P_full() @ x) + self.q @ x)

    def primal_residual(self, x: np.ndarray) -> float:
        """Largest violation of the row and box bounds."""
        Ax = self.A @ x
        parts = [
            np.maximum(self.l - Ax, 0),
            np.maximum(Ax - self.u, 0),
            np.maximum(self.lb - x, 0),
            np.maximum(x - self.ub, 0),
        ]
        return float(max((p.max() if p.size else 0.0) for p in parts))

    def dual_residual(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> float:
        """||P x + q + A'y + z||_inf, with y the row duals and z the box duals."""
        return float(np.abs(self.P_full() @ x + self.q + self.A.T @ y + z).max())

    def scaled(self, col: np.ndarray) -> tuple[QP, np.ndarray]:
        """The same QP in the variables ``x / col``, each row divided by its largest entry then (a row whose
        largest entry is below 1e-8 becomes a zero row).

        Returns (the scaled QP, the row factors r: row i was multiplied by r_i). With ``col`` in the
        problem's own units (lengths by the mission's length scale) the scaled QP is the same for a
        mission and its copy drawn at another scale: the backend sees one problem whatever the unit.
        """
        col = np.asarray(col, dtype=float)
        P = self.P.tocsc(copy=True)
        P.data = P.data * col[P.indices] * np.repeat(col, np.diff(P.indptr))  # C P C (upper triangle kept)
        A = self.A.tocsc(copy=True)
        A.data = A.data * np.repeat(col, np.diff(A.indptr))  # A C
        big = np.zeros(A.shape[0])
        np.maximum.at(big, A.indices, np.abs(A.data))
        # a row that no step moves by 1e-8 per unit (a gradient at its zero: 5e-24) is a zero row; divided by its
        # largest entry, its bounds grew to 1e23 and stalled the backend (rows of missions: 0.07 and more)
        flat = (big > 0) & (big < 1e-8)
        if flat.any():
            A.data[flat[A.indices]] = 0.0
            A.eliminate_zeros()
            big[flat] = 0.0
        row = np.where(big > 0, 1.0 / np.where(big > 0, big, 1.0), 1.0)
        A.data = A.data * row[A.indices]  # R A C
        return QP(P, self.q * col, A, self.l * row, self.u * row, self.lb / col, self.ub / col), row

    def pattern_key(self) -> tuple[bytes, ...]:
        """Identifies the sparsity patterns of P and A (equal keys: values can be updated in place)."""
        return (
            self.P.indptr.tobytes(),
            self.P.indices.tobytes(),
            self.A.indptr.tobytes(),
            self.A.indices.tobytes(),
            (self.l == self.u).tobytes(),
        )


class QPStatus(Enum):
    """Normalised outcome of a QP solve (values are messages)."""

    SOLVED = "solved"
    INACCURATE = "solved to reduced accuracy"
    INFEASIBLE = "primal infeasible"
    UNBOUNDED = "dual infeasible (unbounded)"
    MAX_ITER = "iteration or time limit reached"
    FAILED = "solver failed"

    @property
    def usable(self) -> bool:
        """Whether the returned x can be used as a step."""
        return self in (QPStatus.SOLVED, QPStatus.INACCURATE, QPStatus.MAX_ITER)


@dataclass
class QPResult:
    """What a backend returns.

    Attributes
    ----------
    x, y, z
        Primal solution, row duals, box duals (sign convention: Px + q + A'y + z = 0).
    setup_time, solve_time
        Wall time spent building/updating the solver and solving [s].
    iterations
        The solver's own iteration count (0 when it does not say).
    """

    status: QPStatus
    x: np.ndarray | None
    y: np.ndarray | None = None
    z: np.ndarray | None = None
    iterations: int = 0
    setup_time: float = 0.0
    solve_time: float = 0.0
    raw_status: str = ""
    extras: dict = field(default_factory=dict)

    def unscaled(self, col: np.ndarray, row: np.ndarray) -> QPResult:
        """This result of :meth:`QP.scaled`'s QP, in the original variables (x = col x', y = row y',
        z = z' / col)."""
        return dataclasses.replace(
            self,
            x=None if self.x is None else self.x * col,
            y=None if self.y is None else self.y * row,
            z=None if self.z is None else self.z / col,
        )
