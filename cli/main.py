"""The ``ntg`` command line: parse, call the library, print, map errors to exit codes.

Exit codes: 0 ok, 1 no solution found, 2 bad input or usage.
"""

from __future__ import annotations

import json
import logging
import math
import sys
from enum import Enum
from pathlib import Path
from typing import Any, Annotated, Optional

import typer
from rich.markup import escape
from rich.table import Table

from cli.batch import JobsOption, SchedulerOption
from cli.console import EXIT_BAD_INPUT, EXIT_NO_SOLUTION, EXIT_OK, ctrl_c_exits, err, error, out, print_json
from cli.disjunctive import choices_caption, tightened_relations
from cli.live import (DEFAULT_HOST, HostOption, LingerOption, LiveOption, SpeedOption, check_live_options, live_view,
                      play, waits_for_a_viewer, with_default_port)
from ntgdsl.errors import MissionError, NtgError, TemporalInconsistency


class Mode(str, Enum):
    """``--mode``: how a mission is planned (``[solver] mode``)."""

    centralized = "centralized"
    distributed = "distributed"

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
    add_completion=False,
    pretty_exceptions_enable=False,
)



@app.callback()
def main(verbose: Annotated[int, typer.Option("--verbose", "-v", count=True, help="More log output (-v info, -vv debug).")] = 0) -> None:
    """ntg: trajectory generation for robot teams with temporal constraints."""
    from rich.logging import RichHandler

    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(verbose, 2)]
    logging.basicConfig(level=level, format="%(message)s", handlers=[RichHandler(console=err, show_path=False)])


def _fmt_time(v: float) -> str:
    return "∞" if math.isinf(v) else f"{v:.2f}"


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
            error(e)
            bad = True
            continue
        table = Table(title=f"{f}: {mission.name} — temporally consistent", title_justify="left")
        for col in ("robot", "activity", "target", "earliest start [s]", "latest start [s]", "earliest end [s]", "latest end [s]"):
            table.add_column(escape(col), justify="right" if "[s]" in col else "left")
        try:
            relations = tightened_relations(f, mission, net)
        except TemporalInconsistency as e:
            error(e)
            bad = True
            continue
        for b in net.activity_bounds():
            table.add_row(b.robot, b.activity, b.target, _fmt_time(b.earliest_start), _fmt_time(b.latest_start),
                          _fmt_time(b.earliest_end), _fmt_time(b.latest_end))
        if relations is not None:
            table.caption = "disjunctive relations left out of these bounds (any choice of one relation per statement " \
                            "narrows them)"
            table.caption_justify = "left"
        out.print(table)
        if relations is not None:
            out.print(relations)
    raise typer.Exit(EXIT_BAD_INPUT if bad else EXIT_OK)


@app.command()
def schema() -> None:
    """Print the JSON Schema of the mission format (for editor completion)."""
    from ntgdsl.mission import Mission

    out.print_json(json.dumps(Mission.model_json_schema(mode="validation")))


@app.command("qp")
def show_qp(file: Annotated[Path, typer.Argument(help="Mission TOML file.")]) -> None:
    """Build the first SQP iteration's QP at the initial guess and describe it (no solver runs)."""
    from collections import Counter

    from ntgdsl.initial_guess import initial_guess
    from ntgdsl.mission import load_mission
    from ntgdsl.sqp import Sqp
    from ntgdsl.temporal import check_temporal
    from ntgdsl.transcription import transcribe

    try:
        mission = load_mission(file)
        tr = transcribe(mission, check_temporal(mission))
    except (MissionError, TemporalInconsistency) as e:
        error(e)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    sqp = Sqp(tr)
    qp, kinds = sqp.build_qp(initial_guess(tr))
    n_bounds = int(sqp.bound_rows.sum())
    table = Table(title=f"{file}: first QP — {qp.n} variables ({tr.layout.n} NLP + {qp.n - tr.layout.n} slacks), "
                        f"{qp.m} rows (and {n_bounds} single-variable rows as variable bounds), "
                        f"nnz(P) {qp.P.nnz}, nnz(A) {qp.A.nnz}", title_justify="left")
    table.add_column("row kind")
    table.add_column("rows", justify="right")
    table.add_column("nnz", justify="right")
    indptr = qp.A.tocsr().indptr
    nnz = indptr[1:] - indptr[:-1]  # per row
    per = Counter()
    for k, c in zip(kinds, nnz):
        per[k] += int(c)
    for k, n in Counter(kinds).most_common():
        table.add_row(k, str(n), str(per[k]))
    out.print(table)


