"""The sampling of robot pairs: every robot's samples at fixed tau over its schedule, the parked samples after
its end, and the thinning of a pair's rows to their local peaks (:mod:`~ntgdsl.transcription.terms.separation`,
:mod:`~ntgdsl.transcription.terms.formation`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.terms.base import REFINE

PAIR_STRIDE = 10_000_000
"""Row id of a pair's sample: ``pair * PAIR_STRIDE + grid index``."""


def thin_to_peaks(ids: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Of rows ``pair * PAIR_STRIDE + k`` (k: sample index), those where c is locally largest along k, and their
    two neighbours: consecutive rows at 20 Hz are nearly parallel, and a QP full of near-duplicate rows
    is degenerate (first-order solvers slow down by 10x and more)."""
    if len(ids) < 3:
        return ids
    if np.any(np.diff(ids) <= 0):  # screened ids of values() are increasing already
        order = np.argsort(ids)
        ids, values = ids[order], values[order]
    pair, k = ids // PAIR_STRIDE, ids % PAIR_STRIDE
    same_prev = np.r_[False, (pair[1:] == pair[:-1]) & (k[1:] == k[:-1] + 1)]
    same_next = np.r_[same_prev[1:], False]
    prev_v = np.r_[-np.inf, values[:-1]]
    next_v = np.r_[values[1:], -np.inf]
    # ties within rounding count as peaks, so a plateau (robots at rest) is kept whole whichever
    # way the positions were rounded: the row set must not depend on 1e-12 m of noise
    tol = 1e-9 * (1.0 + np.abs(values))
    peak = (~same_prev | (values >= prev_v - tol)) & (~same_next | (values >= next_v - tol))
    keep = peak.copy()
    keep[1:] |= peak[:-1] & same_prev[1:]
    keep[:-1] |= peak[1:] & same_next[:-1]
    return ids[keep]


class Samples(NamedTuple):
    """Every robot's samples at fixed tau over its whole schedule (a boundary between segments once), robot after
    robot (:func:`all_samples`).

    A sample's sampling margin is ``(v_i + v_j) / 2`` times the longer of its two gaps to the
    neighbouring samples, ``sum(coef * T[seg]) + const`` [s] (a gap of tau step h on segment g is
    ``h T_g`` long; at a boundary between segments both gaps are added: conservative, and linear
    in T).
    """

    seg: np.ndarray  # (K,) gid
    local: np.ndarray  # (K,) index among the robot's segments
    tau: np.ndarray  # (K,)
    margin_seg: np.ndarray  # (K, 2) gid of a duration in the margin, -1: none
    margin_coef: np.ndarray  # (K, 2) its tau step
    margin_const: np.ndarray  # (K,) [s]: after the end, the parked grid's first step


_FINE = np.r_[0.0, 2.0 ** (np.arange(1, REFINE + 1) - 1 - REFINE)]  # parked offsets m <= REFINE, in dt


def parked_offsets(m: np.ndarray, dt: float) -> np.ndarray:
    """Time [s] after the end of a robot's schedule of its m-th parked sample (m = 0: the end itself):
    ``dt 2**(m - 1 - REFINE)`` for m <= REFINE (refined next to the end), then ``dt (m - REFINE)``."""
    m = np.asarray(m)
    fine = dt * _FINE[np.minimum(np.maximum(m, 0), REFINE)]  # (np.clip on integers costs 4x more)
    return np.where(m <= 0, 0.0, np.where(m <= REFINE, fine, dt * (m - REFINE)))


def parked_count(gap: np.ndarray, dt: float) -> np.ndarray:
    """Number of parked samples that cover ``gap`` [s] (the last one at or past it; none for a gap within
    rounding of 0, as between two robots whose schedules end together)."""
    gap = np.asarray(gap, dtype=float)
    gap = np.where(gap <= 1e-9, 0.0, gap)
    with np.errstate(divide="ignore"):
        fine = REFINE + 1 + np.ceil(np.log2(np.maximum(gap, 1e-300) / dt))
    return np.where(gap <= 0, 0, np.where(gap <= dt / 2, np.clip(fine, 1, REFINE), REFINE + np.ceil(gap / dt))).astype(
        int
    )


def all_samples(tr: Discretization, rate: float) -> tuple[Samples, np.ndarray]:
    """Samples of every robot: at least ``rate`` per second of each segment's reference duration, refined
    towards t = 0 and towards the robot's end (fixed points, where the exact distance is known: there the
    margin shrinks with the step); and where each robot's samples start in the table (and the end)."""
    segs = tr.timeline.robot_segments
    nseg, gids = np.array([len(g) for g in segs], dtype=int), np.concatenate([np.asarray(g, dtype=int) for g in segs])
    local = np.arange(len(gids)) - np.repeat(np.cumsum(nseg) - nseg, nseg)
    first, last = local == 0, local == np.repeat(nseg - 1, nseg)
    fine = 2.0 ** -np.arange(1, REFINE + 1)  # 1/2, 1/4, ...
    Ks = np.maximum(2, np.ceil(rate * tr.reference_durations[gids]).astype(int))
    # segment l at tau = j / K_l as linspace has them, j = 0 .. K_l (from 1 after a robot's first: tau = 0 of a later
    # segment is tau = 1 of the one before); then the refinements after a robot's first sample and before its last
    counts = Ks + first
    at = np.repeat(np.arange(len(gids)), counts)  # each sample's segment, in the flat list
    j = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + ~first[at]
    tau = np.where(j == Ks[at], 1.0, j * (1.0 / Ks[at]))
    start = np.cumsum(counts) - counts
    where = np.concatenate([np.repeat(start[first] + 1, REFINE), np.repeat((start + counts - 1)[last], REFINE)])
    tau = np.insert(
        tau,
        where,
        np.concatenate(
            [(fine[None, ::-1] / Ks[first][:, None]).ravel(), (1.0 - fine[None, :] / Ks[last][:, None]).ravel()]
        ),
    )
    at = np.insert(
        at, where, np.concatenate([np.repeat(np.flatnonzero(first), REFINE), np.repeat(np.flatnonzero(last), REFINE)])
    )
    seg, loc = gids[at], local[at]
    offs = np.concatenate([[0], np.cumsum(np.add.reduceat(counts, np.cumsum(nseg) - nseg) + 2 * REFINE)])
    # gap i, between samples i and i + 1, lies in the segment of sample i + 1 (none between two robots)
    gap_seg, gap_h = seg[1:], np.where(seg[1:] == seg[:-1], tau[1:] - tau[:-1], tau[1:])
    left_seg, left_h = np.concatenate([[-1], gap_seg]), np.concatenate([[0.0], gap_h])
    right_seg, right_h = np.concatenate([gap_seg, [-1]]), np.concatenate([gap_h, [0.0]])
    left_seg[offs[:-1]], left_h[offs[:-1]], right_seg[offs[1:] - 1], right_h[offs[1:] - 1] = -1, 0.0, -1, 0.0
    same = left_seg == right_seg
    m_seg = np.stack([left_seg, np.where(same, -1, right_seg)], axis=1)
    m_coef = np.stack([np.where(same, np.maximum(left_h, right_h), left_h), np.where(same, 0.0, right_h)], axis=1)
    m_const = np.zeros(len(tau))
    m_const[offs[1:] - 1] = parked_offsets(np.array(1), 1.0 / rate)  # after a robot's end: the first parked gap
    m_coef[m_seg < 0] = 0.0
    return Samples(seg, loc, tau, m_seg, m_coef, m_const), offs
