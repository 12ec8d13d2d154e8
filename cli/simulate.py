"""``ntg simulate``: closed-loop execution with re-solves (the library: :mod:`ntgdsl.replanning.simulate`).

Exit codes: 0 the mission was completed, 1 it failed (a robot did not finish, a zone was entered, the
separation broken, a relation broken, no plan at all), 2 bad input or usage (an invalid mission or events
file, bad --period / --noise / --rate / --speed / --linger, a log that cannot be written, a live view that cannot
start), 130 stopped by Ctrl+C (the log is written completely or not at all).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape

from ntgdsl.errors import MissionError, NtgError, TemporalInconsistency

from .console import EXIT_BAD_INPUT, EXIT_NO_SOLUTION, EXIT_OK, ctrl_c_exits, err, error, out, print_json
from .live import (
    DEFAULT_HOST,
    HostOption,
    LingerOption,
    LiveOption,
    SpeedOption,
    check_live_options,
    live_view,
    play,
)

if TYPE_CHECKING:
    from ntgdsl.mission import Mission
    from ntgdsl.mission.events import Event
    from ntgdsl.replanning.simulate import ReplanRecord, Simulation

REPLAN_FIELDS = ("t", "trigger", "status", "iterations", "solve_time", "cost", "warm")
"""The fields of a ``--json`` replan line (after ``kind``)."""


def default_log(mission_file: Path) -> Path:
    """Where the log goes without ``-o``: ``logs/<mission stem>.simulation.mcap``."""
    return Path("logs") / f"{mission_file.stem}.simulation.mcap"


def simulate(
    mission_file: Annotated[Path, typer.Argument(help="Mission TOML file.")],
    events: Annotated[
        Path | None,
        typer.Option(
            "--events",
            "-e",
            help="Events TOML file: [[events]] at = …, with add_zone, remove_zone, move_target, delay or remove_robot.",
        ),
    ] = None,
    period: Annotated[float, typer.Option("--period", help="Re-solve period [s]; also at every event.")] = 1.0,
    noise: Annotated[float, typer.Option("--noise", help="Position noise per tick, standard deviation [m].")] = 0.0,
    seed: Annotated[int | None, typer.Option("--seed", help="Seed of the noise.")] = None,
    output: Annotated[
        Path | None,
        typer.Option("--output", "-o", help="The MCAP log to write; default logs/<mission stem>.simulation.mcap."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="JSON Lines: one per re-solve, then a summary.")] = False,
    rate: Annotated[
        float, typer.Option("--rate", help="Tick rate of the motion and of the logged states [Hz].")
    ] = 10.0,
    backend: Annotated[str | None, typer.Option("--backend", "-b", help="QP backend; default: the mission's.")] = None,
    live: LiveOption = None,
    host: HostOption = DEFAULT_HOST,
    speed: SpeedOption = None,
    linger: LingerOption = None,
) -> None:
    """Execute a mission in closed loop: robots follow the plan (with noise), the world changes at the events,
    and the planner re-solves warm from the robots' states every period and at each event; write the MCAP log.

    With --live, the written log is then played on a live view in real time (scaled by --speed): the same
    channels and messages as the file.
    """
    from ntgdsl.io.mcap_.simulation import simulation_channels
    from ntgdsl.replanning.simulate import simulate as run

    _check_numbers(period, noise, rate)
    speed, linger = check_live_options(live, speed, linger)
    log_path = _log_path(backend, output, mission_file)
    mission, evs = _load(mission_file, events)
    with ctrl_c_exits("simulation"), live_view(live, host, simulation_channels(mission)) as server:
        try:
            sim = run(
                mission,
                evs,
                period=period,
                noise=noise,
                seed=seed,
                rate=rate,
                backend=backend,
                on_replan=functools.partial(_show_replan, as_json=as_json),
            )
        except TemporalInconsistency as e:
            error(str(e))
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except NtgError as e:  # an unknown backend, a backend that failed beyond a status
            error(str(e))
            raise typer.Exit(EXIT_BAD_INPUT) from None
        _write_log(sim, log_path, events)
        _print_summary(sim, mission.name, mission_file, log_path, as_json)
        if server is not None:
            play(server, log_path, speed, linger)
        raise typer.Exit(EXIT_OK if sim.status == "completed" else EXIT_NO_SOLUTION)


def _check_numbers(period: float, noise: float, rate: float) -> None:
    """Exits 2 unless --period [s] and --rate [Hz] are finite and > 0 and --noise [m] finite and >= 0."""
    for name, value, ok, what in (
        ("--period", period, period > 0, "> 0 [s]"),
        ("--noise", noise, noise >= 0, ">= 0 [m]"),
        ("--rate", rate, rate > 0, "> 0 [Hz]"),
    ):
        if not (math.isfinite(value) and ok):
            error(f"{name} must be a number {what}, got {value:g}")
            raise typer.Exit(EXIT_BAD_INPUT)


def _log_path(backend: str | None, output: Path | None, mission_file: Path) -> Path:
    """The log to write (``--output``, or :func:`default_log`); exits 2 on a bad --backend or an --output that is
    not a file ending in .mcap."""
    from ntgdsl.sqp.backends import known_backend_syntax

    if backend is not None and (bad := known_backend_syntax(backend)):
        error(f"--backend: {bad}")
        raise typer.Exit(EXIT_BAD_INPUT)
    log_path = output if output is not None else default_log(mission_file)
    if log_path.suffix.lower() != ".mcap" or log_path.is_dir():
        error(f"--output {log_path}: expected a file ending in .mcap")
        raise typer.Exit(EXIT_BAD_INPUT)
    return log_path


def _load(mission_file: Path, events: Path | None) -> tuple[Mission, list[Event]]:
    """The mission and its events (none without ``--events``); exits 2 when either is invalid."""
    from ntgdsl.mission import load_mission
    from ntgdsl.mission.events import load_events

    try:
        mission = load_mission(mission_file)
        return mission, load_events(events, mission) if events is not None else []
    except MissionError as e:  # EventsError too
        error(str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None


def _show_replan(rec: ReplanRecord, as_json: bool) -> None:
    """One re-solve as it ends: its ``--json`` line (:data:`REPLAN_FIELDS`), or a line of time [s], trigger,
    status, iterations, solve time [ms], cost and warm or cold start."""
    if as_json:
        print_json({"kind": "replan", **{k: rec.to_dict()[k] for k in REPLAN_FIELDS}})
        return
    style = "green" if rec.accepted else "red"
    cost = "n/a" if rec.cost is None else f"{rec.cost:.6g}"
    out.print(
        f"t = {rec.t:7.2f} s  {escape(rec.trigger):12s} [{style}]{rec.status.value:15s}[/{style}] "
        f"{rec.iterations:3d} it  {rec.solve_time * 1e3:7.1f} ms  cost {cost}  "
        f"{'warm' if rec.warm else 'cold'}",
        highlight=False,
    )


def _write_log(sim: Simulation, log_path: Path, events: Path | None) -> None:
    """Write the simulation's log, with the events file attached; exits 2 when either cannot be read or written."""
    from ntgdsl.io.mcap_.simulation import write_simulation

    try:
        attach = (events.name, events.read_bytes()) if events is not None else None
        write_simulation(sim, log_path, attach)
    except OSError as e:
        error(f"{e.filename or log_path}: cannot write: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None


def _print_summary(sim: Simulation, name: str, mission_file: Path, log_path: Path, as_json: bool) -> None:
    """The outcome of the simulation of mission ``name``: its ``--json`` summary line, or its status, re-solves,
    least distance between robots [m], least clearance from a keep-out zone [m], violations (on stderr) and log."""
    summary = {
        "kind": "summary",
        "mission": name,
        "status": sim.status,
        "replans": len(sim.replans) - 1,
        "min_separation": sim.min_separation,
        "min_zone_clearance": sim.min_zone_clearance,
        "violations": sim.violations,
        "log": str(log_path),
    }
    if as_json:
        print_json(summary)
        return
    style = "green" if sim.status == "completed" else "red"
    sep = "n/a (one robot)" if not math.isfinite(sim.min_separation) else f"{sim.min_separation:.3f} m"
    zone = "" if not math.isfinite(sim.min_zone_clearance) else f", closest to a zone {sim.min_zone_clearance:.3f} m"
    out.print(
        f"{escape(str(mission_file))}: simulation [{style}]{sim.status}[/{style}], {len(sim.replans) - 1} "
        f"re-solves, least distance between robots {sep}{zone}",
        highlight=False,
    )
    for v in sim.violations:
        err.print(f"  {v}", style="red", highlight=False, markup=False)
    out.print(f"log: {log_path}", highlight=False, markup=False)
