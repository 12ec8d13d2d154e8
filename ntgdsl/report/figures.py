"""The report's figures: convergence per mission (:func:`plot_convergence`) and runtime bars with each
cell's time split (:func:`plot_runtime`), PNG files written atomically."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ntgdsl.io.atomic_file import atomic_file
from ntgdsl.report.metrics import Cell, Summary

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes


def _colors(backends: Sequence[str]) -> dict[str, Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if len(backends) <= 10 else "tab20"]
    return {b: cmap(i % cmap.N) for i, b in enumerate(backends)}


def _save(fig: Any, path: Path, dpi: int = 110) -> None:
    with atomic_file(path) as f:
        fig.savefig(f, dpi=dpi, format="png")


def plot_convergence(summary: Summary, mission: str, path: Path, feasibility_tolerance: float | None = None) -> Path:
    """Merit and max violation vs SQP iteration for one mission, one line per backend (its first timed run)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    cells = [c for c in summary.cells if c.mission == mission]
    colors = _colors([b.backend for b in summary.backends])
    fig = Figure(figsize=(11, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax_m, ax_v = fig.subplots(1, 2)
    floor = 1e-10
    drawn = False
    styles = [("-", "o"), ("--", "s"), ("-.", "^"), (":", "D"), ("-", "v"), ("--", "P"), ("-.", "X")]
    for j, c in enumerate(cells):
        ls, marker = styles[j % len(styles)]
        style = dict(
            color=colors[c.backend],
            ls=ls,
            lw=2.4 - 1.2 * j / max(len(cells) - 1, 1),
            marker=marker,
            ms=3.5,
            markevery=max(1, len(c.runs[0].history) // 12) if c.runs and c.runs[0].history else 1,
        )
        run = next((r for r in c.runs if r.history), None)
        if run is None:
            continue
        h = run.history
        k = [it["k"] for it in h]
        merit = [it["merit"] for it in h]
        viol = [max(it["violation"], floor) for it in h]
        label = f"{c.backend} ({run.status}, {len(h)} it)"
        ax_m.plot(k, merit, label=label, **style)
        ax_v.plot(k, viol, label=label, **style)
        rej = [i for i, it in enumerate(h) if not it.get("accepted", True) and not it.get("stopped", False)]
        if rej:
            ax_m.plot([k[i] for i in rej], [merit[i] for i in rej], "x", color=colors[c.backend], ms=5, mew=1.2)
            ax_v.plot([k[i] for i in rej], [viol[i] for i in rej], "x", color=colors[c.backend], ms=5, mew=1.2)
        drawn = True
    if feasibility_tolerance:
        ax_v.axhline(
            feasibility_tolerance,
            color="0.4",
            ls="--",
            lw=1.0,
            label=f"feasibility tolerance {feasibility_tolerance:g} m",
        )
    ms = [it["merit"] for c in cells for r in c.runs for it in r.history if math.isfinite(it["merit"])]
    if ms and min(ms) > 0 and max(ms) / min(ms) > 30:
        ax_m.set_yscale("log")
    ax_v.set_yscale("log")
    ax_m.set_title("merit  J + μ·Σ max(0, c)  (after each iteration)")
    ax_v.set_title(f"max constraint violation [m]  (values < {floor:g} drawn at {floor:g})")
    from matplotlib.ticker import MaxNLocator

    for ax in (ax_m, ax_v):
        ax.set_xlabel("SQP iteration")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(True, which="major", alpha=0.35)
        ax.grid(True, which="minor", alpha=0.12)
    if drawn:
        ax_v.legend(fontsize=8, loc="upper right")
    else:
        for ax in (ax_m, ax_v):
            ax.text(
                0.5,
                0.5,
                "no iteration history (every backend failed before the SQP)",
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
    fig.suptitle(f"{mission}: convergence per backend (× = rejected step)", fontsize=12)
    _save(fig, path)
    return path


def _wrap(label: str, width: int) -> str:
    """Break a long mission label at underscores, spaces or hyphens into lines of about ``width`` characters."""
    parts = re.split(r"(?<=[_\- ])", label)
    lines, cur = [], ""
    for p in parts:
        if cur and len(cur) + len(p) > width:
            lines.append(cur)
            cur = ""
        cur += p
    lines.append(cur)
    return "\n".join(lines)


TIME_PARTS: tuple[tuple[str, str, str], ...] = (
    ("build/update QPs", "build", "#4c72b0"),
    ("QP solver", "qp", "#dd8452"),
    ("rest of the SQP", "rest", "#55a868"),
    ("before the SQP", "pre", "#8c8c8c"),
)
"""The phases of a solve in the runtime figure's lower panel: (legend name, :class:`Cell` attribute, colour)."""


def plot_runtime(summary: Summary, path: Path) -> Path:
    """Median wall time per (mission, backend) with min–max bars (log scale), and each cell's time split."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    missions = list(dict.fromkeys(c.mission for c in summary.cells))
    n_cells = len(summary.cells)
    fig = Figure(figsize=(11, 4.2 + 0.26 * n_cells), layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(2, 1, height_ratios=[4.0, 0.6 + 0.26 * n_cells])
    _runtime_bars(fig.add_subplot(gs[0]), summary, missions)
    _time_split(fig.add_subplot(gs[1]), summary, missions)
    fig.legend(
        handles=[Patch(color=col, label=n) for n, _, col in TIME_PARTS],
        fontsize=8,
        ncols=4,
        loc="outside lower center",
        frameon=False,
    )
    _save(fig, path)
    return path


def _runtime_bars(ax: Axes, summary: Summary, missions: list[str]) -> None:
    """The upper panel: per mission, a bar per backend from the axis' bottom to the median wall time [s] (log
    scale) with its min–max, hatched when not every repeat succeeded; the time limit; the legend."""
    from matplotlib.patches import Patch

    backends = [b.backend for b in summary.backends]
    colors = _colors(backends)
    width = 0.8 / max(len(backends), 1)
    walls = [c.wall_median for c in summary.cells if math.isfinite(c.wall_median) and c.wall_median > 0]
    bottom = 10 ** math.floor(math.log10(min(walls))) if walls else 1e-3
    crowded = len(missions) * len(backends) > 8  # value labels upright would overlap
    for j, b in enumerate(backends):
        for i, m in enumerate(missions):
            try:
                c = summary.cell(m, b)
            except KeyError:
                continue
            _runtime_bar(ax, c, i - 0.4 + width * (j + 0.5), width, bottom, colors[b], crowded)
    if summary.time_limit:
        ax.axhline(summary.time_limit, color="firebrick", ls="--", lw=1, label=f"time limit {summary.time_limit:g} s")
    ax.set_yscale("log")
    ax.set_ylim(bottom=bottom)
    ax.set_xticks(range(len(missions)), [_wrap(m, max(12, int(90 / max(len(missions), 1)))) for m in missions])
    ax.set_ylabel("wall time per solve [s] (median, min–max)")
    ax.set_title("runtime per mission and backend (hatched: not every repeat succeeded)")
    ax.grid(True, axis="y", which="both", alpha=0.25)
    handles: list[Artist] = [Patch(color=colors[b], label=b) for b in backends]
    if summary.time_limit:
        handles.append(ax.get_legend_handles_labels()[0][0])
    ax.legend(handles=handles, fontsize=8, ncols=min(len(handles), 5), loc="upper left")
    top = max([c.wall_max for c in summary.cells if math.isfinite(c.wall_max)] + [summary.time_limit or 0, bottom * 10])
    ax.set_ylim(top=top * (12 if crowded else 4))


def _runtime_bar(ax: Axes, c: Cell, x: float, width: float, bottom: float, color: Any, crowded: bool) -> None:
    """One cell's bar at ``x``: from ``bottom`` to its median wall time [s] with its min–max, and its value (and
    status when it failed) above it, upright when ``crowded``; only its status when it has no wall time."""
    status = c.status.split(":")[0]
    if not (math.isfinite(c.wall_median) and c.wall_median > 0):
        ax.text(x, bottom * 1.15, status, rotation=90, ha="center", va="bottom", fontsize=8, color="firebrick")
        return
    ax.bar(
        x,
        c.wall_median - bottom,
        width * 0.92,
        bottom=bottom,
        color=color,
        hatch=None if c.success else "///",
        edgecolor="firebrick" if not c.success else "none",
        alpha=1.0 if c.success else 0.55,
    )
    ax.errorbar(
        x,
        c.wall_median,
        yerr=[[c.wall_median - c.wall_min], [c.wall_max - c.wall_median]],
        fmt="none",
        ecolor="0.15",
        capsize=3,
        lw=1,
    )
    value_color = "0.1" if c.success else "firebrick"
    if not crowded:
        txt = f"{c.wall_median:.3g} s" if c.success else f"{c.wall_median:.3g} s\n{status}"
        ax.text(x, c.wall_max * 1.08, txt, ha="center", va="bottom", fontsize=7, color=value_color)
        return
    ax.text(
        x,
        c.wall_max * 1.1,
        f"{c.wall_median:.3g} s",
        ha="center",
        va="bottom",
        fontsize=7,
        rotation=90,
        color=value_color,
    )
    if not c.success:  # the status inside the bar, half-way up on the log axis
        ax.text(
            x,
            math.sqrt(bottom * c.wall_median),
            status,
            ha="center",
            va="center",
            fontsize=7,
            rotation=90,
            color="firebrick",
            fontweight="bold",
        )


def _time_split(ax: Axes, summary: Summary, missions: list[str]) -> None:
    """The lower panel: per cell, the share of each phase (:data:`TIME_PARTS`) in its median times as a stacked
    bar, and their total [ms or s] on the right."""
    labels = []
    for y, c in enumerate(summary.cells):
        labels.append(f"{c.mission} · {c.backend}" if len(missions) > 1 else c.backend)
        vals = [max(getattr(c, key), 0.0) if math.isfinite(getattr(c, key)) else 0.0 for _, key, _ in TIME_PARTS]
        total = sum(vals)
        left = 0.0
        if total <= 0:
            ax.text(0.01, y, f"no timing ({c.status.split(':')[0]})", va="center", fontsize=8, color="firebrick")
            continue
        for (_name, _, color), v in zip(TIME_PARTS, vals, strict=True):
            share = v / total
            ax.barh(y, share, left=left, color=color, height=0.7)
            if share > 0.07:
                ax.text(left + share / 2, y, f"{share:.0%}", ha="center", va="center", fontsize=7, color="white")
            left += share
        ax.text(1.01, y, f"{total * 1e3:.0f} ms" if total < 10 else f"{total:.1f} s", va="center", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 1.12)
    ax.set_xticks([0, 0.25, 0.5, 0.75, 1.0], ["0", "25 %", "50 %", "75 %", "100 %"])
    ax.set_title("where the time goes: share of each phase in the median times (total on the right)", fontsize=10)
