"""The Foxglove / Lichtblick layout for ntg logs: shipped as package data, fitted to a mission or built
from a log's data (:func:`log_layout`)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ntgdsl.io.mcap_.labels import View, fit_view, scene_discs
from ntgdsl.io.palette import robot_colors
from ntgdsl.mission import Mission
from ntgdsl.mission.geo import LocalFrame

LAYOUT_FILE = Path(__file__).resolve().parent.parent / "data" / "foxglove_layout.json"
"""The layout shipped with the package (package data)."""


def foxglove_layout(
    mission: Mission | None = None,
    robots: Sequence[str] | None = None,
    points: Iterable[tuple[float, float]] = (),
    scene: Iterable[dict[str, Any]] = (),
) -> dict[str, Any]:
    """The Foxglove / Lichtblick layout of ntg logs, as a JSON object.

    A 3D panel on ``map`` seen from above (orthographic) showing ``/scene``, ``/scene/robots``
    and ``/tf``, with the transform tree's parent–child lines hidden (the ``map`` frame's axes
    are hidden, and a frame's line to its parent is drawn only while the parent's axes are
    shown; the line width is 0 as well), so no line runs from the origin to every robot;
    plots of ``/solver/iterations`` cost, merit and violation against the iteration number
    ``k``; a plot of every robot's speed from ``/robots/<robot>/state``; a log panel on ``/log``.

    Without arguments, the shipped file, set up for the paper mission (uav1–uav3 around
    (150, 150) m). Given a mission, or robot names and points [m], the speed plot lists
    those robots (``robots`` first, else the mission's) and the camera and grid frame the
    mission's targets, zones and starts together with ``points`` [m] and the planned paths of a ``/scene``'s
    ``scene`` entities (:func:`~ntgdsl.io.mcap_.labels.scene_discs`: the same view the scene's labels are placed at).
    """
    layout = json.loads(LAYOUT_FILE.read_text(encoding="utf-8"))
    pts = [(float(x), float(y), 0.0) for x, y in points] + scene_discs(mission, scene)
    names = list(robots) if robots is not None else [r.name for r in mission.robots] if mission is not None else None
    cfg = layout["configById"]
    view = fit_view(pts)
    if view is not None:
        cfg["3D!ntg-map"]["cameraState"]["targetOffset"] = [view.cx, view.cy, 0]
        cfg["3D!ntg-map"]["cameraState"]["distance"] = view.distance
        grid = cfg["3D!ntg-map"]["layers"]["ntg-grid"]
        step = 10.0 ** math.floor(math.log10(view.extent / 4))
        grid["size"] = math.ceil(view.extent / step) * step
        grid["divisions"] = int(round(grid["size"] / step))
        grid["label"] = f"Grid ({step:g} m)"
        grid["position"] = [view.cx, view.cy, 0]
    if names is not None:
        # the map's colours (the scene colours the mission's robots in its order)
        colors = robot_colors([r.name for r in mission.robots] if mission is not None else names)
        template = cfg[SPEED_PLOT]["paths"][0]
        cfg[SPEED_PLOT]["paths"] = [
            {**template, "value": f"/robots/{r}/state.speed", "label": r, "color": colors.get(r, "#7f7f7f")}
            for r in names
        ]
    for key, plot in cfg.items():
        if key.startswith("Plot!"):
            legend_beside(plot, always=key == SPEED_PLOT)
    if mission is not None and mission.mission.origin is not None:
        map_panel(layout, mission, view)
    return layout


MAP_PANEL = "map!ntg-geo"
MAP_PIXELS = 560.0
"""About the width [px] of the Map panel in the layout (the zoom is chosen to frame the scene in it)."""


def map_panel(layout: dict[str, Any], mission: Mission, view: View | None) -> None:
    """Give a geographic mission's layout Foxglove's Map panel beside the log: every robot's
    ``/robots/<robot>/location`` in its colour on the map (OpenStreetMap tiles, which need a network), centred and
    zoomed on the scene."""
    assert mission.mission.origin is not None
    frame = LocalFrame(mission.mission.origin)
    cx, cy, extent = (view.cx, view.cy, view.extent) if view is not None else (0.0, 0.0, 500.0)
    lon, lat = frame.to_geo(cx, cy)
    # web-mercator metres per pixel at zoom 0 and this latitude: 156 543 m * cos(lat)
    zoom = math.log2(156543.03 * math.cos(math.radians(float(lat))) * MAP_PIXELS / max(extent, 1.0))
    colors = robot_colors([r.name for r in mission.robots])
    layout["configById"][MAP_PANEL] = {
        "center": {"lat": float(lat), "lon": float(lon)},
        "customTileUrl": "",
        "disabledTopics": [],
        "followTopic": "",
        "layer": "map",
        "topicColors": {f"/robots/{r}/location": c for r, c in colors.items()},
        "zoomLevel": max(1, min(19, math.floor(zoom))),
    }
    tree = layout["layout"]["second"]
    tree["second"]["second"] = {
        "direction": "row",
        "first": "RosOut!ntg-log",
        "second": MAP_PANEL,
        "splitPercentage": 40,
    }


SPEED_PLOT = "Plot!ntg-speed"
"""The layout's plot of every robot's speed: its legend names the robots, however many."""
LEGEND_CHAR_PX = 8
"""Width [px] of one character of a plot legend's entry (the legend's width follows the longest name)."""


def legend_beside(plot: dict[str, Any], always: bool = False) -> None:
    """Put a plot's legend in a column left of its plot, where it covers no data, as wide as its longest entry
    (names only, no values; a long list scrolls); a plot of one series has none (its title names it) unless
    ``always`` (the robots' speeds: a lone robot's name is in no title)."""
    longest = max((len(str(p.get("label", p["value"]))) for p in plot["paths"]), default=4)
    shown = always or len(plot["paths"]) > 1
    plot.update(
        showLegend=shown,
        legendDisplay="left" if shown else "none",
        showPlotValuesInLegend=False,
        sidebarDimension=min(40 + LEGEND_CHAR_PX * longest, 170),
    )


def log_layout(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The layout built from a log's data: every robot of its ``/plan``, the camera fitted to its
    scene (the stored mission's targets, zones and starts, and the planned paths of ``/scene``).

    Raises
    ------
    LogFileError
        Missing, not MCAP, unfinished, or without ``/plan``.
    """
    from ntgdsl.errors import MissionError
    from ntgdsl.io.mcap_.reader import first_message, inspect_mcap

    summary = inspect_mcap(path)
    try:
        mission = summary.mission(without_user_terms=True)
    except MissionError:  # the plan and the paths alone still fit the layout
        mission = None
    scene = (first_message(path, "/scene") or {}).get("entities", [])
    layout = foxglove_layout(mission, robots=[r["name"] for r in summary.plan.get("robots", [])], scene=scene)
    if any(c.topic == "/replan" for c in summary.channels):
        replan_panel(layout)
    return layout


def replan_panel(layout: dict[str, Any]) -> None:
    """Turn a layout into a simulation log's (``ntg simulate``): the SQP cost plot, whose iterations are only the
    first solve's, becomes the re-solves' SQP iterations against mission time, and a plot of their wall time [s]
    joins it (quantities of different units on different axes); one point per re-solve, so they line up with the
    speeds and the log."""
    cfg = layout["configById"]
    plot = cfg["Plot!ntg-cost"]
    template = plot["paths"][0]
    plot["title"] = "Re-solve iterations"
    plot["paths"] = [{**template, "value": "/replan.iterations", "label": "SQP iterations"}]
    plot["xAxisVal"] = "timestamp"
    plot.pop("xAxisPath", None)
    plot["isSynced"] = True
    cfg["Plot!ntg-replan-time"] = {
        **plot,
        "title": "Re-solve time [s]",
        "paths": [{**template, "value": "/replan.solve_time", "label": "time [s]"}],
    }
    cfg["Plot!ntg-violation"]["title"] = "SQP violation [m]"
    for key in ("Plot!ntg-cost", "Plot!ntg-replan-time", "Plot!ntg-violation"):
        legend_beside(cfg[key])
    tree = layout["layout"]["second"]
    tree["first"] = {
        "direction": "row",
        "first": "Plot!ntg-cost",
        "second": {"direction": "row", "first": "Plot!ntg-replan-time", "second": "Plot!ntg-violation"},
        "splitPercentage": 34,
    }
