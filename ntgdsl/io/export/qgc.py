"""A geographic log's plan as QGroundControl missions: ``ntg export LOG --format qgc-plan -o DIR``.

One ``<robot>.plan`` per robot (QGroundControl's JSON plan file, ``fileType = "Plan"``; PX4 and ArduPilot fly it):

- the mission: optionally a take-off at the start, then ``MAV_CMD_NAV_WAYPOINT`` items from the start along the
  planned path, as few as keep the polyline within ``tolerance`` [m] of it (Douglas-Peucker on the sampled path;
  every waypoint is a point of the path), each preceded by a ``MAV_CMD_DO_CHANGE_SPEED`` to the ground speed that
  flies the straight leg in the time the plan takes, so that a vehicle that holds those speeds reaches every
  waypoint when the plan does (the timing relations are kept); where the robot stands still (hovering during an
  action) the waypoint holds for that long (param 1);
- the geofence: every keep-out zone as an exclusion polygon (a disc zone as an exclusion circle).

Altitudes are the plan's (``[mission] origin.alt`` [m], above mean sea level: frame ``MAV_FRAME_GLOBAL``): plans are
flat. The home position is the robot's start.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from ntgdsl.io.atomic_file import atomic_dir
from ntgdsl.io.export.geo import MapPlan, RobotPath
from ntgdsl.mission.geo import LocalFrame
from ntgdsl.mission.zones import PolygonZone

NAV_WAYPOINT = 16
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178
FRAME_GLOBAL = 0
"""MAV_FRAME_GLOBAL: altitudes above mean sea level."""
ALTITUDE_MODE_AMSL = 2
"""QGroundControl's AltitudeMode for altitudes above mean sea level."""
STILL_SPEED = 0.05
"""Below this speed [m/s] a robot stands still."""
STILL_TIME = 0.5
"""A stand-still of this long [s] or longer becomes a hold at a waypoint."""


def waypoints(p: RobotPath, tolerance: float) -> list[tuple[int, float]]:
    """The waypoints of a path: (sample index, hold [s]) from the first sample to the last, the polyline through
    them within ``tolerance`` [m] of the sampled path; a stand-still of :data:`STILL_TIME` or longer is one waypoint
    that holds for its duration."""
    xy = np.column_stack([p.x, p.y])
    still = np.hypot(p.vx, p.vy) < STILL_SPEED
    runs = _still_runs(still, p.t)
    out: list[tuple[int, float]] = []
    k = 0
    for a, b in [*runs, (len(xy) - 1, len(xy) - 1)]:
        # the piece's first sample is the last waypoint, or the end of a stand-still that waypoint holds through
        out += [(i, 0.0) for i in _simplified(xy, k, a, tolerance)[1 if out else 0 :]]
        if b > a:
            out[-1] = (a, float(p.t[b] - p.t[a]))
        k = b
    return out


