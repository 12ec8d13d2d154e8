"""Pictures of a plan: the map (paths over targets and zones) and the activity timeline.

:func:`plot_solution` draws a :class:`~ntgdsl.solution.Solution`; :func:`plot_log` draws an
MCAP log read back with :func:`ntgdsl.mcap_.read_mcap` (the plan from ``/plan``, the paths
from the ``/robots/<robot>/state`` samples, targets, zones and relations from the mission
TOML stored in the file). One figure, two panels:

1. the map, equal aspect [m]: targets as circles of their radius with their names, keep-out
   zones hatched, robot bases (starts) as squares, each robot's path (actions drawn thicker),
   and every robot's position at the chosen times, annotated "t = 17.45 s, uav1 = (x, y)"
   (like Fig. 6a/6b of Lian & Murray 2003);
2. the timeline [s]: one row per robot, transit segments as hatched outlines and actions as
   solid bars, activity names on the bars, and each Allen relation drawn between the
   activities it links: an arrow for every strict ``<`` between endpoints, a dashed
   bracket for every ``=``.

Rendering uses matplotlib's Agg canvas directly (no pyplot, no global backend switch).
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from ntgdsl.mcap_ import ROBOT_COLORS

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ntgdsl.mcap_ import McapLog
    from ntgdsl.mission import Mission
    from ntgdsl.solution import Solution

log = logging.getLogger(__name__)

Positions = Callable[[float], dict[str, tuple[float, float]]]
"""Mission time [s] -> each robot's (x, y) [m]."""

_MARKERS = ("o", "D", "^", "v", "P", "X", "*")


def default_times(horizon: float) -> list[float]:
    """Times marked when none are given: mid-mission and the end [s]."""
    return [round(horizon / 2, 2), horizon]


def _check_times(at: Sequence[float]) -> list[float]:
    out = []
    for t in at:
        t = float(t)
        if not math.isfinite(t) or t < 0:
            raise ValueError(f"times to mark must be finite and >= 0 [s], got {t!r}")
        out.append(t)
    return out


def plot_solution(solution: Solution, out: str | os.PathLike[str], at: Sequence[float] | None = None,
                  dpi: int = 150) -> Path:
    """Draw a solved mission to an image file (format from the suffix: .png, .pdf, .svg).

    Parameters
    ----------
    solution
        The plan to draw.
    out
        Image file; missing parent directories are created.
    at
        Mission times [s] at which to mark every robot's position; default
        :func:`default_times`.
    dpi
        Resolution of raster formats [dots per inch].

    Raises
    ------
    ValueError
        A time is negative or not finite.
    """
    plan = solution.to_dict()
    horizon = float(plan["horizon"])
    t = np.unique(np.concatenate([np.linspace(0.0, horizon, max(400, int(horizon * 20) + 1)),
                                  [s["start"] for r in plan["robots"] for s in r["segments"]], [horizon]]))
    st = solution.sample(t)

    def positions(time: float) -> dict[str, tuple[float, float]]:
        s = solution.sample(np.array([time]))
        return {r: (float(v["x"][0]), float(v["y"][0])) for r, v in s.items()}

    return _draw(plan, solution.mission, st, positions, at, Path(out), dpi, exact=True)


def plot_log(mcap_log: McapLog, out: str | os.PathLike[str], at: Sequence[float] | None = None, dpi: int = 150) -> Path:
    """Draw a plan read back from an MCAP log (see :func:`plot_solution`).

    Positions at times between two state ticks are interpolated linearly (exact at ticks).
    If the stored mission TOML cannot be parsed, targets, zones, bases and relations are
    left out (with a warning in the log).
    """
    from ntgdsl.errors import MissionError

    try:
        mission = mcap_log.mission()
    except MissionError as e:
        log.warning("%s: stored mission not usable, drawing paths and timeline only: %s", mcap_log.path, e)
        mission = None
    st = mcap_log.states()

    def positions(time: float) -> dict[str, tuple[float, float]]:
        return {r: (float(np.interp(time, v["t"], v["x"])), float(np.interp(time, v["t"], v["y"])))
                for r, v in st.items() if len(v["t"])}

    return _draw(mcap_log.plan, mission, st, positions, at, Path(out), dpi, exact=False)


# --------------------------------------------------------------------------- drawing


