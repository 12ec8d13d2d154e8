"""What the exports to other tools share: a log's plan on the map (:class:`MapPlan`) and its outlines.

Every path is sampled from the log (:func:`~ntgdsl.io.export.table.sample_log`: its own ticks, or a rate), in the
mission's local metres and, for a geographic mission (``[mission] origin``), in longitude and latitude through the
mission's local frame (:mod:`ntgdsl.mission.geo`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ntgdsl.errors import ExportError
from ntgdsl.io.export.table import sample_log
from ntgdsl.io.mcap_ import McapLog
from ntgdsl.mission import Mission
from ntgdsl.mission.geo import LocalFrame
from ntgdsl.mission.zones import PolygonZone

CIRCLE_VERTICES = 64
"""Vertices of the polygon that stands for a disc (a target's region, a disc zone) on the map."""


@dataclass
class RobotPath:
    """One robot's sampled path: times [s], local x, y [m], velocities [m/s] and heading [rad] (NaN: none)."""

    name: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    heading: np.ndarray


@dataclass
class MapPlan:
    """A log's plan for the exports: its mission, each robot's path and, when geographic, the local frame."""

    mission: Mission
    paths: list[RobotPath]
    frame: LocalFrame | None

    def geographic(self, fmt: str) -> LocalFrame:
        """The local frame, or a clear error naming the format ``fmt`` when the mission has no origin."""
        if self.frame is None:
            raise ExportError(
                f"--format {fmt} needs a geographic mission: mission '{self.mission.name}' has no [mission] origin "
                "(add origin = { lat = ..., lon = ... } and solve it again)"
            )
        return self.frame


def map_plan(log: McapLog, rate: float | None = None) -> MapPlan:
    """The plan of a log, sampled at its own ticks (``rate=None``) or at ``rate`` [Hz].

    Raises
    ------
    LogFileError
        The log holds no mission or no plan.
    MissionError
        The stored mission is no longer valid.
    """
    mission = log.mission(without_user_terms=True)
    table = sample_log(log, rate)
    cols = {k: np.asarray(table.columns[k], dtype=object) for k in ("t", "robot", "x", "y", "vx", "vy", "heading")}
    paths = []
    for name in table.robots:
        on = cols["robot"] == name
        heading = np.array([np.nan if h is None else h for h in cols["heading"][on]], dtype=float)
        t, x, y, vx, vy = (cols[k][on].astype(float) for k in ("t", "x", "y", "vx", "vy"))
        paths.append(RobotPath(name, t, x, y, vx, vy, heading))
    origin = mission.mission.origin
    return MapPlan(mission, paths, LocalFrame(origin) if origin is not None else None)


def circle(center: tuple[float, float], radius: float, n: int = CIRCLE_VERTICES) -> np.ndarray:
    """A disc's boundary as ``n`` vertices (n, 2) [m], counter-clockwise."""
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])


def outlines(mission: Mission) -> list[tuple[str, str, np.ndarray]]:
    """(kind ``target`` or ``zone``, name, vertices (k, 2) [m] counter-clockwise) of every target and zone."""
    out = [("target", t.name, circle(t.position, t.radius)) for t in mission.targets]
    for z in mission.zones:
        verts = np.asarray(z.vertices) if isinstance(z, PolygonZone) else circle(*z.disc())
        out.append(("zone", z.name, verts))
    return out


__all__ = ["MapPlan", "RobotPath", "circle", "map_plan", "outlines"]
