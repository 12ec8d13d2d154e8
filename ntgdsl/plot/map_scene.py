"""What the map of a plan's picture shows (:class:`MapScene`), the labels its panel places (:class:`MapLabel`),
the markers of the marked times and the limits that show the whole scene (:func:`map_limits`).

Shared by the map's drawing (:mod:`ntgdsl.plot.map_panel`, :mod:`ntgdsl.plot.map_groups`), the timeline (the
marked times' markers) and the page (:mod:`ntgdsl.plot.picture`, which sizes the map from its limits).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ntgdsl.mission import Mission
    from ntgdsl.plot.marks import FormationSpan, ViolationMark
    from ntgdsl.plot.simulation import TimedZone

Positions = Callable[[float], dict[str, tuple[float, float]]]
"""Mission time [s] -> each robot's (x, y) [m]."""

MARKERS = ("o", "D", "^", "v", "P", "h", "p", "<", ">")
"""Marker of the i-th marked time (cycled), on the map and on the timeline."""
PER_ROBOT_LEGEND = 8
"""Largest team with a legend entry per robot; beyond it, paths are named at their ends."""
MAX_POSITION_LABELS = 30
"""Most coordinate labels of robots at the marked times that a map carries."""
MANY_TARGETS = 16
"""Beyond this many targets, their names are placed after the robots' (and left out first)."""


@dataclass
class MapScene:
    """What the map shows: the plan (JSON form), its mission (``None`` if unusable), every robot's
    dense samples ``{t, x, y, …}``, positions at any time, the marked times [s], robot colours,
    violation marks and formation spans; ``exact`` is False for positions interpolated from a log."""

    plan: dict[str, Any]
    mission: Mission | None
    states: dict[str, dict[str, np.ndarray]]
    positions: Positions
    times: list[float]
    colors: dict[str, str]
    exact: bool
    marks: list[ViolationMark] = field(default_factory=list)
    spans: list[FormationSpan] = field(default_factory=list)
    planned: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    """A simulation's first plan: each robot's path (x, y) [m], drawn thin and dashed under the executed one."""
    timed_zones: list[TimedZone] | None = None
    """A simulation's keep-out zones with their times (instead of the mission's)."""


@dataclass
class MapLabel:
    """A label waiting for a place: text at a point [m], its style, candidates by kind."""

    x: float
    y: float
    text: str
    kind: str  # "near" (a name beside its point) or "far" (a boxed label with a leader line)
    color: str
    fontsize: float
    boxed: bool = False
    face: str = "white"
    style: str = "normal"
    weight: str = "normal"
    group: str = ""


def map_limits(mission: Mission | None, states: dict[str, dict[str, np.ndarray]]) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) [m] that show every path, target, zone and base with a margin."""
    xs = [float(v) for st in states.values() if len(st["x"]) for v in (st["x"].min(), st["x"].max())]
    ys = [float(v) for st in states.values() if len(st["y"]) for v in (st["y"].min(), st["y"].max())]
    if mission is not None:
        for c, r in (
            [(t.position, t.radius) for t in mission.targets]
            + [z.disc() for z in mission.zones]
            + [(rb.start, 0.0) for rb in mission.robots]
        ):
            xs += [c[0] - r, c[0] + r]
            ys += [c[1] - r, c[1] + r]
    if not xs:
        return 0.0, 1.0, 0.0, 1.0
    span = max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    pad = 0.07 * span
    return min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad
