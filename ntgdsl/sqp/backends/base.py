"""The interface of a QP backend."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ntgdsl.sqp.qp import QP, QPResult


class QPBackend(ABC):
    """Solves a sequence of QPs of one fixed sparsity pattern.

    The first :meth:`solve` sets the solver up; later calls with the same pattern
    (:meth:`ntgdsl.sqp.qp.QP.pattern_key`) only update values and warm-start where the
    solver can, and a new pattern triggers a fresh setup (counted in ``setups``).

    Parameters
    ----------
    tolerance
        Absolute and relative tolerance passed to the solver (None: :attr:`default_tolerance`).
    time_limit
        Per-QP wall-clock limit [s], where the solver supports one.
    """

    name: ClassVar[str]
    warm_starts: ClassVar[bool] = False
    """Whether the solver uses a previous solution as its starting point."""
    default_tolerance: ClassVar[float] = 1e-7
    """Tolerance when the mission sets no ``qp_tolerance``."""

    def __init__(self, tolerance: float | None = None, time_limit: float | None = None) -> None:
        self.tolerance = self.default_tolerance if tolerance is None else tolerance
        self.time_limit = time_limit
        self.setups = 0
        self.label = self.name
        self._key: tuple[bytes, ...] | None = None

    def like(self, tolerance: float | None = None) -> QPBackend:
        """A fresh backend of this kind and solver, at ``tolerance`` and without a time limit: for the SQP's own
        QPs that need more accuracy than its steps (projections onto the linear rows, the final polish)."""
        out = self._fresh(tolerance)
        out.label = self.label
        return out

    def _fresh(self, tolerance: float | None) -> QPBackend:
        """A new backend of this class at ``tolerance`` (subclasses with a solver name pass it on)."""
        return type(self)(tolerance)

    def solve(self, qp: QP, x0: np.ndarray | None = None, y0: np.ndarray | None = None) -> QPResult:
        """Solve ``qp``; ``x0, y0`` are a warm start (ignored by solvers that cannot use one)."""
        key = qp.pattern_key()
        if key != self._key:
            self._setup(qp)
            self.setups += 1
            self._key = key
            fresh = True
        else:
            fresh = False
        return self._solve(qp, fresh, x0, y0)

    @abstractmethod
    def _setup(self, qp: QP) -> None:
        """Build the solver for this pattern (values included)."""

    @abstractmethod
    def _solve(self, qp: QP, fresh: bool, x0: np.ndarray | None, y0: np.ndarray | None) -> QPResult:
        """Update values unless ``fresh``, then solve."""
