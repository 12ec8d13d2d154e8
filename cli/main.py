"""The ``ntg`` command line: parse, call the library, print, map errors to exit codes.

Exit codes: 0 ok, 1 no solution found, 2 bad input or usage.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.table import Table

from ntgdsl.errors import MissionError, NtgError, TemporalInconsistency

app = typer.Typer(
    name="ntg",
    help="Plan cooperative multi-robot trajectories under spatial and Allen-style temporal constraints.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
out = Console(soft_wrap=True)
err = Console(stderr=True, soft_wrap=True)

EXIT_OK, EXIT_NO_SOLUTION, EXIT_BAD_INPUT = 0, 1, 2


@app.callback()
def main(verbose: Annotated[int, typer.Option("--verbose", "-v", count=True, help="More log output (-v info, -vv debug).")] = 0) -> None:
    """ntg: trajectory generation for robot teams with temporal constraints."""
    from rich.logging import RichHandler

    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(verbose, 2)]
    logging.basicConfig(level=level, format="%(message)s", handlers=[RichHandler(console=err, show_path=False)])


def _fmt_time(v: float) -> str:
    return "∞" if math.isinf(v) else f"{v:.2f}"


def _report_error(e: NtgError) -> None:
    from rich.text import Text

    for line in str(e).splitlines():
        err.print(Text.assemble(("error", "bold red"), ": ", line), highlight=False)


@app.command()
def check(files: Annotated[list[Path], typer.Argument(help="Mission TOML files.")]) -> None:
    """Validate missions and check their timing; print each activity's schedule bounds."""
    from ntgdsl.mission import load_mission
    from ntgdsl.temporal import check_temporal

    bad = False
    for f in files:
        try:
            mission = load_mission(f)
            net = check_temporal(mission)
        except (MissionError, TemporalInconsistency) as e:
            _report_error(e)
            bad = True
            continue
        table = Table(title=f"{f}: {mission.name} — temporally consistent", title_justify="left")
        for col in ("robot", "activity", "target", "earliest start [s]", "latest start [s]", "earliest end [s]", "latest end [s]"):
            table.add_column(col, justify="right" if "[s]" in col else "left")
        for b in net.activity_bounds():
            table.add_row(b.robot, b.activity, b.target, _fmt_time(b.earliest_start), _fmt_time(b.latest_start),
                          _fmt_time(b.earliest_end), _fmt_time(b.latest_end))
        out.print(table)
    raise typer.Exit(EXIT_BAD_INPUT if bad else EXIT_OK)


@app.command()
def schema() -> None:
    """Print the JSON Schema of the mission format (for editor completion)."""
    from ntgdsl.mission import Mission

    out.print_json(json.dumps(Mission.model_json_schema(mode="validation")))


@app.command()
def backends() -> None:
    """List the QP backends installed here."""
    from ntgdsl.backends import available_backends

    table = Table(title="QP backends", title_justify="left")
    table.add_column("name")
    table.add_column("kind")
    for name in available_backends():
        kind = {"osqp": "native, warm-started ADMM", "piqp": "native, interior point"}.get(
            name, "via qpsolvers (cold)" if name.startswith("qpsolvers") else "via CVXPY (restated each QP)")
        table.add_row(name, kind)
    out.print(table)


if __name__ == "__main__":  # pragma: no cover
    app()
