"""``ntg layout``: the Foxglove / Lichtblick layout, built from a log's data or fitted to a mission
(the library: :mod:`ntgdsl.io.mcap_.layout`); and the layout file ``ntg solve --layout`` writes next to a log.

Exit codes: 0 written, 2 bad input (a file that is neither a mission nor a readable log, or that
cannot be written).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from ntgdsl.errors import NtgError

from .console import EXIT_BAD_INPUT, EXIT_OK, error, out


def layout_for(source: Path | None) -> dict[str, Any]:
    """The layout for a log (.mcap: from its data), a mission (.toml) or nothing (the shipped one).

    Raises
    ------
    NtgError
        The file is not a readable log or a valid mission (``LogFileError``, ``MissionError``).
    """
    from ntgdsl.io.mcap_ import foxglove_layout, log_layout

    if source is None:
        return foxglove_layout()
    if source.suffix.lower() == ".mcap":
        return log_layout(source)
    from ntgdsl.mission import load_mission

    return foxglove_layout(load_mission(source))


def layout_file_of(log_path: Path) -> Path:
    """Where ``ntg solve --layout`` puts the layout of a log: ``<dir>/<log stem>.layout.json``."""
    return log_path.with_name(f"{log_path.stem}.layout.json")


def write_layout(layout: dict[str, Any], path: Path) -> Path:
    """Write a layout as indented JSON, atomically (parent directories created)."""
    from ntgdsl.io.atomic_file import atomic_file

    with atomic_file(path) as f:
        f.write((json.dumps(layout, indent=2) + "\n").encode("utf-8"))
    return path


def write_layout_next_to(log_path: Path) -> Path:
    """Build the layout from a log just written and put it next to it (see :func:`layout_file_of`)."""
    return write_layout(layout_for(log_path), layout_file_of(log_path))


def layout(
    source: Annotated[
        Path | None,
        typer.Argument(
            help="An MCAP log (.mcap: every robot of its plan, the camera "
            "fitted to its scene) or a mission (.toml); none: the "
            "shipped layout (the paper mission)."
        ),
    ] = None,
    output: Annotated[
        Path | None, typer.Option("--output", "-o", help="File to write; default: print to stdout.")
    ] = None,
    mission_file: Annotated[
        Path | None, typer.Option("--mission", "-m", help="The same as the argument (kept for older scripts).")
    ] = None,
) -> None:
    """Write the Foxglove/Lichtblick layout for ntg logs (3D map, SQP plots, every robot's speed, log)."""
    if source is not None and mission_file is not None:
        error("give the log or mission once: as the argument or with --mission, not both")
        raise typer.Exit(EXIT_BAD_INPUT)
    try:
        data = layout_for(source if source is not None else mission_file)
    except NtgError as e:  # LogFileError, MissionError
        error(str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    if output is None:
        out.print(json.dumps(data, indent=2), soft_wrap=True, highlight=False, markup=False)
        raise typer.Exit(EXIT_OK)
    try:
        write_layout(data, output)
    except OSError as e:
        error(f"{output}: cannot write: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    out.print(f"wrote {output}", highlight=False, markup=False)
