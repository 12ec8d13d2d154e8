"""``ntg sweep``: copies of one mission with targets and starts moved and/or the scene rotated, each solved
and verified; a report of how the iterations, the cost and the time spread, and which seeds failed.

The library does the work (:mod:`ntgdsl.report.sweep`, :mod:`ntgdsl.mission.variants`,
:mod:`ntgdsl.report.sweep_files`);
this module parses, shows progress on stderr and prints the summary.

Exit codes: 0 every copy converged and verified, 1 some did not (the report lists them with their
seeds), 2 bad input or usage, 130 interrupted (a partial report is written).
"""

from __future__ import annotations

import math
import shlex
import statistics
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from ntgdsl.errors import MissionError, TemporalInconsistency

from .batch import JobsOption, SchedulerOption, TaskBar, executor_for
from .console import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_NO_SOLUTION, EXIT_OK, err, error, out

if TYPE_CHECKING:
    from ntgdsl.mission import Mission
    from ntgdsl.report.sweep import VariantRun


def _command(
    file: Path,
    variants: int | None,
    seed: int | None,
    shift: float,
    rotate: bool,
    backend: str | None,
    jobs: int | None,
    scheduler: str | None,
    directory: Path,
    only: int | None,
) -> str:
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
    shift: Annotated[
        float,
        typer.Option(
            "--shift", help="Move every target and start by up to this much along each axis [m] (uniform, seeded)."
        ),
    ] = 0.0,
    rotate: Annotated[
        bool,
        typer.Option(
            "--rotate",
            help="Rotate the whole scene about the centre of its targets by a seeded angle in [0, 360) degrees.",
        ),
    ] = False,
    only: Annotated[
        int | None,
        typer.Option(
            "--only",
            metavar="SEED",
            help="Solve only the copy of this seed (e.g. a failure from a report); --variants and --seed are ignored.",
            show_default=False,
        ),
    ] = None,
    backend: Annotated[
        str | None, typer.Option("--backend", "-b", help="QP backend; default: the mission's.", show_default=False)
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option(
            "--output", "-o", help="Report directory; default: logs/sweep-<YYYYMMDD-HHMMSS>/.", show_default=False
        ),
    ] = None,
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Solve seeded copies of a mission (targets and starts moved, scene rotated) and verify each; write report.md,
    results.csv, results.json and figures.

    The figures: SQP iterations, the cost per copy, the slowest copies. Failed copies are listed with their seeds and
    the command that solves one again alone (--only SEED).
    """
    from ntgdsl.report.provenance import environment
    from ntgdsl.report.sweep import seeds

    directory = output if output is not None else Path("logs") / f"sweep-{datetime.now():%Y%m%d-%H%M%S}"
    base = _checked(file, shift, rotate, backend, directory)
    seed_list = [only] if only is not None else seeds(seed, variants)
    env = environment()
    ran = _run(base, seed_list, shift, rotate, backend, jobs, scheduler)
    command = _command(file, variants, seed, shift, rotate, backend, jobs, scheduler, directory, only)
    rerun = _command(file, None, None, shift, rotate, backend, None, None, directory / "rerun", None)
    settings = {
        "command": command,
        "rerun": rerun,
        "mission": str(file),
        "mission_name": base.name,
        "seeds_text": (f"{only} (--only)" if only is not None else f"{seed_list[0]}–{seed_list[-1]}"),
        "seeds": seed_list,
        "shift": shift,
        "rotate": rotate,
        "backend": backend,
        "parallel": ran.parallel,
        "executor": ran.where,
        "elapsed": ran.elapsed,
        "interrupted": ran.interrupted,
    }
    if not ran.runs:
        error("interrupted before any copy was solved; no report written")
        raise typer.Exit(EXIT_INTERRUPTED)
    written = _write_report(ran.runs, directory, settings, env)
    ok = _print_summary(base.name, ran.runs, rerun)
    out.print(f"report: {written}  ({ran.elapsed:.1f} s)", highlight=False, markup=False)
    raise typer.Exit(EXIT_INTERRUPTED if ran.interrupted else EXIT_OK if ok else EXIT_NO_SOLUTION)


def _checked(file: Path, shift: float, rotate: bool, backend: str | None, directory: Path) -> Mission:
    """The mission, valid and temporally consistent; exits 2 on a bad --shift, nothing to vary, a bad --backend,
    a report ``directory`` that is a file, or a mission that cannot be planned."""
    from ntgdsl.mission import load_mission
    from ntgdsl.sqp.backends import known_backend_syntax
    from ntgdsl.temporal.network import check_temporal

    if not (math.isfinite(shift) and shift >= 0):
        error(f"--shift must be a number of metres >= 0, got {shift:g}")
        raise typer.Exit(EXIT_BAD_INPUT)
    if shift == 0 and not rotate:
        error("nothing varies: give --shift M (metres) and/or --rotate")
        raise typer.Exit(EXIT_BAD_INPUT)
    if backend is not None and (bad := known_backend_syntax(backend)):
        error(f"--backend: {bad}")
        raise typer.Exit(EXIT_BAD_INPUT)
    if directory.exists() and not directory.is_dir():
        error(f"--output {directory} is a file; give a directory")
        raise typer.Exit(EXIT_BAD_INPUT)
    try:
        base = load_mission(file)
        check_temporal(base)
    except (MissionError, TemporalInconsistency) as e:
        error(str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    return base


@dataclass(frozen=True)
class _Ran:
    """The copies solved (those finished, in seed order, when ``interrupted`` by Ctrl+C), the sweep's wall time
    [s], and how many solves ran at once where."""

    runs: list[VariantRun]
    interrupted: bool
    elapsed: float
    parallel: int
    where: str


def _run(
    base: Mission,
    seed_list: list[int],
    shift: float,
    rotate: bool,
    backend: str | None,
    jobs: int | None,
    scheduler: str | None,
) -> _Ran:
    """Solve and verify the copy of each seed (moved by up to ``shift`` [m], rotated), with a progress bar on a
    terminal's stderr; Ctrl+C stops it with the copies so far."""
    from ntgdsl.report.sweep import run_sweep

    t0 = time.perf_counter()
    runs: list[VariantRun] = []
    interrupted = False
    with (
        executor_for(jobs, scheduler) as executor,
        TaskBar("sweep", len(seed_list), enabled=err.is_terminal, console=err) as bar,
    ):
        parallel, where = executor.slots, executor.description

        def done(run: VariantRun) -> None:
            runs.append(run)
            bar.finished(run.seed, "" if run.success else f"  seed {run.seed}: {run.status}")

        try:
            runs = run_sweep(
                base,
                seed_list,
                shift,
                rotate,
                backend,
                executor,
                on_start=lambda s, k: bar.started(s, f"seed {s}", k),
                on_done=done,
            )
        except KeyboardInterrupt:
            interrupted = True
            runs = sorted(runs, key=lambda r: seed_list.index(r.seed))
    return _Ran(runs, interrupted, time.perf_counter() - t0, parallel, where)


