"""The cost Hessian's sparsity pattern: :class:`HessianPattern`, the same at every iterate.

The cost (:meth:`ntgdsl.transcription.transcription.Transcription.cost`) couples a segment's coefficients along each
axis
(the effort's Gram matrix), each coefficient with the segment's duration, and the duration with itself; a
user's quadratic cost adds its own entries. Only the values change with v, so the pattern and where each
kind of entry sits in its data are made once per layout (:func:`effort_pattern`).
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp


class HessianPattern(NamedTuple):
    """The cost Hessian's upper-triangle CSC pattern (the same at every v) and where each kind of entry is
    in its data: effort blocks ``cc`` (coefficient pair ``pq`` of segment ``cc_g``), coefficient-duration
    entries ``cT`` (segment ``cT_g``, coefficient ``cT_i``), durations ``TT``, and the user's P (``user``,
    values ``user_val``; None without one)."""

    H: sp.csc_matrix
    cc: np.ndarray
    pq: tuple[np.ndarray, np.ndarray]
    cc_g: np.ndarray
    cT: np.ndarray
    cT_g: np.ndarray
    cT_i: np.ndarray
    TT: np.ndarray
    user: np.ndarray
    user_val: np.ndarray | None


def build_hessian_pattern(n_segments: int, p: int, user_upper: sp.coo_matrix | None = None) -> HessianPattern:
    """:class:`HessianPattern` of ``n_segments`` segments of ``p`` coefficients per axis (layout of
    :class:`ntgdsl.transcription.transcription.Layout`), merged with the upper triangle of a user's P."""
    n = n_segments * (2 * p + 1)
    iu = np.triu_indices(p)
    g = np.arange(n_segments)
    x0 = (g * 2 * p)[:, None]  # first x coefficient of each segment
    Tcol = n_segments * 2 * p + g
    # per segment: x block, y block (upper triangles), coefficients x duration, duration x duration
    r = [np.concatenate([x0 + iu[0], x0 + p + iu[0]], axis=1).ravel(), (x0 + np.arange(2 * p)).ravel(), Tcol]
    c = [np.concatenate([x0 + iu[1], x0 + p + iu[1]], axis=1).ravel(), np.repeat(Tcol, 2 * p), Tcol]
    tag = [np.zeros(n_segments * 2 * len(iu[0]), int), np.ones(n_segments * 2 * p, int), np.full(n_segments, 2)]
    g_of = [np.repeat(g, 2 * len(iu[0])), np.repeat(g, 2 * p), g]
    a_i = [
        np.tile(np.concatenate([iu[0], iu[0]]), n_segments),
        np.tile(np.arange(2 * p), n_segments),
        np.zeros(n_segments, int),
    ]
    b_i = [
        np.tile(np.concatenate([iu[1], iu[1]]), n_segments),
        np.zeros(n_segments * 2 * p, int),
        np.zeros(n_segments, int),
    ]
    user_val = None
    if user_upper is not None:  # the upper triangle of the user's P (tag 3), merged into the pattern
        r.append(user_upper.row)
        c.append(user_upper.col)
        tag.append(np.full(user_upper.nnz, 3))
        g_of.append(np.zeros(user_upper.nnz, int))
        a_i.append(np.zeros(user_upper.nnz, int))
        b_i.append(np.zeros(user_upper.nnz, int))
        user_val = user_upper.data
    rr, cl, tg = np.concatenate(r), np.concatenate(c), np.concatenate(tag)
    gg, ai, bi = np.concatenate(g_of), np.concatenate(a_i), np.concatenate(b_i)
    # each entry's position in the data of the CSC pattern (sorted by column, then row), remembering its
    # meaning; an entry of the user's P may share its position with one of the effort and time terms
    keys = cl.astype(np.int64) * n + rr
    uniq, pos = np.unique(keys, return_inverse=True)
    H = sp.csc_matrix((np.zeros(len(uniq)), (uniq % n, uniq // n)), shape=(n, n))
    H.sort_indices()
    assert H.nnz == len(uniq)
    cc, cT, TT = np.flatnonzero(tg == 0), np.flatnonzero(tg == 1), np.flatnonzero(tg == 2)
    assert np.all(np.diff(gg[TT]) > 0)
    return HessianPattern(
        H, pos[cc], (ai[cc], bi[cc]), gg[cc], pos[cT], gg[cT], ai[cT], pos[TT], pos[tg == 3], user_val
    )


@lru_cache(maxsize=32)
def effort_pattern(n_segments: int, p: int) -> HessianPattern:
    """:func:`build_hessian_pattern` without a user's P, made once per layout (re-solves and branch-and-bound
    nodes of one mission share it). Read-only."""
    return build_hessian_pattern(n_segments, p)
