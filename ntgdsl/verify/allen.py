"""Allen's thirteen relations written from the textbook definitions, as excesses [s] (:func:`allen_excess`)."""

from __future__ import annotations

import math

# X relation Y as conditions on the endpoints xs, xe, ys, ye; ("lt", a, b) is a < b, ("eq", a, b) a = b.
_ALLEN: dict[str, tuple[tuple[str, str, str], ...]] = {
    "before": (("lt", "xe", "ys"),),
    "after": (("lt", "ye", "xs"),),
    "meets": (("eq", "xe", "ys"),),
    "met_by": (("eq", "ye", "xs"),),
    "overlaps": (("lt", "xs", "ys"), ("lt", "ys", "xe"), ("lt", "xe", "ye")),
    "overlapped_by": (("lt", "ys", "xs"), ("lt", "xs", "ye"), ("lt", "ye", "xe")),
    "starts": (("eq", "xs", "ys"), ("lt", "xe", "ye")),
    "started_by": (("eq", "xs", "ys"), ("lt", "ye", "xe")),
    "during": (("lt", "ys", "xs"), ("lt", "xe", "ye")),
    "contains": (("lt", "xs", "ys"), ("lt", "ye", "xe")),
    "finishes": (("eq", "xe", "ye"), ("lt", "ys", "xs")),
    "finished_by": (("eq", "xe", "ye"), ("lt", "xs", "ys")),
    "equals": (("eq", "xs", "ys"), ("eq", "xe", "ye")),
}


def allen_excess(
    relation: str, x: tuple[float, float], y: tuple[float, float], margin: float, min_gap: float | None = None
) -> tuple[float, str]:
    """Worst excess [s] of ``X relation Y`` for intervals x = (start, end), y = (start, end) [s].

    A strict ``a < b`` needs ``b - a >= margin`` (``min_gap`` instead, for before/after,
    when given): excess ``margin - (b - a)``. An equality ``a = b`` has excess ``|a - b|``.
    :func:`verify` accepts an excess up to :data:`TIME_TOL`.

    Returns
    -------
    (excess, condition)
        The worst condition's excess [s] and the condition as text.
    """
    pts = {"xs": x[0], "xe": x[1], "ys": y[0], "ye": y[1]}
    names = {"xs": "X.start", "xe": "X.end", "ys": "Y.start", "ye": "Y.end"}
    gap = min_gap if (min_gap is not None and relation in ("before", "after")) else margin
    worst, what = -math.inf, ""
    for op, a, b in _ALLEN[relation]:
        if op == "eq":
            e = abs(pts[a] - pts[b])
            txt = f"{names[a]} = {names[b]} ({pts[a]:.6g} vs {pts[b]:.6g} s)"
        else:
            e = gap - (pts[b] - pts[a])
            txt = f"{names[a]} + {gap:g} s <= {names[b]} ({pts[a]:.6g} vs {pts[b]:.6g} s)"
        if e > worst:
            worst, what = e, txt
    return worst, what
