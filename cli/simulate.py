"""``ntg simulate``: closed-loop execution with re-solves (the library: :mod:`ntgdsl.simulate`).

Exit codes: 0 the mission was completed, 1 it failed (a robot did not finish, a zone was entered, the
separation broken, a relation broken, no plan at all), 2 bad input or usage (an invalid mission or events
file, bad --period / --noise / --rate / --speed / --linger, a log that cannot be written, a live view that cannot
start), 130 stopped by Ctrl+C (the log is written completely or not at all).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.markup import escape

from cli.console import EXIT_BAD_INPUT, EXIT_NO_SOLUTION, EXIT_OK, ctrl_c_exits, err, error, out, print_json
from cli.live import DEFAULT_HOST, HostOption, LingerOption, LiveOption, SpeedOption, check_live_options, live_view, play
from ntgdsl.errors import MissionError, NtgError, TemporalInconsistency

REPLAN_FIELDS = ("t", "trigger", "status", "iterations", "solve_time", "cost", "warm")
"""The fields of a ``--json`` replan line (after ``kind``)."""


def default_log(mission_file: Path) -> Path:
    """Where the log goes without ``-o``: ``logs/<mission stem>.simulation.mcap``."""
    return Path("logs") / f"{mission_file.stem}.simulation.mcap"


def simulate(
    mission_file: Annotated[Path, typer.Argument(help="Mission TOML file.")],
    events: Annotated[Optional[Path], typer.Option("--events", "-e", help="Events TOML file: \\[\\[events]] at = …, with "
                                                    "add_zone, remove_zone, move_target, delay or remove_robot.")] = None,
    period: Annotated[float, typer.Option("--period", help="Re-solve period \\[s]; also at every event.")] = 1.0,
    noise: Annotated[float, typer.Option("--noise", help="Position noise per tick, standard deviation \\[m].")] = 0.0,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Seed of the noise.")] = None,
    output: Annotated[Optional[Path], typer.Option("--output", "-o", help="The MCAP log to write; default "
                                                    "logs/<mission stem>.simulation.mcap.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="JSON Lines: one per re-solve, then a summary.")] = False,
    rate: Annotated[float, typer.Option("--rate", help="Tick rate of the motion and of the logged states [Hz].")] = 10.0,
    backend: Annotated[Optional[str], typer.Option("--backend", "-b", help="QP backend; default: the mission's.")] = None,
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
    from ntgdsl.backends import known_backend_syntax
    from ntgdsl.events import load_events
    from ntgdsl.mcap_.simulation import simulation_channels, write_simulation
    from ntgdsl.mission import load_mission
    from ntgdsl.simulate import simulate as run

    for name, value, ok, what in (("--period", period, period > 0, "> 0 [s]"), ("--noise", noise, noise >= 0, ">= 0 [m]"),
                                  ("--rate", rate, rate > 0, "> 0 [Hz]")):
        if not (math.isfinite(value) and ok):
            error(f"{name} must be a number {what}, got {value:g}")
            raise typer.Exit(EXIT_BAD_INPUT)
    speed, linger = check_live_options(live, speed, linger)
    if backend is not None and (bad := known_backend_syntax(backend)):
        error(f"--backend: {bad}")
        raise typer.Exit(EXIT_BAD_INPUT)
    log_path = output if output is not None else default_log(mission_file)
    if log_path.suffix.lower() != ".mcap" or log_path.is_dir():
        error(f"--output {log_path}: expected a file ending in .mcap")
        raise typer.Exit(EXIT_BAD_INPUT)
    try:
        mission = load_mission(mission_file)
        evs = load_events(events, mission) if events is not None else []
    except MissionError as e:  # EventsError too
        error(str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None

    def show(rec) -> None:
        if as_json:
            print_json({"kind": "replan", **{k: rec.to_dict()[k] for k in REPLAN_FIELDS}})
            return
        style = "green" if rec.accepted else "red"
        cost = "n/a" if rec.cost is None else f"{rec.cost:.6g}"
        out.print(f"t = {rec.t:7.2f} s  {escape(rec.trigger):12s} [{style}]{rec.status:15s}[/{style}] "
                  f"{rec.iterations:3d} it  {rec.solve_time * 1e3:7.1f} ms  cost {cost}  "
                   f"{'warm' if rec.warm else 'cold'}", highlight=False)

    with ctrl_c_exits("simulation"), live_view(live, host, simulation_channels(mission)) as server:
        try:
            sim = run(mission, evs, period=period, noise=noise, seed=seed, rate=rate, backend=backend, on_replan=show)
        except TemporalInconsistency as e:
            error(str(e))
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except NtgError as e:  # an unknown backend, a backend that failed beyond a status
            error(str(e))
            raise typer.Exit(EXIT_BAD_INPUT) from None
        try:
            attach = (events.name, events.read_bytes()) if events is not None else None
            write_simulation(sim, log_path, attach)
        except OSError as e:
            error(f"{e.filename or log_path}: cannot write: {e.strerror or e}")
            raise typer.Exit(EXIT_BAD_INPUT) from None
        summary = {"kind": "summary", "mission": mission.name, "status": sim.status, "replans": len(sim.replans) - 1,
                   "min_separation": sim.min_separation, "violations": sim.violations, "log": str(log_path)}
        if as_json:
            print_json(summary)
        else:
            style = "green" if sim.status == "completed" else "red"
            sep = "n/a (one robot)" if not math.isfinite(sim.min_separation) else f"{sim.min_separation:.3f} m"
            out.print(f"{escape(str(mission_file))}: simulation [{style}]{sim.status}[/{style}], {len(sim.replans) - 1} "
                      f"re-solves, least distance between robots {sep}", highlight=False)
            for v in sim.violations:
                err.print(f"  {v}", style="red", highlight=False, markup=False)
            out.print(f"log: {log_path}", highlight=False, markup=False)
        if server is not None:
            play(server, log_path, speed, linger)
        raise typer.Exit(EXIT_OK if sim.status == "completed" else EXIT_NO_SOLUTION)
