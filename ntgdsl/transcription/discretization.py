"""A mission's discretization: every robot's flat output as B-spline segments on one variable vector.

Variables ``v``: for every segment g (see :mod:`ntgdsl.temporal.timeline`) the p x- and p y-coefficients
of its flat output, then all durations ``T`` [s]: ``v = [c_0^x, c_0^y, c_1^x, c_1^y, ..., T_0, ..., T_{G-1}]``
(:class:`Layout`). :class:`Discretization` is what every constraint term needs to evaluate a robot at a time:
the mission, its timeline, the basis, the layout and the scales the rows are expressed in. The NLP itself
(cost, linear rows, terms) is :class:`ntgdsl.transcription.transcription.Transcription`, which extends it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from ntgdsl.mission import Mission
from ntgdsl.temporal.network import TemporalNetwork
from ntgdsl.temporal.timeline import Timeline
from ntgdsl.transcription.bspline import SplineBasis
from ntgdsl.transcription.dynamics import SegmentColumns


@lru_cache(maxsize=64)
def _segment_columns(p: int, n_segments: int) -> tuple[SegmentColumns, ...]:
    """:meth:`Layout.cols` of every segment, made once per layout shape (a re-solve every period asks again)."""
    out = []
    for g in range(n_segments):
        x, y = np.arange(2 * p * g, 2 * p * g + p), np.arange(2 * p * g + p, 2 * p * (g + 1))
        x.flags.writeable = y.flags.writeable = False
        out.append(SegmentColumns(x, y, n_segments * 2 * p + g))
    return tuple(out)


@dataclass
class Layout:
    """Where each segment's variables are in ``v``."""

    p: int
    n_segments: int

    @property
    def n(self) -> int:
        """Number of NLP variables."""
        return self.n_segments * (2 * self.p + 1)

    def cols(self, g: int) -> SegmentColumns:
        """Columns of segment g (shared, read only)."""
        return _segment_columns(self.p, self.n_segments)[g]

    def T(self, g: int) -> int:
        """Column of the duration of segment g."""
        return self.n_segments * 2 * self.p + g

    @property
    def T_slice(self) -> slice:
        """Slice of all durations in ``v``."""
        return slice(self.n_segments * 2 * self.p, self.n)

    def coefficients(self, v: np.ndarray) -> np.ndarray:
        """(G, 2, p) coefficients of all segments."""
        return v[: self.n_segments * 2 * self.p].reshape(self.n_segments, 2, self.p)


@dataclass
class Discretization:
    """A mission on its B-spline segments: what a constraint term evaluates (no cost, no rows)."""

    mission: Mission
    network: TemporalNetwork
    basis: SplineBasis
    layout: Layout
    speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Speed bound of each robot [m/s]."""
    reference_durations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Segment durations of the initial guess [s] (a re-solve's: those of the problem it continues): fixed scales
    that express nonlinear rows in metres."""
    elapsed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Per segment, time it had already run before t = 0 [s] (a re-solve from mid-mission,
    :mod:`ntgdsl.replanning.replan`):
    the time cost is on the whole duration, ``alpha_T (elapsed + T)^2``; empty: none."""
    guess_paths: dict[int, list[np.ndarray]] | None = None
    """Transit polylines of the initial guess [m], per segment id (:mod:`ntgdsl.transcription.initial_guess`; kept
    once made:
    the guess's durations and its coefficients both follow them)."""
    _pieces: tuple[np.ndarray, np.ndarray] | None = field(default=None, init=False, repr=False, compare=False)

    @cached_property
    def length_scale(self) -> float:
        """The mission's length [m] (:attr:`ntgdsl.mission.Mission.length_scale`; a median over its legs, read by
        every term's screen: computed once)."""
        return self.mission.length_scale

    @property
    def timeline(self) -> Timeline:
        """Segments and time points."""
        return self.network.timeline

    # ------------------------------------------------------------------ evaluation
    def positions(self, v: np.ndarray, robot_index: int, t: np.ndarray) -> dict[str, np.ndarray]:
        """Position of a robot at absolute times ``t`` [s] and what it depends on.

        Returns a dict with ``p`` (K, 2) [m], ``dp`` (K, 2) tau-derivative [m], ``seg`` (K,)
        gid of the segment (the last one when parked), ``local`` (K,) its index among the robot's
        segments, ``tau`` (K,), ``parked`` (K,) bool (after the robot's last segment it stays at its
        final position), ``T`` and ``gids``: the robot's durations [s] and segment ids.
        """
        return self.positions_all(v, t, [robot_index])[0]

    def positions_all(
        self, v: np.ndarray, t: np.ndarray, robots: list[int] | None = None
    ) -> list[dict[str, np.ndarray]]:
        """:meth:`positions` of several robots (all by default) at the same times, in one evaluation."""
        L = self.layout
        which: Sequence[int] = range(len(self.mission.robots)) if robots is None else robots
        t = np.asarray(t, dtype=float)
        Tall = v[L.T_slice]
        out, segs, taus = [], [], []
        for r in which:
            gids = np.asarray(self.timeline.robot_segments[r])
            T = Tall[gids]
            b = np.concatenate([[0.0], np.cumsum(T)])
            k = np.minimum(np.maximum(np.searchsorted(b, t, side="right") - 1, 0), len(gids) - 1)
            parked = t >= b[-1]
            tau = np.minimum(np.maximum(np.where(parked, 1.0, (t - b[k]) / T[k]), 0.0), 1.0)
            out.append({"seg": gids[k], "local": k, "tau": tau, "parked": parked, "T": T, "gids": gids})
            segs.append(gids[k])
            taus.append(tau)
        pieces = self.curve_pieces(v)
        pos, dp = self.basis.evaluate_pieces(pieces, np.concatenate(segs), np.concatenate(taus))
        for i, info in enumerate(out):
            info["p"] = pos[i * len(t) : (i + 1) * len(t)]
            info["dp"] = dp[i * len(t) : (i + 1) * len(t)]
            info["dp"][info["parked"]] = 0.0
        return out

    def curve_pieces(self, v: np.ndarray) -> np.ndarray:
        """Every segment's curves at v as polynomial pieces, (G, 2, l, k) (:meth:`SplineBasis.curve_pieces`); the
        last v's are kept (the terms evaluate one iterate several times)."""
        if self._pieces is None or not np.array_equal(self._pieces[0], v):
            self._pieces = (v.copy(), self.basis.curve_pieces(self.layout.coefficients(v)))
        return self._pieces[1]

    def durations(self, v: np.ndarray) -> np.ndarray:
        """Segment durations [s]."""
        return v[self.layout.T_slice].copy()
