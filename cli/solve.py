"""``ntg solve``: plan missions, print each plan, write each one's MCAP log (the library: :func:`ntgdsl.solve`,
batched by :func:`cli.batch.solve_files`), optionally streamed to a live view.

Exit codes: 0 every mission planned, 1 no plan found for some, 2 bad input or usage (an invalid mission, bad
options, a log that cannot be written, a live view that cannot start), 130 stopped by Ctrl+C.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ntgdsl.errors import MissionError

from .batch import JobsOption, SchedulerOption, executor_for, solve_files
from .console import EXIT_BAD_INPUT, EXIT_INTERRUPTED, ctrl_c_exits, err, error, out, print_json
from .examples import mission_file
from .live import (
    DEFAULT_HOST,
    HostOption,
    LingerOption,
    LiveOption,
    SpeedOption,
    check_live_options,
    live_view,
    play,
    waits_for_a_viewer,
)
from .plan_table import plan_table

if TYPE_CHECKING:
    from ntgdsl.io.live import LiveServer
    from ntgdsl.io.mcap_.messages import Channel
    from ntgdsl.io.solve_file import FileResult


class Mode(StrEnum):
    """``--mode``: how a mission is planned (``[solver] mode``)."""

    centralized = "centralized"
    distributed = "distributed"


def solve(
    files: Annotated[
        list[Path], typer.Argument(help="Mission TOML files, or the names of bundled examples (see `ntg examples`).")
    ],
    backend: Annotated[
        str | None, typer.Option("--backend", "-b", help="QP backend (see `ntg backends`); default: the mission's.")
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print JSON Lines (one object per mission) instead of tables.")
    ] = False,
    log_out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="Where MCAP logs go: a directory (default logs/), or a file ending in .mcap (one mission only).",
        ),
    ] = None,
    no_log: Annotated[bool, typer.Option("--no-log", help="Write no MCAP log.")] = False,
    rate: Annotated[float, typer.Option("--rate", help="Sample rate of robot states in the log [Hz].")] = 10.0,
    with_layout: Annotated[
        bool,
        typer.Option(
            "--layout",
            help="Also write each log's Foxglove/Lichtblick layout "
            "next to it: <log stem>.layout.json (see `ntg layout`).",
        ),
    ] = False,
    mode: Annotated[
        Mode | None,
        typer.Option(
            "--mode",
            help="centralized: one NLP over every robot; distributed: "
            "one NTG module per robot and a coordinator (rounds), each round's "
            "modules on --jobs / --scheduler (the files one after another); "
            "default: the mission's [solver] mode.",
            case_sensitive=False,
        ),
    ] = None,
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
    live: LiveOption = None,
    host: HostOption = DEFAULT_HOST,
    speed: SpeedOption = None,
    linger: LingerOption = None,
) -> None:
    """Plan each mission; print its schedule, cost and status; write logs/<mission file stem>.mcap for each.

    Logs are written for non-converged plans too (their status is in /plan). Open them in Foxglove or Lichtblick with
    the layout of `ntg layout`.
    With --jobs or --scheduler the missions are solved in parallel; results still come in input order.
    With --live (one mission), each SQP iteration is streamed to a live view as it ends (/solver/iterations, and the
    iterate's paths on /scene), then the written log is played once at --speed.
    """
    _check_backend(backend)
    files = [mission_file(f) for f in files]
    if with_layout and no_log:
        error("--layout is written next to the log; drop --no-log")
        raise typer.Exit(EXIT_BAD_INPUT)
    speed, linger = check_live_options(live, speed, linger)
    channels = [] if live is None else _live_channels(files, jobs, scheduler, no_log)
    targets = {} if no_log else _log_targets(files, log_out, rate)
    run = _SolveRun(files, backend, targets, rate, as_json, with_layout, mode, jobs, scheduler)
    with ctrl_c_exits("solve"), live_view(live, host, channels) as server:
        code = _solve_and_show(run, server, bool(channels), speed, linger)
    raise typer.Exit(code)


@dataclass(frozen=True)
class _SolveRun:
    """What ``ntg solve`` was asked for, its options checked (see :func:`solve`); ``targets``: the log file of each
    mission file (none with ``--no-log``)."""

    files: list[Path]
    backend: str | None
    targets: dict[Path, Path]
    rate: float
    as_json: bool
    with_layout: bool
    mode: Mode | None
    jobs: int | None
    scheduler: str | None


def _check_backend(backend: str | None) -> None:
    """Exits 2 when ``--backend`` is not the name of a backend in form
    (:func:`ntgdsl.sqp.backends.known_backend_syntax`)."""
    if backend is not None:
        from ntgdsl.sqp.backends import known_backend_syntax

        if bad := known_backend_syntax(backend):
            error(f"--backend: {bad}")
            raise typer.Exit(EXIT_BAD_INPUT)


def _live_channels(files: list[Path], jobs: int | None, scheduler: str | None, no_log: bool) -> list[Channel]:
    """With ``--live``: the channels of the one mission's log, advertised from the start (none when the mission
    cannot be loaded: the solve reports why, without waiting for a viewer); exits 2 for several missions or with
    ``--jobs``, ``--scheduler`` or ``--no-log``."""
    if len(files) != 1:
        error(f"--live streams one mission, but {len(files)} were given")
        raise typer.Exit(EXIT_BAD_INPUT)
    for flag, given in (("--jobs", jobs is not None), ("--scheduler", scheduler is not None), ("--no-log", no_log)):
        if given:
            error(f"--live solves in this process and plays the log it writes: drop {flag}")
            raise typer.Exit(EXIT_BAD_INPUT)
    from ntgdsl.io.mcap_.messages import solve_channels
    from ntgdsl.mission import load_mission

    try:  # the log's channels, advertised from the start
        return solve_channels(load_mission(files[0]))
    except (MissionError, OSError):
        return []  # reported by the solve below, without waiting for a viewer


def _log_targets(files: list[Path], log_out: Path | None, rate: float) -> dict[Path, Path]:
    """The log file of each mission file; exits 2 on a bad --out or --rate."""
    if not (math.isfinite(rate) and rate > 0):
        error(f"--rate must be a positive number [Hz], got {rate:g}")
        raise typer.Exit(EXIT_BAD_INPUT)
    if log_out is not None and log_out.suffix.lower() == ".mcap":
        if len(files) != 1:
            error(f"--out {log_out} names one file but {len(files)} missions were given; pass a directory instead")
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
            error(
                f"{f} and {seen[f.stem]} would both log to {directory / (f.stem + '.mcap')}; "
                "solve them separately with --out"
            )
            raise typer.Exit(EXIT_BAD_INPUT)
        seen[f.stem] = f
        targets[f] = directory / f"{f.stem}.mcap"
    return targets


def _solve_and_show(run: _SolveRun, server: LiveServer | None, streamed: bool, speed: float, linger: float) -> int:
    """Solve the files, print each result as it comes; with a live view (``server``, the mission's channels
    ``streamed``), stream the SQP iterations and then play the written log at ``speed``, up ``linger`` [s] more.
    Returns the worst exit code."""
    from ntgdsl.batch.tasks import Serial
    from ntgdsl.distributed.runners import ExecutorRunner

    on_iterate = None
    logs: list[str | None] = []
    if server is not None and streamed:
        from ntgdsl.io.live import iteration_view

        on_iterate = waits_for_a_viewer(server, iteration_view(server))

    def show(r: FileResult) -> None:
        _print_result(r, run.as_json)
        logs.append(r.record.get("log"))
        if r.status == "interrupted":  # Ctrl-C or SIGTERM in the SQP: its last iterate is logged; the rest is not run
            where = f"; the last iterate is logged in {r.record['log']}" if r.record.get("log") else ""
            err.print(f"interrupted: solve stopped{where}", highlight=False, markup=False)
            raise typer.Exit(EXIT_INTERRUPTED)

    # distributed: the executor runs each round's modules, the files go one after another in this process
    modules = run.mode is Mode.distributed and (run.jobs is not None or run.scheduler is not None)
    with executor_for(run.jobs, run.scheduler) as executor:
        code = solve_files(
            run.files,
            run.backend,
            run.targets,
            run.rate,
            Serial() if modules else executor,
            show,
            quiet=run.as_json,
            with_layout=run.with_layout,
            on_iterate=on_iterate,
            mode=None if run.mode is None else run.mode.value,
            runner=ExecutorRunner(executor) if modules else None,
        )
    if server is not None and on_iterate is not None and logs and logs[0]:  # on_iterate: a server is there
        play(server, Path(logs[0]), speed, linger, skip=["/solver/iterations"])  # those went live already
    return code


def _print_result(r: FileResult, as_json: bool) -> None:
    """One file's result (:class:`ntgdsl.io.solve_file.FileResult`): its errors on stderr, then its JSON line, or its
    plan table, log, layout and (not converged) the violated constraints."""
    d = r.record
    error(r.error)
    if as_json:
        print_json(d)
        return
    if "robots" not in d:  # invalid or error: the message is all there is
        return
    out.print(plan_table(d, f"{r.file}: {d['mission']}"))
    if d.get("log"):
        out.print(f"log: {d['log']}", highlight=False, markup=False)
    if d.get("layout"):
        out.print(f"layout: {d['layout']}", highlight=False, markup=False)
    if not r.converged:
        err.print(f"{r.file}: {d['message']}", style="red", highlight=False, markup=False)
        for line in d.get("violations", [])[:10]:
            err.print(f"  violated: {line}", highlight=False, markup=False)
