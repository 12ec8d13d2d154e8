"""The Foxglove / Lichtblick layout for ntg logs: shipped as package data, fitted to a mission or built
from a log's data (:func:`log_layout`)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ntgdsl.mission import Mission

LAYOUT_FILE = Path(__file__).resolve().parent.parent / "data" / "foxglove_layout.json"
"""The layout shipped with the package (package data)."""


def foxglove_layout(
    mission: Mission | None = None, robots: Sequence[str] | None = None, points: Iterable[tuple[float, float]] = ()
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
    mission's targets, zones and starts together with ``points`` (e.g. the planned paths).
    """
    layout = json.loads(LAYOUT_FILE.read_text(encoding="utf-8"))
    pts = [(float(x), float(y), 0.0) for x, y in points]
    if mission is not None:
        pts += [(r.start[0], r.start[1], 0.0) for r in mission.robots]
        pts += [(t.position[0], t.position[1], t.radius) for t in mission.targets]
        pts += [(z.center[0], z.center[1], z.radius) for z in mission.zones]
    names = list(robots) if robots is not None else [r.name for r in mission.robots] if mission is not None else None
    cfg = layout["configById"]
    if pts:
        xs = [p[0] - p[2] for p in pts] + [p[0] + p[2] for p in pts]
        ys = [p[1] - p[2] for p in pts] + [p[1] + p[2] for p in pts]
        cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
        extent = max(max(xs) - min(xs), max(ys) - min(ys), 10.0) * 1.2
        cfg["3D!ntg-map"]["cameraState"]["targetOffset"] = [cx, cy, 0]
        cfg["3D!ntg-map"]["cameraState"]["distance"] = 1.5 * extent
        grid = cfg["3D!ntg-map"]["layers"]["ntg-grid"]
        step = 10.0 ** math.floor(math.log10(extent / 4))
        grid["size"] = math.ceil(extent / step) * step
        grid["divisions"] = int(round(grid["size"] / step))
        grid["label"] = f"Grid ({step:g} m)"
        grid["position"] = [cx, cy, 0]
    if names is not None:
        template = cfg["Plot!ntg-speed"]["paths"][0]
        cfg["Plot!ntg-speed"]["paths"] = [{**template, "value": f"/robots/{r}/state.speed", "label": r} for r in names]
    return layout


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
    scene = first_message(path, "/scene") or {}
    pts = [
        (p["x"], p["y"])
        for e in scene.get("entities", [])
        if str(e.get("id", "")).startswith("path/")
        for line in e.get("lines", [])
        for p in line.get("points", [])
    ]
    layout = foxglove_layout(mission, robots=[r["name"] for r in summary.plan.get("robots", [])], points=pts)
    if any(c.topic == "/replan" for c in summary.channels):
        replan_panel(layout)
    return layout


def replan_panel(layout: dict[str, Any]) -> None:
    """Turn a layout into a simulation log's (``ntg simulate``): the SQP cost plot, whose iterations are only
    the first solve's, becomes a plot of the re-solves against mission time (one point per re-solve: its SQP
    iterations and its wall time [s]), so the replan times line up with the speeds and the log."""
    cfg = layout["configById"]
    plot = cfg["Plot!ntg-cost"]
    template = plot["paths"][0]
    plot["title"] = "Re-solves: SQP iterations and solve time [s] at each replan"
    plot["paths"] = [
        {**template, "value": "/replan.iterations", "label": "SQP iterations"},
        {**template, "value": "/replan.solve_time", "label": "solve time [s]"},
    ]
    plot["xAxisVal"] = "timestamp"
    plot.pop("xAxisPath", None)
    plot["isSynced"] = True
