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


@app.command()
def solve(
    files: Annotated[list[Path], typer.Argument(help="Mission TOML files.")],
    backend: Annotated[Optional[str], typer.Option("--backend", "-b", help="QP backend (see `ntg backends`); default: the mission's.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON Lines (one object per mission) instead of tables.")] = False,
) -> None:
    """Plan each mission; print its schedule, cost and status."""
    from ntgdsl.errors import UnknownBackend
    from ntgdsl.mission import load_mission
    from ntgdsl.solve import solve as solve_mission

    code = EXIT_OK
    for f in files:
        try:
            mission = load_mission(f)
            sol = solve_mission(mission, backend)
        except (MissionError, TemporalInconsistency) as e:
            _report_error(e)
            code = EXIT_BAD_INPUT
            continue
        except UnknownBackend as e:
            _report_error(e)
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except NtgError as e:
            _report_error(e)
            code = max(code, EXIT_NO_SOLUTION)
            continue
        if not sol.converged and code == EXIT_OK:
            code = EXIT_NO_SOLUTION
        _print_solution(sol, f, as_json)
    raise typer.Exit(code)


def _print_solution(sol, path: Path, as_json: bool) -> None:
    d = sol.to_dict()
    if as_json:
        out.print(json.dumps(d), soft_wrap=True, highlight=False, markup=False)
        return
    style = "green" if sol.converged else "red"
    table = Table(title=f"{path}: {d['mission']}", title_justify="left",
                  caption=f"status [{style}]{d['status']}[/{style}] · cost {d['cost']:.6g} · {d['iterations']} SQP iterations · "
                          f"{d['solve_time'] * 1e3:.0f} ms · backend {d['backend']}", caption_justify="left")
    for col in ("robot", "segment", "kind", "target", "start [s]", "end [s]", "duration [s]"):
        table.add_column(col, justify="right" if "[s]" in col else "left")
    for r in d["robots"]:
        for i, s in enumerate(r["segments"]):
            table.add_row(r["name"] if i == 0 else "", s["name"], s["kind"], s["target"], f"{s['start']:.2f}",
                          f"{s['end']:.2f}", f"{s['end'] - s['start']:.2f}", end_section=i == len(r["segments"]) - 1)
    out.print(table)
    if not sol.converged:
        err.print(f"{path}: {sol.result.message}", style="red", highlight=False, markup=False)
        for line in d.get("violations", [])[:10]:
            err.print(f"  violated: {line}", highlight=False, markup=False)


if __name__ == "__main__":  # pragma: no cover
    app()
