"""``ntg sweep``: copies of one mission with targets and starts moved and/or the scene rotated, each solved
and verified; a report of how the iterations, the cost and the time spread, and which seeds failed.

The library does the work (:mod:`ntgdsl.sweep`, :mod:`ntgdsl.variants`, :mod:`ntgdsl.report.sweep_files`);
this module parses, shows progress on stderr and prints the summary.

Exit codes: 0 every copy converged and verified, 1 some did not (the report lists them with their
seeds), 2 bad input or usage, 130 interrupted (a partial report is written).
"""

from __future__ import annotations

import math
import shlex
import statistics
import time
from datetime import datetime
from pathlib import Path
from typing import Annotated, Optional

import typer

from cli.batch import JobsOption, SchedulerOption, TaskBar, executor_for
from cli.console import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_NO_SOLUTION, EXIT_OK, err, error, out


def _command(file: Path, variants: int | None, seed: int | None, shift: float, rotate: bool, backend: str | None,
             jobs: int | None, scheduler: str | None, directory: Path, only: int | None) -> str:
    parts = ["ntg", "sweep", str(file)]
    if variants is not None and seed is not None:
        parts += ["--variants", str(variants), "--seed", str(seed)]
    if shift:
        parts += ["--shift", f"{shift:g}"]
    if rotate:
        parts.append("--rotate")
    if backend:
        parts += ["--backend", backend]
    if jobs is not None:
        parts += ["--jobs", str(jobs)]
    if scheduler is not None:
        parts += ["--scheduler", scheduler]
    parts += ["-o", str(directory)]
    if only is not None:
        parts += ["--only", str(only)]
    return " ".join(shlex.quote(p) for p in parts)


def sweep(
    file: Annotated[Path, typer.Argument(help="Mission TOML file.", show_default=False)],
    variants: Annotated[int, typer.Option("--variants", "-n", min=1, help="Copies to solve.")] = 20,
    seed: Annotated[int, typer.Option("--seed", "-s", help="Seed of the first copy; copy k has seed SEED + k.")] = 0,
    shift: Annotated[float, typer.Option("--shift", help="Move every target and start by up to this much along "
                                         "each axis [m] (uniform, seeded).")] = 0.0,
    rotate: Annotated[bool, typer.Option("--rotate", help="Rotate the whole scene about the centre of its targets "
                                         "by a seeded angle in [0, 360) degrees.")] = False,
    only: Annotated[Optional[int], typer.Option("--only", metavar="SEED", help="Solve only the copy of this seed "
                                                "(e.g. a failure from a report); --variants and --seed are ignored.",
                                                show_default=False)] = None,
    backend: Annotated[Optional[str], typer.Option("--backend", "-b", help="QP backend; default: the mission's.",
                                                   show_default=False)] = None,
    output: Annotated[Optional[Path], typer.Option("--output", "-o", help="Report directory; default: "
                                                   "logs/sweep-<YYYYMMDD-HHMMSS>/.", show_default=False)] = None,
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Solve seeded copies of a mission (targets and starts moved, scene rotated) and verify each; write report.md, results.csv, results.json and figures.

    The figures: SQP iterations, the cost per copy, the slowest copies. Failed copies are listed with their seeds and the command that solves one again alone (--only SEED).
    """
    from ntgdsl.backends import known_backend_syntax
    from ntgdsl.errors import MissionError, TemporalInconsistency
    from ntgdsl.mission import load_mission
    from ntgdsl.report.provenance import environment
    from ntgdsl.report.sweep_files import write_sweep_report
    from ntgdsl.sweep import run_sweep, seeds
    from ntgdsl.temporal import check_temporal

    if not (math.isfinite(shift) and shift >= 0):
        error(f"--shift must be a number of metres >= 0, got {shift:g}")
        raise typer.Exit(EXIT_BAD_INPUT)
    if shift == 0 and not rotate:
        error("nothing varies: give --shift M (metres) and/or --rotate")
        raise typer.Exit(EXIT_BAD_INPUT)
    if backend is not None and (bad := known_backend_syntax(backend)):
        error(f"--backend: {bad}")
        raise typer.Exit(EXIT_BAD_INPUT)
    directory = output if output is not None else Path("logs") / f"sweep-{datetime.now():%Y%m%d-%H%M%S}"
    if directory.exists() and not directory.is_dir():
        error(f"--output {directory} is a file; give a directory")
        raise typer.Exit(EXIT_BAD_INPUT)
    try:
        base = load_mission(file)
        check_temporal(base)
    except (MissionError, TemporalInconsistency) as e:
        error(str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None

    seed_list = [only] if only is not None else seeds(seed, variants)
    env = environment()
    t0 = time.perf_counter()
    runs, interrupted = [], False
    with executor_for(jobs, scheduler) as executor, \
            TaskBar("sweep", len(seed_list), enabled=err.is_terminal, console=err) as bar:
        parallel, where = executor.slots, executor.description

        def done(run) -> None:
            runs.append(run)
            bar.finished(run.seed, "" if run.success else f"  seed {run.seed}: {run.status}")

        try:
            runs = run_sweep(base, seed_list, shift, rotate, backend, executor,
                             on_start=lambda s, k: bar.started(s, f"seed {s}", k), on_done=done)
        except KeyboardInterrupt:
            interrupted = True
            runs = sorted(runs, key=lambda r: seed_list.index(r.seed))
    elapsed = time.perf_counter() - t0
    command = _command(file, variants, seed, shift, rotate, backend, jobs, scheduler, directory, only)
    rerun = _command(file, None, None, shift, rotate, backend, None, None, directory / "rerun", None)
    settings = {
        "command": command, "rerun": rerun, "mission": str(file), "mission_name": base.name,
        "seeds_text": (f"{only} (--only)" if only is not None else f"{seed_list[0]}–{seed_list[-1]}"),
        "seeds": seed_list, "shift": shift, "rotate": rotate, "backend": backend, "parallel": parallel,
        "executor": where, "elapsed": elapsed, "interrupted": interrupted,
    }
    if not runs:
        error("interrupted before any copy was solved; no report written")
        raise typer.Exit(EXIT_INTERRUPTED)
    try:
        written = write_sweep_report(runs, directory, settings, env)
    except OSError as e:
        error(f"{directory}: cannot write the report: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    ok = [r for r in runs if r.success]
    its = [r.iterations for r in ok]
    summary = f"{base.name}: {len(ok)}/{len(runs)} copies converged and verified"
    if its:
        summary += (f"; SQP iterations {min(its)}–{max(its)} (median {statistics.median(its):g}); "
                    f"solve time median {statistics.median(r.solve_time for r in ok) * 1e3:.0f} ms")
    out.print(summary, highlight=False, markup=False)
    for r in runs:
        if not r.success:
            out.print(f"  failed: seed {r.seed}: {r.status} (re-run: {rerun} --only {r.seed})", highlight=False,
                      markup=False)
    out.print(f"report: {written.markdown}  ({elapsed:.1f} s)", highlight=False, markup=False)
    raise typer.Exit(EXIT_INTERRUPTED if interrupted else EXIT_OK if len(ok) == len(runs) else EXIT_NO_SOLUTION)