def _draw(plan: dict[str, Any], mission: Mission | None, states: dict[str, dict[str, np.ndarray]],
          positions: Positions, at: Sequence[float] | None, out: Path, dpi: int, exact: bool) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    horizon = float(plan["horizon"])
    times = _check_times(default_times(horizon) if at is None else at)
    robots = [r["name"] for r in plan["robots"]]
    colors = {r: ROBOT_COLORS[i % len(ROBOT_COLORS)] for i, r in enumerate(robots)}

    fig = Figure(figsize=(10.5, 13.5), layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(2, 2, height_ratios=[3.2, max(1.0, 0.42 * len(robots) + 0.5)], width_ratios=[3.0, 1.0])
    ax_map = fig.add_subplot(gs[0, 0])
    ax_key = fig.add_subplot(gs[0, 1])
    ax_key.axis("off")
    ax_tl = fig.add_subplot(gs[1, :])
    _draw_map(ax_map, plan, mission, states, positions, times, colors, exact, ax_key)
    _draw_timeline(ax_tl, plan, mission, times, colors)
    status = plan["status"]
    cost = plan.get("cost")
    fig.suptitle(f"{plan['mission']}: {status}, cost {cost:.6g}, horizon {horizon:.2f} s, "
                 f"{plan['iterations']} SQP iterations ({plan['backend']})" if cost is not None else
                 f"{plan['mission']}: {status}", fontsize=13, color="black" if status == "converged" else "firebrick")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    log.info("wrote %s", out)
    return out


def _draw_map(ax: Axes, plan: dict[str, Any], mission: Mission | None, states: dict[str, dict[str, np.ndarray]],
              positions: Positions, times: list[float], colors: dict[str, str], exact: bool, ax_key: Axes) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    handles: list[Any] = []
    if mission is not None:
        for tg in mission.targets:
            ax.add_patch(Circle(tg.position, tg.radius, facecolor="#2ca02c", alpha=0.13, edgecolor="none", zorder=1))
            ax.add_patch(Circle(tg.position, tg.radius, facecolor="none", edgecolor="#2ca02c", lw=1.4, zorder=2))
            ax.plot(*tg.position, marker="+", color="#2ca02c", ms=7, zorder=2)
            ax.text(tg.position[0] + tg.radius * 0.75, tg.position[1] + tg.radius * 0.75, tg.name, fontsize=13,
                    fontweight="bold", color="#1a6b1a", ha="left", va="bottom", zorder=6)
        for z in mission.zones:
            ax.add_patch(Circle(z.center, z.radius, facecolor="none", edgecolor="#d62728", hatch="///", lw=1.2, zorder=1))
            ax.text(*z.center, z.name, fontsize=10, color="#a01010", ha="center", va="center", zorder=6,
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8})
        handles.append(Patch(facecolor="#2ca02c", alpha=0.3, edgecolor="#2ca02c", label="target (radius)"))
        if mission.zones:
            handles.append(Patch(facecolor="none", edgecolor="#d62728", hatch="///", label="keep-out zone"))

    seg_times = {r["name"]: [(s["start"], s["end"], s["kind"]) for s in r["segments"]] for r in plan["robots"]}
    for r, st in states.items():
        if not len(st["t"]):
            continue
        c = colors[r]
        ax.plot(st["x"], st["y"], color=c, lw=1.6, zorder=3, solid_capstyle="round")
        for a, b, kind in seg_times.get(r, []):
            if kind == "action":
                sel = (st["t"] >= a) & (st["t"] <= b)
                ax.plot(st["x"][sel], st["y"][sel], color=c, lw=4.0, alpha=0.8, zorder=3, solid_capstyle="round")
        _direction_arrows(ax, st, c)
        handles.append(Line2D([], [], color=c, lw=1.6, label=f"{r} path (thick: action)"))
    if mission is not None:
        for i, rb in enumerate(mission.robots):
            c = colors.get(rb.name, "black")
            ax.plot(*rb.start, marker="s", ms=9, color=c, mec="black", zorder=5)

    # positions at the chosen times
    sep = mission.mission.separation if mission is not None else 0.0
    marks: list[tuple[float, float, str, float, str]] = []
    for j, t in enumerate(times):
        m = _MARKERS[j % len(_MARKERS)]
        for r, (x, y) in positions(t).items():
            ax.plot(x, y, marker=m, ms=10, color=colors[r], mec="black", mew=1.2, zorder=7)
            if sep > 0:
                ax.add_patch(Circle((x, y), sep, facecolor="none", edgecolor=colors[r], lw=0.8, ls=":", zorder=4))
            marks.append((x, y, r, t, m))
        handles.append(Line2D([], [], marker=m, ls="none", color="gray", mec="black", ms=8,
                              label=f"positions at t = {t:.2f} s" + ("" if exact else " (log samples)")))
    if sep > 0 and times:
        handles.append(Line2D([], [], color="gray", ls=":", lw=0.8, label=f"separation {sep:g} m (dotted)"))
    handles.append(Line2D([], [], marker="s", ls="none", color="gray", mec="black", ms=8, label="base (start)"))
    _set_limits(ax, mission, states)
    ax.figure.canvas.draw()  # fix the limits so labels can be placed in screen space
    labels_at = [] if mission is None else [(t.position[0] + t.radius, t.position[1] + t.radius) for t in mission.targets]
    items: list[_Label] = []
    if mission is not None:
        items += [_Label(rb.start[0], rb.start[1], f"{rb.name} base", colors.get(rb.name, "black"), boxed=False)
                  for rb in mission.robots]
    items += [_Label(x, y, f"t = {t:.2f} s, {r} = ({_f1(x)}, {_f1(y)})", colors[r]) for x, y, r, t, _ in marks]
    _place_labels(ax, items, states, labels_at + [(x, y) for x, y, *_ in marks])
    ax.grid(True, color="0.9", lw=0.6, zorder=0)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Paths", loc="left", fontsize=11)
    ax_key.legend(handles=handles, loc="upper left", fontsize=9, framealpha=0.9, borderaxespad=0.0)


