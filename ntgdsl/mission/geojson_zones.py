"""Keep-out zones from a GeoJSON file: ``[[zones]] geojson = "file.geojson"`` (RFC 7946: lon/lat on WGS 84).

Every Polygon and MultiPolygon feature of the file becomes a polygon keep-out zone (one per polygon of a
MultiPolygon), named by the feature's ``name`` property or ``file#index`` (the feature's index in the file, or
``name#index`` with the entry's own ``name``; a MultiPolygon's k-th polygon adds ``#k``), its vertices projected
into the mission's local frame (:mod:`ntgdsl.mission.geo`). Other geometry types (points, lines) are skipped, with a
warning that names them. A polygon with holes is an error for now, and so is an invalid ring (a clear message names
the feature and what is wrong, from shapely). The path is relative to the mission file (to the working directory for
a mission read from a string). The file is read when the mission is loaded: the mission stored in a log holds the
zones it made.
"""

from __future__ import annotations

import copy
import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.validation import explain_validity

from ntgdsl.errors import Problem
from ntgdsl.mission.geo import LocalFrame, frame_of

log = logging.getLogger(__name__)

KEY = "geojson"
"""The zone key that names a GeoJSON file."""


class _Bad(Exception):
    """A problem with the file (its message)."""


def expand_geojson_zones(data: dict[str, Any], base: Path) -> tuple[dict[str, Any], list[Problem], bool]:
    """The raw tables with each ``[[zones]] geojson = ...`` entry replaced by the polygon zones of its file (a copy
    where any was), the problems of entries that cannot be read, and whether any entry was expanded."""
    zones = data.get("zones")
    if not isinstance(zones, list) or not any(isinstance(z, dict) and KEY in z for z in zones):
        return data, [], False
    frame = frame_of(data)
    out: list[Any] = []
    problems: list[Problem] = []
    for i, z in enumerate(zones):
        if not (isinstance(z, dict) and KEY in z):
            out.append(z)
            continue
        path = f"zones[{i}].{KEY}"
        extra = sorted(set(z) - {KEY, "name"})
        if extra:
            problems.append(
                Problem(f"zones[{i}].{extra[0]}", f"unknown key '{extra[0]}' beside geojson (valid: geojson, name)")
            )
            continue
        if "name" in z and not isinstance(z["name"], str):
            problems.append(Problem(f"zones[{i}].name", f"expected a string, got {z['name']!r}"))
            continue
        if frame is None:
            problems.append(Problem(path, "GeoJSON is in lon/lat: the mission needs [mission] origin = { lat, lon }"))
            continue
        if not isinstance(z[KEY], str):
            problems.append(Problem(path, f"expected the path of a .geojson file, got {z[KEY]!r}"))
            continue
        try:
            out += _zones_of(base / z[KEY], z[KEY], frame, z.get("name"))
        except _Bad as e:
            problems.append(Problem(path, str(e)))
    if problems:
        return data, problems, False
    return {**copy.deepcopy({k: v for k, v in data.items() if k != "zones"}), "zones": out}, [], True


def _zones_of(file: Path, shown: str, frame: LocalFrame, stem: str | None = None) -> list[dict[str, Any]]:
    """The polygon zone tables of a GeoJSON file (``shown``: the path as the mission gives it; a feature without a
    ``name`` property is called ``stem#index``, by default the file's name)."""
    try:
        doc = json.loads(file.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise _Bad(f"{shown}: no such file (looked at {file})") from None
    except OSError as e:
        raise _Bad(f"{shown}: cannot read: {e.strerror or e}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise _Bad(f"{shown}: not a GeoJSON (JSON) file: {e}") from None
    features = _features(doc, shown)
    out: list[dict[str, Any]] = []
    skipped: list[str] = []
    for index, feature in enumerate(features):
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        kind = geometry.get("type") if isinstance(geometry, dict) else None
        props = feature.get("properties") if isinstance(feature, dict) else None
        name = props.get("name") if isinstance(props, dict) and isinstance(props.get("name"), str) else None
        label = name or f"{stem or Path(shown).name}#{index}"
        if kind == "Polygon":
            rings = [geometry["coordinates"]]  # type: ignore[index]
        elif kind == "MultiPolygon":
            rings = list(geometry["coordinates"])  # type: ignore[index]
        else:
            skipped.append(f"#{index} {label!r} ({kind or 'no geometry'})")
            continue
        for k, polygon in enumerate(rings):
            zone = label if len(rings) == 1 else f"{label}#{k}"
            out.append({"name": zone, "polygon": _local_ring(polygon, f"{shown}: feature #{index} ({zone!r})", frame)})
    if skipped:
        log.warning("%s: skipped %d feature(s) that are not polygons: %s", shown, len(skipped), ", ".join(skipped))
    if not out:
        log.warning("%s: no Polygon or MultiPolygon feature: no zone", shown)
    return out


def _features(doc: Any, shown: str) -> list[Any]:
    """The features of a GeoJSON document (a FeatureCollection, a Feature, or a bare geometry)."""
    kind = doc.get("type") if isinstance(doc, dict) else None
    if kind == "FeatureCollection" and isinstance(doc.get("features"), list):
        return list(doc["features"])
    if kind == "Feature":
        return [doc]
    if kind in ("Polygon", "MultiPolygon", "Point", "MultiPoint", "LineString", "MultiLineString"):
        return [{"type": "Feature", "geometry": doc, "properties": {}}]
    raise _Bad(f"{shown}: not GeoJSON: expected a FeatureCollection, a Feature or a geometry, got type {kind!r}")


def _local_ring(polygon: Any, where: str, frame: LocalFrame) -> list[list[float]]:
    """A GeoJSON polygon's outer ring as local vertices [[x, y], ...] [m] (the closing vertex dropped)."""
    if not isinstance(polygon, list) or not polygon or not isinstance(polygon[0], list):
        raise _Bad(f"{where}: expected coordinates [[[lon, lat], ...]], got {polygon!r}")
    if len(polygon) > 1:
        raise _Bad(
            f"{where}: has {len(polygon) - 1} hole(s); holes are not supported (draw the area round a hole as "
            "zones of its own)"
        )
    ring = polygon[0]
    try:
        pts = np.array(ring, dtype=float)
    except (TypeError, ValueError):
        raise _Bad(f"{where}: a position is not [lon, lat] numbers: {ring!r}") from None
    if pts.ndim != 2 or pts.shape[1] not in (2, 3) or not np.isfinite(pts).all():
        raise _Bad(f"{where}: positions must be [lon, lat] (or [lon, lat, alt]) numbers")
    if len(pts) > 1 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]
    if len(pts) < 3:
        raise _Bad(f"{where}: a ring needs at least 3 distinct positions, got {len(pts)}")
    bad = (np.abs(pts[:, 0]) > 180.0) | (np.abs(pts[:, 1]) > 90.0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise _Bad(
            f"{where}: position {k} {pts[k, :2].tolist()} is not [lon, lat] (lon in [-180, 180], lat in "
            "[-90, 90]; GeoJSON puts longitude first)"
        )
    shape = shapely.Polygon(pts[:, :2])
    if not shape.is_valid:
        raise _Bad(f"{where}: invalid ring: {explain_validity(shape)}")
    x, y = frame.to_local(pts[:, 0], pts[:, 1])
    return np.column_stack([x, y]).tolist()


__all__ = ["KEY", "expand_geojson_zones"]