def _write_report(runs: list[VariantRun], directory: Path, settings: dict[str, Any], env: dict[str, Any]) -> Path:
    """Write the sweep's report into ``directory``; its ``report.md``. Exits 2 when it cannot be written."""
    from ntgdsl.report.sweep_files import write_sweep_report

    try:
        return write_sweep_report(runs, directory, settings, env).markdown
    except OSError as e:
        error(f"{directory}: cannot write the report: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None


def _print_summary(name: str, runs: list[VariantRun], rerun: str) -> bool:
    """How many copies converged and were verified, their iterations and median solve time [ms], and each failed
    copy with the command that solves it again alone; whether every copy succeeded."""
    ok = [r for r in runs if r.success]
    its = [r.iterations for r in ok]
    summary = f"{name}: {len(ok)}/{len(runs)} copies converged and verified"
    if its:
        summary += (
            f"; SQP iterations {min(its)}–{max(its)} (median {statistics.median(its):g}); "
            f"solve time median {statistics.median(r.solve_time for r in ok) * 1e3:.0f} ms"
        )
    out.print(summary, highlight=False, markup=False)
    for r in runs:
        if not r.success:
            out.print(
                f"  failed: seed {r.seed}: {r.status} (re-run: {rerun} --only {r.seed})", highlight=False, markup=False
            )
    return len(ok) == len(runs)
