r"""The small problem interface the trust-region SQP works on: an NLP in a vector of variables v.

.. math::

    \min_v\; J(v) \quad\text{s.t.}\quad l \le A v \le u, \qquad c_b(v) \le 0 \text{ for every block } b

:class:`Problem` states it: the cost with its gradient and positive semidefinite Hessian (fixed sparsity
pattern), the hard linear rows, and the nonlinear rows grouped in :class:`ConstraintBlock`\ s, each of which
evaluates and linearizes its own rows (:class:`Linearization`) and says them in the problem's terms. A
block's linearization may depend on the trust region (:class:`StepBox`). Units: the problem's lengths
(:attr:`Problem.length_scale`); the trust box is measured per variable in :attr:`Problem.step_scale`.

Nothing here knows a mission: a mission's transcription (:class:`ntgdsl.transcription.Transcription`) is
one such problem, a textbook NLP another.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, NamedTuple, Protocol

import numpy as np
import scipy.sparse as sp


def member(small: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """``np.isin(small, ids)`` for a short ``small`` and a long, sorted ``ids`` (a block's row ids):
    a binary search per element instead of hashing every id (seconds for a 24-robot team)."""
    if not len(small) or not len(ids):
        return np.zeros(len(small), bool)
    pos = np.minimum(np.searchsorted(ids, small), len(ids) - 1)
    return ids[pos] == small


class StepBox(NamedTuple):
    """The trust region's box around the iterate: a step moves variable j by at most ``radius * scale[j]``."""

    radius: float
    """The trust radius, in the problem's length unit."""
    scale: np.ndarray
    """Per variable, its unit in the box (:attr:`Problem.step_scale`)."""
    timing: float = 1.0
    """How much of its bound a block's model keeps against changes of relative timing (0: none)."""
    last_step: np.ndarray | None = None
    """The step that led to the iterate (None: none yet), for a model that follows how the variables moved."""


@dataclass
class Linearization:
    """Values and sparse Jacobian of a block's selected rows at one iterate: the QP's model of them.

    ``ids`` are the block's stable row ids and ``value`` their values c(v). The model has one QP row
    per id unless ``group`` is given: then QP row r belongs to ``ids[group[r]]`` (an id may have
    several QP rows, e.g. the two branches of a convex |.|; each takes the value of its id at v plus its
    ``offset`` (<= 0, none by default: a branch that is slack at v), and the model's violation of the id is the
    largest of its rows'). ``row`` indexes QP rows.
    """

    ids: np.ndarray
    value: np.ndarray
    row: np.ndarray
    col: np.ndarray
    val: np.ndarray
    group: np.ndarray | None = None
    offset: np.ndarray | None = None

    @property
    def owner(self) -> np.ndarray:
        """For every QP row, the position in ``ids`` of the row id it models."""
        return np.arange(len(self.ids)) if self.group is None else self.group

    @property
    def row_values(self) -> np.ndarray:
        """Every QP row's value at v: its id's value plus its offset."""
        values = self.value[self.owner]
        return values if self.offset is None else values + self.offset


class ConstraintBlock(ABC):
    """A family of nonlinear rows ``c_i(v) <= 0`` in the problem's length unit, with stable integer ids.

    :meth:`values` evaluates every row (for the merit function); :meth:`linearize` gives values and
    Jacobian of selected rows (the QP's model).
    """

    kind: str
    """What the rows are (a label of the QP's rows): a class attribute, or set per instance."""
    screened: ClassVar[bool] = True
    """Whether rows enter the QP only when near-active (:meth:`screen_distance`); otherwise always all rows."""

    def __init__(self) -> None:
        self._last_values: tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None

    @abstractmethod
    def screen_distance(self, radius: float) -> float:
        """How far below zero a row may be and still enter the QP at trust radius ``radius``. Rows further from
        active that a step violates enter the next QP (sticky rows)."""

    @abstractmethod
    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ids, c(v)) of the rows at v, ids strictly increasing (the SQP looks rows up by bisection).

        A block may leave out rows it knows to be below ``-screen_distance(inf)``: they are satisfied (no
        merit) and too far from active to enter a QP.
        """

    def has_rows(self, v: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Whether each of the row ids exists at v (a block whose row set changes with v)."""
        return member(np.asarray(ids, dtype=int), self.values(v)[0])

    def values_within(self, v: np.ndarray, within: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`values`, of which rows known to be below ``-within`` may be left out: they are satisfied, and
        too far from active for a QP whose screen reaches less than ``within``. A block that can tell them
        cheaply evaluates fewer rows. The last v's values are kept (read only): the SQP evaluates an iterate
        again at its end."""
        last = self._last_values
        if last is not None and np.array_equal(last[0], v):
            return last[1]
        ids, c = self.values(v)
        ids.flags.writeable = c.flags.writeable = False
        self._last_values = (np.array(v, dtype=float), (ids, c))
        return ids, c

    @abstractmethod
    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        """Values and Jacobian of the rows ``ids`` at v: the QP's model of them.

        ``box`` is the trust region the step will stay in (None: unknown); a block whose model bounds
        its rows over a whole step can use it to be as tight as that step allows.
        """

    @abstractmethod
    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        """The row's violation in the problem's terms (for a mission: robots, activity, time)."""

    def weights(self, v: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Weight of each row's violation in the l1 merit (1 by default).

        A block whose row set changes with v gives entering rows weight 0, so the merit stays continuous.
        """
        return np.ones(len(ids))

    def thin(self, ids: np.ndarray, values: np.ndarray) -> np.ndarray:
        """The screened rows (``ids``, values at the iterate) that the QP needs; all by default.

        A block whose neighbouring rows are near copies of each other may keep fewer: rows left
        out still count in the merit, and one violated at a trial point enters the next QP.
        """
        return ids


@dataclass(frozen=True)
class SqpSettings:
    """How the SQP runs on one problem; lengths in the problem's unit (:attr:`Problem.length_scale`)."""

    trust_radius: float
    """Initial trust radius, and the scale of its cap and floor."""
    penalty: float
    """Initial l1 penalty weight [cost per unit length of violation]."""
    feasibility_tolerance: float
    """Largest violation accepted as feasible."""
    max_iterations: int = 200
    """Iteration limit."""
    tolerance: float = 1e-6
    """Relative tolerance on the step and on the merit decrease."""
    stall_tolerance: float = 3e-4
    """A feasible plan whose merit fell by less than this (relative) over the last few accepted steps has
    converged (:attr:`ntgdsl.sqp.trust_region.Sqp.stall_tolerance`)."""
    time_limit: float | None = None
    """Wall-clock limit of the whole solve [s] (None: none)."""
    qp_tolerance: float | None = None
    """Tolerance of the QP backend (None: the backend's default)."""


class Problem(Protocol):
    """The NLP the SQP solves (see the module docstring)."""

    @property
    def n(self) -> int:
        """Number of variables."""
        ...

    A: sp.csr_matrix
    """Hard linear rows ``lower <= A v <= upper``."""
    lower: np.ndarray
    upper: np.ndarray

    @property
    def blocks(self) -> list[ConstraintBlock]:
        """The nonlinear rows, block by block."""
        ...

    @property
    def step_scale(self) -> np.ndarray:
        """Per variable, its unit in the trust box: a step may move v_j by ``radius * step_scale[j]``."""
        ...

    @property
    def length_scale(self) -> float:
        """The problem's typical length (the QPs are scaled by it, so that they do not depend on the unit)."""
        ...

    @property
    def hessian_pattern(self) -> sp.csc_matrix:
        """The fixed sparsity pattern of the cost's Hessian, upper triangle CSC, sorted, with its diagonal."""
        ...

    @property
    def sqp_settings(self) -> SqpSettings:
        """The settings the problem is solved with, in its own units, unless the caller gives others."""
        ...

    def cost(self, v: np.ndarray) -> float:
        """J(v)."""
        ...

    def cost_derivatives(self, v: np.ndarray) -> tuple[float, np.ndarray, sp.csc_matrix]:
        """J(v), its gradient and its (positive semidefinite) Hessian on :attr:`hessian_pattern`."""
        ...

    def linear_violation(self, v: np.ndarray) -> float:
        """Largest violation of the linear rows."""
        ...

    def linear_kinds(self) -> np.ndarray:
        """What each linear row is (a label per row of ``A``)."""
        ...
