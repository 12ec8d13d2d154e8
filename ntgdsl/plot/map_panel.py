"""The map panel of a plan's picture: paths over targets and zones, with what happens at the marked times.

Drawn in two steps, because labels are placed in screen pixels: :meth:`MapPanel.draw` draws
everything but labels (targets, hatched zones, paths with thick actions, bases, the robots at
the marked times, formation links, violation marks) and fills the legend; once the figure's
layout is fixed, :meth:`MapPanel.place_labels` places the labels with
:class:`~ntgdsl.plot.labels.Placer` and returns notes on what it left out.

What scales with the team: up to :data:`PER_ROBOT_LEGEND` robots get a legend entry each and
labelled bases; a larger team gets thinner lines and smaller markers, and each path is named
at its end instead. Positions at the marked times are annotated with coordinates only when
there are at most :data:`MAX_POSITION_LABELS` such labels (one per robot and place: a parked
robot marked at several times gets one label listing them), and each only where it overlaps
nothing; the notes say what was left out.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ntgdsl.io.palette import TARGET_COLOR, TARGET_TEXT_COLOR, ZONE_COLOR, ZONE_TEXT_COLOR
from ntgdsl.mission.zones import Zone
from ntgdsl.plot.labels import Placer, measure, renderer_of, ring, text_box, text_box_of_axes
from ntgdsl.plot.map_groups import draw_formations, draw_violations
from ntgdsl.plot.map_scene import (
    MANY_TARGETS,
    MARKERS,
    MAX_POSITION_LABELS,
    PER_ROBOT_LEGEND,
    MapLabel,
    MapScene,
    map_limits,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.text import Text


class MapPanel:
    """The map of one figure (see the module docstring)."""

    def __init__(self, ax: Axes, ax_key: Axes, scene: MapScene) -> None:
        self.ax, self.ax_key, self.s = ax, ax_key, scene
        n = len(scene.colors)
        self.big = n > PER_ROBOT_LEGEND
        self.lw = 1.6 if n <= 8 else (1.1 if n <= 24 else 0.8)
        self.ms = 10.0 if n <= 8 else (7.0 if n <= 24 else 5.0)
        self.items: list[MapLabel] = []
        self.fixed: list[Text] = []  # texts drawn in place, which labels must not cover
        self.marked: list[tuple[float, float]] = []  # points labels must not cover [m]
        self.notes: list[str] = []
        self.position_labels = 0

    # ------------------------------------------------------------------ drawing

    def draw(self) -> None:
        """Everything but the labels, the limits and the legend."""
        handles: list[Any] = []
        self._draw_scene(handles)
        self._draw_paths(handles)
        self._draw_times(handles)
        self._draw_formations(handles)
        self._draw_violations(handles)
        ax = self.ax
        x0, x1, y0, y1 = map_limits(self.s.mission, self.s.states)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)  # equal aspect once the layout is fixed: fit_limits()
        ax.grid(True, color="0.9", lw=0.6, zorder=0)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title("Paths", loc="left", fontsize=11)
        self.ax_key.axis("off")
        self.ax_key.legend(
            handles=handles,
            loc="upper center",
            ncol=legend_columns(len(handles)),
            fontsize=9,
            frameon=False,
            borderaxespad=0.0,
            handlelength=2.2,
            columnspacing=1.6,
        )

    @staticmethod
    def legend_size(s: MapScene) -> int:
        """How many entries :meth:`draw` puts in the legend (to size its row beforehand)."""
        big = len(s.colors) > PER_ROBOT_LEGEND
        n = (1 if big else len(s.colors)) + len(s.times) + 1 + len(s.spans) + bool(s.marks)
        if s.mission is not None:
            n += 1 + bool(s.mission.zones) + (s.mission.mission.separation > 0 and not big and bool(s.times))
        return n

    def _draw_scene(self, handles: list[Any]) -> None:
        from matplotlib.patches import Circle, Patch
        from matplotlib.patches import Polygon as MplPolygon

        m, ax = self.s.mission, self.ax
        if m is None:
            return
        few = len(m.targets) <= MANY_TARGETS and not self.big  # else robot names come first
        for tg in m.targets:
            ax.add_patch(Circle(tg.position, tg.radius, facecolor=TARGET_COLOR, alpha=0.13, edgecolor="none", zorder=1))
            ax.add_patch(Circle(tg.position, tg.radius, facecolor="none", edgecolor=TARGET_COLOR, lw=1.4, zorder=2))
            ax.plot(*tg.position, marker="+", color=TARGET_COLOR, ms=7 if few else 4, zorder=2)
            self.items.append(
                MapLabel(
                    tg.position[0] + tg.radius * 0.7,
                    tg.position[1] + tg.radius * 0.7,
                    tg.name,
                    "near",
                    TARGET_TEXT_COLOR,
                    12 if few else 8,
                    weight="bold",
                    group="target" if few else "target-late",
                )
            )
        zones = (
            [
                (z.label_at(), z.radius, z.name, None)
                if isinstance(z, Zone)
                else (z.label_at(), 0.0, z.name, z.vertices)
                for z in m.zones
            ]
            if self.s.timed_zones is None
            else [(z.center, z.radius, z.label, z.outline) for z in self.s.timed_zones]
        )
        for center, radius, name, outline in zones:
            style: dict[str, Any] = {
                "facecolor": "none",
                "edgecolor": ZONE_COLOR,
                "hatch": "///",
                "lw": 1.2,
                "zorder": 1,
            }
            ax.add_patch(
                Circle(center, radius, **style) if outline is None else MplPolygon(outline, closed=True, **style)
            )
            self.fixed.append(
                ax.text(
                    *center,
                    name,
                    fontsize=10,
                    color=ZONE_TEXT_COLOR,
                    ha="center",
                    va="center",
                    zorder=6,
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8},
                )
            )
        handles.append(Patch(facecolor=TARGET_COLOR, alpha=0.3, edgecolor=TARGET_COLOR, label="target (radius)"))
        if zones:
            handles.append(Patch(facecolor="none", edgecolor=ZONE_COLOR, hatch="///", label="keep-out zone"))

    def _draw_paths(self, handles: list[Any]) -> None:
        from matplotlib.lines import Line2D

        s, ax = self.s, self.ax
        n = len(s.colors)
        arrows = 5 if n <= 3 else 3 if n <= 8 else 1 if n <= 24 else 0
        segs = {
            r["name"]: [(g["start"], g["end"]) for g in r["segments"] if g["kind"] == "action"]
            for r in s.plan["robots"]
        }
        for r, (x, y) in s.planned.items():
            ax.plot(x, y, color=s.colors.get(r, "gray"), lw=0.8 * self.lw, ls="--", alpha=0.7, zorder=2)
        if s.planned:
            handles.append(Line2D([], [], color="0.4", lw=1.0, ls="--", label="first plan (executed: solid)"))
        for r, st in s.states.items():
            if not len(st["t"]):
                continue
            c = s.colors[r]
            ax.plot(st["x"], st["y"], color=c, lw=self.lw, zorder=3, solid_capstyle="round")
            for a, b in segs.get(r, []):
                sel = (st["t"] >= a) & (st["t"] <= b)
                ax.plot(
                    st["x"][sel], st["y"][sel], color=c, lw=2.5 * self.lw, alpha=0.8, zorder=3, solid_capstyle="round"
                )
            _direction_arrows(ax, st, c, arrows)
            if self.big:
                self.items.append(
                    MapLabel(float(st["x"][-1]), float(st["y"][-1]), r, "near", c, 8, weight="bold", group="robot")
                )
            else:
                handles.append(Line2D([], [], color=c, lw=1.6, label=f"{r} (thick: action)"))
        if self.big:
            handles.append(
                Line2D([], [], color="0.3", lw=1.2, label=f"{n} robots' paths (thick: action), named at their ends")
            )
        if s.mission is not None:
            for rb in s.mission.robots:
                ax.plot(
                    *rb.start,
                    marker="s",
                    ms=0.9 * self.ms,
                    color=s.colors.get(rb.name, "black"),
                    mec="black",
                    mew=0.8,
                    zorder=5,
                )
                self.marked.append((rb.start[0], rb.start[1]))
                if not self.big:
                    self.items.append(
                        MapLabel(
                            rb.start[0],
                            rb.start[1],
                            f"{rb.name} base",
                            "near",
                            s.colors.get(rb.name, "black"),
                            9,
                            group="robot",
                        )
                    )
        handles.append(Line2D([], [], marker="s", ls="none", color="gray", mec="black", ms=8, label="base (start)"))

    def _draw_times(self, handles: list[Any]) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Circle

        s, ax = self.s, self.ax
        sep = s.mission.mission.separation if s.mission is not None else 0.0
        circles = sep > 0 and not self.big
        where: dict[tuple[str, float, float], list[float]] = {}
        for j, t in enumerate(s.times):
            mk = MARKERS[j % len(MARKERS)]
            for r, (x, y) in s.positions(t).items():
                ax.plot(
                    x, y, marker=mk, ms=self.ms, color=s.colors[r], mec="black", mew=1.0 if self.big else 1.2, zorder=7
                )
                if circles:
                    ax.add_patch(Circle((x, y), sep, facecolor="none", edgecolor=s.colors[r], lw=0.8, ls=":", zorder=4))
                self.marked.append((x, y))
                where.setdefault((r, round(x, 1), round(y, 1)), []).append(t)
            handles.append(
                Line2D(
                    [],
                    [],
                    marker=mk,
                    ls="none",
                    color="gray",
                    mec="black",
                    ms=8,
                    label=f"positions at t = {t:.2f} s" + ("" if s.exact else " (log samples)"),
                )
            )
        if circles and s.times:
            handles.append(Line2D([], [], color="gray", ls=":", lw=0.8, label=f"separation {sep:g} m (dotted)"))
        if len(where) > MAX_POSITION_LABELS:
            self.notes.append(
                f"Positions at the marked times are not labelled: {len(where)} labels would not stay "
                "legible (coordinates: `ntg export`)."
            )
            return
        self.position_labels = len(where)
        for (r, _, _), ts in where.items():
            x, y = s.positions(ts[0])[r]
            when = ", ".join(f"{t:.2f}" for t in ts)
            self.items.append(
                MapLabel(
                    x,
                    y,
                    f"t = {when} s, {r} = ({_f1(x)}, {_f1(y)})",
                    "far",
                    s.colors[r],
                    8,
                    boxed=True,
                    group="position",
                )
            )

    def _draw_formations(self, handles: list[Any]) -> None:
        draw_formations(self.ax, self.s, self.ms, self.items, handles)

    def _draw_violations(self, handles: list[Any]) -> None:
        draw_violations(self.ax, self.s, self.ms, self.items, self.marked, handles)

    # ------------------------------------------------------------------ labels

    def fit_limits(self) -> None:
        """Widen the shorter side of the limits so the map fills its (now fixed) box at equal aspect."""
        ax = self.ax
        e = ax.get_window_extent()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        want = e.height / e.width * (x1 - x0)  # y range that equal aspect needs
        if want >= y1 - y0:
            c = (y0 + y1) / 2
            ax.set_ylim(c - want / 2, c + want / 2)
        else:
            c, half = (x0 + x1) / 2, (y1 - y0) * e.width / e.height / 2
            ax.set_xlim(c - half, c + half)
        ax.set_aspect("equal", adjustable="box")

    def place_labels(self) -> list[str]:
        """Place the labels (the figure's layout must be fixed); returns notes on what was left out."""
        self.fit_limits()
        ax = self.ax
        renderer = renderer_of(ax.figure)
        to_px = ax.transData.transform
        pt = ax.figure.dpi / 72.0
        frame = text_box_of_axes(ax)
        soft = [
            to_px(np.column_stack([st["x"], st["y"]])[:: max(1, len(st["x"]) // 400)])
            for st in self.s.states.values()
            if len(st["t"])
        ]
        placer = Placer(
            frame,
            [text_box(t, renderer, 2.0) for t in self.fixed],
            points=to_px(np.array(self.marked, dtype=float).reshape(-1, 2)),
            soft=np.concatenate(soft) if soft else None,
            point_pad=0.5 * self.ms * pt + 1,
        )
        order = {"violation": 0, "target": 1, "robot": 2, "formation": 3, "target-late": 4, "position": 5}
        left: dict[str, int] = {}
        for it in sorted(self.items, key=lambda i: order[i.group]):
            pad = 2.0 if it.boxed else 0.5
            w, h = measure(ax, renderer, it.text, it.fontsize, pad, fontweight=it.weight, style=it.style)
            px, py = (float(v) for v in to_px((it.x, it.y)))
            radii = [4 * pt, 12 * pt, 22 * pt] if it.kind == "near" else [14 * pt, 26 * pt, 40 * pt, 56 * pt]
            box = placer.choose(ring(px, py, w, h, radii), own=(px, py))
            if box is None:
                left[it.group] = left.get(it.group, 0) + 1
                continue
            cx, cy = box.centre
            kw: dict[str, Any] = {
                "fontsize": it.fontsize,
                "fontweight": it.weight,
                "style": it.style,
                "ha": "center",
                "va": "center",
                "zorder": 10,
                "annotation_clip": False,
            }
            if it.boxed:
                kw["bbox"] = {"boxstyle": "round,pad=0.2", "fc": it.face, "ec": it.color, "lw": 0.8, "alpha": 0.95}
            if it.kind == "far":
                kw["arrowprops"] = {"arrowstyle": "-", "color": it.color, "lw": 0.8, "shrinkA": 0, "shrinkB": 4}
            ax.annotate(
                it.text,
                (it.x, it.y),
                xytext=((cx - px) / pt, (cy - py) / pt),
                textcoords="offset points",
                color="black" if it.boxed else it.color,
                **kw,
            )
        return self.notes + _left_out_notes(left, self.position_labels)


def legend_columns(entries: int) -> int:
    """Columns of the map legend."""
    return 1 if entries <= 1 else 2 if entries <= 4 else 3


def _left_out_notes(left: dict[str, int], positions: int) -> list[str]:
    what = {
        "violation": "violation marks' labels",
        "target": "target names",
        "target-late": "target names",
        "robot": "robot names",
        "formation": "formation names",
    }
    notes = []
    if left.get("position"):
        notes.append(
            f"Map: {left['position']} of {positions} position labels left out where they would overlap "
            "other labels or marks (coordinates: `ntg export`)."
        )
    others: dict[str, int] = {}
    for k, v in left.items():
        if k != "position":
            others[what[k]] = others.get(what[k], 0) + v
    if others:
        notes.append("Map: left out for lack of free space: " + ", ".join(f"{v} {k}" for k, v in others.items()) + ".")
    return notes


def _f1(v: float) -> str:
    """One decimal, without "-0.0"."""
    s = f"{v:.1f}"
    return "0.0" if s == "-0.0" else s


def _direction_arrows(ax: Axes, st: dict[str, np.ndarray], color: str, n: int) -> None:
    x, y = st["x"], st["y"]
    if n <= 0 or len(x) < 2:
        return
    d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    if d[-1] <= 0:
        return
    for s in np.linspace(0, d[-1], n + 2)[1:-1]:
        i = min(max(int(np.searchsorted(d, s)), 1), len(x) - 1)
        if math.hypot(x[i] - x[i - 1], y[i] - y[i - 1]) <= 0:
            continue
        ax.annotate(
            "",
            (x[i], y[i]),
            xytext=(x[i - 1], y[i - 1]),
            arrowprops={"arrowstyle": "-|>", "color": color, "lw": 0, "mutation_scale": 14},
            zorder=3,
        )
