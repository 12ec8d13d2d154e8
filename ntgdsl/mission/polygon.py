"""The geometry of a polygon keep-out zone: its validity, its convex pieces and its signed distance.

A polygon is a list of vertices [m], in either orientation, closed implicitly (the last vertex joins the first). It
must be *simple*: at least three vertices, no two consecutive ones equal, a non-zero area, and no two edges that
cross or touch other than consecutive ones at their shared vertex (:func:`polygon_problems` names the edges).
Non-convex polygons are allowed: :func:`convex_pieces` splits one into convex pieces (shapely's constrained
Delaunay triangles, merged two at a time while the union stays convex, as Hertel and Mehlhorn do), which cover it
exactly, so a point is at least r from the polygon if and only if it is at least r from every piece. The signed
distance to a convex piece is a convex function of the point, which makes each piece's keep-out row concave in the
position and its linearization an inner approximation (:class:`~ntgdsl.transcription.terms.keep_out.KeepOutTerm`).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import shapely

Points = np.ndarray | Sequence[Sequence[float]]
"""Points [m] as an (n, 2) array or a list of [x, y]."""

AREA_TOL = 1e-9
"""Relative area below which a polygon (or a merge of two pieces) counts as degenerate (or as convex)."""


def _edges(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end vertex of every edge (edge i runs from vertex i to vertex i + 1, the last back to 0)."""
    return v, np.roll(v, -1, axis=0)


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The z component of (a - o) x (b - o), elementwise."""
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def _segments_meet(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray, tol: float) -> bool:
    """Whether the segments p1-p2 and q1-q2 [m] cross or touch (within ``tol`` [m^2] of a cross product)."""
    d1, d2 = float(_cross(q1, q2, p1)), float(_cross(q1, q2, p2))
    d3, d4 = float(_cross(p1, p2, q1)), float(_cross(p1, p2, q2))
    if ((d1 > tol and d2 < -tol) or (d1 < -tol and d2 > tol)) and (
        (d3 > tol and d4 < -tol) or (d3 < -tol and d4 > tol)
    ):
        return True

    def on(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float) -> bool:  # c on segment a-b, given collinear
        return (
            abs(d) <= tol
            and bool(np.all(np.minimum(a, b) - 1e-12 <= c))
            and bool(np.all(c <= np.maximum(a, b) + 1e-12))
        )

    return on(q1, q2, p1, d1) or on(q1, q2, p2, d2) or on(p1, p2, q1, d3) or on(p1, p2, q2, d4)


def _xy(p: np.ndarray) -> str:
    return f"[{p[0]:g}, {p[1]:g}]"


def polygon_problems(vertices: Points) -> list[str]:
    """What makes ``vertices`` [m] no simple polygon, each as a message (empty: a valid one).

    Names the vertices (0-based, as the file lists them) or the two edges (edge i joins vertex i to vertex i + 1,
    the last one back to vertex 0) at fault."""
    try:
        key = tuple((float(x), float(y)) for x, y in np.asarray(vertices, dtype=float).reshape(-1, 2))
    except (TypeError, ValueError):
        return ["expected a list of vertices [[x, y], ...]"]
    return list(_problems(key))


@lru_cache(maxsize=256)
def _problems(vertices: tuple[tuple[float, float], ...]) -> tuple[str, ...]:
    return tuple(_find_problems(vertices))


def _find_problems(vertices: Points) -> list[str]:
    """:func:`polygon_problems`, uncached."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    n = len(v)
    if n < 3:
        return [f"needs at least 3 vertices [x, y], got {n}"]
    if not np.all(np.isfinite(v)):
        return ["every vertex must be finite"]
    a, b = _edges(v)
    size = float(np.ptp(v, axis=0).max())
    for i in np.flatnonzero(np.all(np.abs(a - b) <= 1e-12 * max(size, 1.0), axis=1)).tolist():
        return [f"vertices {i} and {(i + 1) % n} are the same point {_xy(v[i])}: an edge of zero length"]
    tol = 1e-12 * max(size, 1.0) ** 2
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # consecutive edges share a vertex
            if _segments_meet(a[i], b[i], a[j], b[j], tol):
                return [
                    f"is not simple: edge {i} ({_xy(a[i])} -> {_xy(b[i])}) meets edge {j} ({_xy(a[j])} -> {_xy(b[j])})"
                ]
    area = 0.5 * abs(float(np.sum(_cross(np.zeros(2), a, b))))
    if area <= AREA_TOL * max(size, 1.0) ** 2:
        return [f"has no area ({area:.3g} m^2): its vertices lie on one line"]
    return []


