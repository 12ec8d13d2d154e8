"""A plan as a table: every robot's state at sample times, as a numpy record array or a pandas DataFrame,
and the small HTML tables notebooks show for a mission and a plan."""

from __future__ import annotations

import html
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Protocol

import numpy as np

from ntgdsl.mission import Mission

COLUMNS = ("t", "robot", "x", "y", "vx", "vy", "segment", "activity")
"""The table's columns: time [s], robot name, position [m], velocity [m/s], segment (name, or ``done`` once the
robot has finished) and that segment's activity (empty while parked)."""

DEFAULT_RATE = 10.0
"""Samples per second of :func:`sample_table` when no times are given [1/s]."""


class Segment(Protocol):
    """A segment of a robot's plan (:class:`~ntgdsl.solution.solution.SegmentPlan`)."""

    @property
    def name(self) -> str: ...

    @property
    def activity(self) -> str: ...


class Planned(Protocol):
    """A robot's plan (:class:`~ntgdsl.solution.solution.RobotPlan`)."""

    @property
    def name(self) -> str: ...

    @property
    def segments(self) -> Sequence[Segment]: ...


class Sampled(Protocol):
    """A plan that can be sampled: a :class:`~ntgdsl.solution.solution.Solution` or a re-solve's plan."""

    mission: Mission

    @property
    def horizon(self) -> float: ...

    def sample(self, times: np.ndarray) -> dict[str, dict[str, np.ndarray]]: ...


def sample_times(times: float | Sequence[float] | np.ndarray | None, horizon: float, rate: float) -> np.ndarray:
    """Times [s] to sample: ``times`` as a 1-d array, or 0 to ``horizon`` [s] at ``rate`` [1/s] (both ends)."""
    if times is not None:
        return np.atleast_1d(np.asarray(times, dtype=float)).ravel()
    if not rate > 0.0:
        raise ValueError(f"rate must be > 0 [1/s], got {rate!r}")
    n = max(int(np.ceil(horizon * rate)), 1)
    return np.linspace(0.0, horizon, n + 1)


def scalar_sample(sample: Callable[[np.ndarray], dict[str, dict[str, np.ndarray]]], t: float) -> dict[str, dict]:
    """:meth:`Solution.sample` at one time [s]: each robot's values as numbers (and the segment's name)."""
    out = sample(np.array([float(t)]))
    return {
        robot: {k: v[0].item() if hasattr(v[0], "item") else v[0] for k, v in st.items()} for robot, st in out.items()
    }


def sample_table(
    plan: Sampled,
    robots: Iterable[Planned],
    times: float | Sequence[float] | np.ndarray | None = None,
    rate: float = DEFAULT_RATE,
) -> np.ndarray:
    """Every robot's state at ``times`` [s] (default: 0 to the horizon at ``rate`` [1/s]) as a record array with the
    fields of :data:`COLUMNS`, robot by robot, each in time order."""
    t = sample_times(times, plan.horizon, rate)
    states = plan.sample(t)
    activity = {(rp.name, s.name): s.activity for rp in robots for s in rp.segments}
    names = [r.name for r in plan.mission.robots]
    width = max([len(n) for n in names] + [1])
    seg_width = max([len(s) for (_, s) in activity] + [4])
    dtype = [
        ("t", float),
        ("robot", f"U{width}"),
        ("x", float),
        ("y", float),
        ("vx", float),
        ("vy", float),
        ("segment", f"U{seg_width}"),
        ("activity", f"U{seg_width}"),
    ]
    out = np.zeros(len(t) * len(names), dtype=dtype)
    for i, name in enumerate(names):
        st, rows = states[name], slice(i * len(t), (i + 1) * len(t))
        out["t"][rows] = t
        out["robot"][rows] = name
        for k in ("x", "y", "vx", "vy"):
            out[k][rows] = st[k]
        out["segment"][rows] = st["segment"].astype(str)
        out["activity"][rows] = [activity.get((name, s), "") for s in st["segment"]]
    return out


def to_pandas(table: np.ndarray) -> Any:
    """The record array of :func:`sample_table` as a pandas DataFrame (the ``pandas`` extra)."""
    try:
        import pandas as pd  # an optional dependency: imported where it is used
    except ImportError:
        raise ImportError("to_pandas needs pandas: pip install 'ntg[pandas]' (or pip install pandas)") from None
    return pd.DataFrame.from_records(table)


def html_table(caption: str, header: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """A small HTML table (every cell escaped) with a caption: what a notebook shows for a mission or a plan."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><caption>{html.escape(caption)}</caption><tr>{head}</tr>{body}</table>"


__all__ = ["COLUMNS", "DEFAULT_RATE", "html_table", "sample_table", "sample_times", "scalar_sample", "to_pandas"]
