"""The flat-system interface every robot model implements.

A model's flat output is the robot's planar position z = (x, y), one B-spline
per coordinate and segment, on rescaled time tau in [0, 1] with t = t0 + T tau.
A model contributes

* validation of its own mission keys (:meth:`FlatModel.validate`);
* a lower bound on travel time, for the temporal network;
* a speed bound, which sizes the sampling margins of zones and separation;
* its constraint blocks on one segment's coefficients and duration
  (:meth:`FlatModel.segment_constraints`), linear rows and/or nonlinear terms;
* how many derivatives must be continuous in physical time across segments;
* state recovery (x, y, vx, vy, ...) from the flat output, for logs and plots.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

if TYPE_CHECKING:
    from ntgdsl.bspline import SplineBasis
    from ntgdsl.mission import Robot


@dataclass
class LinearRows:
    """Linear constraint rows ``lower <= A x <= upper`` in COO triplets.

    ``row`` indices are local (0 .. n_rows-1); ``col`` are global variable indices.
    ``kind`` and ``tau`` label each row for diagnostics.
    """

    row: list[np.ndarray] = field(default_factory=list)
    col: list[np.ndarray] = field(default_factory=list)
    val: list[np.ndarray] = field(default_factory=list)
    lower: list[np.ndarray] = field(default_factory=list)
    upper: list[np.ndarray] = field(default_factory=list)
    kind: list[str] = field(default_factory=list)
    """One kind per block of rows."""
    count: list[int] = field(default_factory=list)
    tau: list[np.ndarray] = field(default_factory=list)
    n_rows: int = 0

    def add(self, row: np.ndarray, col: np.ndarray, val: np.ndarray, lower: np.ndarray, upper: np.ndarray,
            kind: str, tau: np.ndarray) -> None:
        """Append a block whose local row indices start at 0."""
        n = len(lower)
        self.row.append(np.asarray(row) + self.n_rows)
        self.col.append(np.asarray(col))
        self.val.append(np.asarray(val, dtype=float))
        self.lower.append(np.asarray(lower, dtype=float))
        self.upper.append(np.asarray(upper, dtype=float))
        self.kind.append(kind)
        self.count.append(n)
        self.tau.append(np.asarray(tau, dtype=float))
        self.n_rows += n


@dataclass(frozen=True)
class SegmentColumns:
    """Where one segment's variables sit in the NLP's variable vector."""

    x: np.ndarray
    """Column indices of the x coefficients (p of them)."""
    y: np.ndarray
    """Column indices of the y coefficients."""
    T: int
    """Column of the duration [s]."""


class FlatModel(ABC):
    """A differentially flat robot model with planar position as flat output."""

    name: ClassVar[str]
    continuous_derivatives: ClassVar[int] = 0
    """Derivatives of position that must be continuous in physical time across segments (0: position only)."""

    @classmethod
    @abstractmethod
    def validate(cls, robot: Robot) -> list[tuple[str, str]]:
        """Problems with the model's keys of ``robot``: (key path below the robot, message)."""

    @classmethod
    @abstractmethod
    def speed_bound(cls, robot: Robot) -> float:
        """An upper bound on the robot's speed [m/s]."""

    @classmethod
    @abstractmethod
    def min_travel_time(cls, robot: Robot, delta: np.ndarray, slack: float) -> float:
        """A lower bound [s] on the time to move by ``delta`` [m], less ``slack`` [m] of freedom."""

    @classmethod
    @abstractmethod
    def segment_constraints(cls, robot: Robot, basis: SplineBasis, cols: SegmentColumns, rows: LinearRows) -> None:
        """Append the model's linear rows for one segment to ``rows``."""

    @classmethod
    @abstractmethod
    def state(cls, robot: Robot, basis: SplineBasis, cx: np.ndarray, cy: np.ndarray, T: float,
              tau: np.ndarray) -> dict[str, np.ndarray]:
        """State along a segment at rescaled times ``tau``: at least x, y [m], vx, vy [m/s]."""

    @classmethod
    def initial_speed_fraction(cls) -> float:
        """Fraction of the speed bound used by the straight-line initial guess."""
        return 0.7
