"""A corridor added in Python to the paper mission, planned, verified and drawn before and after.

uav3 of Lian & Murray's mission (``missions/lian_murray_2003.toml``) flies from target e to strike c
together with uav1. Here it must first follow a valley north of e: for the first half of that
transit (tau in [0, 0.5]) it stays in the rectangle x in [40, 62] m, y in [90, 180] m, imposed as
affine rows on its position at 26 rescaled times. The SQP holds them exactly, the independent
checker reports them as ``user:valley``, and the timing of everyone adapts (c is struck by uav1 and
uav3 together, so uav1 waits for the longer route).

Usage::

    python examples/corridor.py [OUT_DIR]

writes ``before.png`` and ``after.png`` (ntg's own pages, :func:`ntgdsl.plot.picture.plot_solution`) and
``corridor.png`` (both plans' paths over the corridor) to OUT_DIR, by default a new temporary
directory; it prints where.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import ntgdsl
from ntgdsl.io.palette import robot_colors
from ntgdsl.plot.picture import plot_solution
from ntgdsl.verify import verify

MISSION = Path(__file__).resolve().parent.parent / "missions" / "lian_murray_2003.toml"
X_RANGE = (40.0, 62.0)
"""The valley's west and east walls [m]."""
Y_RANGE = (90.0, 180.0)
"""Its south and north ends [m]."""
TAU = np.linspace(0.0, 0.5, 26)
"""Where on uav3's transit e -> c the corridor holds (rescaled time)."""


def corridor_model(mission: ntgdsl.Mission) -> ntgdsl.Model:
    """The mission with uav3 held in the valley for the first half of its transit to c."""
    model = ntgdsl.Model(mission)
    p = model.position("uav3", "to_strike_c", TAU)  # (26, 2) [m], affine in the spline coefficients
    model.add_constraint(
        [p[:, 0] >= X_RANGE[0], p[:, 0] <= X_RANGE[1], p[:, 1] >= Y_RANGE[0], p[:, 1] <= Y_RANGE[1]], name="valley"
    )
    return model


def draw_paths(before: ntgdsl.Solution, after: ntgdsl.Solution, out: Path) -> Path:
    """Both plans' paths (before dashed, after solid) over the targets and the corridor."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Rectangle

    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    m = after.mission
    ax.add_patch(
        Rectangle(
            (X_RANGE[0], Y_RANGE[0]),
            X_RANGE[1] - X_RANGE[0],
            Y_RANGE[1] - Y_RANGE[0],
            facecolor="tab:blue",
            alpha=0.12,
            edgecolor="tab:blue",
            label="corridor (uav3, tau <= 0.5)",
        )
    )
    for t in m.targets:
        ax.add_patch(Circle(t.position, t.radius, facecolor="tab:green", alpha=0.25, edgecolor="tab:green"))
        ax.annotate(t.name, t.position, ha="center", va="center", fontsize=10)
    colors = robot_colors([r.name for r in m.robots])
    for sol, style, tag in ((before, "--", "before"), (after, "-", "after")):
        t = np.linspace(0.0, sol.horizon, 800)
        for name, st in sol.sample(t).items():
            ax.plot(
                st["x"],
                st["y"],
                style,
                color=colors[name],
                lw=1.2 if tag == "before" else 2.0,
                alpha=0.6 if tag == "before" else 1.0,
                label=f"{name} {tag}",
            )
    seg = next(s for s in after.robots()[2].segments if s.name == "to_strike_c")
    pts = after.sample(seg.start + TAU * seg.duration)["uav3"]
    ax.plot(pts["x"], pts["y"], "o", ms=3, color="black", label="uav3 at the constrained tau")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(
        f"{m.name}: cost {before.cost:.1f} -> {after.cost:.1f}, horizon {before.horizon:.1f} -> {after.horizon:.1f} s"
    )
    fig.savefig(out, dpi=130)
    return out


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(tempfile.mkdtemp(prefix="ntg_corridor_"))
    out.mkdir(parents=True, exist_ok=True)
    mission = ntgdsl.load_mission(MISSION)
    before = ntgdsl.solve(mission)
    after = corridor_model(mission).solve()
    report = verify(after)
    print(f"before: {before.status.value}, cost {before.cost:.2f}, horizon {before.horizon:.2f} s")
    print(f"after:  {after.status.value}, cost {after.cost:.2f}, horizon {after.horizon:.2f} s")
    print(
        f"verify: {'OK' if report.ok else 'FAILED'}; "
        f"{report['user:valley'].name}: worst {report['user:valley'].worst:+.2e} m"
    )
    for name, sol in (("before", before), ("after", after)):
        plot_solution(sol, out / f"{name}.png")
    draw_paths(before, after, out / "corridor.png")
    print(f"pictures in {out}: before.png, after.png, corridor.png")
    return 0 if after.converged and report.ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