@app.command()
def backends() -> None:
    """List the QP backends installed here."""
    from ntgdsl.backends import available_backends, describe

    table = Table(title="QP backends", title_justify="left")
    for col in ("name", "kind", "suits"):
        table.add_column(col)
    for name in available_backends():
        table.add_row(name, *describe(name))
    out.print(table)


@app.command()
def solve(
    files: Annotated[list[Path], typer.Argument(help="Mission TOML files.")],
    backend: Annotated[Optional[str], typer.Option("--backend", "-b", help="QP backend (see `ntg backends`); default: the mission's.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON Lines (one object per mission) instead of tables.")] = False,
    log_out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Where MCAP logs go: a directory (default logs/), "
                                                     "or a file ending in .mcap (one mission only).")] = None,
    no_log: Annotated[bool, typer.Option("--no-log", help="Write no MCAP log.")] = False,
    rate: Annotated[float, typer.Option("--rate", help="Sample rate of robot states in the log [Hz].")] = 10.0,
    with_layout: Annotated[bool, typer.Option("--layout", help="Also write each log's Foxglove/Lichtblick layout "
                                               "next to it: <log stem>.layout.json (see `ntg layout`).")] = False,
    mode: Annotated[Optional[Mode], typer.Option("--mode", help="centralized: one NLP over every robot; distributed: "
                                                 "one NTG module per robot and a coordinator (rounds), each round's "
                                                 "modules on --jobs / --scheduler (the files one after another); "
                                                 "default: the mission's [solver] mode.", case_sensitive=False)] = None,
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
    live: LiveOption = None,
    host: HostOption = DEFAULT_HOST,
    speed: SpeedOption = None,
    linger: LingerOption = None,
) -> None:
    """Plan each mission; print its schedule, cost and status; write logs/<mission file stem>.mcap for each.

    Logs are written for non-converged plans too (their status is in /plan). Open them in Foxglove or Lichtblick with the layout of `ntg layout`.
    With --jobs or --scheduler the missions are solved in parallel; results still come in input order.
    With --live (one mission), each SQP iteration is streamed to a live view as it ends (/solver/iterations, and the
    iterate's paths on /scene), then the written log is played once at --speed.
    """
    from cli.batch import executor_for, solve_files
    from ntgdsl.batch import Serial
    from ntgdsl.module_runners import ExecutorRunner

    if backend is not None:
        from ntgdsl.backends import known_backend_syntax

        if bad := known_backend_syntax(backend):
            error(f"--backend: {bad}")
            raise typer.Exit(EXIT_BAD_INPUT)
    if with_layout and no_log:
        error("--layout is written next to the log; drop --no-log")
        raise typer.Exit(EXIT_BAD_INPUT)
    speed, linger = check_live_options(live, speed, linger)
    channels = []
    if live is not None:
        if len(files) != 1:
            error(f"--live streams one mission, but {len(files)} were given")
            raise typer.Exit(EXIT_BAD_INPUT)
        for flag, given in (("--jobs", jobs is not None), ("--scheduler", scheduler is not None), ("--no-log", no_log)):
            if given:
                error(f"--live solves in this process and plays the log it writes: drop {flag}")
                raise typer.Exit(EXIT_BAD_INPUT)
        from ntgdsl.mcap_.messages import solve_channels
        from ntgdsl.mission import load_mission

        try:  # the log's channels, advertised from the start
            channels = solve_channels(load_mission(files[0]))
        except (MissionError, OSError):
            pass  # reported by the solve below, without waiting for a viewer
    targets = {} if no_log else _log_targets(files, log_out, rate)
    with ctrl_c_exits("solve"), live_view(live, host, channels) as server:
        on_iterate, logs = None, []
        if server is not None and channels:
            from ntgdsl.live import iteration_view

            on_iterate = waits_for_a_viewer(server, iteration_view(server))

        def show(r) -> None:
            _print_result(r, as_json)
            logs.append(r.record.get("log"))

        # distributed: the executor runs each round's modules, the files go one after another in this process
        modules = mode is Mode.distributed and (jobs is not None or scheduler is not None)
        with executor_for(jobs, scheduler) as executor:
            code = solve_files(files, backend, targets, rate, Serial() if modules else executor, show, quiet=as_json,
                               with_layout=with_layout, on_iterate=on_iterate, mode=None if mode is None else mode.value,
                               runner=ExecutorRunner(executor) if modules else None)
        if on_iterate is not None and logs and logs[0]:
            play(server, Path(logs[0]), speed, linger, skip=["/solver/iterations"])  # those went live already
    raise typer.Exit(code)


