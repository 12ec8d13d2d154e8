"""Geographic missions: the local frame at ``[mission] origin`` and positions given as latitude and longitude.

A mission with ``origin = { lat = ..., lon = ... }`` in its ``[mission]`` table is *geographic*: any position in it
(a robot's ``start``, a target's ``position``, a disc zone's ``center``, a polygon zone's vertices) may be written
``{ lat = ..., lon = ... }`` [deg, WGS 84] or, as in every mission, ``[x, y]`` metres east and north of the origin;
the two are mixed freely. Loading turns every geographic position into local metres
(:func:`resolve_positions`), so the planner only ever sees metres; the origin stays in the mission
(:attr:`~ntgdsl.mission.schema.MissionHeader.origin`) for the exports that go back to the map.

The local frame is the azimuthal equidistant projection centred on the origin (PROJ's ``aeqd`` on the WGS 84
ellipsoid): distances and bearings from the origin are true (distances to 0.2 mm in a 10 km scene), and between
two points of a 10 km scene the distance differs from the geodesic one by less than a millimetre (0.83 mm at
most; measured anywhere but the poles by ``tests/mission/test_geo.py``).
Projections go through pyproj, the ``geo`` extra of ntg (``pip install 'ntg[geo]'``).

Plans are flat (2-D): every position is planned in the plane at ``origin.alt`` [m], which the exports fly at; a
position's own ``alt`` [m] is accepted, and one that is not the origin's is named in a warning (it is not planned).
"""

from __future__ import annotations

import copy
import logging
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from pydantic import Field

from ntgdsl.errors import MissionError, Problem
from ntgdsl.mission.base import Table

log = logging.getLogger(__name__)

INSTALL_HINT = "pip install 'ntg[geo]' (pyproj)"
"""How to install what geographic missions need."""
ALT_TOLERANCE = 0.5
"""A position's ``alt`` may differ from the origin's by this much [m] before a warning says it is not planned."""


class GeoPoint(Table):
    """A point on the WGS 84 ellipsoid: ``{ lat = ..., lon = ..., alt = ... }``."""

    lat: float = Field(ge=-90.0, le=90.0, description="Latitude [deg], north positive.")
    lon: float = Field(ge=-180.0, le=180.0, description="Longitude [deg], east positive.")
    alt: float = Field(default=0.0, description="Altitude [m] of the plan's plane (used by the exports).")


CENTRE_SNAP = 1e-8
"""[deg] PROJ takes a projection centre's latitude or longitude below 1e-10 rad (5.7e-9 deg) for 0; the frame's
projection is centred at the origin with every coordinate below this snapped to 0, and shifted by the (sub-mm)
geodesic offset of the origin from that centre, so that the origin is (0, 0) and distances from it are true."""


class _Projection(NamedTuple):
    transformer: Any  # pyproj.Transformer, lon/lat -> aeqd metres at the snapped centre
    offset: tuple[float, float]  # [m] the origin in those metres


@lru_cache(maxsize=32)
def _projection(lat: float, lon: float) -> _Projection:
    try:
        import pyproj
    except ImportError as e:
        raise MissionError("mission.origin", [Problem("mission.origin", f"needs pyproj: {INSTALL_HINT}")]) from e
    c_lat, c_lon = (0.0 if abs(v) < CENTRE_SNAP else v for v in (lat, lon))
    local = pyproj.CRS.from_proj4(f"+proj=aeqd +lat_0={c_lat!r} +lon_0={c_lon!r} +datum=WGS84 +units=m +no_defs")
    azimuth, _, dist = pyproj.Geod(ellps="WGS84").inv(c_lon, c_lat, lon, lat)
    offset = (dist * np.sin(np.radians(azimuth)), dist * np.cos(np.radians(azimuth)))
    return _Projection(pyproj.Transformer.from_crs("EPSG:4326", local, always_xy=True), offset)


@dataclass(frozen=True)
class LocalFrame:
    """The mission's local frame: metres east (x) and north (y) of ``origin``."""

    origin: GeoPoint

    def to_local(self, lon: Any, lat: Any) -> tuple[np.ndarray, np.ndarray]:
        """Local x, y [m] of points at longitude ``lon`` and latitude ``lat`` [deg]."""
        proj = _projection(self.origin.lat, self.origin.lon)
        x, y = proj.transformer.transform(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
        return np.asarray(x, dtype=float) - proj.offset[0], np.asarray(y, dtype=float) - proj.offset[1]

    def to_geo(self, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """Longitude and latitude [deg] of local points x, y [m]."""
        proj = _projection(self.origin.lat, self.origin.lon)
        east, north = np.asarray(x, dtype=float) + proj.offset[0], np.asarray(y, dtype=float) + proj.offset[1]
        lon, lat = proj.transformer.transform(east, north, direction="INVERSE")
        return np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)


def frame_of(data: dict[str, Any]) -> LocalFrame | None:
    """The local frame of a mission's raw tables, None when it has no usable ``[mission] origin`` (a bad origin is
    pydantic's to report)."""
    header = data.get("mission")
    raw = header.get("origin") if isinstance(header, dict) else None
    if not isinstance(raw, dict):
        return None
    try:
        return LocalFrame(GeoPoint.model_validate(raw))
    except ValueError:
        return None


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))


