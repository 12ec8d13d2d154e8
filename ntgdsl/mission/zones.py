"""Keep-out zones: a ``[[zones]]`` entry is a disc (``center``, ``radius``) or a polygon (``polygon``).

Both kinds answer the same questions, so what only needs the zone's geometry never asks which it is:
:meth:`Zone.clearance` (the signed distance of points from the zone, negative inside), :meth:`Zone.disc` (a disc
that holds it, for heuristics such as the first guess's detours and the viewers' framing) and :meth:`Zone.label_at`
(where its name is drawn). The transcription keeps robots out of both in one term
(:mod:`ntgdsl.transcription.terms.keep_out`: a row per sample and disc, or per sample and convex piece of a polygon).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Annotated, Any, ClassVar

import numpy as np
import shapely
from pydantic import BeforeValidator, Discriminator, Field, Tag

from ntgdsl.mission.base import Table, Vec2
from ntgdsl.mission.polygon import bounding_disc, convex_pieces, counter_clockwise, piece_distance, signed_distance


@lru_cache(maxsize=256)
def _vertices_of(polygon: tuple[tuple[float, float], ...]) -> np.ndarray:
    """A polygon's vertices counter-clockwise, read-only (once per polygon: zones are frozen, their copies equal)."""
    out = counter_clockwise(polygon)
    out.flags.writeable = False
    return out


@lru_cache(maxsize=256)
def _pieces_of(polygon: tuple[tuple[float, float], ...]) -> tuple[np.ndarray, ...]:
    """A polygon's convex pieces, read-only (once per polygon)."""
    out = tuple(convex_pieces(_vertices_of(polygon)))
    for p in out:
        p.flags.writeable = False
    return out


def _vertices(value: Any) -> Any:
    """Accept a list of [x, y] vertices (as a tuple); anything else is a clear error."""
    if isinstance(value, (list, tuple)):
        return tuple(value)
    raise ValueError(f"expected a list of vertices [[x, y], ...], got {value!r}")


class Zone(Table):
    """A ``[[zones]]`` entry with ``center`` and ``radius``: a keep-out disc."""

    kind: ClassVar[str] = "disc"
    name: str
    center: Vec2 = Field(description="Centre [x, y] [m].")
    radius: float = Field(description="Keep-out radius [m].")

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Signed distance [m] of points ``xy`` (k, 2) [m] from the zone (negative inside)."""
        d = np.asarray(xy, dtype=float).reshape(-1, 2) - np.asarray(self.center)
        return np.hypot(d[:, 0], d[:, 1]) - self.radius

    def away(self, xy: np.ndarray) -> np.ndarray:
        """Unit vectors (k, 2): the direction in which the clearance of points ``xy`` (k, 2) [m] grows fastest."""
        d = np.asarray(xy, dtype=float).reshape(-1, 2) - np.asarray(self.center)
        r = np.hypot(d[:, 0], d[:, 1])
        return np.where(r[:, None] > 1e-12, d / np.maximum(r, 1e-300)[:, None], np.array([1.0, 0.0]))

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> float:
        """The least clearance [m] of the segment from a to b [m] (negative: it passes inside)."""
        ab, c = b - a, np.asarray(self.center, dtype=float)
        s = float(np.clip((c - a) @ ab / (ab @ ab), 0.0, 1.0)) if ab @ ab > 0 else 0.0
        return float(np.hypot(*(a + s * ab - c))) - self.radius

    def disc(self) -> tuple[tuple[float, float], float]:
        """A disc (centre [m], radius [m]) that holds the zone: the zone itself."""
        return (float(self.center[0]), float(self.center[1])), float(self.radius)

    def shape(self) -> shapely.Polygon:
        """The zone as a shapely area [m]: its disc as a 16-gon inscribed in it."""
        return shapely.Point(self.center).buffer(self.radius, quad_segs=4)

    def label_at(self) -> tuple[float, float]:
        """Where the zone's name is drawn [m]: its centre."""
        return float(self.center[0]), float(self.center[1])


class PolygonZone(Table):
    """A ``[[zones]]`` entry with ``polygon``: a keep-out polygon, simple, in either orientation, non-convex allowed
    (:mod:`ntgdsl.mission.polygon`)."""

    kind: ClassVar[str] = "polygon"
    name: str
    polygon: Annotated[tuple[Vec2, ...], BeforeValidator(_vertices)] = Field(
        description="Vertices [[x, y], ...] [m] of a simple polygon (at least 3, either orientation, closed "
        "implicitly); non-convex allowed."
    )

    @property
    def vertices(self) -> np.ndarray:
        """The vertices (n, 2) [m], counter-clockwise (read-only)."""
        return _vertices_of(self.polygon)

    @property
    def pieces(self) -> list[np.ndarray]:
        """Convex pieces (k, 2) [m] that cover the polygon exactly (:func:`~ntgdsl.mission.polygon.convex_pieces`;
        read-only)."""
        return list(_pieces_of(self.polygon))

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Signed distance [m] of points ``xy`` (k, 2) [m] from the polygon (negative inside)."""
        return signed_distance(np.asarray(xy, dtype=float).reshape(-1, 2), self.vertices)

    def away(self, xy: np.ndarray) -> np.ndarray:
        """Unit vectors (k, 2): the direction in which the clearance of points ``xy`` (k, 2) [m] grows fastest (of
        the convex piece nearest each point, which is the polygon's outside it)."""
        pts = np.asarray(xy, dtype=float).reshape(-1, 2)
        found = [piece_distance(pts, p) for p in self.pieces]
        k = np.argmin(np.stack([d for d, _ in found]), axis=0)
        return np.stack([g for _, g in found])[k, np.arange(len(pts))]

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> float:
        """The least clearance [m] of the segment from a to b [m] (negative: it passes inside; then the least of
        33 points along it, not necessarily the exact depth)."""
        gap = float(shapely.distance(shapely.LineString([a, b]), self.shape()))
        if gap > 0.0:
            return gap
        return min(0.0, float(self.clearance(a + np.linspace(0.0, 1.0, 33)[:, None] * (b - a)).min()))

    def shape(self) -> shapely.Polygon:
        """The zone as a shapely polygon [m]."""
        return shapely.Polygon(self.vertices)

    def disc(self) -> tuple[tuple[float, float], float]:
        """A disc (centre [m], radius [m]) that holds the polygon."""
        return bounding_disc(self.vertices)

    def label_at(self) -> tuple[float, float]:
        """Where the zone's name is drawn [m]: a point inside the polygon (its widest convex piece's centroid)."""
        best = max(self.pieces, key=lambda p: float(np.ptp(p, axis=0).min()))
        c = best.mean(axis=0)
        return float(c[0]), float(c[1])

    def outline(self) -> np.ndarray:
        """The polygon's boundary as a closed polyline (vertices + 1, 2) [m]."""
        return np.vstack([self.vertices, self.vertices[:1]])


def _zone_kind(table: Any) -> str:
    """The tag of a zone table: ``polygon`` when it has that key (or is a :class:`PolygonZone`), else ``disc``."""
    if isinstance(table, dict):
        return "polygon" if "polygon" in table else "disc"
    return getattr(table, "kind", "disc")


AnyZone = Annotated[
    Annotated[Zone, Tag("disc")] | Annotated[PolygonZone, Tag("polygon")],
    Discriminator(_zone_kind),
]
"""A ``[[zones]]`` entry of either kind, told apart by whether it has a ``polygon``."""


__all__ = ["AnyZone", "PolygonZone", "Zone"]
