"""The timeline panel of a plan's picture: one row per robot, its segments as bars, the Allen relations
between activities (for a disjunctive one, the relation the branch and bound chose, labelled "(chosen)"),
the marked times and an infeasible plan's worst violations.

Like the map, it is drawn in two steps: :meth:`TimelinePanel.draw` draws bars, relation
brackets and arrows, time lines and violation marks; once the figure's layout is fixed,
:meth:`TimelinePanel.place_labels` writes the texts where they fit: an activity's name inside
its bar, else just above or below it in the gap between rows, else nowhere (counted in the
notes); each relation's name beside one end of its bracket or arrow, on the row of an activity
it links; the marked times along the top, on a second level when two would collide.

Row pitch comes from :func:`timeline_geometry`: up to ~8 robots get roomy rows, 64 robots
rows of 0.17 in with 7-pt names, so the panel grows with the team instead of squeezing it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ntgdsl.io.palette import VIOLATION_COLOR
from ntgdsl.plot.labels import CELL_PX, Box, Placer, measure, renderer_of, ring, text_box_of_axes
from ntgdsl.plot.map_scene import MARKERS

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.backend_bases import RendererBase

    from ntgdsl.mission import Mission
    from ntgdsl.plot.marks import ViolationMark

BAR = 0.36
"""Half the height of an action bar, in rows (transits are 0.6 of it)."""
TIME_LEVELS = 2
"""Levels of time labels along the top of the timeline."""
_LEVEL_IN = 0.17


def timeline_geometry(robots: int) -> tuple[float, float]:
    """(row pitch, panel height) [in] for a team: rows of 0.45 in for 3 robots, down to 0.17 in from
    about 18 robots on, plus the time-label band, title and time axis."""
    pitch = max(0.17, min(0.45, 3.0 / max(robots, 1)))
    return pitch, robots * pitch + TIME_LEVELS * _LEVEL_IN + 0.2 + 0.85


@dataclass
class _Bar:
    a: float
    b: float
    y: int
    text: str
    color: str
    action: bool


@dataclass
class _Pixels:
    """The fixed layout's display space, where the timeline's texts are placed.

    Attributes
    ----------
    renderer
        Measures texts.
    to_px
        Data (t [s], row) -> display [px].
    pt
        Pixels per point [px/pt].
    placer
        What is taken and what to avoid.
    bar_px
        Each bar's box [px], by ``id`` of its :class:`_Bar`.
    """

    renderer: RendererBase
    to_px: Callable[[Any], np.ndarray]
    pt: float
    placer: Placer
    bar_px: dict[int, Box]


class TimelinePanel:
    """The timeline of one figure (see the module docstring)."""

    def __init__(
        self,
        ax: Axes,
        plan: dict[str, Any],
        mission: Mission | None,
        times: list[float],
        colors: dict[str, str],
        marks: list[ViolationMark],
        pitch_in: float,
    ) -> None:
        self.ax, self.plan, self.mission, self.times, self.colors, self.marks = ax, plan, mission, times, colors, marks
        self.robots = [r["name"] for r in plan["robots"]]
        n = len(self.robots)
        self.row = {r: n - 1 - i for i, r in enumerate(self.robots)}
        pitch_pt = pitch_in * 72.0
        self.fs_row = float(np.clip(0.62 * pitch_pt, 6.5, 10.0))
        self.fs_name = float(np.clip(0.55 * pitch_pt, 6.0, 9.0))
        self.band = (TIME_LEVELS * _LEVEL_IN + 0.1) / pitch_in  # rows above the top row for time labels
        self.roomy = pitch_in >= 0.25  # room for a name in the gap between two rows
        self.bars: list[_Bar] = []
        self.relation_labels: list[tuple[str, list[tuple[float, float]]]] = []
        self.vmarks: list[tuple[str, float, int]] = []
        self.lines: list[tuple[tuple[float, float], tuple[float, float]]] = []  # relation strokes, kept clear of names
        self.time_marks: list[tuple[float, str]] = []

    def draw(self) -> None:
        """Bars, relations, time lines and violation marks; no texts but the axis labels."""
        ax, h = self.ax, BAR
        horizon = float(self.plan["horizon"])
        n = len(self.robots)
        for r in self.plan["robots"]:
            y, c = self.row[r["name"]], self.colors[r["name"]]
            for s in r["segments"]:
                a, b = s["start"], s["end"]
                if s["kind"] == "action":
                    ax.barh(y, b - a, left=a, height=2 * h, color=c, edgecolor="black", lw=0.8, zorder=3)
                    self.bars.append(_Bar(a, b, y, s["activity"], c, True))
                else:
                    ax.barh(
                        y, b - a, left=a, height=1.2 * h, facecolor="white", edgecolor=c, hatch="////", lw=1.0, zorder=2
                    )
                    self.bars.append(_Bar(a, b, y, f"to {s['target']}", c, False))
        self._draw_relations()
        top = n - 0.5 + self.band
        for j, t in enumerate(self.times):
            mk = MARKERS[j % len(MARKERS)]
            ax.axvline(t, color="0.35", ls=":", lw=1.0, zorder=1)
            self.time_marks.append((t, mk))
        for vm in self.marks:
            if vm.time is None:
                continue
            for r in vm.robots:
                if r in self.row:
                    ax.plot(
                        vm.time, self.row[r], marker="X", ms=11, color=VIOLATION_COLOR, mec="black", mew=1.2, zorder=8
                    )
                    self.vmarks.append((vm.label, vm.time, self.row[r]))
        ax.set_yticks(range(n), [self.robots[n - 1 - i] for i in range(n)], fontsize=self.fs_row)
        for lbl in ax.get_yticklabels():
            lbl.set_color(self.colors.get(lbl.get_text(), "black"))
            lbl.set_fontweight("bold")
        ax.set_ylim(-0.6, top)
        ax.set_xlim(0, horizon * 1.04 + 1e-9)
        ax.set_xlabel("t [s]")
        ax.grid(True, axis="x", color="0.9", lw=0.6, zorder=0)
        ax.set_title("Activity timeline", loc="left", fontsize=11)

    def _draw_relations(self) -> None:
        from matplotlib.patches import FancyArrowPatch

        if self.mission is None or not self.mission.relations:
            return
        from ntgdsl.temporal.network import ALLEN_DEFINITIONS

        ax, h = self.ax, BAR
        horizon = float(self.plan["horizon"])
        acts = {
            f"{r['name']}.{s['activity']}": (s["start"], s["end"], self.row[r["name"]])
            for r in self.plan["robots"]
            for s in r["segments"]
            if s["kind"] == "action"
        }
        # a choice names its statement by activities and allowed relations: after a re-solve that removed a
        # robot the plan's statements are fewer than the log's mission has, and their positions shift
        chosen = {(c["first"], c["second"], tuple(c["allowed"])): c["relation"] for c in self.plan.get("choices", [])}
        for rel in self.mission.relations:
            key = (rel.first, rel.second, rel.alternatives)
            if rel.first not in acts or rel.second not in acts or (rel.disjunctive and key not in chosen):
                continue
            name = rel.relation if isinstance(rel.relation, str) else chosen[key]  # a str: not disjunctive
            X, Y = acts[rel.first], acts[rel.second]
            pts = {"X-": (X[0], X[2]), "X+": (X[1], X[2]), "Y-": (Y[0], Y[2]), "Y+": (Y[1], Y[2])}
            anchors: list[tuple[float, float]] = []
            for ea, op, eb in ALLEN_DEFINITIONS[name]:
                (ta, ya), (tb, yb) = pts[ea], pts[eb]
                if op == "=":
                    if ya == yb:
                        lo, hi = ya + h, ya + h + 0.25
                    else:  # between the bars, not through them (nor through their names)
                        lo, hi = min(ya, yb) + h, max(ya, yb) - h
                    tick = 0.005 * horizon
                    ax.plot([ta, ta], [lo, hi], color="black", ls="--", lw=1.1, zorder=5)
                    self.lines.append(((ta, lo), (ta, hi)))
                    for yy in (lo, hi):
                        ax.plot([ta - tick, ta + tick], [yy, yy], color="black", lw=1.1, zorder=5)
                    anchors += [(ta, hi), (ta, lo)]
                else:
                    if ya == yb:
                        start, end, style = (ta, ya + h), (tb, yb + h), "arc3,rad=-0.4"
                    else:
                        off = -h if ya > yb else h
                        start, end, style = (ta, ya + off), (tb, yb - off), "arc3,rad=0.0"
                    self.lines.append((start, end))
                    ax.add_patch(
                        FancyArrowPatch(
                            start,
                            end,
                            arrowstyle="-|>",
                            mutation_scale=11,
                            color="black",
                            lw=1.1,
                            connectionstyle=style,
                            zorder=5,
                        )
                    )
                    anchors += [start, end]
            # a disjunctive statement: its chosen relation, marked as the branch and bound's choice
            self.relation_labels.append((f"{name} (chosen)" if rel.disjunctive else name, anchors))

    def legend_handles(self) -> list[Artist]:
        """Legend entries of the timeline's symbols."""
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        out: list[Artist] = [
            Patch(facecolor="white", edgecolor="0.3", hatch="////", label="transit"),
            Patch(facecolor="0.45", edgecolor="black", label="action"),
        ]
        if self.relation_labels:
            out.append(Line2D([], [], color="black", lw=1.1, marker=">", ms=5, label="relation: arrow '<'"))
            out.append(Line2D([], [], color="black", lw=1.1, ls="--", label="relation: dashed '='"))
        if self.times:
            out.append(Line2D([], [], color="0.35", ls=":", lw=1.0, label="marked times (map markers)"))
        if self.vmarks:
            out.append(
                Line2D([], [], marker="X", ls="none", color=VIOLATION_COLOR, mec="black", ms=9, label="violation")
            )
        return out

    # ------------------------------------------------------------------ texts

    def place_labels(self) -> list[str]:
        """Write the texts where they fit (the figure's layout must be fixed); notes on what was left out."""
        ax = self.ax
        renderer = renderer_of(ax.figure)
        to_px = ax.transData.transform
        frame = text_box_of_axes(ax)
        bar_px = {id(b): _bar_box(to_px, b) for b in self.bars}
        strokes = [to_px(np.linspace(a, b, 40)) for a, b in self.lines]
        placer = Placer(
            frame, soft=np.concatenate(strokes) if strokes else None, soft_rects=list(bar_px.values()), gap=1.0
        )
        px = _Pixels(renderer, to_px, ax.figure.dpi / 72.0, placer, bar_px)
        dropped_times = self._place_times(placer, renderer, to_px, px.pt, frame)
        # names inside bars first (they take no room from anything else), then the rest
        outside = self._place_names_inside(px)
        left_names = sum(not self._place_name_outside(px, b) for b in outside)
        left_rel = sum(not self._place_relation_label(px, text, anchors) for text, anchors in self.relation_labels)
        for label, t, y in self.vmarks:
            self._place_violation_label(px, label, t, y)
        return _left_out_notes(left_names, left_rel, dropped_times)

    def _place_names_inside(self, px: _Pixels) -> list[_Bar]:
        """Each bar's name inside it where it fits (actions bold, transits italic on white); returns the actions
        whose names do not fit (transits' are left out)."""
        ax = self.ax
        outside: list[_Bar] = []
        for b in self.bars:
            fs = self.fs_name if b.action else self.fs_name * 0.9
            kw: dict[str, Any] = {"fontweight": "bold"} if b.action else {"style": "italic"}
            w, hh = measure(ax, px.renderer, b.text, fs, 0.5, **kw)
            box = px.bar_px[id(b)]
            if w <= box.x1 - box.x0 - 3 and hh <= box.y1 - box.y0 + 2:
                cx, cy = box.centre
                px.placer.taken.append(Box.centred(cx, cy, w, hh))
                ax.text(
                    (b.a + b.b) / 2,
                    b.y,
                    b.text,
                    ha="center",
                    va="center",
                    fontsize=fs,
                    zorder=6,
                    color="white" if b.action else "0.25",
                    **kw,
                    **({} if b.action else {"bbox": {"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none"}}),
                )
            elif b.action:
                outside.append(b)
        return outside

    def _place_name_outside(self, px: _Pixels, b: _Bar) -> bool:
        """An action's name beside its bar, on its own row where that row is free, else (roomy rows) in the gap
        above or below it; whether it found a place."""
        w, hh = measure(self.ax, px.renderer, b.text, self.fs_name * 0.9, 0.5, fontweight="bold")
        box = px.bar_px[id(b)]
        cx, cy = box.centre
        g = CELL_PX + 1.5  # clear of the bar's own cells
        side = [
            Box(box.x1 + g, cy - hh / 2, box.x1 + g + w, cy + hh / 2),
            Box(box.x0 - g - w, cy - hh / 2, box.x0 - g, cy + hh / 2),
        ]
        got = px.placer.choose(side, max_cover=0.02)
        if got is None and self.roomy:
            shifts = (0.0, w / 2, -w / 2)
            gaps = [Box(cx - w / 2 + dx, box.y1 + 0.5, cx + w / 2 + dx, box.y1 + 0.5 + hh) for dx in shifts]
            gaps += [Box(cx - w / 2 + dx, box.y0 - 0.5 - hh, cx + w / 2 + dx, box.y0 - 0.5) for dx in shifts]
            got = px.placer.choose(gaps, max_cover=0.3)
        if got is None:
            return False
        self._write(got, b.text, self.fs_name * 0.9, b.color, fontweight="bold")
        return True

    def _place_relation_label(self, px: _Pixels, text: str, anchors: list[tuple[float, float]]) -> bool:
        """A relation's name beside one end of its bracket or arrow (``anchors`` [s, rows]), boxed; whether it found
        a place."""
        w, hh = measure(self.ax, px.renderer, text, self.fs_name, 1.5, style="italic")
        cands = []
        for tx, ty in anchors:
            x, y = (float(v) for v in px.to_px((tx, ty)))
            d = 3 * px.pt
            cands += [
                Box(x + d, y - hh / 2, x + d + w, y + hh / 2),
                Box(x - d - w, y - hh / 2, x - d, y + hh / 2),
                Box.centred(x, y + d + hh / 2, w, hh),
                Box.centred(x, y - d - hh / 2, w, hh),
            ]
        got = px.placer.choose(cands, max_cover=0.35) or px.placer.choose(cands, max_cover=1.0)
        if got is None:
            return False
        self._write(
            got,
            text,
            self.fs_name,
            "black",
            style="italic",
            bbox={"boxstyle": "round,pad=0.15", "fc": "#fffbe6", "ec": "0.4", "lw": 0.6},
        )
        return True

    def _place_violation_label(self, px: _Pixels, label: str, t: float, y: int) -> None:
        """A violation mark's label (V1, …) around its mark at time ``t`` [s] on row ``y``, if there is room."""
        x0, y0 = (float(v) for v in px.to_px((t, y)))
        w, hh = measure(self.ax, px.renderer, label, 8, 2.0, fontweight="bold")
        got = px.placer.choose(ring(x0, y0, w, hh, [5 * px.pt, 10 * px.pt], start=0.0), max_cover=1.0)
        if got is not None:
            self._write(
                got,
                label,
                8,
                "black",
                fontweight="bold",
                bbox={"boxstyle": "round,pad=0.2", "fc": VIOLATION_COLOR, "ec": "black", "lw": 0.8},
            )

    def _place_times(self, placer: Placer, renderer: Any, to_px: Any, pt: float, frame: Box) -> int:
        """Marked times along the top: the time's map marker and its value, on the lowest free level."""
        ax = self.ax
        n = len(self.robots)
        y_level = [n - 0.5 + (k + 0.6) * self.band / (TIME_LEVELS + 0.2) for k in range(TIME_LEVELS)]
        ends = [-np.inf] * TIME_LEVELS
        dropped = 0
        for t, mk in sorted(self.time_marks):
            text = f"{t:.2f} s"
            w, hh = measure(ax, renderer, text, 8, 1.0)
            px = float(to_px((t, 0))[0])
            x0 = px - 5 * pt
            for k in range(TIME_LEVELS):
                if x0 > ends[k] + 3 and px + 5 * pt + w < frame.x1 + 40:
                    ends[k] = px + 5 * pt + w
                    ax.plot(t, y_level[k], marker=mk, ms=6, color="0.5", mec="black", mew=0.8, zorder=7, clip_on=False)
                    ax.annotate(
                        text,
                        (t, y_level[k]),
                        xytext=(5, 0),
                        textcoords="offset points",
                        ha="left",
                        va="center",
                        fontsize=8,
                        color="0.2",
                        zorder=7,
                        annotation_clip=False,
                    )
                    py = float(to_px((t, y_level[k]))[1])
                    placer.taken.append(Box(x0, py - hh / 2, px + 5 * pt + w, py + hh / 2))
                    break
            else:
                ax.plot(t, y_level[-1], marker=mk, ms=6, color="0.5", mec="black", mew=0.8, zorder=7, clip_on=False)
                dropped += 1
        return dropped

    def _write(self, box: Box, text: str, fontsize: float, color: str, **kw: Any) -> None:
        """A text centred on a pixel box."""
        x, y = self.ax.transData.inverted().transform(box.centre)
        self.ax.text(x, y, text, ha="center", va="center", fontsize=fontsize, color=color, zorder=7, **kw)


def _left_out_notes(names: int, relations: int, times: int) -> list[str]:
    """Notes on the timeline's texts left out: activity names, relation labels, marked times."""
    notes: list[str] = []
    if names:
        notes.append(
            f"Timeline: {names} activity name{'s' * (names != 1)} left out (bars too short, "
            "no free room beside them); the `ntg solve` table lists every segment."
        )
    if relations:
        notes.append(f"Timeline: {relations} relation label{'s' * (relations != 1)} left out (no free room).")
    if times:
        notes.append(
            f"Timeline: {times} marked time{'s' * (times != 1)} too close to others to label (see the map legend)."
        )
    return notes


def _bar_box(to_px: Any, b: _Bar) -> Box:
    h = BAR if b.action else 0.6 * BAR
    (x0, y0), (x1, y1) = to_px([(b.a, b.y - h), (b.b, b.y + h)])
    return Box(float(min(x0, x1)), float(min(y0, y1)), float(max(x0, x1)), float(max(y0, y1)))