def _f1(v: float) -> str:
    """One decimal, without "-0.0"."""
    s = f"{v:.1f}"
    return "0.0" if s == "-0.0" else s


def _set_limits(ax: Axes, mission: Mission | None, states: dict[str, dict[str, np.ndarray]]) -> None:
    """Everything drawn in view, with room for labels, at equal aspect."""
    xs = [float(v) for st in states.values() for v in (st["x"].min(), st["x"].max()) if len(st["x"])]
    ys = [float(v) for st in states.values() for v in (st["y"].min(), st["y"].max()) if len(st["y"])]
    if mission is not None:
        for c, r in [(t.position, t.radius) for t in mission.targets] + [(z.center, z.radius) for z in mission.zones] + \
                [(rb.start, 0.0) for rb in mission.robots]:
            xs += [c[0] - r, c[0] + r]
            ys += [c[1] - r, c[1] + r]
    if not xs:
        return
    span = max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    pad = 0.08 * span
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - 1.3 * pad, max(ys) + pad)
    ax.set_aspect("equal", adjustable="box")


@dataclass(frozen=True)
class _Label:
    """A text label for the point (x, y) [m] of the map."""

    x: float
    y: float
    text: str
    color: str
    boxed: bool = True


def _place_labels(ax: Axes, items: list[_Label], states: dict[str, dict[str, np.ndarray]],
                  extra_obstacles: list[tuple[float, float]] = ()) -> None:
    """Annotate points, greedily in screen pixels: per label, among candidate offsets, the box inside
    the axes that overlaps no label placed before and keeps farthest from paths, marked points and
    target labels."""
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    to_px = ax.transData.transform
    pts = [to_px(np.column_stack([st["x"], st["y"]])) for st in states.values() if len(st["t"])]
    pts.append(to_px(np.array([[it.x, it.y] for it in items] + list(extra_obstacles)).reshape(-1, 2)))
    obstacles = np.concatenate(pts)
    frame = ax.get_window_extent()
    pt = fig.dpi / 72.0
    placed: list[tuple[float, float, float, float]] = []
    near = [(0, -14), (0, 14), (14, 0), (-14, 0), (0, -26), (0, 26)]
    far = [(dx, dy) for dy in (22, -22, 38, -38, 54, -54, 0) for dx in (16, -16, 40, -40) if dy or abs(dx) > 30]
    for it in items:
        fontsize = 8 if it.boxed else 9
        probe = ax.text(0, 0, it.text, fontsize=fontsize)
        ext = probe.get_window_extent(renderer)
        probe.remove()
        w, h = ext.width + 6 * pt, ext.height + 5 * pt
        px, py = to_px((it.x, it.y))
        best, best_score, best_box = None, -np.inf, (0.0, 0.0, 0.0, 0.0)
        for dx, dy in (far if it.boxed else near):
            # box anchored beside the offset point: left/right of it, or centred above/below it
            if dx == 0:
                x0 = px - w / 2
            else:
                x0 = px + dx * pt if dx > 0 else px + dx * pt - w
            y0 = py + dy * pt - h / 2 if dx != 0 or dy == 0 else (py + dy * pt if dy > 0 else py + dy * pt - h)
            x1, y1 = x0 + w, y0 + h
            score = 0.0
            if x0 < frame.x0 or x1 > frame.x1 or y0 < frame.y0 or y1 > frame.y1:
                score -= 1e6
            for a0, b0, a1, b1 in placed:
                overlap = max(0.0, min(x1, a1) - max(x0, a0)) * max(0.0, min(y1, b1) - max(y0, b0))
                score -= 1e5 * overlap / (w * h)
            ddx = np.maximum(np.maximum(x0 - obstacles[:, 0], 0), obstacles[:, 0] - x1)
            ddy = np.maximum(np.maximum(y0 - obstacles[:, 1], 0), obstacles[:, 1] - y1)
            score += min(float(np.min(np.hypot(ddx, ddy))), 25 * pt)
            score -= 0.05 * math.hypot(dx, dy)
            if score > best_score:
                best, best_score, best_box = (dx, dy), score, (x0, y0, x1, y1)
        placed.append(best_box)
        dx, dy = best
        ha = "center" if dx == 0 else ("left" if dx > 0 else "right")
        va = "center" if dx != 0 or dy == 0 else ("bottom" if dy > 0 else "top")
        if it.boxed:
            ax.annotate(it.text, (it.x, it.y), xytext=(dx, dy), textcoords="offset points", fontsize=fontsize,
                        color="black", ha=ha, va=va, zorder=8,
                        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": it.color, "lw": 0.8, "alpha": 0.92},
                        arrowprops={"arrowstyle": "-", "color": it.color, "lw": 0.8, "shrinkA": 0, "shrinkB": 4})
        else:
            ax.annotate(it.text, (it.x, it.y), xytext=(dx, dy), textcoords="offset points", fontsize=fontsize,
                        color=it.color, ha=ha, va=va, zorder=6)


