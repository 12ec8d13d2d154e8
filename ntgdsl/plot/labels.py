"""Text that stays legible: choosing where labels go, in screen pixels, once a figure's layout is fixed.

A :class:`Placer` works on one axes: labels already placed and fixed texts (target names, …) are
*taken* boxes that no new label may overlap; marked points (robot positions, bases) may not be
covered either; drawn lines and bars are *soft* obstacles, counted on a coarse occupancy grid
(an integral image, so a box costs O(1) to score). :meth:`Placer.choose` takes a label's
candidate boxes in order of preference and returns the best one that is free, or ``None``:
a label that has no free place is left out, never piled on another (the caller says so).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.backend_bases import RendererBase
    from matplotlib.figure import Figure, SubFigure
    from matplotlib.text import Text

CELL_PX = 3.0
"""Side of a cell of the occupancy grid [px]."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in display pixels (y up)."""

    x0: float
    y0: float
    x1: float
    y1: float

    @staticmethod
    def centred(cx: float, cy: float, w: float, h: float) -> Box:
        """The w x h box centred on (cx, cy) [px]."""
        return Box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)

    @property
    def centre(self) -> tuple[float, float]:
        """(x, y) of the centre [px]."""
        return (self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2

    def overlaps(self, o: Box, pad: float = 0.0) -> bool:
        """Whether the boxes intersect once this one is grown by ``pad`` [px] on every side."""
        return self.x0 - pad < o.x1 and o.x0 < self.x1 + pad and self.y0 - pad < o.y1 and o.y0 < self.y1 + pad

    def within(self, o: Box) -> bool:
        """Whether this box lies inside ``o``."""
        return self.x0 >= o.x0 and self.x1 <= o.x1 and self.y0 >= o.y0 and self.y1 <= o.y1


def renderer_of(fig: Figure | SubFigure) -> RendererBase:
    """The renderer of a figure's canvas, which texts are measured with (an Agg canvas, as ntg draws on)."""
    # Agg canvases (FigureCanvasAgg and the interactive ones built on it) have get_renderer; FigureCanvasBase,
    # the type matplotlib declares for Figure.canvas, does not
    return fig.canvas.get_renderer()  # type: ignore[attr-defined]


def text_box_of_axes(ax: Axes) -> Box:
    """The axes' drawing area [px]."""
    e = ax.get_window_extent()
    return Box(e.x0, e.y0, e.x1, e.y1)


def text_box(text: Text, renderer: RendererBase, pad_pt: float = 0.0) -> Box:
    """Window extent of a drawn text, grown by ``pad_pt`` [pt] (e.g. its bbox patch's pad)."""
    e = text.get_window_extent(renderer)
    p = pad_pt * text.figure.dpi / 72.0
    return Box(e.x0 - p, e.y0 - p, e.x1 + p, e.y1 + p)


def measure(
    ax: Axes, renderer: RendererBase, text: str, fontsize: float, pad_pt: float = 0.0, **kw: Any
) -> tuple[float, float]:
    """(width, height) [px] of ``text`` at ``fontsize`` [pt], grown by ``pad_pt`` [pt] per side."""
    probe = ax.text(0, 0, text, fontsize=fontsize, **kw)
    box = text_box(probe, renderer, pad_pt)
    probe.remove()
    return box.x1 - box.x0, box.y1 - box.y0


class Placer:
    """Greedy label placement on one axes (see the module docstring).

    Parameters
    ----------
    frame
        Where labels may go (usually the axes' window extent) [px].
    taken
        Boxes no label may overlap [px].
    points
        (N, 2) points no label may cover [px], e.g. markers.
    soft
        (M, 2) points a label should avoid covering [px], e.g. samples of the drawn paths.
    soft_rects
        Boxes a label should avoid covering [px], e.g. the bars of a timeline.
    gap
        Least free space between two labels [px].
    point_pad
        Least free space between a label and a point [px] (a marker's half size).
    """

    def __init__(
        self,
        frame: Box,
        taken: Iterable[Box] = (),
        points: np.ndarray | None = None,
        soft: np.ndarray | None = None,
        soft_rects: Iterable[Box] = (),
        gap: float = 1.5,
        point_pad: float = 2.0,
    ) -> None:
        self.frame = frame
        self.taken: list[Box] = list(taken)
        self.points = np.zeros((0, 2)) if points is None else np.asarray(points, dtype=float).reshape(-1, 2)
        self.gap = gap
        self.point_pad = point_pad
        nx = max(1, int(np.ceil((frame.x1 - frame.x0) / CELL_PX)))
        ny = max(1, int(np.ceil((frame.y1 - frame.y0) / CELL_PX)))
        grid = np.zeros((ny, nx))
        if soft is not None and len(soft):
            s = np.asarray(soft, dtype=float).reshape(-1, 2)
            i = ((s[:, 1] - frame.y0) // CELL_PX).astype(int)
            j = ((s[:, 0] - frame.x0) // CELL_PX).astype(int)
            ok = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
            grid[i[ok], j[ok]] = 1.0
        for b in soft_rects:
            i0, i1 = (int(np.clip((v - frame.y0) // CELL_PX, 0, ny)) for v in (b.y0, b.y1))
            j0, j1 = (int(np.clip((v - frame.x0) // CELL_PX, 0, nx)) for v in (b.x0, b.x1))
            grid[i0 : i1 + 1, j0 : j1 + 1] = 1.0
        self._integral = np.zeros((ny + 1, nx + 1))
        self._integral[1:, 1:] = grid.cumsum(0).cumsum(1)

    def covered(self, box: Box) -> float:
        """Soft obstacle cells under a box."""
        ny, nx = self._integral.shape[0] - 1, self._integral.shape[1] - 1
        i0, i1 = (int(np.clip((v - self.frame.y0) // CELL_PX, 0, ny)) for v in (box.y0, box.y1 + CELL_PX))
        j0, j1 = (int(np.clip((v - self.frame.x0) // CELL_PX, 0, nx)) for v in (box.x0, box.x1 + CELL_PX))
        I = self._integral
        return float(I[i1, j1] - I[i0, j1] - I[i1, j0] + I[i0, j0])

    def free(self, box: Box, own: tuple[float, float] | None = None) -> bool:
        """Inside the frame, clear of taken boxes and of every marked point except ``own``."""
        if not box.within(self.frame) or any(box.overlaps(t, self.gap) for t in self.taken):
            return False
        if len(self.points):
            p, d = self.points, self.point_pad
            inside = (p[:, 0] > box.x0 - d) & (p[:, 0] < box.x1 + d) & (p[:, 1] > box.y0 - d) & (p[:, 1] < box.y1 + d)
            if own is not None:
                inside &= np.hypot(p[:, 0] - own[0], p[:, 1] - own[1]) > 0.5
            if inside.any():
                return False
        return True

    def choose(
        self,
        candidates: Sequence[Box],
        own: tuple[float, float] | None = None,
        rank_cost: float = 0.4,
        max_cover: float = 1.0,
    ) -> Box | None:
        """The free candidate that covers the fewest soft cells (earlier ones preferred by ``rank_cost``
        cells each), now taken; ``None`` if none is free. A candidate whose soft cells exceed
        ``max_cover`` of its area is not free."""
        best, best_cost = None, np.inf
        for k, b in enumerate(candidates):
            if not self.free(b, own):
                continue
            cover = self.covered(b)
            if cover > max_cover * max(1.0, (b.x1 - b.x0 + CELL_PX) * (b.y1 - b.y0 + CELL_PX) / CELL_PX**2):
                continue
            cost = cover + rank_cost * k
            if cost < best_cost:
                best, best_cost = b, cost
        if best is not None:
            self.taken.append(best)
        return best


def ring(
    px: float, py: float, w: float, h: float, radii_px: Sequence[float], angles: int = 8, start: float = np.pi / 4
) -> list[Box]:
    """Boxes of w x h [px] around (px, py), their nearest edge ``r`` away, for each r then each angle
    (from ``start`` [rad], up-right by default, counter-clockwise)."""
    out = []
    for r in radii_px:
        for k in range(angles):
            a = start + 2 * np.pi * k / angles
            c, s = float(np.cos(a)), float(np.sin(a))
            out.append(Box.centred(px + c * (r + w / 2), py + s * (r + h / 2), w, h))
    return out
