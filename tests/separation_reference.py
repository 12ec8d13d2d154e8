"""The separation rows' definition, written out independently of :mod:`ntgdsl.transcription.terms.separation`.

Shared by the tests that check the term's values by hand and by the SLSQP reference NLP. For a pair
of robots the *primary* p is the one with the longer schedule at the reference durations; p is
sampled at fixed tau on each of its segments (at least ``separation_rate`` samples per second of
the segment's reference duration, the first and last gaps of p's schedule halved ``REFINE`` times
towards t = 0 and towards p's end), and once p has finished at ``H_p + offset`` while the other
robot q still moves (offsets dt 2^-J, ..., dt/2, dt, 2 dt, ...). A row is ``d + margin - |p - q|``
at one of those times, the margin being (v_p + v_q)/2 times the longer of the sample's two gaps
(both added where they lie on different segments), or v_q/2 times the next gap once p is parked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REFINE = 10


@dataclass
class Sample:
    """One fixed sample of the primary: its segment, local index and tau."""

    gid: int
    local: int
    tau: float


def primary_samples(tr, robot: int) -> list[Sample]:
    """The primary's fixed samples, in time order."""
    rate = tr.mission.solver.separation_rate
    gids = tr.timeline.robot_segments[robot]
    out = [Sample(gids[0], 0, 0.0)]
    for l, g in enumerate(gids):
        K = max(2, int(np.ceil(rate * tr.reference_durations[g])))
        taus = list(np.arange(1, K + 1) / K)
        if l == 0:
            taus = [taus[0] / 2**e for e in range(REFINE, 0, -1)] + taus
        if l == len(gids) - 1:
            taus = taus[:-1] + [1.0 - (1.0 / K) / 2**e for e in range(1, REFINE + 1)] + [1.0]
        out += [Sample(g, l, float(t)) for t in taus]
    return out


def parked_offset(m: int, dt: float) -> float:
    """Offset [s] after the primary's end of its m-th parked row (m >= 1); 0 for m = 0."""
    if m <= 0:
        return 0.0
    return dt / 2 ** (REFINE - m + 1) if m <= REFINE else dt * (m - REFINE)


def primary_of(tr, i: int, j: int) -> tuple[int, int]:
    """(primary, other) of the pair (i, j): the longer schedule at the reference durations (i on a tie)."""
    href = [tr.reference_durations[list(g)].sum() for g in tr.timeline.robot_segments]
    return (i, j) if href[i] >= href[j] else (j, i)


def sample_times(tr, samples: list[Sample], T: np.ndarray, robot: int) -> np.ndarray:
    """Absolute times [s] of the primary's samples for durations T."""
    starts = {}
    acc = 0.0
    for g in tr.timeline.robot_segments[robot]:
        starts[g] = acc
        acc += T[g]
    return np.array([starts[s.gid] + s.tau * T[s.gid] for s in samples])


def margins(tr, samples: list[Sample], T: np.ndarray, vpq: float) -> np.ndarray:
    """Sampling margin [m] of every fixed sample for durations T."""
    dt = 1.0 / tr.mission.solver.separation_rate
    gid = np.array([s.gid for s in samples])
    tau = np.array([s.tau for s in samples])
    # gap k, from sample k to k + 1, lies on the segment of sample k + 1 (from its tau = 0 when it starts one)
    gap_seg = gid[1:]
    gap_len = np.where(gid[1:] == gid[:-1], tau[1:] - tau[:-1], tau[1:]) * T[gap_seg]
    left = np.r_[0.0, gap_len]
    right = np.r_[gap_len, dt / 2**REFINE]  # after p's end: its first parked row
    same = np.r_[False, gap_seg[:-1] == gap_seg[1:], False]
    return vpq / 2 * np.where(same, np.maximum(left, right), left + right)


def parked_rows(gap: float, dt: float) -> int:
    """How many parked rows a pair has when q ends ``gap`` [s] after p (none within rounding of 0)."""
    if gap <= 1e-9:
        return 0
    m = 1
    while parked_offset(m, dt) < gap:
        m += 1
    return m
