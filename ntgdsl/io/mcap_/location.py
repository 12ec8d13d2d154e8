"""Robots on the map: a geographic mission's ``/robots/<robot>/location`` channels (foxglove.LocationFix), which
Foxglove's Map panel draws; positions from the mission's local frame (:mod:`ntgdsl.mission.geo`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ntgdsl.io.mcap_.log_time import timestamp
from ntgdsl.mission.geo import GeoPoint, LocalFrame
from ntgdsl.mission.schema import MissionHeader


def location_topic(robot: str) -> str:
    """The location channel of a robot."""
    return f"/robots/{robot}/location"


def origin_of(mission: Any) -> GeoPoint | None:
    """The mission's ``[mission] origin`` (None: not geographic)."""
    header = getattr(mission, "mission", None)
    return header.origin if isinstance(header, MissionHeader) else None


def location_messages(
    ch: dict[str, int],
    mission: Any,
    ticks: np.ndarray,
    st: dict[str, dict[str, np.ndarray]],
    colors: dict[str, dict[str, float]],
) -> list[tuple[int, int, dict[str, Any]]]:
    """Each robot's ``/robots/<robot>/location`` (foxglove.LocationFix) at every tick it has a sample, for a
    geographic mission (none for another); ``colors`` (foxglove.Color by robot) is the fix's colour on the map."""
    origin = origin_of(mission)
    if origin is None:
        return []
    frame = LocalFrame(origin)
    out: list[tuple[int, int, dict[str, Any]]] = []
    for r in (r.name for r in mission.robots):
        topic = location_topic(r)
        if r not in st or topic not in ch:
            continue
        n = min(len(st[r]["x"]), len(ticks))
        lon, lat = frame.to_geo(np.asarray(st[r]["x"][:n], dtype=float), np.asarray(st[r]["y"][:n], dtype=float))
        for ns, lo, la in zip(ticks[:n].tolist(), lon.tolist(), lat.tolist(), strict=True):
            msg = {
                "timestamp": timestamp(ns),
                "frame_id": r,
                "latitude": la,
                "longitude": lo,
                "altitude": float(origin.alt),
                "position_covariance": [0.0] * 9,
                "position_covariance_type": 0,
                "color": colors[r],
                "metadata": [],
            }
            out.append((ns, ch[topic], msg))
    return out


__all__ = ["location_messages", "location_topic", "origin_of"]