def _log_targets(files: list[Path], log_out: Path | None, rate: float) -> dict[Path, Path]:
    """The log file of each mission file; exits 2 on a bad --out or --rate."""
    if not (math.isfinite(rate) and rate > 0):
        error(f"--rate must be a positive number [Hz], got {rate:g}")
        raise typer.Exit(EXIT_BAD_INPUT)
    if log_out is not None and log_out.suffix.lower() == ".mcap":
        if len(files) != 1:
            error(f"--out {log_out} names one file but {len(files)} missions were given; "
                  "pass a directory instead")
            raise typer.Exit(EXIT_BAD_INPUT)
        if log_out.is_dir():
            error(f"--out {log_out} is a directory; a .mcap file was expected")
            raise typer.Exit(EXIT_BAD_INPUT)
        return {files[0]: log_out}
    directory = Path("logs") if log_out is None else log_out
    if directory.exists() and not directory.is_dir():
        error(f"--out {directory} is a file; give a directory or a path ending in .mcap")
        raise typer.Exit(EXIT_BAD_INPUT)
    targets: dict[Path, Path] = {}
    seen: dict[str, Path] = {}
    for f in files:
        if f.stem in seen and seen[f.stem] != f:
            error(f"{f} and {seen[f.stem]} would both log to {directory / (f.stem + '.mcap')}; "
                  "solve them separately with --out")
            raise typer.Exit(EXIT_BAD_INPUT)
        seen[f.stem] = f
        targets[f] = directory / f"{f.stem}.mcap"
    return targets


def _plan_table(d: dict, title: str) -> Table:
    ok = d["status"] == "converged"
    style = "green" if ok else "red"
    cost = "n/a" if d.get("cost") is None else f"{d['cost']:.6g}"
    table = Table(title=escape(title), title_justify="left",
                  caption=f"status [{style}]{d['status']}[/{style}] · cost {cost} · {d['iterations']} SQP iterations · "
                          f"{d['solve_time'] * 1e3:.0f} ms · backend {d['backend']}" + choices_caption(d)
                          + (f" · distributed: {len(d['modules'])} modules, {len(d['rounds']) - 1} rounds"
                             if d.get("mode") == "distributed" else ""),
                  caption_justify="left")
    for col in ("robot", "segment", "kind", "target", "start [s]", "end [s]", "duration [s]"):
        table.add_column(escape(col), justify="right" if "[s]" in col else "left")  # "[s]" is rich markup
    for r in d["robots"]:
        for i, s in enumerate(r["segments"]):
            table.add_row(escape(r["name"]) if i == 0 else "", escape(s["name"]), s["kind"], escape(s["target"]),
                          f"{s['start']:.2f}", f"{s['end']:.2f}", f"{s['end'] - s['start']:.2f}",
                          end_section=i == len(r["segments"]) - 1)
    return table


def _print_result(r, as_json: bool) -> None:
    """One file's result (:class:`ntgdsl.solve_file.FileResult`): its errors on stderr, then its JSON line, or its
    plan table, log, layout and (not converged) the violated constraints."""
    d = r.record
    error(r.error)
    if as_json:
        print_json(d)
        return
    if "robots" not in d:  # invalid or error: the message is all there is
        return
    out.print(_plan_table(d, f"{r.file}: {d['mission']}"))
    if d.get("log"):
        out.print(f"log: {d['log']}", highlight=False, markup=False)
    if d.get("layout"):
        out.print(f"layout: {d['layout']}", highlight=False, markup=False)
    if not r.converged:
        err.print(f"{r.file}: {d['message']}", style="red", highlight=False, markup=False)
        for line in d.get("violations", [])[:10]:
            err.print(f"  violated: {line}", highlight=False, markup=False)


