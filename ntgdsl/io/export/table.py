"""Sampled trajectories out of an MCAP log, as a table for spreadsheets and data frames (``ntg export``).

One row per robot and sample time, time-major (every robot at t0, then at t1, …), with the
columns :data:`COLUMNS`:

``t`` [s] mission time; ``robot``; ``x``, ``y`` [m]; ``vx``, ``vy`` [m/s]; ``heading`` [rad]
for robots that have one (unicycles; empty / null for the others); ``segment`` (its name, or
``done`` once the robot has finished); ``kind`` (``transit``, ``action`` or ``done``);
``activity`` (the activity the segment belongs to: for a transit, the one it flies to).

Sample times: by default the log's own state ticks, where every value is the state message's
(so an export equals the log). With a rate, ticks k / rate from 0 to the horizon plus the
horizon, the same ticks ``ntg solve --rate`` would log: a time the log has gets its message's
values; between two logged ticks, positions and velocities (and a unicycle's heading, the
velocity's direction) are the planned B-splines' own, evaluated from the log's ``plan_pieces.json``
(:func:`~ntgdsl.io.logged_plan.plan_from_log`, as ``ntg verify`` reads them), and segment, kind and
activity come from the plan's segment times. A log without the pieces (``ntg simulate``'s) is
interpolated between its ticks instead: positions on the cubic Hermite curve through both ticks'
positions and velocities, velocities and heading linearly.

Formats (:data:`FORMATS`): ``csv`` (a header, floats in full precision), ``json`` (an array of
row objects) and ``parquet`` (through pyarrow, only if it is installed). Files are written
atomically (:mod:`ntgdsl.io.atomic_file`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ntgdsl.errors import ExportError, LogFileError, MissionError
from ntgdsl.io.atomic_file import atomic_file
from ntgdsl.io.logged_plan import plan_from_log
from ntgdsl.io.mcap_ import McapLog
from ntgdsl.verify.trajectory import Trajectory, trajectories

COLUMNS: tuple[str, ...] = ("t", "robot", "x", "y", "vx", "vy", "heading", "segment", "kind", "activity")
"""Columns of an export, in order."""
FORMATS: tuple[str, ...] = ("csv", "json", "parquet")
"""File formats of an export."""
_SAME_TIME = 1e-7
"""Two times closer than this [s] are one tick."""


@dataclass
class TrajectoryTable:
    """Sampled trajectories, column-wise (see the module docstring for the columns).

    Attributes
    ----------
    columns
        One list per name of :data:`COLUMNS`, all of one length; ``heading`` holds ``None`` where
        the robot has no heading.
    robots
        Robot names, in plan order.
    times
        Number of sample times.
    """

    columns: dict[str, list[Any]]
    robots: list[str]
    times: int

    def __len__(self) -> int:
        return len(self.columns["t"])

    def records(self) -> list[dict[str, Any]]:
        """The rows as dicts, in column order."""
        cols = [self.columns[c] for c in COLUMNS]
        return [dict(zip(COLUMNS, row, strict=True)) for row in zip(*cols, strict=True)]


def _tf_headings(log: McapLog) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per robot frame, (t [s], heading [rad]) from the ``/tf`` rotations (yaw of a z-rotation)."""
    from ntgdsl.io.mcap_ import EPOCH_NS

    acc: dict[str, tuple[list[float], list[float]]] = {}
    for ns, msg in log.messages_by_topic.get("/tf", []):
        for tf in msg.get("transforms", []):
            q = tf["rotation"]
            ts, hs = acc.setdefault(tf["child_frame_id"], ([], []))
            ts.append((ns - EPOCH_NS) / 1e9)
            hs.append(2.0 * math.atan2(q["z"], q["w"]))
    return {k: (np.array(t), np.unwrap(np.array(h))) for k, (t, h) in acc.items()}


def _hermite(
    t: np.ndarray, t0: np.ndarray, t1: np.ndarray, p0: np.ndarray, p1: np.ndarray, v0: np.ndarray, v1: np.ndarray
) -> np.ndarray:
    """Cubic Hermite interpolation on [t0, t1] through positions p and velocities v."""
    h = t1 - t0
    s = (t - t0) / h
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1


def sample_log(log: McapLog, rate: float | None = None) -> TrajectoryTable:
    """The trajectories of a log at its own ticks (``rate=None``) or at ``rate`` [Hz].

    Raises
    ------
    ValueError
        ``rate`` is not a positive finite number.
    ExportError
        A robot of the plan has no state messages.
    """
    plan = log.plan
    robots = [r["name"] for r in plan["robots"]]
    states = log.states()
    try:
        dynamics = {r.name: r.dynamics for r in log.mission(without_user_terms=True).robots}
    except MissionError:  # no stored mission: nobody's heading is known
        dynamics = {}
    headings = _tf_headings(log)
    times = _sample_times(plan, states, robots, rate)
    per: dict[str, dict[str, Any]] = {}
    for rp in plan["robots"]:
        r = rp["name"]
        if not len(states[r]["t"]):
            raise ExportError(f"{log.path}: robot {r} has no state messages (/robots/{r}/state)")
        heading = headings.get(r) if dynamics.get(r) == "unicycle" else None
        per[r] = _robot_samples(states[r], rp["segments"], times, heading)
    if rate is not None:
        for r, traj in _planned(log).items():
            _exact_motion(per[r], states[r]["t"], traj, times)
    return TrajectoryTable(_time_major(per, robots, times), robots, len(times))


