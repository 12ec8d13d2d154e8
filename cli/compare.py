"""``ntg compare``: solve missions with several QP backends, repeatedly, and write a comparison report.

The library does the work (:mod:`ntgdsl.report`); this module parses, checks the input before
anything is solved, shows progress on stderr and prints the summary.

Exit codes: 0 the report was written (failed backends are results, not errors), 2 bad input or
usage, 130 interrupted (a partial report is written).
"""

from __future__ import annotations

import math
import time
from datetime import datetime
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.markup import escape
from rich.table import Table

from cli.batch import JobsOption, SchedulerOption, TaskBar, executor_for
from cli.console import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, err, error, out
from ntgdsl.errors import MissionError, TemporalInconsistency


def parse_backends(text: str | None) -> list[str]:
    """Comma-separated backend names, stripped, duplicates dropped; None means every installed backend.

    Raises
    ------
    typer.BadParameter
        The list is empty.
    """
    if text is None:
        from ntgdsl.backends import available_backends

        return available_backends()
    names = list(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise typer.BadParameter(f"no backend named in {text!r}; e.g. --backends piqp,osqp (see `ntg backends`)",
                                 param_hint="--backends")
    return names


def compare(
    files: Annotated[list[Path], typer.Argument(help="Mission TOML files.", show_default=False)],
    backends: Annotated[Optional[str], typer.Option(
        "--backends", "-b", help="Comma-separated QP backends, e.g. piqp,osqp,qpsolvers:clarabel,cvxpy "
        "(see `ntg backends`); default: every installed backend. Unknown names become failed rows.",
        show_default=False)] = None,
    repeats: Annotated[int, typer.Option("--repeats", "-n", min=1, help="Solves per mission and backend.")] = 3,
    output: Annotated[Optional[Path], typer.Option(
        "--output", "-o", help="Report directory; default: logs/compare-<YYYYMMDD-HHMMSS>/.",
        show_default=False)] = None,
    time_limit: Annotated[float, typer.Option("--time-limit", help="Limit per solve [s]; a failed run counts as "
                                              "this in the runtime mean.")] = 60.0,
    isolate: Annotated[bool, typer.Option("--isolate/--in-process", help="Solve in a worker process that is killed "
                                          "when a solve overruns its time limit by far (1.5 x + 5 s), or in this "
                                          "process (no hard stop).")] = True,
    modes: Annotated[str, typer.Option(
        "--modes", help="Comma-separated planning modes: centralized, distributed (one NTG module per robot); each "
        "backend in each mode is a column of its own, e.g. 'piqp (distributed)'.")] = "centralized",
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Compare QP backends: solve each mission with each backend N times; write report.md, results.csv, results.json and figures.

    Per mission and backend: status, SQP and QP iterations, median wall time and spread, time
    split, cost and gap to the best cost, the independent checker's max violation. Per backend:
    success rate and the shifted geometric mean of runtimes (qpbenchmark's definition).

    With --jobs N or --scheduler, N solves run at once, one per worker process (the report says so: parallel solves on one machine perturb each other's timings).
    """
    from ntgdsl.backends import known_backend_syntax
    from ntgdsl.mission import load_mission
    from ntgdsl.report.runner import column
    from ntgdsl.report import (
        HARD_LIMIT_FACTOR,
        HARD_LIMIT_GRACE,
        command_line,
        environment,
        run_comparison,
        write_report,
    )
    from ntgdsl.temporal import check_temporal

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
        error(f"--modes: unknown mode {', '.join(map(repr, bad_modes)) or repr(modes)} (modes: centralized, distributed)")
        raise typer.Exit(EXIT_BAD_INPUT)
    directory = output if output is not None else Path("logs") / f"compare-{datetime.now():%Y%m%d-%H%M%S}"
    if directory.exists() and not directory.is_dir():
        error(f"--output {directory} is a file; give a directory")
        raise typer.Exit(EXIT_BAD_INPUT)

    # every mission valid and temporally consistent before minutes of solving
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
    for n in names:
        msg = known_backend_syntax(n)
        if msg:
            err.print(f"warning: {msg}; it is reported as unknown_backend", style="yellow", highlight=False,
                      markup=False)

    total = len(missions) * len(names) * len(mode_names) * repeats
    env = environment()  # date and source revision as the runs start
    t0 = time.perf_counter()
    interrupted = False
    with executor_for(jobs, scheduler, exclusive=True, isolate=isolate) as executor, \
            TaskBar("compare", total, enabled=True, console=err) as bar:
        parallel, where = executor.slots, executor.description

        def progress(run, what: str) -> None:
            if run is None:  # what: "mission / backend #k", maybe with " (attempt 2)"
                bar.started(what.split(" (attempt ")[0], what)
            else:
                bar.finished(f"{run.mission} / {run.backend} #{run.repeat}", "" if run.success or run.skipped else
                             f"  {run.mission} / {run.backend} #{run.repeat}: {run.status}")

        try:
            runs = run_comparison(missions, names, repeats, time_limit, executor=executor, progress=progress,
                                  modes=mode_names)
        except KeyboardInterrupt as e:
            runs = getattr(e, "runs", [])
            interrupted = True
    elapsed = time.perf_counter() - t0
    settings = {
        "command": command_line(files, names, repeats, time_limit, directory, isolate, jobs, scheduler, mode_names),
        "files": [str(f) for f in files], "backends": [column(b, m) for b in names for m in mode_names], "repeats": repeats, "time_limit": time_limit,
        "hard_limit": HARD_LIMIT_FACTOR * time_limit + HARD_LIMIT_GRACE, "isolate": isolate,
        "elapsed": elapsed, "interrupted": interrupted, "parallel": parallel, "executor": where,
        "hard_stop": "drop" if scheduler is not None else "kill" if isolate else None, "jobs": jobs,
        "scheduler": scheduler,
    }
    if not runs:
        error("interrupted before any run finished; no report written")
        raise typer.Exit(EXIT_INTERRUPTED)
    try:
        files_written, summary = write_report(runs, directory, settings, missions, env)
    except OSError as e:
        error(f"{directory}: cannot write the report: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None

    table = Table(title=f"backends over {len(missions)} mission(s), {repeats} repeat(s), time limit {time_limit:g} s",
                  title_justify="left")
    for col in ("backend", "success", "missions solved", "shifted geo. mean [ms]", "relative"):
        table.add_column(escape(col), justify="left" if col == "backend" else "right")
    for b in sorted(summary.backends, key=lambda b: (b.sgm_normalised, b.backend)):
        style = "green" if b.successes == b.runs else "red"
        table.add_row(escape(b.backend), f"[{style}]{b.success_rate:.0%}[/{style}] ({b.successes}/{b.runs})",
                      f"{b.missions_solved}/{b.missions}", f"{b.sgm_ms:.1f}", f"{b.sgm_normalised:.2f}")
    out.print(table)
    out.print(f"report: {files_written.markdown}  ({elapsed:.1f} s)", highlight=False, markup=False)
    raise typer.Exit(EXIT_INTERRUPTED if interrupted else EXIT_OK)
