"""The QP rows of the separation's pair ids (:class:`~ntgdsl.transcription.terms.separation.SeparationTerm`):
coupled, or split robot by robot."""

from __future__ import annotations

import numpy as np

from ntgdsl.sqp.problem import Linearization


def pair_rows(
    ids: np.ndarray,
    value: np.ndarray,
    base: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    clocks: tuple[np.ndarray, np.ndarray, np.ndarray],
    s_plus: np.ndarray,
    s_minus: np.ndarray,
    has_B: np.ndarray,
    split: np.ndarray,
    share: np.ndarray,
    offset_minus: np.ndarray | None = None,
) -> Linearization:
    r"""The QP rows of ``ids``: coupled, or split robot by robot where ``split``.

    A coupled id has the row ``c + a_p dC_p + m dT + a_q dC_q + s_+ dt <= 0`` and, where ``has_B``, the
    same with s_-. A split id with p's share theta of the clearance has
    ``c + (a_p dC_p + m dT) / theta <= 0`` and ``c + (a_q dC_q + s dt) / (1 - theta) <= 0`` for each s:
    theta times p's row plus 1 - theta times one of q's is the coupled row, so holding them holds it (each
    robot kept on its side of a plane between the two samples: a linear safe corridor), and the id's
    modelled violation, the largest of its rows', is at least the coupled one's, the same at the
    iterate. p's row touches p's coefficients and durations, q's rows q's coefficients and the clocks'
    durations: a split pair does not join the two robots' coefficients in the KKT system. The rows with s_- take
    ``offset_minus`` (per id, <= 0; none by default) on top of the id's value (scaled as q's row where split).
    """
    base_r, base_c, base_v, is_q = base
    cr, ccol, cv = clocks
    n = len(ids)
    coupled = ~split
    second = (coupled & has_B) | split  # row B of a coupled id, q's row of a split one
    third = split & has_B  # q's row with s_- of a split id
    r1 = np.arange(n)
    r2 = n + np.cumsum(second) - 1
    r3 = n + int(second.sum()) + np.cumsum(third) - 1
    wp = np.where(split, 1.0 / share, 1.0)  # the factor of p's row
    wq = np.where(split, 1.0 / (1.0 - share), 1.0)  # and of q's
    plus = s_plus[cr] != 0
    to1 = coupled[base_r] | ~is_q
    to2 = (coupled & has_B)[base_r] | (split[base_r] & is_q)
    to3 = third[base_r] & is_q
    dt1, dt2 = plus & coupled[cr], plus & split[cr]  # the s_+ entries: row A, or q's row
    dtB2, dtB3 = (coupled & has_B)[cr], third[cr]  # the s_- entries: row B, or q's second row
    sp_, sm = s_plus[cr] * cv, s_minus[cr] * cv
    r_all = [
        r1[base_r[to1]],
        r2[base_r[to2]],
        r3[base_r[to3]],
        r1[cr[dt1]],
        r2[cr[dt2]],
        r2[cr[dtB2]],
        r3[cr[dtB3]],
    ]
    c_all = [base_c[to1], base_c[to2], base_c[to3], ccol[dt1], ccol[dt2], ccol[dtB2], ccol[dtB3]]
    v_all = [
        base_v[to1] * wp[base_r[to1]],
        base_v[to2] * wq[base_r[to2]],
        base_v[to3] * wq[base_r[to3]],
        sp_[dt1],
        sp_[dt2] * wq[cr[dt2]],
        sm[dtB2],
        sm[dtB3] * wq[cr[dtB3]],
    ]
    group = np.concatenate([r1, np.flatnonzero(second), np.flatnonzero(third)])
    offset = None
    if offset_minus is not None:
        # row A and q's s_+ row of a split id: none; row B of a coupled id, q's s_- row of a split one: theirs
        on_B = np.where(coupled, offset_minus, 0.0)[second]
        offset = np.concatenate([np.zeros(n), on_B, (offset_minus * wq)[third]])
    return Linearization(ids, value, np.concatenate(r_all), np.concatenate(c_all), np.concatenate(v_all), group, offset)
