"""The nonlinear constraint terms ``c(v) <= 0`` of a mission: :class:`Term`, the SQP's constraint blocks
(:class:`ntgdsl.sqp.problem.ConstraintBlock`) over a mission's discretization, and helpers they share."""

from __future__ import annotations

import numpy as np

from ntgdsl.sqp.problem import ConstraintBlock, Linearization, StepBox, member
from ntgdsl.transcription.discretization import Discretization

REFINE = 10
"""Halvings of the sample step next to a fixed point (a robot's start, its end): the first gap is
2**-REFINE of the regular one, so the sampling margin there is that small too."""


def segment_rows(
    tr: Discretization,
    ids: np.ndarray,
    value: np.ndarray,
    g: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    dT: np.ndarray,
    alive: np.ndarray,
) -> Linearization:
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


def segment_time(tr: Discretization, v: np.ndarray, g: int, tau: np.ndarray | float) -> np.ndarray:
    """Mission time t [s] of rescaled time ``tau`` on segment ``g`` at the iterate ``v``: the segment's
    start plus ``tau T_g`` (an array shaped like ``tau``; 0-d for a number)."""
    T = v[tr.layout.T_slice]
    s = tr.timeline.segments[g]
    return tr.timeline.robot_boundaries(T, s.robot_index)[s.index] + np.asarray(tau, dtype=float) * T[g]


def duration_step(tr: Discretization, box: StepBox) -> float:
    """The largest step [s] a duration may take in the trust box ``box``."""
    return box.radius * float(box.scale[tr.layout.T_slice].max(initial=0.0))


class Term(ConstraintBlock):
    """A family of nonlinear constraint rows ``c_i(v) <= 0`` in metres, over a mission's discretization.

    For the separation and keep-out terms the linearization is the supporting half-plane of the distance, a
    convex inner approximation in the positions.
    """

    def __init__(self, tr: Discretization) -> None:
        super().__init__()
        self.tr = tr

    def screen_distance(self, radius: float) -> float:
        """How far below zero [m] a row may be and still enter the QP at trust radius ``radius`` [m]: the
        mission's separation (at least 5 m), widened by half the radius up to 30 m more (lengths for a
        mission of 100 m legs: they scale with its length). Rows further from active that a step violates
        enter the next QP (sticky rows)."""
        f = self.tr.length_scale / 100.0
        return max(self.tr.mission.mission.separation, 5.0 * f) + min(0.5 * radius, 30.0 * f)


__all__ = ["REFINE", "duration_step", "Linearization", "StepBox", "Term", "member", "segment_rows", "segment_time"]
