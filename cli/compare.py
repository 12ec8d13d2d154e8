"""``ntg compare``: solve missions with several QP backends, repeatedly, and write a comparison report.

The library does the work (:mod:`ntgdsl.report`); this module parses, checks the input before
anything is solved, shows progress on stderr and prints the summary.

Exit codes: 0 the report was written (failed backends are results, not errors), 2 bad input or
usage, 130 interrupted (a partial report is written).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table

from ntgdsl.errors import MissionError, TemporalInconsistency

from .batch import JobsOption, SchedulerOption, TaskBar, executor_for
from .console import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, err, error, out

if TYPE_CHECKING:
    from ntgdsl.mission import Mission
    from ntgdsl.report import Run, Summary


def parse_backends(text: str | None) -> list[str]:
    """Comma-separated backend names, stripped, duplicates dropped; None means every installed backend.

    Raises
    ------
    typer.BadParameter
        The list is empty.
    """
    if text is None:
        from ntgdsl.sqp.backends import available_backends

        return available_backends()
    names = list(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise typer.BadParameter(
            f"no backend named in {text!r}; e.g. --backends piqp,osqp (see `ntg backends`)", param_hint="--backends"
        )
    return names


def compare(
    files: Annotated[list[Path], typer.Argument(help="Mission TOML files.", show_default=False)],
    backends: Annotated[
        str | None,
        typer.Option(
            "--backends",
            "-b",
            help="Comma-separated QP backends, e.g. piqp,osqp,qpsolvers:clarabel,cvxpy "
            "(see `ntg backends`); default: every installed backend. Unknown names become failed rows.",
            show_default=False,
        ),
    ] = None,
    repeats: Annotated[int, typer.Option("--repeats", "-n", min=1, help="Solves per mission and backend.")] = 3,
    output: Annotated[
        Path | None,
        typer.Option(
            "--output", "-o", help="Report directory; default: logs/compare-<YYYYMMDD-HHMMSS>/.", show_default=False
        ),
    ] = None,
    time_limit: Annotated[
        float,
        typer.Option("--time-limit", help="Limit per solve [s]; a failed run counts as this in the runtime mean."),
    ] = 60.0,
    isolate: Annotated[
        bool,
        typer.Option(
            "--isolate/--in-process",
            help="Solve in a worker process that is killed "
            "when a solve overruns its time limit by far (1.5 x + 5 s), or in this "
            "process (no hard stop).",
        ),
    ] = True,
    modes: Annotated[
        str,
        typer.Option(
            "--modes",
            help="Comma-separated planning modes: centralized, distributed (one NTG module per robot); each "
            "backend in each mode is a column of its own, e.g. 'piqp (distributed)'.",
        ),
    ] = "centralized",
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Compare QP backends: solve each mission with each backend N times; write report.md, results.csv, results.json
    and figures.

    Per mission and backend: status, SQP and QP iterations, median wall time and spread, time
    split, cost and gap to the best cost, the independent checker's max violation. Per backend:
    success rate and the shifted geometric mean of runtimes (qpbenchmark's definition).

    With --jobs N or --scheduler, N solves run at once, one per worker process (the report says so: parallel solves on
    one machine perturb each other's timings).
    """
    opts = _options(files, backends, repeats, output, time_limit, isolate, modes, jobs, scheduler)
    missions = _load_missions(files)
    _warn_unknown_backends(opts.backends)
    from ntgdsl.report import environment, write_report

    env = environment()  # date and source revision as the runs start
    ran = _run(missions, opts)
    settings = _settings(opts, ran)
    if not ran.runs:
        error("interrupted before any run finished; no report written")
        raise typer.Exit(EXIT_INTERRUPTED)
    try:
        files_written, summary = write_report(ran.runs, opts.directory, settings, missions, env)
    except OSError as e:
        error(f"{opts.directory}: cannot write the report: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    out.print(_summary_table(summary, len(missions), repeats, time_limit))
    out.print(f"report: {files_written.markdown}  ({ran.elapsed:.1f} s)", highlight=False, markup=False)
    raise typer.Exit(EXIT_INTERRUPTED if ran.interrupted else EXIT_OK)


@dataclass(frozen=True)
class _Options:
    """The options of ``ntg compare``, checked: mission files, backends and modes named (duplicates dropped), solves
    per cell, time limit [s], report directory, worker process or this one, workers."""

    files: list[Path]
    backends: list[str]
    modes: list[str]
    repeats: int
    time_limit: float
    directory: Path
    isolate: bool
    jobs: int | None
    scheduler: str | None


def _options(
    files: list[Path],
    backends: str | None,
    repeats: int,
    output: Path | None,
    time_limit: float,
    isolate: bool,
    modes: str,
    jobs: int | None,
    scheduler: str | None,
) -> _Options:
    """The checked options (see :func:`compare`); exits 2 on a bad --time-limit, --modes or --output, or
    --in-process with --jobs N or --scheduler (an empty --backends is typer's usage error)."""
    if not (math.isfinite(time_limit) and time_limit > 0):
        error(f"--time-limit must be a positive number of seconds, got {time_limit:g}")
        raise typer.Exit(EXIT_BAD_INPUT)
    if not isolate and (jobs is not None and jobs > 1 or scheduler is not None):
        error("--in-process solves in this process, one at a time: it cannot go with --jobs N or --scheduler")
        raise typer.Exit(EXIT_BAD_INPUT)
    names = parse_backends(backends)
    mode_names = list(dict.fromkeys(x.strip() for x in modes.split(",") if x.strip()))
    bad_modes = [x for x in mode_names if x not in ("centralized", "distributed")]
    if bad_modes or not mode_names:
        error(
            f"--modes: unknown mode {', '.join(map(repr, bad_modes)) or repr(modes)} (modes: centralized, distributed)"
        )
        raise typer.Exit(EXIT_BAD_INPUT)
    directory = output if output is not None else Path("logs") / f"compare-{datetime.now():%Y%m%d-%H%M%S}"
    if directory.exists() and not directory.is_dir():
        error(f"--output {directory} is a file; give a directory")
        raise typer.Exit(EXIT_BAD_INPUT)
    return _Options(files, names, mode_names, repeats, time_limit, directory, isolate, jobs, scheduler)


def _load_missions(files: list[Path]) -> list[Mission]:
    """Every mission, valid and temporally consistent, before minutes of solving; exits 2 (each problem said) if
    one is not."""
    from ntgdsl.mission import load_mission
    from ntgdsl.temporal.network import check_temporal

    missions, bad = [], False
    for f in files:
        try:
            m = load_mission(f)
            check_temporal(m)
        except (MissionError, TemporalInconsistency) as e:
            error(str(e))
            bad = True
            continue
        missions.append(m)
    if bad:
        raise typer.Exit(EXIT_BAD_INPUT)
    return missions


def _warn_unknown_backends(names: list[str]) -> None:
    """A warning for each backend name not in a known form: its runs are reported as ``unknown_backend``."""
    from ntgdsl.sqp.backends import known_backend_syntax

    for n in names:
        msg = known_backend_syntax(n)
        if msg:
            err.print(
                f"warning: {msg}; it is reported as unknown_backend", style="yellow", highlight=False, markup=False
            )


@dataclass(frozen=True)
class _Ran:
    """The runs of a comparison (those finished, when ``interrupted`` by Ctrl+C), its wall time [s], and how many
    solves ran at once where."""

    runs: list[Run]
    interrupted: bool
    elapsed: float
    parallel: int
    where: str


def _run(missions: list[Mission], opts: _Options) -> _Ran:
    """Solve every (mission, backend, mode, repeat), with a progress bar on stderr; Ctrl+C stops it with the runs
    so far."""
    from ntgdsl.report import run_comparison

    total = len(missions) * len(opts.backends) * len(opts.modes) * opts.repeats
    t0 = time.perf_counter()
    interrupted = False
    with (
        executor_for(opts.jobs, opts.scheduler, exclusive=True, isolate=opts.isolate) as executor,
        TaskBar("compare", total, enabled=True, console=err) as bar,
    ):
        parallel, where = executor.slots, executor.description

        def progress(run: Run | None, what: str) -> None:
            if run is None:  # what: "mission / backend #k", maybe with " (attempt 2)"
                bar.started(what.split(" (attempt ")[0], what)
            else:
                bar.finished(
                    f"{run.mission} / {run.backend} #{run.repeat}",
                    ""
                    if run.success or run.skipped
                    else f"  {run.mission} / {run.backend} #{run.repeat}: {run.status}",
                )

        try:
            runs = run_comparison(
                missions,
                opts.backends,
                opts.repeats,
                opts.time_limit,
                executor=executor,
                progress=progress,
                modes=opts.modes,
            )
        except KeyboardInterrupt as e:
            runs = getattr(e, "runs", [])
            interrupted = True
    return _Ran(runs, interrupted, time.perf_counter() - t0, parallel, where)


def _settings(opts: _Options, ran: _Ran) -> dict[str, Any]:
    """The report header's settings (see :func:`ntgdsl.report.write_report`)."""
    from ntgdsl.report import HARD_LIMIT_FACTOR, HARD_LIMIT_GRACE, command_line
    from ntgdsl.report.runner import column

    return {
        "command": command_line(
            opts.files,
            opts.backends,
            opts.repeats,
            opts.time_limit,
            opts.directory,
            opts.isolate,
            opts.jobs,
            opts.scheduler,
            opts.modes,
        ),
        "files": [str(f) for f in opts.files],
        "backends": [column(b, m) for b in opts.backends for m in opts.modes],
        "repeats": opts.repeats,
        "time_limit": opts.time_limit,
        "hard_limit": HARD_LIMIT_FACTOR * opts.time_limit + HARD_LIMIT_GRACE,
        "isolate": opts.isolate,
        "elapsed": ran.elapsed,
        "interrupted": ran.interrupted,
        "parallel": ran.parallel,
        "executor": ran.where,
        "hard_stop": "drop" if opts.scheduler is not None else "kill" if opts.isolate else None,
        "jobs": opts.jobs,
        "scheduler": opts.scheduler,
    }


def _summary_table(summary: Summary, missions: int, repeats: int, time_limit: float) -> Table:
    """A row per backend, fastest first: success rate, missions solved, shifted geometric mean [ms] and relative."""
    table = Table(
        title=f"backends over {missions} mission(s), {repeats} repeat(s), time limit {time_limit:g} s",
        title_justify="left",
    )
    for col in ("backend", "success", "missions solved", "shifted geo. mean [ms]", "relative"):
        table.add_column(escape(col), justify="left" if col == "backend" else "right")
    for b in sorted(summary.backends, key=lambda b: (b.sgm_normalised, b.backend)):
        style = "green" if b.successes == b.runs else "red"
        table.add_row(
            escape(b.backend),
            f"[{style}]{b.success_rate:.0%}[/{style}] ({b.successes}/{b.runs})",
            f"{b.missions_solved}/{b.missions}",
            f"{b.sgm_ms:.1f}",
            f"{b.sgm_normalised:.2f}",
        )
    return table
