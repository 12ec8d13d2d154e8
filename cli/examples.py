"""``ntg examples``: the example missions that ship with ntg, listed or copied into a folder; and the mission
arguments of other commands that name one of them (``ntg solve lian_murray_2003``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from ntgdsl.mission.examples import copy_examples, example, examples, summary

from .console import EXIT_BAD_INPUT, EXIT_OK, error, out


def mission_file(path: Path) -> Path:
    """``path``, or the bundled example it names when no such file exists and it is a bare name
    (``lian_murray_2003`` or ``lian_murray_2003.toml``)."""
    if path.exists() or len(path.parts) != 1:
        return path
    found = example(path.name)
    return found if found is not None else path


def examples_command(
    copy: Annotated[
        Path | None,
        typer.Option(
            "--copy",
            metavar="DIR",
            help="Copy every example (and the events files they use) into DIR, made if needed; files already "
            "there are kept.",
        ),
    ] = None,
) -> None:
    """List the example missions that ship with ntg, with a line each; with --copy, write them into a folder.

    Each can be run by name from anywhere: `ntg solve lian_murray_2003`.
    """
    found = examples()
    if copy is None:
        table = Table(title=f"{len(found)} example missions", title_justify="left")
        table.add_column("name")
        table.add_column("what")
        for name, path in found.items():
            table.add_row(name, summary(path))
        out.print(table)
        raise typer.Exit(EXIT_OK)
    if copy.exists() and not copy.is_dir():
        error(f"--copy {copy}: not a folder")
        raise typer.Exit(EXIT_BAD_INPUT)
    written = copy_examples(copy)
    kept = len(found) + len(list(copy.glob("*.geojson"))) + len(list(copy.glob("events/*.toml"))) - len(written)
    out.print(f"wrote {len(written)} files to {copy}" + (f" ({kept} already there, kept)" if kept > 0 else ""))
    for path in written:
        out.print(f"  {path}")
    raise typer.Exit(EXIT_OK)
