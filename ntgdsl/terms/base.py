"""The interface of a nonlinear constraint term ``c(v) <= 0``."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from ntgdsl.transcription import Transcription


REFINE = 10
"""Halvings of the sample step next to a fixed point (a robot's start, its end): the first gap is
2**-REFINE of the regular one, so the sampling margin there is that small too."""


def member(small: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """``np.isin(small, ids)`` for a short ``small`` and a long, sorted ``ids`` (a term's row ids):
    a binary search per element instead of hashing every id (seconds for a 24-robot team)."""
    if not len(small) or not len(ids):
        return np.zeros(len(small), bool)
    pos = np.minimum(np.searchsorted(ids, small), len(ids) - 1)
    return ids[pos] == small


class StepBox(NamedTuple):
    """The trust region's box around the iterate: how far one step may move each kind of variable."""

    coefficients: float
    """Half-width for every B-spline coefficient [m]."""
    durations: float
    """Half-width for every duration [s]."""
    timing: float = 1.0
    """How much of its speed bound a term's model keeps against changes of relative timing (0: none)."""
    last_step: np.ndarray | None = None
    """The step that led to the iterate (None: none yet), for a model that follows how the variables moved."""


@dataclass
class Linearization:
    """Values and sparse Jacobian of a term's selected rows at one iterate: the QP's model of them.

    ``ids`` are the term's stable row ids and ``value`` their values c(v). The model has one QP row
    per id unless ``group`` is given: then QP row r belongs to ``ids[group[r]]`` (an id may have
    several QP rows, e.g. the two branches of a convex |.|; all take the value of their id at v, and
    the model's violation of the id is the largest of its rows'). ``row`` indexes QP rows.
    """

    ids: np.ndarray
    value: np.ndarray
    row: np.ndarray
    col: np.ndarray
    val: np.ndarray
    group: np.ndarray | None = None

    @property
    def owner(self) -> np.ndarray:
        """For every QP row, the position in ``ids`` of the row id it models."""
        return np.arange(len(self.ids)) if self.group is None else self.group


def segment_rows(tr: Transcription, ids: np.ndarray, value: np.ndarray, g: np.ndarray, dx: np.ndarray,
                 dy: np.ndarray, dT: np.ndarray, alive: np.ndarray) -> Linearization:
    """The linearization of rows that each depend on one segment's coefficients and duration.

    Row i (segment ``g[i]``) has the derivatives ``dx[i]``, ``dy[i]`` (p each) with respect to the
    segment's x and y coefficients and ``dT[i]`` with respect to its duration; only the coefficients
    flagged in ``alive[i]`` (p bools: the k basis functions alive where the row lives) are stored.
    """
    p = tr.basis.n_coefficients
    base = (g * 2 * p)[:, None]
    cols = np.concatenate([base + np.arange(2 * p)[None, :], (tr.layout.T_slice.start + g)[:, None]], axis=1)
    vals = np.concatenate([dx, dy, np.asarray(dT)[:, None]], axis=1)
    keep = np.concatenate([alive, alive, np.ones((len(ids), 1), bool)], axis=1)
    rows = np.broadcast_to(np.arange(len(ids))[:, None], keep.shape)
    return Linearization(ids, value, rows[keep], cols[keep], vals[keep])


def segment_time(tr: Transcription, v: np.ndarray, g: int, tau):
    """Mission time t [s] of rescaled time ``tau`` on segment ``g`` at the iterate ``v``: the segment's
    start plus ``tau T_g``."""
    T = v[tr.layout.T_slice]
    s = tr.timeline.segments[g]
    return tr.timeline.robot_boundaries(T, s.robot_index)[s.index] + np.asarray(tau, dtype=float) * T[g]


class Term(ABC):
    """A family of nonlinear constraint rows ``c_i(v) <= 0`` in metres.

    Rows have stable integer ids. :meth:`values` evaluates every row (for the merit
    function); :meth:`linearize` gives values and Jacobian of selected rows. For the
    separation and keep-out terms the linearization is the supporting half-plane of
    the distance, a convex inner approximation in the positions.
    """

    kind: ClassVar[str]
    screened: ClassVar[bool] = True
    """Whether rows enter the QP only when near-active (values in metres); otherwise always all rows."""

    def screen_distance(self, radius: float) -> float:
        """How far below zero [m] a row may be and still enter the QP at trust radius ``radius`` [m]: the
        mission's separation (at least 5 m), widened by half the radius up to 30 m more (lengths for a
        mission of 100 m legs: they scale with its length). Rows further from active that a step violates
        enter the next QP (sticky rows)."""
        f = self.tr.length_scale / 100.0
        return max(self.tr.mission.mission.separation, 5.0 * f) + min(0.5 * radius, 30.0 * f)

    def __init__(self, tr: Transcription) -> None:
        self.tr = tr
        self._last_values: tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None

    @abstractmethod
    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ids, c(v)) of the rows at v, ids strictly increasing (the SQP looks rows up by bisection).

        A term may leave out rows it knows to be below ``-screen_distance(inf)``: they are satisfied (no
        merit) and too far from active to enter a QP.
        """

    def has_rows(self, v: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Whether each of the row ids exists at v (a term whose row set changes with v: separation rows after a
        robot's end, as many as the other robot's schedule outlasts it)."""
        return member(np.asarray(ids, dtype=int), self.values(v)[0])

    def values_within(self, v: np.ndarray, within: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`values`, of which rows known to be below ``-within`` [m] may be left out: they are satisfied, and
        too far from active for a QP whose screen reaches less than ``within``. A term that can tell them
        cheaply evaluates fewer rows (separation: pairs far apart at the time). The last v's values are kept (read
        only): the SQP evaluates an iterate again at its end."""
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

        ``box`` is the trust region the step will stay in (None: unknown); a term whose model bounds
        its rows over a whole step can use it to be as tight as that step allows.
        """

    @abstractmethod
    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        """The row's violation in mission terms (robots, activity, time)."""

    def weights(self, v: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Weight of each row's violation in the l1 merit (1 by default).

        A term whose row set changes with v gives entering rows weight 0, so the merit stays continuous.
        """
        return np.ones(len(ids))

    def thin(self, ids: np.ndarray, values: np.ndarray) -> np.ndarray:
        """The screened rows (``ids``, values at the iterate) that the QP needs; all by default.

        A term whose neighbouring rows are near copies of each other may keep fewer: rows left
        out still count in the merit, and one violated at a trial point enters the next QP.
        """
        return ids
