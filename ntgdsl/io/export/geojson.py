"""A geographic log's plan as GeoJSON (RFC 7946): ``ntg export LOG --format geojson -o plan.geojson``.

One FeatureCollection, positions [lon, lat] on WGS 84 (to 1e-7 deg, about 1 cm), exterior rings counter-clockwise:

- per robot, its path as a LineString (``kind = "path"``; ``times`` [s], one per position, and ``speed`` [m/s]
  in its properties) and its start as a Point (``kind = "start"``);
- per target, its region as a Polygon (``kind = "target"``, ``radius`` [m]; a disc as a 64-gon);
- per keep-out zone, its area as a Polygon (``kind = "zone"``; a disc zone as a 64-gon).

A path or an area that crosses the antimeridian is cut there (RFC 7946, 3.1.9: :mod:`~ntgdsl.io.export.antimeridian`):
a MultiLineString whose ``times`` and ``speed`` are one list per part, a MultiPolygon.

Properties carry ``stroke`` / ``fill`` colours (the simplestyle convention that web viewers such as geojson.io
read), the robots' in their plot colours.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ntgdsl.io.atomic_file import atomic_file
from ntgdsl.io.export.antimeridian import split_line, split_ring
from ntgdsl.io.export.geo import MapPlan, outlines
from ntgdsl.io.palette import robot_colors
from ntgdsl.mission.geo import LocalFrame

DIGITS = 7
"""Decimal places of longitude and latitude [deg] (1e-7 deg is about 1 cm)."""
COLORS = {"target": "#2ca02c", "zone": "#d62728"}
"""Map colours of targets and zones."""


def _lonlat(frame: LocalFrame, xy: np.ndarray) -> np.ndarray:
    lon, lat = frame.to_geo(xy[:, 0], xy[:, 1])
    return np.column_stack([lon, lat])


def _rounded(a: np.ndarray, digits: int = DIGITS) -> list:
    return np.round(a, digits).tolist()


def _path(name: str, lonlat: np.ndarray, t: np.ndarray, speed: np.ndarray, stroke: str) -> dict[str, Any]:
    """A robot's path: a LineString, or a MultiLineString cut at the antimeridian (``times`` and ``speed`` then one
    list per part)."""
    props: dict[str, Any] = {"kind": "path", "robot": name, "stroke": stroke, "stroke-width": 3}
    parts = split_line(lonlat, [t, speed])
    if len(parts) == 1:
        return _feature("LineString", _rounded(lonlat), {**props, "times": _rounded(t, 6), "speed": _rounded(speed, 4)})
    props["times"] = [_rounded(v[0], 6) for _, v in parts]
    props["speed"] = [_rounded(v[1], 4) for _, v in parts]
    return _feature("MultiLineString", [_rounded(c) for c, _ in parts], props)


def plan_features(plan: MapPlan) -> dict[str, Any]:
    """The GeoJSON FeatureCollection of a geographic plan (see the module docstring).

    Raises
    ------
    ExportError
        The mission is not geographic.
    """
    frame = plan.geographic("geojson")
    colors = robot_colors([p.name for p in plan.paths])
    features: list[dict[str, Any]] = []
    for p in plan.paths:
        lonlat = _lonlat(frame, np.column_stack([p.x, p.y]))
        features.append(_path(p.name, lonlat, np.asarray(p.t), np.hypot(p.vx, p.vy), colors[p.name]))
        features.append(
            _feature("Point", _rounded(lonlat[0]), {"kind": "start", "robot": p.name, "marker-color": colors[p.name]})
        )
    for kind, name, verts in outlines(plan.mission):
        rings = split_ring(_lonlat(frame, verts))
        area: dict[str, Any] = {"kind": kind, "name": name, "stroke": COLORS[kind], "fill": COLORS[kind]}
        if kind == "target":
            area["radius"] = plan.mission.target(name).radius
        area["fill-opacity"] = 0.25
        if len(rings) == 1:
            features.append(_feature("Polygon", [_rounded(rings[0])], area))
        else:
            features.append(_feature("MultiPolygon", [[_rounded(r)] for r in rings], area))
    origin = plan.mission.mission.origin
    assert origin is not None  # geographic
    return {
        "type": "FeatureCollection",
        "name": plan.mission.name,
        "origin": {"lat": origin.lat, "lon": origin.lon, "alt": origin.alt},
        "features": features,
    }


def _feature(kind: str, coordinates: Any, properties: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "geometry": {"type": kind, "coordinates": coordinates}, "properties": properties}


def write_geojson(plan: MapPlan, path: str | os.PathLike[str]) -> Path:
    """Write :func:`plan_features` to ``path`` atomically (parent folders created).

    Raises
    ------
    ExportError
        The mission is not geographic.
    OSError
        The file cannot be written.
    """
    doc = plan_features(plan)
    path = Path(path)
    with atomic_file(path) as f:
        f.write(json.dumps(doc, allow_nan=False, separators=(",", ":")).encode())
        f.write(b"\n")
    return path


__all__ = ["plan_features", "write_geojson"]