def point_problem(value: dict[str, Any], frame: LocalFrame | None) -> str | None:
    """What is wrong with a ``{ lat, lon }`` position (None: nothing)."""
    extra = sorted(set(value) - {"lat", "lon", "alt"})
    if extra:
        return f"unknown key '{extra[0]}' in a geographic position (valid: lat, lon, alt)"
    for key, lo, hi in (("lat", -90.0, 90.0), ("lon", -180.0, 180.0)):
        if key not in value:
            return f"a geographic position needs '{key}' [deg] (got keys {', '.join(sorted(value)) or 'none'})"
        if not _is_number(value[key]) or not lo <= value[key] <= hi:
            return f"{key} must be a number in [{lo:g}, {hi:g}] [deg], got {value[key]!r}"
    if "alt" in value and not _is_number(value["alt"]):
        return f"alt must be a finite number [m], got {value['alt']!r}"
    if frame is None:
        return "a { lat, lon } position needs the mission's origin: [mission] origin = { lat = ..., lon = ... }"
    return None


def _off_plane(slots: list[Slot], frame: LocalFrame) -> None:
    """Warn about positions whose ``alt`` is not the plan's: plans are flat, so it is not planned."""
    off = [
        (p, h[k]["alt"])
        for p, h, k in slots
        if abs(h[k].get("alt", frame.origin.alt) - frame.origin.alt) > ALT_TOLERANCE
    ]
    if off:
        path, alt = off[0]
        log.warning(
            "%d position(s) with an alt other than the plan's %g m (mission.origin.alt), the first %s at %g m: plans "
            "are flat (2-D), so altitudes are not planned; the exports fly at origin.alt",
            len(off),
            frame.origin.alt,
            path,
            alt,
        )


Slot = tuple[str, list[Any] | dict[str, Any], Any]
"""Where raw tables hold a position: (key path, the holder, its key or index)."""


def _tables(data: dict[str, Any], key: str) -> list[tuple[int, dict[str, Any]]]:
    items = data.get(key)
    return [(i, t) for i, t in enumerate(items) if isinstance(t, dict)] if isinstance(items, list) else []


def _zone_slots(zone: dict[str, Any], path: str) -> list[Slot]:
    out: list[Slot] = [(f"{path}.center", zone, "center")] if "center" in zone else []
    if isinstance(zone.get("polygon"), list):
        out += [(f"{path}.polygon[{k}]", zone["polygon"], k) for k in range(len(zone["polygon"]))]
    return out


def _point_slots(data: dict[str, Any]) -> list[Slot]:
    """Where a mission's raw tables hold positions."""
    out: list[Slot] = [(f"robots[{i}].start", t, "start") for i, t in _tables(data, "robots") if "start" in t]
    out += [(f"targets[{i}].position", t, "position") for i, t in _tables(data, "targets") if "position" in t]
    for i, t in _tables(data, "zones"):
        out += _zone_slots(t, f"zones[{i}]")
    return out


def _event_slots(data: dict[str, Any]) -> list[Slot]:
    """Where an events file's raw tables hold positions: a new zone's, a moved target's."""
    out: list[Slot] = []
    for i, ev in _tables(data, "events"):
        zone, target = ev.get("add_zone"), ev.get("move_target")
        if isinstance(zone, dict):
            out += _zone_slots(zone, f"events[{i}].add_zone")
        if isinstance(target, dict) and "position" in target:
            out.append((f"events[{i}].move_target.position", target, "position"))
    return out


def _resolved(data: dict[str, Any], slots_of: Any, frame: LocalFrame | None) -> tuple[dict[str, Any], list[Problem]]:
    """``data`` with the ``{ lat, lon }`` positions at ``slots_of(data)`` in local metres (a copy where any), and the
    problems of those that cannot be."""
    if not any(isinstance(h[k], dict) for _, h, k in slots_of(data)):
        return data, []
    data = copy.deepcopy(data)
    slots = [(p, h, k) for p, h, k in slots_of(data) if isinstance(h[k], dict)]
    problems = [Problem(p, msg) for p, h, k in slots if (msg := point_problem(h[k], frame)) is not None]
    if problems or frame is None:
        return data, problems
    lon = np.array([h[k]["lon"] for _, h, k in slots], dtype=float)
    lat = np.array([h[k]["lat"] for _, h, k in slots], dtype=float)
    _off_plane(slots, frame)
    x, y = frame.to_local(lon, lat)
    for (_, holder, key), xi, yi in zip(slots, x.tolist(), y.tolist(), strict=True):
        holder[key] = [xi, yi]
    return data, []


def resolve_positions(data: dict[str, Any]) -> tuple[dict[str, Any], list[Problem]]:
    """The raw tables with every ``{ lat, lon }`` position as local ``[x, y]`` metres (a copy where any changed), and
    the problems of those that cannot be (no origin, a bad latitude, ...)."""
    return _resolved(data, _point_slots, frame_of(data))


def resolve_event_positions(data: dict[str, Any], origin: GeoPoint | None) -> tuple[dict[str, Any], list[Problem]]:
    """:func:`resolve_positions` for an events file's tables, in the frame of the mission's ``origin``."""
    return _resolved(data, _event_slots, LocalFrame(origin) if origin is not None else None)


__all__ = ["GeoPoint", "LocalFrame", "frame_of", "resolve_event_positions", "resolve_positions"]