@app.command("inspect")
def inspect_log(file: Annotated[Path, typer.Argument(help="An MCAP log written by `ntg solve`.")]) -> None:
    """Show an MCAP log as stored: channels, message counts, time range, metadata and the plan."""
    from ntgdsl.mcap_ import EPOCH_NS, LogFileError, inspect_mcap

    try:
        s = inspect_mcap(file)
    except LogFileError as e:
        error(e)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    from datetime import datetime, timezone

    def wall(ns: int) -> str:
        return datetime.fromtimestamp(ns // 1_000_000_000, tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%S") + \
            f".{ns % 1_000_000_000 // 1_000_000:03d}Z"

    head = Table(title=escape(str(file)), title_justify="left", show_header=False)
    head.add_column("key")
    head.add_column("value")
    head.add_row("library", s.library)
    head.add_row("chunks", f"{s.chunks} ({s.compression})")
    head.add_row("messages", str(s.messages))
    head.add_row("time range", f"{wall(s.start_ns)} … {wall(s.end_ns)}")
    head.add_row(escape("mission time [s]"), f"{s.start:.3f} … {s.end:.3f}  (t = 0 at {wall(EPOCH_NS)})")
    head.add_row("attachments", ", ".join(f"{n} ({t}, {size} B)" for n, t, size in s.attachments) or "none")
    out.print(head)

    ch = Table(title="channels", title_justify="left")
    for col in ("topic", "schema", "encoding", "messages"):
        ch.add_column(col, justify="right" if col == "messages" else "left")
    for c in s.channels:
        ch.add_row(escape(c.topic), escape(c.schema), c.encoding, str(c.messages))
    out.print(ch)

    md = Table(title="metadata", title_justify="left")
    md.add_column("record")
    md.add_column("key")
    md.add_column("value", overflow="fold")
    for name, rec in s.metadata.items():
        for i, (k, v) in enumerate(rec.items()):
            lines = len(v.splitlines())
            shown = v if len(v) <= 100 and lines <= 1 else f"({lines} line{'s' * (lines != 1)}, {len(v)} characters)"
            md.add_row(escape(name) if i == 0 else "", escape(k), escape(shown), end_section=i == len(rec) - 1)
    out.print(md)
    out.print(_plan_table(s.plan, f"/plan: {s.plan.get('mission', '?')}"))


@app.command()
def plot(
    file: Annotated[Path, typer.Argument(help="A mission .toml (solved first) or an MCAP log .mcap.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Image to write (.png, .pdf, .svg).")],
    at: Annotated[Optional[str], typer.Option("--at", help="Comma-separated mission times [s] at which to mark robot "
                                               "positions, within [0, horizon], e.g. 17.45,26.5; default: mid-mission and the end.")] = None,
    backend: Annotated[Optional[str], typer.Option("--backend", "-b", help="QP backend for a .toml.")] = "piqp",
) -> None:
    """Draw a plan: paths over targets and zones, robot positions at chosen times, and the activity timeline."""
    times = None
    if at is not None:
        try:
            times = [float(x) for x in at.split(",") if x.strip()]
        except ValueError:
            error(f"--at: expected comma-separated times [s], e.g. 17.45,26.5; got {at!r}")
            raise typer.Exit(EXIT_BAD_INPUT) from None
        if any(not math.isfinite(t) or t < 0 for t in times):
            error(f"--at: times must be finite and >= 0 [s], got {at!r}")
            raise typer.Exit(EXIT_BAD_INPUT)
    suffix = file.suffix.lower()
    if suffix not in (".toml", ".mcap"):
        error(f"{file}: expected a mission .toml or an MCAP log .mcap")
        raise typer.Exit(EXIT_BAD_INPUT)
    if output.suffix.lower() not in (".png", ".pdf", ".svg"):
        error(f"--output {output}: expected a .png, .pdf or .svg file name")
        raise typer.Exit(EXIT_BAD_INPUT)
    from ntgdsl import plot as plotting

    code = EXIT_OK
    try:
        if suffix == ".toml":
            from ntgdsl.mission import load_mission
            from ntgdsl.solve import solve as solve_mission

            sol = solve_mission(load_mission(file), backend)
            if not sol.converged:
                err.print(f"{file}: {sol.result.message}; drawing the last iterate", style="red", highlight=False,
                          markup=False)
                code = EXIT_NO_SOLUTION
            plotting.plot_solution(sol, output, times)
        else:
            from ntgdsl.mcap_ import read_mcap

            plotting.plot_log(read_mcap(file), output, times)
    except NtgError as e:  # MissionError, TemporalInconsistency, UnknownBackend, LogFileError, MarkedTimeError: bad input
        error(e)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except OSError as e:
        error(f"{output}: cannot write: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    out.print(f"wrote {output}", highlight=False, markup=False)
    raise typer.Exit(code)


from cli.compare import compare as _compare  # noqa: E402
from cli.export import export as _export  # noqa: E402
from cli.layout import layout as _layout  # noqa: E402
from cli.simulate import simulate as _simulate  # noqa: E402

app.command("compare")(_compare)
app.command("layout")(_layout)
app.command("export")(_export)
app.command("simulate")(_simulate)

from cli.sweep import sweep as _sweep  # noqa: E402

app.command("sweep")(_sweep)


if __name__ == "__main__":  # pragma: no cover
    app()
