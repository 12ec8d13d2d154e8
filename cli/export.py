"""``ntg export``: a log's sampled trajectories as CSV, JSON or Parquet (the library: :mod:`ntgdsl.io.export`).

Exit codes: 0 written, 2 bad input or usage (not a log, bad --rate or --format, parquet
without pyarrow, a file that cannot be written).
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
    output: Annotated[Path, typer.Option("--output", "-o", help="File to write (.csv, .json or .parquet).")],
    rate: Annotated[
        float | None,
        typer.Option("--rate", help="Samples per second [Hz]; default: the log's own state ticks, exactly as logged."),
    ] = None,
    fmt: Annotated[
        str | None,
        typer.Option(
            "--format", "-f", help="csv, json or parquet (parquet needs pyarrow); default: from the suffix of --output."
        ),
    ] = None,
) -> None:
    """Write a log's sampled trajectories: t, robot, x, y, vx, vy, heading (unicycles), segment, kind, activity."""
    from ntgdsl.io.export import format_of, sample_log, write_table
    from ntgdsl.io.mcap_ import read_mcap

    if file.suffix.lower() != ".mcap":
        error(f"{file}: expected an MCAP log .mcap (write one with `ntg solve MISSION.toml`)")
        raise typer.Exit(EXIT_BAD_INPUT)
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        error(f"--rate must be a positive number [Hz], got {rate:g}")
        raise typer.Exit(EXIT_BAD_INPUT)
    try:
        kind = format_of(output, fmt)
        table = sample_log(read_mcap(file), rate)
        write_table(table, output, kind)
    except NtgError as e:  # LogFileError, ExportError
        error(str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except OSError as e:
        error(f"{output}: cannot write: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    out.print(
        f"wrote {output}: {len(table)} rows ({len(table.robots)} robots × {table.times} times, {kind})",
        highlight=False,
        markup=False,
    )
    raise typer.Exit(EXIT_OK)
