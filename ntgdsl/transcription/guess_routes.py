"""Routes of the initial guess past keep-out polygons: the shortest polyline in the visibility graph of the zones,
each grown by the robot's clearance (:func:`visible_route`).

The guess passes a disc zone on its near side (:func:`~ntgdsl.transcription.initial_guess.detour`); a polygon that
way is passed round the disc that holds it, and a straight line from a start to a target behind a building, or in
the notch of an L, still cuts through it. The SQP then starts with a path tens of metres inside a non-convex zone,
where the linearized keep-out rows pull it out through the nearest edge, often the wrong one (random yards of two
to four robots behind L-, T- and U-shaped buildings: 2 of 30 ended locally infeasible, two more took 43 and 47
iterations). A route in the visibility graph goes round the building on the shorter side.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.sparse.csgraph import shortest_path

KEEP_OFF = 0.5
"""A leg of the route may come this fraction of the clearance near a zone (the graph's corners are the zones grown
by the whole clearance, so that legs along an edge do not graze it)."""


def visible_route(
    a: np.ndarray, b: np.ndarray, zones: list[shapely.Polygon], clearance: float
) -> list[np.ndarray] | None:
    """The shortest polyline from a to b [m] whose legs keep :data:`KEEP_OFF` of ``clearance`` [m] off every zone,
    through corners of the zones grown by ``clearance``; None when there is none. Legs from an end point nearer a
    zone than that keep half its distance off it; a zone that holds a or b is left out (no route keeps off it).

    Parameters
    ----------
    a, b
        End points [m].
    zones
        Keep-out areas [m] (discs as polygons).
    clearance
        How far [m] the corners are off the zones.
    """
    ends = shapely.points(np.array([a, b]))
    near = [float(np.min(shapely.distance(z, ends))) for z in zones]
    kept = [(z, d) for z, d in zip(zones, near, strict=True) if d > 0]
    if not kept:
        return [a, b]
    grown = [z.buffer(clearance, join_style="mitre", mitre_limit=2.0) for z, _ in kept]
    # legs keep KEEP_OFF of the clearance off a zone, or half the way to it from an end point nearer than that (a
    # target in a building's notch)
    off = shapely.union_all(
        [z.buffer(min(KEEP_OFF * clearance, 0.5 * d), join_style="mitre", mitre_limit=2.0) for z, d in kept]
    )
    corners = [np.asarray(g.exterior.coords)[:-1] for g in grown if isinstance(g, shapely.Polygon)]
    nodes = np.vstack([a, b, *corners])
    n = len(nodes)
    i, j = np.triu_indices(n, 1)
    legs = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    free = ~shapely.intersects(legs, off)
    length = np.hypot(*(nodes[i] - nodes[j]).T)
    W = np.zeros((n, n))
    W[i[free], j[free]] = length[free]
    W[j[free], i[free]] = length[free]
    dist, pred = shortest_path(W, method="D", directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    route, k = [nodes[1]], 1
    while k != 0:
        k = int(pred[k])
        route.append(nodes[k])
    return [np.asarray(p, dtype=float) for p in route[::-1]]


def crosses(path: list[np.ndarray], zones: list[shapely.Polygon], clearance: float) -> bool:
    """Whether the polyline ``path`` [m] passes within ``clearance`` [m] of (or through) any zone."""
    if len(path) < 2 or not zones:
        return False
    line = shapely.LineString(np.array(path))
    return bool(np.any(shapely.intersects([z.buffer(clearance) for z in zones], line)))


__all__ = ["crosses", "visible_route"]