def _still_runs(still: np.ndarray, t: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample of each stand-still that lasts at least :data:`STILL_TIME`."""
    out = []
    k = 0
    while k < len(still):
        if not still[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(still) and still[j + 1]:
            j += 1
        if t[j] - t[k] >= STILL_TIME:
            out.append((k, j))
        k = j + 1
    return out


def _simplified(xy: np.ndarray, a: int, b: int, tolerance: float) -> list[int]:
    """Indices a..b of the Douglas-Peucker simplification of samples a..b (ends kept)."""
    if b <= a:
        return [a]
    kept = np.asarray(shapely.simplify(shapely.LineString(xy[a : b + 1]), tolerance, preserve_topology=False).coords)
    # map the kept vertices back to their samples (each is one of them, in order)
    idx, j = [], a
    for v in kept:
        while j <= b and not np.allclose(xy[j], v, rtol=0.0, atol=1e-9):
            j += 1
        idx.append(min(j, b))
    return idx


def _item(seq: int, command: int, params: list[Any], alt: float | None = None) -> dict[str, Any]:
    item: dict[str, Any] = {
        "type": "SimpleItem",
        "autoContinue": True,
        "command": command,
        "doJumpId": seq,
        "frame": FRAME_GLOBAL if alt is not None else 2,  # 2: MAV_FRAME_MISSION (no position)
        "params": params,
    }
    if alt is not None:
        item.update(Altitude=alt, AltitudeMode=ALTITUDE_MODE_AMSL, AMSLAltAboveTerrain=None)
    return item


def robot_plan(plan: MapPlan, p: RobotPath, frame: LocalFrame, tolerance: float, takeoff: bool) -> dict[str, Any]:
    """The QGroundControl plan of one robot (see the module docstring)."""
    alt = float(frame.origin.alt)
    wps = waypoints(p, tolerance)
    lon, lat = frame.to_geo(p.x, p.y)
    items: list[dict[str, Any]] = []

    def add(command: int, params: list[Any], with_alt: bool = True) -> None:
        items.append(_item(len(items) + 1, command, params, alt if with_alt else None))

    if takeoff:
        add(NAV_TAKEOFF, [0, 0, 0, None, float(lat[0]), float(lon[0]), alt])
    cruise = 0.0
    for n, (k, hold) in enumerate(wps):
        if n:  # the vehicle flies the straight leg from the last waypoint in the time the plan takes from there
            j, held = wps[n - 1]
            moving = float(p.t[k] - p.t[j]) - held
            speed = math.hypot(p.x[k] - p.x[j], p.y[k] - p.y[j]) / moving if moving > 1e-9 else 0.0
            cruise = max(cruise, speed)
            add(DO_CHANGE_SPEED, [1, round(max(speed, 0.1), 3), -1, 0, 0, 0, 0], with_alt=False)
        add(NAV_WAYPOINT, [round(hold, 3), 0, 0, None, float(lat[k]), float(lon[k]), alt])
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": 12,  # MAV_AUTOPILOT_PX4; ArduPilot reads the same items
            "vehicleType": 2,  # MAV_TYPE_QUADROTOR
            "cruiseSpeed": round(cruise, 3),
            "hoverSpeed": round(cruise, 3),
            "plannedHomePosition": [float(lat[0]), float(lon[0]), alt],
            "items": items,
        },
        "geoFence": _fence(plan, frame),
        "rallyPoints": {"version": 2, "points": []},
    }


def _fence(plan: MapPlan, frame: LocalFrame) -> dict[str, Any]:
    polygons, circles = [], []
    for z in plan.mission.zones:
        if isinstance(z, PolygonZone):
            ring = np.asarray(z.polygon, dtype=float)  # as the mission (its GeoJSON file) gives it
            lon, lat = frame.to_geo(ring[:, 0], ring[:, 1])
            polygons.append({"version": 1, "inclusion": False, "polygon": np.column_stack([lat, lon]).tolist()})
        else:
            (cx, cy), r = z.disc()
            lon, lat = frame.to_geo(cx, cy)
            circles.append(
                {"version": 1, "inclusion": False, "circle": {"center": [float(lat), float(lon)], "radius": r}}
            )
    return {"version": 2, "polygons": polygons, "circles": circles}


def write_qgc_plans(plan: MapPlan, path: str | os.PathLike[str], tolerance: float = 1.0, takeoff: bool = True) -> Path:
    """Write ``<robot>.plan`` for every robot into the folder ``path`` (replaced whole if it exists).

    Raises
    ------
    ExportError
        The mission is not geographic.
    ValueError
        ``tolerance`` is not a positive number [m].
    OSError
        The folder cannot be written.
    """
    if not (isinstance(tolerance, (int, float)) and np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be a positive number [m], got {tolerance!r}")
    frame = plan.geographic("qgc-plan")
    path = Path(path)
    docs = {p.name: robot_plan(plan, p, frame, float(tolerance), takeoff) for p in plan.paths}
    with atomic_dir(path) as tmp:
        tmp.mkdir()
        for name, doc in docs.items():
            (tmp / f"{name}.plan").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


__all__ = ["robot_plan", "waypoints", "write_qgc_plans"]
