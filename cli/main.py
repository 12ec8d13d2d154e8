"""The ``ntg`` command line: parse, call the library, print, map errors to exit codes.

The app and its small commands (``check``, ``schema``, ``qp``, ``backends``) are here; the others have modules of
their own (:mod:`cli.solve`, :mod:`cli.inspect_log`, :mod:`cli.plot`, :mod:`cli.compare`, ...) and are registered
at the end, in the order ``ntg --help`` lists them.

Exit codes: 0 ok, 1 no solution found, 2 bad input or usage.
"""

from __future__ import annotations

import json
import logging
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table

from ntgdsl.errors import MissionError, TemporalInconsistency

from .compare import compare
from .console import EXIT_BAD_INPUT, EXIT_OK, err, error, out
from .disjunctive import tightened_relations
from .examples import examples_command, mission_file
from .export import export
from .inspect_log import inspect_log
from .layout import layout
from .live import with_default_port
from .plot import plot
from .simulate import simulate
from .solve import solve
from .sweep import sweep
from .verify_log import verify_log


class _App(typer.Typer):
    """The typer app, run from the command line with :func:`cli.live.with_default_port` applied to the arguments
    (``--live`` alone means the default port)."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if not args and "args" not in kwargs:
            kwargs["args"] = with_default_port(sys.argv[1:])
        return super().__call__(*args, **kwargs)


app = _App(
    name="ntg",
    help="Plan cooperative multi-robot trajectories under spatial and Allen-style temporal constraints.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts as written: their units in brackets ([s], [m]) are not markup
)


@app.callback(invoke_without_command=True)
def main(
    ctx: typer.Context,
    verbose: Annotated[
        int, typer.Option("--verbose", "-v", count=True, help="More log output (-v info, -vv debug).")
    ] = 0,
    version: Annotated[
        bool, typer.Option("--version", help="Print ntg's version (with -v, also the QP backends found) and exit.")
    ] = False,
) -> None:
    """ntg: trajectory generation for robot teams with temporal constraints."""
    from rich.logging import RichHandler

    if version:
        _print_version(verbose)
        raise typer.Exit(EXIT_OK)
    if ctx.invoked_subcommand is None:
        out.print(ctx.get_help())
        raise typer.Exit(EXIT_OK)
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(verbose, 2)]
    logging.basicConfig(level=level, format="%(message)s", handlers=[RichHandler(console=err, show_path=False)])


def _print_version(verbose: int) -> None:
    """``ntg <version>``; with ``-v``, the Python and each QP backend's package version."""
    from importlib import metadata

    out.print(f"ntg {metadata.version('ntg')}")
    if not verbose:
        return
    from ntgdsl.sqp.backends import available_backends

    out.print(f"python {sys.version.split()[0]}")
    found = available_backends()
    for package in ("piqp", "osqp", "clarabel", "qpsolvers", "cvxpy", "numpy", "scipy"):
        try:
            out.print(f"{package} {metadata.version(package)}")
        except metadata.PackageNotFoundError:
            out.print(f"{package} (not installed)")
    out.print(f"QP backends here: {', '.join(found)}")


def _fmt_time(v: float) -> str:
    return "∞" if math.isinf(v) else f"{v:.2f}"


