"""Every format of ``ntg export`` and the one call that writes any of them (:func:`export_log`)."""

from __future__ import annotations

import os
from enum import Enum
from pathlib import Path

from ntgdsl.errors import ExportError
from ntgdsl.io.export.geo import map_plan
from ntgdsl.io.export.geojson import write_geojson
from ntgdsl.io.export.qgc import write_qgc_plans
from ntgdsl.io.export.ros2 import write_ros2_bag
from ntgdsl.io.export.table import sample_log, write_table
from ntgdsl.io.mcap_ import read_mcap


class ExportFormat(Enum):
    """A format of ``ntg export`` (values as ``--format`` takes them)."""

    CSV = "csv"
    JSON = "json"
    PARQUET = "parquet"
    GEOJSON = "geojson"
    ROS2 = "ros2"
    QGC_PLAN = "qgc-plan"

    @property
    def folder(self) -> bool:
        """Whether the export is a folder (a rosbag2 bag, one plan file per robot) rather than a file."""
        return self in (ExportFormat.ROS2, ExportFormat.QGC_PLAN)

    @property
    def table(self) -> bool:
        """Whether the export is the table of sampled trajectories (:mod:`ntgdsl.io.export.table`)."""
        return self in (ExportFormat.CSV, ExportFormat.JSON, ExportFormat.PARQUET)


CHOICES = ", ".join(f.value for f in ExportFormat)
"""The formats, for messages."""
_SUFFIXES = {
    ".csv": ExportFormat.CSV,
    ".json": ExportFormat.JSON,
    ".parquet": ExportFormat.PARQUET,
    ".geojson": ExportFormat.GEOJSON,
}


def export_format(path: str | os.PathLike[str], fmt: str | None = None) -> ExportFormat:
    """The format: ``fmt`` if given, else from the suffix of ``path`` (folders' formats must be named).

    Raises
    ------
    ExportError
        An unknown format, or none given and a suffix that names none.
    """
    if fmt is not None:
        try:
            return ExportFormat(fmt.lower())
        except ValueError:
            raise ExportError(f"--format: unknown format {fmt!r} (choices: {CHOICES})") from None
    suffix = Path(path).suffix.lower()
    if suffix not in _SUFFIXES:
        raise ExportError(
            f"{path}: cannot tell the format from the suffix {Path(path).suffix or '(none)'!r}; name the file "
            f".csv, .json, .parquet or .geojson, or give --format ({CHOICES}; ros2 and qgc-plan write a folder)"
        )
    return _SUFFIXES[suffix]


def export_log(
    log_path: str | os.PathLike[str],
    output: str | os.PathLike[str],
    fmt: ExportFormat,
    rate: float | None = None,
    tolerance: float = 1.0,
    takeoff: bool = True,
) -> str:
    """Write the log's plan as ``fmt`` to ``output`` (a file, or a folder for :attr:`ExportFormat.folder` formats,
    replaced whole), sampled at the log's ticks or ``rate`` [Hz]; QGroundControl waypoints within ``tolerance``
    [m] of the path, after a take-off unless not ``takeoff``. Returns what was written, in a few words.

    Raises
    ------
    LogFileError
        Not a readable ntg log.
    ExportError
        A geographic format for a mission without an origin, a missing optional library (naming its extra).
    OSError
        The output cannot be written.
    """
    log = read_mcap(log_path)
    if fmt.table:
        table = sample_log(log, rate)
        write_table(table, output, fmt.value)
        return f"{len(table)} rows ({len(table.robots)} robots × {table.times} times, {fmt.value})"
    plan = map_plan(log, rate)
    if fmt is ExportFormat.GEOJSON:
        write_geojson(plan, output)
        return (
            f"{len(plan.paths)} paths, {len(plan.mission.targets)} targets, {len(plan.mission.zones)} zones (GeoJSON)"
        )
    if fmt is ExportFormat.ROS2:
        write_ros2_bag(plan, output)
        poses = sum(len(p.t) for p in plan.paths)
        return f"rosbag2 (MCAP storage): {len(plan.paths)} paths, {poses} poses, /tf"
    write_qgc_plans(plan, output, tolerance, takeoff)
    return f"{len(plan.paths)} QGroundControl plans ({', '.join(p.name + '.plan' for p in plan.paths)})"


__all__ = ["CHOICES", "ExportFormat", "export_format", "export_log"]