def counter_clockwise(vertices: Points) -> np.ndarray:
    """The vertices (n, 2) [m] in counter-clockwise order."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    a, b = _edges(v)
    return v if float(np.sum(_cross(np.zeros(2), a, b))) > 0 else v[::-1].copy()


def _is_convex(ring: np.ndarray) -> bool:
    """Whether the counter-clockwise ring (n, 2) turns left (or goes straight) at every vertex."""
    prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
    turn = _cross(prev, ring, nxt)
    scale = float(np.ptp(ring, axis=0).max()) ** 2
    return bool(np.all(turn >= -1e-12 * scale))


def _ring(geom: shapely.Polygon) -> np.ndarray:
    """The exterior of a polygon as a counter-clockwise (n, 2) array (no closing repeat), collinear points removed."""
    ring = counter_clockwise(np.asarray(geom.exterior.coords)[:-1])
    prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
    scale = float(np.ptp(ring, axis=0).max()) ** 2
    keep = np.abs(_cross(prev, ring, nxt)) > 1e-12 * scale
    return ring[keep]


def convex_pieces(vertices: Points) -> list[np.ndarray]:
    """Convex pieces that cover the simple polygon ``vertices`` [m] exactly, each (k, 2) counter-clockwise.

    A convex polygon is its own piece. Otherwise its constrained Delaunay triangles are merged two at a time, along
    a shared edge, while the merge stays convex (a merge is kept if its area equals its hull's): an L-shaped
    building of 6 vertices becomes 2 convex quadrilaterals."""
    ring = counter_clockwise(vertices)
    if _is_convex(ring):
        return [ring]
    poly = shapely.Polygon(ring)
    pieces = [shapely.Polygon(_ring(t)) for t in shapely.get_parts(shapely.constrained_delaunay_triangles(poly))]
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                shared = pieces[i].boundary.intersection(pieces[j].boundary)
                if shared.length <= 0.0:
                    continue
                union = shapely.union(pieces[i], pieces[j])
                if isinstance(union, shapely.Polygon) and union.convex_hull.area - union.area <= AREA_TOL * union.area:
                    pieces[i] = shapely.Polygon(_ring(union))
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return [_ring(p) for p in pieces]


class Pieces(NamedTuple):
    """Convex pieces as padded edge arrays (P pieces, E edges each; a piece of fewer edges repeats its last edge,
    which changes neither its nearest point nor its inside test): start a, direction e, squared length, outward unit
    normal."""

    a: np.ndarray
    e: np.ndarray
    length2: np.ndarray
    normal: np.ndarray


def padded_pieces(pieces: Sequence[np.ndarray]) -> Pieces:
    """:class:`Pieces` of convex counter-clockwise polygons (each (k, 2) [m])."""
    E = max((len(p) for p in pieces), default=3)
    a = np.zeros((len(pieces), E, 2))
    e = np.zeros((len(pieces), E, 2))
    for i, p in enumerate(pieces):
        start, end = _edges(np.asarray(p, dtype=float))
        pad = E - len(p)
        a[i] = np.vstack([start, np.repeat(start[-1:], pad, axis=0)])
        e[i] = np.vstack([end - start, np.repeat((end - start)[-1:], pad, axis=0)])
    length2 = np.einsum("pea,pea->pe", e, e)
    normal = np.stack([e[..., 1], -e[..., 0]], axis=-1) / np.sqrt(length2)[..., None]  # outward: counter-clockwise
    return Pieces(a, e, length2, normal)


def _to_segments(rel: np.ndarray, e: np.ndarray, length2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """From points at ``rel`` (..., 2) [m] relative to edges' starts, to the edges ``e`` (..., 2) of squared lengths
    ``length2``: the offsets from each edge's nearest point (..., 2) and their lengths (...)."""
    s = np.clip(np.einsum("...a,...a->...", rel, e) / length2, 0.0, 1.0)
    off = rel - s[..., None] * e
    return off, np.hypot(off[..., 0], off[..., 1])


def pieces_distance(xy: np.ndarray, pieces: Pieces, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance [m] of each point ``xy[i]`` (k, 2) [m] to its convex piece ``which[i]`` (negative inside),
    and its gradient (k, 2): the unit vector from the nearest point of the piece (inside: the outward normal of the
    nearest edge). One pass over every point, whatever its piece.

    Outside a convex piece the nearest point lies on the edge whose line the point is farthest outside of (its
    interior, or an end of it): every other edge's line is no farther from the point than the nearest point is. So
    only that edge and, for ties, its two neighbours are measured as segments (:func:`_to_segments`)."""
    a, e, n = pieces.a[which], pieces.e[which], pieces.normal[which]
    rel = xy[:, None, :] - a  # (k, E, 2)
    side = np.einsum("kea,kea->ke", rel, n)  # signed distance to each edge's line
    rows = np.arange(len(xy))
    e_in = np.argmax(side, axis=1)
    inside = side[rows, e_in] <= 0.0
    near = (e_in[:, None] + np.array([-1, 0, 1])) % side.shape[1]  # (k, 3); a padded edge repeats the last one
    rel3 = np.take_along_axis(rel, near[..., None], axis=1)
    e3 = np.take_along_axis(e, near[..., None], axis=1)
    off, dist = _to_segments(rel3, e3, np.take_along_axis(pieces.length2[which], near, axis=1))
    k = np.argmin(dist, axis=1)
    d_out = dist[rows, k]
    g_out = off[rows, k] / np.maximum(d_out, 1e-300)[:, None]
    sd = np.where(inside, side[rows, e_in], d_out)
    grad = np.where(inside[:, None], n[rows, e_in], g_out)
    return sd, grad


def grid_distance(xy: np.ndarray, pieces: Pieces) -> np.ndarray:
    """Signed distance [m] (S, P) of every point ``xy`` (S, 2) [m] to every convex piece (negative inside): the values
    of :func:`pieces_distance` for all pairs at once, the edges' sides by one matrix product."""
    P, E = pieces.normal.shape[:2]
    if not P or not len(xy):
        return np.zeros((len(xy), P))
    offset = np.einsum("pea,pea->pe", pieces.a, pieces.normal)
    side = (xy @ pieces.normal.reshape(-1, 2).T).reshape(len(xy), P, E) - offset  # (S, P, E)
    e_in = np.argmax(side, axis=2)
    most = np.take_along_axis(side, e_in[..., None], axis=2)[..., 0]
    near = (e_in[..., None] + np.array([-1, 0, 1])) % E  # (S, P, 3), as in pieces_distance
    piece = np.arange(P)[None, :, None]
    rel = xy[:, None, None, :] - pieces.a[piece, near]
    e = pieces.e[piece, near]
    outside = _to_segments(rel, e, pieces.length2[piece, near])[1].min(axis=-1)
    return np.where(most <= 0.0, most, outside)


def piece_distance(xy: np.ndarray, piece: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pieces_distance` of points ``xy`` (k, 2) [m] to one convex counter-clockwise polygon ``piece``."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return pieces_distance(xy, padded_pieces([piece]), np.zeros(len(xy), dtype=int))


def signed_distance(xy: np.ndarray, vertices: Points) -> np.ndarray:
    """Signed distance [m] of points ``xy`` (k, 2) [m] to the polygon ``vertices`` (negative inside), by shapely."""
    poly = shapely.Polygon(counter_clockwise(vertices))
    pts = shapely.points(np.asarray(xy, dtype=float).reshape(-1, 2))
    d = shapely.distance(poly.exterior, pts)
    return np.where(shapely.contains(poly, pts), -d, d)


def bounding_disc(vertices: Points) -> tuple[tuple[float, float], float]:
    """A disc (centre [m], radius [m]) that holds the polygon: centred on its vertices' bounding box."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    c = (v.min(axis=0) + v.max(axis=0)) / 2
    return (float(c[0]), float(c[1])), float(np.hypot(*(v - c).T).max())


__all__ = [
    "bounding_disc",
    "convex_pieces",
    "counter_clockwise",
    "Pieces",
    "padded_pieces",
    "piece_distance",
    "pieces_distance",
    "polygon_problems",
    "signed_distance",
]
