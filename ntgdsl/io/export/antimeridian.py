"""Geometry cut at the antimeridian, as RFC 7946 (section 3.1.9) asks of GeoJSON: a line or an area that crosses
longitude +-180 is written in parts, none of which crosses it, so that a viewer does not draw it round the globe.

Longitudes are unwrapped along a line or a ring first (consecutive points of a plan are metres apart, never half
the globe), cut where the unwrapped longitude passes 180 + 360 k, and each part taken back into [-180, 180]; the
crossing point ends one part at +-180 and starts the next at -+180. Lines are cut with their per-point values
(times, speeds) interpolated at the crossing; areas by shapely, intersecting with each 360-degree band.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.polygon import orient


def _bands(lon: np.ndarray) -> np.ndarray:
    """The 360-degree band of each unwrapped longitude: 0 for [-180, 180), 1 for [180, 540), ..."""
    return np.floor((lon + 180.0) / 360.0).astype(int)


def split_line(lonlat: np.ndarray, values: list[np.ndarray]) -> list[tuple[np.ndarray, list[np.ndarray]]]:
    """A line of (K, 2) [lon, lat] points [deg] and per-point ``values`` as parts that do not cross +-180.

    Returns
    -------
    list of (points, values)
        One part when the line does not cross (the input as it is), else one per crossing plus one, each point
        in [-180, 180] and each crossing point (and its values, linearly interpolated) in both parts it joins.
    """
    lon = np.unwrap(lonlat[:, 0], period=360.0)
    band = _bands(lon)
    if np.all(band == band[0]):
        return [(lonlat, values)]
    parts: list[tuple[np.ndarray, list[np.ndarray]]] = []
    pts, vals = [lonlat[:1]], [[v[:1]] for v in values]
    for i in range(1, len(lon)):
        if band[i] != band[i - 1]:
            edge = 180.0 + 360.0 * min(band[i], band[i - 1])  # the line between the two bands (unwrapped)
            f = (edge - lon[i - 1]) / (lon[i] - lon[i - 1])
            lat = lonlat[i - 1, 1] + f * (lonlat[i, 1] - lonlat[i - 1, 1])
            at = [v[i - 1] + f * (v[i] - v[i - 1]) for v in values]
            side = 180.0 if band[i] > band[i - 1] else -180.0  # the +-180 on the side of the part that ends
            pts.append(np.array([[side, lat]]))
            for acc, a in zip(vals, at, strict=True):
                acc.append(np.array([a]))
            parts.append((np.concatenate(pts), [np.concatenate(acc) for acc in vals]))
            pts, vals = [np.array([[-side, lat]])], [[np.array([a])] for a in at]
        pts.append(lonlat[i : i + 1])
        for acc, v in zip(vals, values, strict=True):
            acc.append(v[i : i + 1])
    parts.append((np.concatenate(pts), [np.concatenate(acc) for acc in vals]))
    return parts


def split_ring(ring: np.ndarray) -> list[np.ndarray]:
    """An area's exterior ring of (K, 2) [lon, lat] points [deg] (open, either orientation) as the closed,
    counter-clockwise exterior rings of its parts on either side of +-180 (the ring itself, closed and
    counter-clockwise, when it does not cross)."""
    lon = np.unwrap(ring[:, 0], period=360.0)
    band = _bands(lon)
    if np.all(band == band[0]):
        ccw = ring if shapely.LinearRing(ring).is_ccw else ring[::-1]
        return [np.concatenate([ccw, ccw[:1]])]
    area = orient(shapely.Polygon(np.column_stack([lon, ring[:, 1]])), 1.0)
    out = []
    for k in range(int(band.min()), int(band.max()) + 1):
        part = area.intersection(shapely.box(-180.0 + 360.0 * k, -90.0, 180.0 + 360.0 * k, 90.0))
        for poly in getattr(part, "geoms", [part]):
            if isinstance(poly, shapely.Polygon) and not poly.is_empty and poly.area > 0:
                xy = np.asarray(orient(poly, 1.0).exterior.coords)
                out.append(np.column_stack([xy[:, 0] - 360.0 * k, xy[:, 1]]))
    return out


__all__ = ["split_line", "split_ring"]
