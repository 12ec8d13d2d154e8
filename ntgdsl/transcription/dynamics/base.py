"""The flat-system interface every robot model implements.

A model's flat output is the robot's planar position z = (x, y), one B-spline
per coordinate and segment, on rescaled time tau in [0, 1] with t = t0 + T tau.
A model contributes

* its linear rows on one segment's coefficients and duration (:meth:`FlatModel.segment_constraints`)
  and on a robot's segments together (:meth:`FlatModel.robot_constraints`);
* the nonlinear bounds it imposes, as data (:meth:`FlatModel.nonlinear_bounds`): the terms of
  :mod:`ntgdsl.transcription.terms` build their rows from them, so a model never imports a term;
* how many derivatives must be continuous in physical time across segments;
* state recovery (x, y, vx, vy, ...) from the flat output, for logs and plots.

The model's mission keys (their types, defaults and value checks) are declared by the schema,
in the robot's class (:data:`ntgdsl.mission.schema.ROBOT_CLASSES`), and so are the limits that the
temporal network needs before any transcription (:meth:`ntgdsl.mission.schema.Robot.speed_bound`,
:meth:`~ntgdsl.mission.schema.Robot.min_travel_time`); a model only reads them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import Enum
from typing import ClassVar, Generic, TypeVar

import numpy as np

from ntgdsl.mission import Robot, SpeedBoundedRobot
from ntgdsl.transcription.bspline import SplineBasis

RobotT = TypeVar("RobotT", bound=Robot)
"""The robot class (:data:`ntgdsl.mission.schema.ROBOT_CLASSES`) whose keys a model reads."""
SpeedBoundedRobotT = TypeVar("SpeedBoundedRobotT", bound=SpeedBoundedRobot)
"""The robot class of a model with a bound on the speed norm."""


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

    def add(
        self,
        row: np.ndarray,
        col: np.ndarray,
        val: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        kind: str,
        tau: np.ndarray,
    ) -> None:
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


def speed_polygon_rows(basis: SplineBasis, cols: SegmentColumns, vmax: float, facets: int, rows: LinearRows) -> None:
    r"""|z'(tau)| <= vmax T on every control point of z', as a regular polygon inscribed in that circle.

    Row (i, f): :math:`n_f \cdot D_i C - v_{max} \cos(\pi/N) T \le 0`; by the convex-hull property
    the speed bound then holds at every tau. Linear in coefficients and duration.
    """
    D = basis.derivative_control_coo(1)
    n = D.shape[0]
    ang = 2 * np.pi * (np.arange(facets) + 0.5) / facets
    nx, ny = np.cos(ang), np.sin(ang)
    i_idx, f_idx = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(facets), indexing="ij"))
    nr = len(i_idx)
    # entries of D in row i: D.row == i
    order = np.argsort(D.row, kind="stable")
    drow, dcol, dval = D.row[order], D.col[order], D.data[order]
    starts = np.searchsorted(drow, np.arange(n))
    counts = np.diff(np.append(starts, len(drow)))
    r_list, c_list, v_list = [], [], []
    for r in range(nr):
        i, f = i_idx[r], f_idx[r]
        sl = slice(starts[i], starts[i] + counts[i])
        r_list += [np.full(2 * counts[i] + 1, r)]
        c_list += [np.concatenate([cols.x[dcol[sl]], cols.y[dcol[sl]], [cols.T]])]
        v_list += [np.concatenate([nx[f] * dval[sl], ny[f] * dval[sl], [-vmax * np.cos(np.pi / facets)]])]
    rows.add(
        np.concatenate(r_list),
        np.concatenate(c_list),
        np.concatenate(v_list),
        np.full(nr, -np.inf),
        np.zeros(nr),
        "speed",
        basis.derivative_greville(1)[i_idx],
    )


class Bound(Enum):
    """A nonlinear bound a model imposes; :mod:`ntgdsl.transcription.terms` has a term for each."""

    ACCELERATION = "acceleration"
    """|z''| <= a_max T^2 on the control points of z'' (value: a_max [m/s^2])."""
    VELOCITY_CONTINUITY = "velocity_continuity"
    """Velocity continuous in physical time across a robot's segments."""
    TURN_RATE = "turn_rate"
    """|x' y'' - y' x''| <= omega_max T |z'|^2 at samples (value: omega_max [rad/s])."""
    MIN_SPEED = "min_speed"
    """|z'| >= v_min T at samples (value: v_min [m/s])."""
    HEADING_CONTINUITY = "heading_continuity"
    """Heading continuous across a robot's segments (z' directions agree)."""


@dataclass(frozen=True)
class NonlinearBound:
    """One nonlinear bound of one robot: what it is and its value (None for a continuity condition)."""

    bound: Bound
    value: float | None = None


class FlatModel(ABC, Generic[RobotT]):
    """A differentially flat robot model with planar position as flat output, on robots of class ``RobotT``."""

    name: ClassVar[str]
    """The ``dynamics`` name. The robot's keys of the model, their defaults and their value checks are
    its class's in :data:`ntgdsl.mission.schema.ROBOT_CLASSES`, and so is the spline the model needs."""
    continuous_derivatives: ClassVar[int] = 0
    """Derivatives of position that must be continuous in physical time across segments (0: position only)."""

    @classmethod
    @abstractmethod
    def segment_constraints(
        cls, robot: RobotT, basis: SplineBasis, cols: SegmentColumns, rows: LinearRows, facets: int
    ) -> None:
        """Append the model's linear rows for one segment to ``rows`` (``facets``: polygon resolution of norm
        bounds)."""

    @classmethod
    def robot_constraints(cls, robot: RobotT, basis: SplineBasis, cols: list[SegmentColumns], rows: LinearRows) -> None:
        """Append linear rows that tie a robot's segments together or fix its start/end state (none by default)."""
        return

    @classmethod
    def nonlinear_bounds(cls, robot: RobotT, n_segments: int) -> tuple[NonlinearBound, ...]:
        """The nonlinear bounds the model imposes on one robot of ``n_segments`` segments (none by default), in
        the order their terms' rows come (:func:`ntgdsl.transcription.terms.build_terms` builds them)."""
        return ()

    @classmethod
    @abstractmethod
    def state(
        cls, robot: RobotT, basis: SplineBasis, cx: np.ndarray, cy: np.ndarray, T: float, tau: np.ndarray
    ) -> dict[str, np.ndarray]:
        """State along a segment at rescaled times ``tau``: at least x, y [m], vx, vy [m/s]."""

    @classmethod
    def initial_speed_fraction(cls) -> float:
        """Fraction of the speed bound used by the straight-line initial guess."""
        return 0.7

    @classmethod
    def departure(cls, robot: RobotT, towards: np.ndarray) -> list[np.ndarray]:
        """Points [m] the initial guess flies through after the start, on its way to ``towards``.

        Empty for models that can leave in any direction; a model with a prescribed start direction
        returns a path that leaves along it.
        """
        return []


class SpeedBoundedModel(FlatModel[SpeedBoundedRobotT]):
    """A model with a bound on the speed norm, ``max_speed`` [m/s], and a smooth velocity.

    Shared by the double integrator and the unicycle: the speed bound is linear rows on the
    control points of z' (:func:`speed_polygon_rows`); both need z'' and a continuous velocity.
    """

    @classmethod
    def initial_speed_fraction(cls) -> float:
        return 0.5

    @classmethod
    def segment_constraints(
        cls, robot: SpeedBoundedRobotT, basis: SplineBasis, cols: SegmentColumns, rows: LinearRows, facets: int
    ) -> None:
        speed_polygon_rows(basis, cols, robot.speed_bound(), facets, rows)
