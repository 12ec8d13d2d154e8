"""Pictures of a plan: the map (paths over targets and zones) and the activity timeline.

:func:`plot_solution` draws a :class:`~ntgdsl.solution.solution.Solution`; :func:`plot_log` draws an
MCAP log read back with :func:`ntgdsl.io.mcap_.read_mcap` (the plan from ``/plan``, the paths
from the ``/robots/<robot>/state`` samples, targets, zones, relations and formations from the
mission TOML stored in the file). One page, top to bottom:

1. the map, equal aspect [m], most of the page (:mod:`ntgdsl.plot.map_panel`): targets, hatched
   keep-out zones, bases, every path (actions thicker), the robots at the marked times with
   their coordinates where these stay legible (like Fig. 6a/6b of Lian & Murray 2003), the
   member links of formations, and an infeasible plan's worst violations (V1, V2, …);
2. its legend: one entry per robot up to eight robots; a larger team's paths are named at
   their ends instead;
3. the timeline [s] (:mod:`ntgdsl.plot.timeline_panel`): a row per robot, rows that shrink with the
   team down to a legible minimum (the page grows instead), relations, marked times, violations;
4. notes: the violations in mission terms and whatever labels were left out, and why.

Colours come from :mod:`ntgdsl.io.palette` (no robot is red like the zones or green like the
targets). Rendering uses matplotlib's Agg canvas directly (no pyplot, no global backend
switch). The layout is computed once (constrained layout), then frozen, and only then are the
labels placed in screen pixels (:mod:`ntgdsl.plot.labels`), so they land where they were
measured.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ntgdsl.io.mcap_ import McapLog
from ntgdsl.io.palette import robot_colors
from ntgdsl.mission import Mission
from ntgdsl.plot.map_panel import MapPanel, legend_columns
from ntgdsl.plot.map_scene import MapScene, Positions, map_limits
from ntgdsl.plot.marks import ViolationMark, formation_spans, violation_marks
from ntgdsl.plot.simulation import SimulationOverlay
from ntgdsl.plot.timeline_panel import TimelinePanel, timeline_geometry
from ntgdsl.solution.solution import Solution

log = logging.getLogger(__name__)

WIDTH_IN = 11.0
"""Page width [in]."""
TIME_TOLERANCE = 0.005
"""A marked time up to this much past the horizon [s] (its display rounding) is the horizon."""


def default_times(horizon: float) -> list[float]:
    """Times marked when none are given: mid-mission and the end [s]."""
    return [round(horizon / 2, 2), horizon]


def check_times(at: Sequence[float], horizon: float) -> list[float]:
    """The times to mark [s], each finite and within [0, horizon].

    Raises
    ------
    MarkedTimeError
        A time is not finite, negative or past the horizon; the message names the horizon.
    """
    from ntgdsl.errors import MarkedTimeError

    out, bad = [], []
    for t in at:
        t = float(t)
        if not math.isfinite(t) or t < 0 or t > horizon + TIME_TOLERANCE:
            bad.append(t)
        else:
            out.append(min(t, horizon))
    if bad:
        raise MarkedTimeError(
            f"--at: times to mark must be finite and within the plan's [0, {horizon:.2f}] s "
            f"(its horizon is {horizon:.2f} s), got {', '.join(f'{t:g}' for t in bad)}"
        )
    return out


def plot_solution(
    solution: Solution, out: str | os.PathLike[str], at: Sequence[float] | None = None, dpi: int = 150
) -> Path:
    """Draw a solved mission to an image file (format from the suffix: .png, .pdf, .svg).

    Parameters
    ----------
    solution
        The plan to draw (an infeasible one too: its worst violations are marked).
    out
        Image file; missing parent directories are created.
    at
        Mission times [s] at which to mark every robot's position, within [0, horizon];
        default :func:`default_times`.
    dpi
        Resolution of raster formats [dots per inch].

    Raises
    ------
    MarkedTimeError
        A time is negative, not finite or past the horizon (a ``ValueError``); nothing is written.
    """
    plan = solution.to_dict()
    horizon = float(plan["horizon"])
    times = check_times(default_times(horizon) if at is None else at, horizon)
    t = np.unique(
        np.concatenate(
            [
                np.linspace(0.0, horizon, max(400, int(horizon * 20) + 1)),
                [s["start"] for r in plan["robots"] for s in r["segments"]],
                [horizon],
            ]
        )
    )
    st = solution.sample(t)

    def positions(time: float) -> dict[str, tuple[float, float]]:
        s = solution.sample(np.array([time]))
        return {r: (float(v["x"][0]), float(v["y"][0])) for r, v in s.items()}

    return _draw(plan, solution.mission, st, positions, times, Path(out), dpi, exact=True)


def plot_log(mcap_log: McapLog, out: str | os.PathLike[str], at: Sequence[float] | None = None, dpi: int = 150) -> Path:
    """Draw a plan read back from an MCAP log (see :func:`plot_solution`).

    Positions at times between two state ticks are interpolated linearly (exact at ticks).
    If the stored mission TOML cannot be parsed, targets, zones, bases, relations and
    formations are left out (with a warning in the log).
    """
    from ntgdsl.errors import MissionError
    from ntgdsl.plot.simulation import is_simulation, simulation_overlay

    overlay = simulation_overlay(mcap_log) if is_simulation(mcap_log) else None
    plan = overlay.plan if overlay is not None else mcap_log.plan
    horizon = float(plan["horizon"])
    times = check_times(default_times(horizon) if at is None else at, horizon)
    try:
        mission = mcap_log.mission(without_user_terms=True)
    except MissionError as e:
        log.warning("%s: stored mission not usable, drawing paths and timeline only: %s", mcap_log.path, e)
        mission = None
    st = mcap_log.states()

    def positions(time: float) -> dict[str, tuple[float, float]]:
        return {
            r: (float(np.interp(time, v["t"], v["x"])), float(np.interp(time, v["t"], v["y"])))
            for r, v in st.items()
            if len(v["t"])
        }

    return _draw(plan, mission, st, positions, times, Path(out), dpi, exact=False, overlay=overlay)


# --------------------------------------------------------------------------- the page


def _draw(
    plan: dict[str, Any],
    mission: Mission | None,
    states: dict[str, dict[str, np.ndarray]],
    positions: Positions,
    times: list[float],
    out: Path,
    dpi: int,
    exact: bool,
    overlay: SimulationOverlay | None = None,
) -> Path:
    """Draw the page of a plan (see the module docstring) into ``out`` at ``dpi``: its JSON form ``plan``, its
    mission (None if unusable), each robot's samples ``states`` and ``positions`` at any time [s], the marked
    ``times`` [s] (``exact``: False for positions interpolated from a log), a simulation's ``overlay``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    robots = [r["name"] for r in plan["robots"]]
    colors = robot_colors(robots)
    marks, n_violations = violation_marks(plan)
    scene = MapScene(plan, mission, states, positions, times, colors, exact, marks, formation_spans(plan, mission))
    if overlay is not None:
        scene.planned, scene.timed_zones = overlay.planned, overlay.zones

    # heights [in]: the map as wide as the page allows at its aspect, within bounds; the rest sized to content
    x0, x1, y0, y1 = map_limits(mission, states)
    map_h = float(np.clip((WIDTH_IN - 1.4) * (y1 - y0) / (x1 - x0), 4.5, 9.5))
    pitch, tl_h = timeline_geometry(len(robots))
    violation_lines = _violation_lines(marks, n_violations)
    entries = MapPanel.legend_size(scene)
    key_h = 0.26 * math.ceil(entries / legend_columns(entries)) + 0.1
    notes_h = 0.3 + 0.18 * (len(violation_lines) + 4)
    fig = Figure(figsize=(WIDTH_IN, 0.5 + map_h + key_h + tl_h + notes_h), layout="constrained")
    FigureCanvasAgg(fig)
    engine = fig.get_layout_engine()
    assert isinstance(engine, ConstrainedLayoutEngine)  # layout="constrained"
    engine.set(w_pad=0.2, h_pad=0.06)  # room for a tick label at the map's edge once its limits widen
    gs = fig.add_gridspec(4, 1, height_ratios=[map_h, key_h, tl_h, notes_h])
    ax_map, ax_key, ax_tl, ax_notes = (fig.add_subplot(gs[i]) for i in range(4))
    map_panel = MapPanel(ax_map, ax_key, scene)
    map_panel.draw()
    timeline = TimelinePanel(ax_tl, plan, mission, times, colors, marks, pitch)
    timeline.draw()
    ax_notes.axis("off")
    ax_notes.legend(
        handles=timeline.legend_handles(), loc="upper left", ncol=6, fontsize=8, frameon=False, borderaxespad=0.0
    )
    title = overlay.title if overlay is not None else _title(plan)
    fig.suptitle(title, fontsize=13, color="black" if plan["status"] == "converged" else "firebrick")

    fig.canvas.draw()  # lay out once, then freeze it: labels are placed in the pixels measured now
    fig.set_layout_engine("none")
    notes = map_panel.place_labels() + timeline.place_labels()
    lines = violation_lines + notes
    if lines:
        head = 0.34 / notes_h  # below the timeline legend
        ax_notes.text(
            0.0,
            1.0 - head,
            "\n".join(lines),
            transform=ax_notes.transAxes,
            ha="left",
            va="top",
            fontsize=8,
            color="0.15",
            linespacing=1.45,
            wrap=False,
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi, bbox_inches="tight", pad_inches=0.15)  # the notes' unused room cut off
    log.info("wrote %s", out)
    return out


def _violation_lines(marks: list[ViolationMark], n_violations: int) -> list[str]:
    """The notes' lines of the marked violations (``V1  <text>``), and how many more there are of
    ``n_violations``."""
    lines = [f"{m.label}  {m.text}" for m in marks]
    if n_violations > len(marks):
        lines.append(
            f"… and {n_violations - len(marks)} more violated constraint"
            f"{'s' * (n_violations - len(marks) != 1)} (`ntg solve` lists them)"
        )
    return lines


def _title(plan: dict[str, Any]) -> str:
    """The page's title: mission, status, cost, horizon [s], iterations and backend (the status alone without a
    cost)."""
    status, cost = plan["status"], plan.get("cost")
    return (
        f"{plan['mission']}: {status}, cost {cost:.6g}, horizon {float(plan['horizon']):.2f} s, "
        f"{plan['iterations']} SQP iterations ({plan['backend']})"
        if cost is not None
        else f"{plan['mission']}: {status}"
    )
