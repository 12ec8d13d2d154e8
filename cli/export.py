"""``ntg export``: a log's plan for other tools (the library: :mod:`ntgdsl.io.export`): the sampled trajectories as
CSV, JSON or Parquet; a geographic plan as GeoJSON or QGroundControl plans; a rosbag2 folder for ROS 2.

Exit codes: 0 written, 2 bad input or usage (not a log, bad --rate, --tolerance or --format, a geographic format
for a mission without an origin, a missing optional library, a file that cannot be written).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ntgdsl.errors import NtgError

from .console import EXIT_BAD_INPUT, EXIT_OK, error, out


def export(
    file: Annotated[Path, typer.Argument(help="An MCAP log written by `ntg solve`.")],
    output: Annotated[
        Path,
        typer.Option(
            "--output", "-o", help="File to write (.csv, .json, .parquet, .geojson), or folder (ros2, qgc-plan)."
        ),
    ],
    rate: Annotated[
        float | None,
        typer.Option("--rate", help="Samples per second [Hz]; default: the log's own state ticks, exactly as logged."),
    ] = None,
    fmt: Annotated[
        str | None,
        typer.Option(
            "--format",
            "-f",
            help="csv, json, parquet (needs pyarrow), geojson, ros2 (a rosbag2 folder; needs ntg[ros]) or qgc-plan "
            "(a folder of QGroundControl .plan files); default: from the suffix of --output.",
        ),
    ] = None,
    tolerance: Annotated[
        float,
        typer.Option("--tolerance", help="qgc-plan: largest distance [m] of the waypoints' polyline from the path."),
    ] = 1.0,
    takeoff: Annotated[
        bool, typer.Option("--takeoff/--no-takeoff", help="qgc-plan: start with a take-off (not for ground vehicles).")
    ] = True,
) -> None:
    """Write a log's plan: sampled trajectories (t, robot, x, y, vx, vy, heading, segment, kind, activity), a map
    (GeoJSON), a rosbag2 folder, or QGroundControl missions."""
    from ntgdsl.io.export.formats import export_format, export_log

    if file.suffix.lower() != ".mcap":
        error(f"{file}: expected an MCAP log .mcap (write one with `ntg solve MISSION.toml`)")
        raise typer.Exit(EXIT_BAD_INPUT)
    for name, value in (("--rate", rate), ("--tolerance", tolerance)):
        if value is not None and not (math.isfinite(value) and value > 0):
            error(f"{name} must be a positive number [{'Hz' if name == '--rate' else 'm'}], got {value:g}")
            raise typer.Exit(EXIT_BAD_INPUT)
    try:
        kind = export_format(output, fmt)
        what = export_log(file, output, kind, rate, tolerance, takeoff)
    except NtgError as e:  # LogFileError, ExportError, MissionError
        error(str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except OSError as e:
        error(f"{output}: cannot write: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    out.print(f"wrote {output}: {what}", highlight=False, markup=False)
    raise typer.Exit(EXIT_OK)