@app.command()
def check(
    files: Annotated[
        list[Path], typer.Argument(help="Mission TOML files, or the names of bundled examples (see `ntg examples`).")
    ],
) -> None:
    """Validate missions and check their timing; print each activity's schedule bounds."""
    files = [mission_file(f) for f in files]
    from ntgdsl.mission import load_mission
    from ntgdsl.temporal.network import check_temporal

    bad = False
    for f in files:
        try:
            mission = load_mission(f)
            net = check_temporal(mission)
        except (MissionError, TemporalInconsistency) as e:
            error(e)
            bad = True
            continue
        table = Table(title=f"{f}: {mission.name} — temporally consistent", title_justify="left")
        for col in (
            "robot",
            "activity",
            "target",
            "earliest start [s]",
            "latest start [s]",
            "earliest end [s]",
            "latest end [s]",
        ):
            table.add_column(escape(col), justify="right" if "[s]" in col else "left")
        try:
            relations = tightened_relations(f, mission, net)
        except TemporalInconsistency as e:
            error(e)
            bad = True
            continue
        for b in net.activity_bounds():
            table.add_row(
                b.robot,
                b.activity,
                b.target,
                _fmt_time(b.earliest_start),
                _fmt_time(b.latest_start),
                _fmt_time(b.earliest_end),
                _fmt_time(b.latest_end),
            )
        if relations is not None:
            table.caption = (
                "disjunctive relations left out of these bounds (any choice of one relation per statement narrows them)"
            )
            table.caption_justify = "left"
        out.print(table)
        if relations is not None:
            out.print(relations)
    raise typer.Exit(EXIT_BAD_INPUT if bad else EXIT_OK)


@app.command()
def schema() -> None:
    """Print the JSON Schema of the mission format: every key with its type, unit, default and bounds; robots told
    apart by dynamics.

    For an editor that validates TOML as you type (taplo, or VS Code's Even Better TOML): save it with
    `ntg schema > mission.schema.json`, and start a mission file with the line `#:schema ./mission.schema.json`
    (or map `missions/*.toml` to it in a `.taplo.toml`).
    """
    from ntgdsl.mission.json_schema import mission_json_schema

    out.print_json(json.dumps(mission_json_schema()))


@app.command("qp")
def show_qp(file: Annotated[Path, typer.Argument(help="Mission TOML file.")]) -> None:
    """Build the first SQP iteration's QP at the initial guess and describe it (no solver runs)."""
    from collections import Counter

    from ntgdsl.mission import load_mission
    from ntgdsl.sqp.trust_region import Sqp
    from ntgdsl.temporal.network import check_temporal
    from ntgdsl.transcription.initial_guess import initial_guess
    from ntgdsl.transcription.transcription import transcribe

    try:
        mission = load_mission(file)
        tr = transcribe(mission, check_temporal(mission))
    except (MissionError, TemporalInconsistency) as e:
        error(e)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    sqp = Sqp(tr)
    qp, kinds = sqp.build_qp(initial_guess(tr))
    n_bounds = int(sqp.bound_rows.sum())
    table = Table(
        title=f"{file}: first QP — {qp.n} variables ({tr.layout.n} NLP + {qp.n - tr.layout.n} slacks), "
        f"{qp.m} rows (and {n_bounds} single-variable rows as variable bounds), "
        f"nnz(P) {qp.P.nnz}, nnz(A) {qp.A.nnz}",
        title_justify="left",
    )
    table.add_column("row kind")
    table.add_column("rows", justify="right")
    table.add_column("nnz", justify="right")
    indptr = qp.A.tocsr().indptr
    nnz = indptr[1:] - indptr[:-1]  # per row
    per: Counter[str] = Counter()
    for k, c in zip(kinds, nnz, strict=True):
        per[k] += int(c)
    for k, n in Counter(kinds).most_common():
        table.add_row(k, str(n), str(per[k]))
    out.print(table)


@app.command()
def backends() -> None:
    """List the QP backends installed here."""
    from ntgdsl.sqp.backends import available_backends, describe

    table = Table(title="QP backends", title_justify="left")
    for col in ("name", "kind", "suits"):
        table.add_column(col)
    for name in available_backends():
        table.add_row(name, *describe(name))
    out.print(table)


app.command()(solve)
app.command("inspect")(inspect_log)
app.command()(plot)
app.command("compare")(compare)
app.command("layout")(layout)
app.command("export")(export)
app.command("simulate")(simulate)
app.command("sweep")(sweep)
app.command("examples")(examples_command)
app.command("verify")(verify_log)


if __name__ == "__main__":  # pragma: no cover
    app()
