"""The sweep report's figures, PNG files written atomically: SQP iterations (:func:`plot_iterations`),
the spread of the cost (:func:`plot_cost_spread`) and the slowest copies (:func:`plot_slowest`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ntgdsl.io.atomic_file import atomic_file
from ntgdsl.report.sweep import VariantRun

OK_COLOR, FAIL_COLOR = "#4c72b0", "firebrick"


def _figure(width: float, height: float) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots()


def _save(fig: Any, path: Path) -> Path:
    with atomic_file(path) as f:
        fig.savefig(f, dpi=110, format="png")
    return path


def _no_data(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)


def plot_iterations(runs: Sequence[VariantRun], path: Path, title: str) -> Path:
    """Histogram of SQP iterations, one bar per count, successes and failures stacked."""
    from matplotlib.ticker import MaxNLocator

    fig, ax = _figure(8, 4)
    solved = [r for r in runs if r.iterations > 0]
    if solved:
        lo, hi = min(r.iterations for r in solved), max(r.iterations for r in solved)
        bins = [b - 0.5 for b in range(lo, hi + 2)]
        ok = [r.iterations for r in solved if r.success]
        bad = [r.iterations for r in solved if not r.success]
        ax.hist(
            [ok, bad],
            bins=bins,
            stacked=True,
            color=[OK_COLOR, FAIL_COLOR],
            label=[f"converged and verified ({len(ok)})", f"failed ({len(bad)})"],
        )
        ax.legend(fontsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    else:
        _no_data(ax, "no copy reached the SQP")
    ax.set_xlabel("SQP iterations")
    ax.set_ylabel("copies")
    ax.set_title(f"{title}: SQP iterations per copy")
    ax.grid(True, axis="y", alpha=0.3)
    return _save(fig, path)


def plot_cost_spread(runs: Sequence[VariantRun], path: Path, title: str) -> Path:
    """Each successful copy's cost against its seed, with the median and the min–max band."""
    fig, ax = _figure(8, 4)
    ok = [r for r in runs if r.success and math.isfinite(r.cost)]
    if ok:
        import statistics

        costs = [r.cost for r in ok]
        med = statistics.median(costs)
        ax.axhspan(
            min(costs), max(costs), color=OK_COLOR, alpha=0.08, label=f"min–max {min(costs):.4g}–{max(costs):.4g}"
        )
        ax.axhline(med, color="0.3", ls="--", lw=1, label=f"median {med:.4g}")
        ax.plot([r.seed for r in ok], costs, "o", color=OK_COLOR, ms=4, label="converged and verified")
        bad = [r for r in runs if not r.success and math.isfinite(r.cost)]
        if bad:
            ax.plot(
                [r.seed for r in bad], [r.cost for r in bad], "x", color=FAIL_COLOR, ms=6, label="failed (last iterate)"
            )
        ax.legend(fontsize=8)
        spread = (max(costs) - min(costs)) / abs(med) if med else math.nan
        ax.set_title(f"{title}: cost per copy (spread {spread:.1%} of the median)")
    else:
        _no_data(ax, "no copy converged")
        ax.set_title(f"{title}: cost per copy")
    ax.set_xlabel("seed")
    ax.set_ylabel("cost")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def plot_slowest(runs: Sequence[VariantRun], path: Path, title: str, count: int = 10) -> Path:
    """The ``count`` copies with the longest solve, as bars labelled by seed (failures in red)."""
    timed = sorted((r for r in runs if math.isfinite(r.solve_time)), key=lambda r: -r.solve_time)[:count]
    fig, ax = _figure(8, 1.2 + 0.32 * max(len(timed), 3))
    if timed:
        y = range(len(timed))
        ax.barh(y, [r.solve_time for r in timed], color=[OK_COLOR if r.success else FAIL_COLOR for r in timed])
        ax.set_yticks(list(y), [f"seed {r.seed}" for r in timed], fontsize=8)
        ax.invert_yaxis()
        for i, r in enumerate(timed):
            ax.text(r.solve_time, i, f" {r.solve_time:.3g} s · {r.iterations} it · {r.status}", va="center", fontsize=7)
        ax.set_xlim(0, max(r.solve_time for r in timed) * 1.45)
    else:
        _no_data(ax, "no copy was timed")
    ax.set_xlabel("solve time [s]")
    ax.set_title(f"{title}: the {len(timed)} slowest copies")
    ax.grid(True, axis="x", alpha=0.3)
    return _save(fig, path)
