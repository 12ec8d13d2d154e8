"""Where the map's labels go: the view the layout fits to a scene, and label positions at which no two labels of
the map cover each other at that view.

The viewers draw a label at a fixed size on screen (:data:`FONT_PX`, ``scale_invariant``), so whether two labels overlap
depends on the zoom. The layout's camera (:func:`fit_view`, :mod:`ntgdsl.io.mcap_.layout`) shows
:attr:`View.distance` metres across the 3D panel's height, taken as :data:`VIEW_PIXELS`: at that zoom a label's
box has a size in metres, and each label is put at the first of a few places round its anchor (above, below,
beside, diagonally, then twice as far) where its box meets no label placed before it; where every place is taken,
at the one it overlaps least. Robot labels are placed anew at every tick, keeping the last tick's place while it
stays free (a label jumps only when something comes in its way).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

VIEW_PIXELS = 900.0
"""Height [px] of the 3D panel the placement assumes (the layout's map panel in a 1000 px high window)."""
FONT_PX = 18.0
"""Font size of every map label [px] (the scene's ``font_size``, scale invariant): at 14 px the headless viewer's
WebGL text lost strokes where a label fell between pixels ("base" read "baso"), at 16 px still in one label of the
gallery ("keep" read "kcop"), at 18 px in none."""
CHAR_PX = 0.6 * FONT_PX
"""Advance of one character [px] of the viewers' (monospace) label font at :data:`FONT_PX`: 0.6 em."""
PAD_PX = 3.0
"""Padding round a label's text [px] (the viewers' label box)."""
GAP_PX = 4.0
"""Least distance [px] between a label's box and its anchor's clearance."""

DIRECTIONS = np.array(
    [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (-1, 1), (1, -1), (-1, -1)], dtype=float
)  # above first, as labels always stood
"""Places round an anchor, in order of preference, as unit steps in x and y."""


@dataclass(frozen=True)
class View:
    """What the layout's camera shows: centre [m] and the extent it frames [m]."""

    cx: float
    cy: float
    extent: float

    @property
    def distance(self) -> float:
        """The camera's distance [m]: an orthographic view shows that many metres across the panel's height."""
        return 1.5 * self.extent

    @property
    def metres_per_pixel(self) -> float:
        """Metres per pixel on the panel of :data:`VIEW_PIXELS`."""
        return self.distance / VIEW_PIXELS


def scene_discs(mission: Any | None, entities: Iterable[dict[str, Any]] = ()) -> list[tuple[float, float, float]]:
    """What a view frames, as discs (x, y, radius) [m]: the mission's starts, targets and zones (none without a
    mission) and the points of the ``path/`` entities among a scene's ``entities``."""
    pts: list[tuple[float, float, float]] = []
    if mission is not None:
        pts += [(float(r.start[0]), float(r.start[1]), 0.0) for r in mission.robots]
        pts += [(float(t.position[0]), float(t.position[1]), float(t.radius)) for t in mission.targets]
        pts += [(c[0], c[1], r) for c, r in (z.disc() for z in mission.zones)]
    pts += [
        (float(p["x"]), float(p["y"]), 0.0)
        for e in entities
        if str(e.get("id", "")).startswith("path/")
        for line in e.get("lines", [])
        for p in line.get("points", [])
    ]
    return pts


def fit_view(points: Iterable[tuple[float, float, float]]) -> View | None:
    """The view that frames discs (x, y, radius) [m] with a 20 % margin (at least 10 m across); None for none."""
    pts = list(points)
    if not pts:
        return None
    xs = [p[0] - p[2] for p in pts] + [p[0] + p[2] for p in pts]
    ys = [p[1] - p[2] for p in pts] + [p[1] + p[2] for p in pts]
    extent = max(max(xs) - min(xs), max(ys) - min(ys), 10.0) * 1.2
    return View((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, extent)


def half_size(view: View, text: str) -> tuple[float, float]:
    """Half the width and height [m] of the box of a label ``text`` at ``view``."""
    m = view.metres_per_pixel
    return (len(text) * CHAR_PX / 2 + PAD_PX) * m, (FONT_PX / 2 + PAD_PX) * m


def overlaps(boxes: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Area [m^2] of each box (n, 4: x0, y0, x1, y1) that the boxes ``others`` (m, 4) cover, summed over them."""
    if not len(others) or not len(boxes):
        return np.zeros(len(boxes))
    w = np.minimum(boxes[:, None, 2], others[None, :, 2]) - np.maximum(boxes[:, None, 0], others[None, :, 0])
    h = np.minimum(boxes[:, None, 3], others[None, :, 3]) - np.maximum(boxes[:, None, 1], others[None, :, 1])
    return (np.maximum(w, 0.0) * np.maximum(h, 0.0)).sum(axis=1)


@dataclass
class Placer:
    """Labels placed one after another at a view, each where it covers none placed before it."""

    view: View
    boxes: list[np.ndarray] = field(default_factory=list)
    """The boxes (x0, y0, x1, y1) [m] placed so far."""

    def candidates(self, x: float, y: float, clearance: float, text: str) -> np.ndarray:
        """(k, 4) boxes of ``text`` at each place round the anchor (x, y) [m] that keeps ``clearance`` [m] from it:
        :data:`DIRECTIONS`, then the same twice as far."""
        hw, hh = half_size(self.view, text)
        gap = clearance + GAP_PX * self.view.metres_per_pixel
        out = []
        for far in (1.0, 2.0):
            for dx, dy in DIRECTIONS:
                cx = x + dx * far * (gap + hw)
                cy = y + dy * far * (gap + hh)
                out.append((cx - hw, cy - hh, cx + hw, cy + hh))
        return np.array(out)

    def place(
        self, x: float, y: float, clearance: float, text: str, prefer: int | None = None
    ) -> tuple[int, float, float]:
        """Put label ``text`` of the anchor (x, y) [m] at the first free place round it (``prefer`` first, if free),
        else where it overlaps least. Returns (the place's index, the label's centre x, y [m])."""
        cand = self.candidates(x, y, clearance, text)
        covered = overlaps(cand, np.array(self.boxes).reshape(-1, 4))
        order = list(range(len(cand)))
        if prefer is not None and 0 <= prefer < len(cand):
            order.remove(prefer)
            order.insert(0, prefer)
        free = [i for i in order if covered[i] <= 0.0]
        best = free[0] if free else int(np.argmin(covered))
        self.boxes.append(cand[best])
        b = cand[best]
        return best, float((b[0] + b[2]) / 2), float((b[1] + b[3]) / 2)


def fixed_box(view: View, x: float, y: float, text: str) -> np.ndarray:
    """The box (x0, y0, x1, y1) [m] of a label ``text`` centred at (x, y) [m]."""
    hw, hh = half_size(view, text)
    return np.array([x - hw, y - hh, x + hw, y + hh])


def robot_label_places(
    placer_boxes: Sequence[np.ndarray],
    view: View,
    names: Sequence[str],
    xy: np.ndarray,
    clearance: float,
    previous: dict[str, int],
) -> dict[str, tuple[float, float]]:
    """Label centres [m] of robots ``names`` at positions ``xy`` (n, 2) [m] for one tick: each keeps ``clearance``
    [m] from its robot and covers neither the static labels ``placer_boxes``, nor any robot's marker
    (:func:`marker_box`), nor the robots' labels placed before it (the last tick's place kept while free;
    ``previous`` is updated)."""
    markers = [marker_box(view, float(x), float(y)) for x, y in xy]
    placer = Placer(view, [*placer_boxes, *markers])
    out = {}
    for r, (x, y) in zip(names, xy, strict=True):
        i, cx, cy = placer.place(float(x), float(y), clearance, r, previous.get(r))
        previous[r] = i
        out[r] = (cx, cy)
    return out


MARKER_M = 2.0
"""Radius [m] of a robot's marker on the map (its sphere, 4 m across)."""
MARKER_PX = 6.0
"""Least radius [px] a robot's marker covers on screen, however far the view is zoomed out."""


def marker_box(view: View, x: float, y: float) -> np.ndarray:
    """The box (x0, y0, x1, y1) [m] a robot's marker at (x, y) [m] covers at ``view``: no label is put over it."""
    a = max(MARKER_M, MARKER_PX * view.metres_per_pixel)
    return np.array([x - a, y - a, x + a, y + a])


def label_distance(view: View, text: str, clearance: float) -> float:
    """The farthest a label's centre can be from its anchor [m] (:meth:`Placer.candidates`, twice as far)."""
    hw, hh = half_size(view, text)
    gap = clearance + GAP_PX * view.metres_per_pixel
    return 2.0 * math.hypot(gap + hw, gap + hh)