def _planned(log: McapLog) -> dict[str, Trajectory]:
    """Every robot's planned trajectory from the log's plan pieces; none for a log without them."""
    try:
        return {t.robot: t for t in trajectories(plan_from_log(log.path))}
    except (LogFileError, MissionError):
        return {}


def _exact_motion(out: dict[str, Any], ticks: np.ndarray, traj: Trajectory, times: np.ndarray) -> None:
    """Replace, between the logged ``ticks`` [s], the interpolated x, y, vx, vy (and heading, if any) of ``out`` by
    the planned trajectory's at ``times`` [s]; at a tick the logged values stay (they are the plan's there)."""
    between = _Brackets.of(ticks, times).exact < 0
    if not between.any():
        return
    p, v = traj.position(times[between]), traj.velocity(times[between])
    for key, col in (("x", p[:, 0]), ("y", p[:, 1]), ("vx", v[:, 0]), ("vy", v[:, 1])):
        out[key] = np.array(out[key], dtype=float)
        out[key][between] = col
    if out["heading"] and out["heading"][0] is not None:  # a robot with a heading
        moving = np.hypot(v[:, 0], v[:, 1]) > 1e-9
        for k, i in enumerate(np.flatnonzero(between)):
            if moving[k]:
                out["heading"][i] = float(math.atan2(v[k, 1], v[k, 0]))


def _sample_times(
    plan: dict[str, Any], states: dict[str, dict[str, np.ndarray]], robots: list[str], rate: float | None
) -> np.ndarray:
    """The sample times [s]: every robot's logged state ticks (``rate=None``), or the ticks of ``rate`` [Hz] from 0
    to the plan's horizon plus the horizon.

    Raises
    ------
    ValueError
        ``rate`` is not a positive finite number.
    """
    from ntgdsl.io.mcap_ import EPOCH_NS, tick_times_ns

    if rate is not None:
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be a positive number [Hz], got {rate!r}")
        return (tick_times_ns(float(plan["horizon"]), float(rate)) - EPOCH_NS) / 1e9
    return np.unique(np.concatenate([states[r]["t"] for r in robots if len(states[r]["t"])] or [np.zeros(0)]))


@dataclass
class _Brackets:
    """Where each sample time [s] falls among one robot's logged ticks ``tl`` [s].

    Attributes
    ----------
    exact
        Index of the logged tick within :data:`_SAME_TIME` of the sample time, or -1.
    i0, i1
        Indices of the logged ticks just before and after it (clipped to the log).
    span
        ``tl[i1] - tl[i0]`` [s] (1 where the two are one tick).
    tt
        The sample time clipped to ``[tl[i0], tl[i1]]`` [s].
    """

    exact: np.ndarray
    i0: np.ndarray
    i1: np.ndarray
    span: np.ndarray
    tt: np.ndarray

    @staticmethod
    def of(tl: np.ndarray, times: np.ndarray) -> _Brackets:
        """The brackets of ``times`` [s] among the (non-empty, sorted) logged ticks ``tl`` [s]."""
        k = np.clip(np.searchsorted(tl, times), 1, max(len(tl) - 1, 1))
        lo = np.maximum(k - 1, 0)
        near_hi = np.abs(tl[np.minimum(k, len(tl) - 1)] - times) <= _SAME_TIME
        near_lo = np.abs(tl[lo] - times) <= _SAME_TIME
        exact = np.where(near_lo, lo, np.where(near_hi, np.minimum(k, len(tl) - 1), -1))
        i0, i1 = lo, np.minimum(k, len(tl) - 1)
        span = np.where(tl[i1] > tl[i0], tl[i1] - tl[i0], 1.0)
        return _Brackets(exact, i0, i1, span, np.clip(times, tl[i0], tl[i1]))


