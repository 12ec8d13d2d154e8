"""Groups of robots on the map: formations (member links and a translucent blob at the marked times, or mid-way
through the formation when no marked time falls in it) and an infeasible plan's worst violations (the robots
involved, crossed out and linked, labelled V1, V2, …).

Each function draws on the map's axes, appends its legend entries to ``handles`` and the labels it wants placed
to ``labels`` (placed later by :meth:`ntgdsl.plot.map_panel.MapPanel.place_labels`).
"""

from __future__ import annotations

from itertools import combinations
from typing import TYPE_CHECKING, Any

import numpy as np

from ntgdsl.io.palette import FORMATION_COLOR, VIOLATION_COLOR
from ntgdsl.plot.map_scene import MapLabel, MapScene

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ntgdsl.plot.marks import FormationSpan


def draw_formations(ax: Axes, s: MapScene, ms: float, labels: list[MapLabel], handles: list[Any]) -> None:
    """Every formation span of the scene: its member links and blob at each marked time within it (solid), or
    mid-way through it (dashed, the members' positions marked) when no marked time falls in it.

    Parameters
    ----------
    ax
        The map's axes [m].
    s
        The scene.
    ms
        Marker size of the map [pt]; the blob is a marker wider than its members.
    labels, handles
        The map's labels to place and legend entries, appended to.
    """
    from matplotlib.lines import Line2D

    for span in s.spans:
        inside = [t for t in s.times if span.start - 1e-9 <= t <= span.end + 1e-9]
        at = inside or [(span.start + span.end) / 2]
        for k, t in enumerate(at):
            label = _draw_formation_at(ax, s, ms, span, t, bool(inside), first=k == 0)
            if label is not None:
                labels.append(label)
        text = (
            f"formation '{span.name}': member links at the marked times in {span.start:.2f}–{span.end:.2f} s"
            if inside
            else f"formation '{span.name}' mid-way, t = {at[0]:.2f} s "
            f"(no marked time in {span.start:.2f}–{span.end:.2f} s)"
        )
        handles.append(Line2D([], [], color=FORMATION_COLOR, lw=1.3, ls="-" if inside else "--", label=text))


def _draw_formation_at(
    ax: Axes, s: MapScene, ms: float, span: FormationSpan, t: float, inside: bool, first: bool
) -> MapLabel | None:
    """One formation at time ``t`` [s]: links between its members (all pairs up to four, else a ring) and the
    group's blob; its members' positions too when ``t`` is not a marked time (``inside`` False). Returns the
    formation's name label at the members' centre for the ``first`` time drawn, else None (also when fewer
    than two members have a position)."""
    from matplotlib.patches import Polygon

    pos = s.positions(t)
    pts = [pos[r] for r in span.robots if r in pos]
    if len(pts) < 2:
        return None
    pairs = combinations(range(len(pts)), 2) if len(pts) <= 4 else [(i, (i + 1) % len(pts)) for i in range(len(pts))]
    for i, j in pairs:
        ax.plot(
            [pts[i][0], pts[j][0]],
            [pts[i][1], pts[j][1]],
            color=FORMATION_COLOR,
            lw=1.6,
            ls="-" if inside else "--",
            zorder=6.5,
        )
    # the group as a translucent blob a marker wider than its members: visible when links are short
    hull = convex_hull(pts) if len(pts) > 2 else pts
    ax.add_patch(
        Polygon(
            hull,
            closed=True,
            facecolor=FORMATION_COLOR,
            edgecolor=FORMATION_COLOR,
            alpha=0.2,
            lw=2.2 * ms,
            joinstyle="round",
            capstyle="round",
            zorder=6,
        )
    )
    if not inside:
        for r in span.robots:
            if r in pos:
                ax.plot(*pos[r], marker="o", ms=0.5 * ms, color=s.colors[r], mec="black", zorder=7)
    if not first:
        return None
    cx, cy = float(np.mean([p[0] for p in pts])), float(np.mean([p[1] for p in pts]))
    return MapLabel(
        cx,
        cy,
        f"{span.name}" + ("" if inside else f" (t = {t:.2f} s)"),
        "near",
        FORMATION_COLOR,
        9,
        style="italic",
        group="formation",
    )


def draw_violations(
    ax: Axes,
    s: MapScene,
    ms: float,
    labels: list[MapLabel],
    marked: list[tuple[float, float]],
    handles: list[Any],
) -> None:
    """The worst violations at their times: the robots involved crossed out (and linked when several), each mark's
    label (V1, V2, …) put before every other label, in reverse order.

    Parameters
    ----------
    ax
        The map's axes [m].
    s
        The scene (its violation marks; a mark without a time is not drawn).
    ms
        Marker size of the map [pt].
    labels, marked, handles
        The map's labels to place, points labels must not cover [m] and legend entries, added to.
    """
    from matplotlib.lines import Line2D

    for mk in s.marks:
        if mk.time is None:
            continue
        pos = s.positions(mk.time)
        pts = [pos[r] for r in mk.robots if r in pos]
        if not pts:
            continue
        if len(pts) > 1:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], color="black", lw=1.2, zorder=8)
        for p in pts:
            ax.plot(*p, marker="X", ms=1.3 * ms, color=VIOLATION_COLOR, mec="black", mew=1.2, zorder=9)
            marked.append(p)
        labels.insert(
            0,
            MapLabel(
                pts[0][0],
                pts[0][1],
                mk.label,
                "near",
                "black",
                9,
                boxed=True,
                face=VIOLATION_COLOR,
                weight="bold",
                group="violation",
            ),
        )
    if s.marks:
        handles.append(
            Line2D(
                [],
                [],
                marker="X",
                ls="none",
                color=VIOLATION_COLOR,
                mec="black",
                ms=10,
                label="worst violations V1, V2, … (list below)",
            )
        )


def convex_hull(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Convex hull of points, counter-clockwise (monotone chain)."""
    p = sorted(set(pts))
    if len(p) < 3:
        return p

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for q in seq:
            while (
                len(out) >= 2
                and (out[-1][0] - out[-2][0]) * (q[1] - out[-2][1]) - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])
                <= 0
            ):
                out.pop()
            out.append(q)
        return out

    return half(p)[:-1] + half(p[::-1])[:-1]