def _direction_arrows(ax: Axes, st: dict[str, np.ndarray], color: str, n: int = 5) -> None:
    x, y = st["x"], st["y"]
    d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    if d[-1] <= 0:
        return
    for s in np.linspace(0, d[-1], n + 2)[1:-1]:
        i = int(np.searchsorted(d, s))
        i = min(max(i, 1), len(x) - 1)
        if math.hypot(x[i] - x[i - 1], y[i] - y[i - 1]) <= 0:
            continue
        ax.annotate("", (x[i], y[i]), xytext=(x[i - 1], y[i - 1]),
                    arrowprops={"arrowstyle": "-|>", "color": color, "lw": 0, "mutation_scale": 14}, zorder=3)


def _draw_timeline(ax: Axes, plan: dict[str, Any], mission: Mission | None, times: list[float],
                   colors: dict[str, str]) -> None:
    from matplotlib.patches import FancyArrowPatch, Patch

    robots = [r["name"] for r in plan["robots"]]
    n = len(robots)
    row = {r: n - 1 - i for i, r in enumerate(robots)}
    h = 0.36
    horizon = float(plan["horizon"])
    acts: dict[str, tuple[float, float, float]] = {}  # "robot.activity" -> (start, end, y)
    bar_labels: list[tuple[Any, float, float, float, str]] = []
    for r in plan["robots"]:
        y, c = row[r["name"]], colors[r["name"]]
        for s in r["segments"]:
            a, b = s["start"], s["end"]
            if s["kind"] == "action":
                ax.barh(y, b - a, left=a, height=2 * h, color=c, edgecolor="black", lw=0.8, zorder=3)
                acts[f"{r['name']}.{s['activity']}"] = (a, b, y)
                txt = ax.text((a + b) / 2, y, s["activity"], ha="center", va="center", fontsize=9,
                              fontweight="bold", color="white", zorder=6)
                bar_labels.append((txt, a, b, y, c))
            else:
                ax.barh(y, b - a, left=a, height=1.2 * h, facecolor="white", edgecolor=c, hatch="////", lw=1.0, zorder=2)
                if b - a > 0.06 * horizon:
                    ax.text((a + b) / 2, y, f"to {s['target']}", ha="center", va="center", fontsize=8,
                            style="italic", color="0.25", zorder=4,
                            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.9})
    handles = [Patch(facecolor="white", edgecolor="0.3", hatch="////", label="transit"),
               Patch(facecolor="0.45", edgecolor="black", label="action")]

    if mission is not None and mission.relations:
        from ntgdsl.temporal import ALLEN_DEFINITIONS

        for rel in mission.relations:
            if rel.first not in acts or rel.second not in acts:
                continue
            X, Y = acts[rel.first], acts[rel.second]
            pts = {"X-": (X[0], X[2]), "X+": (X[1], X[2]), "Y-": (Y[0], Y[2]), "Y+": (Y[1], Y[2])}
            label_at = None
            for ea, op, eb in ALLEN_DEFINITIONS[rel.relation]:
                (ta, ya), (tb, yb) = pts[ea], pts[eb]
                if op == "=":
                    lo, hi = min(ya, yb) - h, max(ya, yb) + h
                    ax.plot([ta, ta], [lo, hi], color="black", ls="--", lw=1.1, zorder=5)
                    ax.plot([ta - 0.004 * horizon, ta + 0.004 * horizon], [lo, lo], color="black", lw=1.1, zorder=5)
                    ax.plot([ta - 0.004 * horizon, ta + 0.004 * horizon], [hi, hi], color="black", lw=1.1, zorder=5)
                    label_at = label_at or (ta, (lo + hi) / 2, "right")
                else:
                    if ya == yb:
                        start, end, style = (ta, ya + h), (tb, yb + h), "arc3,rad=-0.4"
                    else:
                        off = -h if ya > yb else h
                        start, end, style = (ta, ya + off), (tb, yb - off), "arc3,rad=0.0"
                    ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=13, color="black",
                                                 lw=1.2, connectionstyle=style, zorder=5))
                    label_at = label_at or ((start[0] + end[0]) / 2, (start[1] + end[1]) / 2, "left")
            if label_at:
                tx, ty, side = label_at
                ax.annotate(rel.relation, (tx, ty), xytext=(6 if side == "left" else -6, 0), textcoords="offset points",
                            ha=side, va="center", fontsize=9, style="italic", zorder=7,
                            bbox={"boxstyle": "round,pad=0.15", "fc": "#fffbe6", "ec": "0.4", "lw": 0.6})
        handles.append(Patch(facecolor="#fffbe6", edgecolor="0.4", label="relation: arrow '<', dashed '='"))
    for t in times:
        ax.axvline(t, color="0.35", ls=":", lw=1.0, zorder=1)
        ax.text(t, n - 0.5 + 0.3, f"t = {t:.2f} s", ha="center", va="bottom", fontsize=8, color="0.3",
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.9}, zorder=6)
    ax.set_yticks(range(n), [robots[n - 1 - i] for i in range(n)])
    for lbl in ax.get_yticklabels():
        lbl.set_color(colors.get(lbl.get_text(), "black"))
        lbl.set_fontweight("bold")
    ax.set_ylim(-0.7, n - 0.5 + 0.65)
    ax.set_xlim(0, horizon * 1.05 + 1e-9)
    ax.set_xlabel("t [s]")
    ax.grid(True, axis="x", color="0.9", lw=0.6, zorder=0)
    ax.set_title("Activity timeline", loc="left", fontsize=11)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=len(handles), fontsize=8,
              frameon=False)
    # activity names inside their bars when they fit, else above in the robot's colour
    ax.figure.canvas.draw()
    renderer = ax.figure.canvas.get_renderer()
    for txt, a, b, y, c in bar_labels:
        width = abs(ax.transData.transform((b, y))[0] - ax.transData.transform((a, y))[0])
        if txt.get_window_extent(renderer).width > width - 4:
            txt.set_position(((a + b) / 2, y + h + 0.04))
            txt.set_verticalalignment("bottom")
            txt.set_color(c)
            txt.set_bbox({"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.85})