def _robot_samples(
    st: dict[str, np.ndarray],
    segs: list[dict[str, Any]],
    times: np.ndarray,
    heading: tuple[np.ndarray, np.ndarray] | None,
) -> dict[str, Any]:
    """One robot's columns at ``times`` [s]: x, y [m] (cubic Hermite between logged ticks), vx, vy [m/s] (linear),
    heading [rad] (from ``heading``'s (t [s], unwrapped heading [rad]), else None), segment, kind and activity.

    Parameters
    ----------
    st
        Its logged states (:meth:`ntgdsl.io.mcap_.McapLog.states`), at least one tick.
    segs
        Its plan's segments (``name``, ``kind``, ``activity``, ``start`` [s], ``end`` [s]).
    """
    tl = st["t"]
    br = _Brackets.of(tl, times)
    i0, i1, span, tt = br.i0, br.i1, br.span, br.tt
    at_tick = br.exact >= 0
    tick = np.maximum(br.exact, 0)
    out: dict[str, Any] = {}
    for p, v in (("x", "vx"), ("y", "vy")):
        out[p] = np.where(
            at_tick, st[p][tick], _hermite(tt, tl[i0], tl[i0] + span, st[p][i0], st[p][i1], st[v][i0], st[v][i1])
        )
    w = (tt - tl[i0]) / span
    for v in ("vx", "vy"):
        out[v] = np.where(at_tick, st[v][tick], (1 - w) * st[v][i0] + w * st[v][i1])
    if heading is not None:
        ht, hv = heading
        out["heading"] = [float(math.remainder(h, 2 * math.pi)) for h in np.interp(times, ht, hv)]
    else:
        out["heading"] = [None] * len(times)
    names = _segment_names(st, segs, times, br.exact)
    info = {s["name"]: (s["kind"], s["activity"]) for s in segs}
    info["done"] = ("done", "")
    out["segment"] = names
    out["kind"] = [info.get(n, ("", ""))[0] for n in names]
    out["activity"] = [info.get(n, ("", ""))[1] for n in names]
    return out


def _segment_names(
    st: dict[str, np.ndarray], segs: list[dict[str, Any]], times: np.ndarray, exact: np.ndarray
) -> list[str]:
    """The segment at each sample time [s]: the logged one at a logged tick (``exact`` its index, else -1), else
    the plan's segment whose [start, end) [s] holds the time, else ``done``."""
    names = []
    for j, t in enumerate(times):
        if exact[j] >= 0:
            names.append(str(st["segment"][exact[j]]))
            continue
        name = "done"
        for s in segs:
            if s["start"] <= t < s["end"]:
                name = s["name"]
                break
        names.append(name)
    return names


def _time_major(per: dict[str, dict[str, Any]], robots: list[str], times: np.ndarray) -> dict[str, list[Any]]:
    """The table's columns, time-major: every robot (in ``robots`` order) at ``times[0]`` [s], then at ``times[1]``,
    …, from each robot's columns ``per[robot]``."""
    cols: dict[str, list[Any]] = {c: [] for c in COLUMNS}
    for j, t in enumerate(times.tolist()):
        for r in robots:
            o = per[r]
            cols["t"].append(float(t))
            cols["robot"].append(r)
            for c in ("x", "y", "vx", "vy"):
                cols[c].append(float(o[c][j]))
            for c in ("heading", "segment", "kind", "activity"):
                cols[c].append(o[c][j])
    return cols


def format_of(path: str | os.PathLike[str], fmt: str | None = None) -> str:
    """The export format: ``fmt`` if given, else from the file's suffix.

    Raises
    ------
    ExportError
        Unknown format, or no format and a suffix that names none.
    """
    if fmt is not None:
        if fmt.lower() not in FORMATS:
            raise ExportError(f"--format: unknown format {fmt!r} (choices: {', '.join(FORMATS)})")
        return fmt.lower()
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise ExportError(
            f"{path}: cannot tell the format from the suffix {Path(path).suffix or '(none)'!r}; "
            f"name the file .csv, .json or .parquet, or give --format ({', '.join(FORMATS)})"
        )
    return suffix


def write_table(table: TrajectoryTable, path: str | os.PathLike[str], fmt: str) -> Path:
    """Write a table atomically as ``fmt`` (one of :data:`FORMATS`); parent directories are created.

    Raises
    ------
    ExportError
        ``parquet`` without pyarrow installed, or an unknown format.
    OSError
        The file cannot be written.
    """
    path = Path(path)
    fmt = format_of(path, fmt)
    if fmt == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ExportError(
                "--format parquet needs pyarrow, which is not installed here: pip install pyarrow "
                "(or export --format csv or json)"
            ) from None
        schema = pa.schema(
            [
                ("t", pa.float64()),
                ("robot", pa.string()),
                ("x", pa.float64()),
                ("y", pa.float64()),
                ("vx", pa.float64()),
                ("vy", pa.float64()),
                ("heading", pa.float64()),
                ("segment", pa.string()),
                ("kind", pa.string()),
                ("activity", pa.string()),
            ]
        )
        arrow = pa.Table.from_pydict({c: table.columns[c] for c in COLUMNS}, schema=schema)
        with atomic_file(path) as f:
            pq.write_table(arrow, f)
        return path
    with atomic_file(path) as f:
        text = io.TextIOWrapper(f, encoding="utf-8", newline="")
        if fmt == "csv":
            w = csv.writer(text, lineterminator="\n")
            w.writerow(COLUMNS)
            cols = [table.columns[c] for c in COLUMNS]
            for row in zip(*cols, strict=True):
                w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in row])
        else:
            json.dump(table.records(), text, allow_nan=False, separators=(",", ":"))
            text.write("\n")
        text.flush()
        text.detach()
    return path
