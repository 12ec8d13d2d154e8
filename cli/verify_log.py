"""``ntg verify``: the independent verification of a logged plan, from the log alone (the library:
:func:`ntgdsl.io.logged_plan.plan_from_log` and :func:`ntgdsl.verify.verify`).

Exit codes: 0 every constraint holds, 1 one does not, 2 not a readable ntg plan log (or a bad mission file).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape

from .console import EXIT_BAD_INPUT, EXIT_NO_SOLUTION, EXIT_OK, error, out

if TYPE_CHECKING:  # for the annotations only: the CLI starts without the library's heavier modules
    from ntgdsl.mission import Mission


def verify_log(
    file: Annotated[Path, typer.Argument(help="An MCAP log written by `ntg solve`.")],
    mission_file: Annotated[
        Path | None,
        typer.Argument(
            help="Check the plan against this mission instead of the one stored in the log (its robots and "
            "activities must be the same)."
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as one JSON object.")] = False,
) -> None:
    """Check a logged plan against its mission, independently of the solver: starts, speed and turn limits, target
    regions, keep-out zones, separation and range between samples, formations, windows and every relation.

    The trajectories are the plan's own B-spline pieces, stored in the log; the report names robots, activities
    and times.
    """
    from ntgdsl.errors import LogFileError, MissionError
    from ntgdsl.io.logged_plan import plan_from_log
    from ntgdsl.mission import load_mission
    from ntgdsl.verify import verify

    try:
        plan = plan_from_log(file)
        if mission_file is not None:
            plan.mission = _same_plan(load_mission(mission_file), plan.mission, mission_file)
    except (LogFileError, MissionError) as e:
        error(e)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    report = verify(plan)
    if as_json:
        checks = [
            {"name": c.name, "ok": c.ok, "skipped": c.skipped, "worst": c.worst, "unit": c.unit, "detail": c.detail}
            for c in report.checks
        ]
        out.print_json(json.dumps({"log": str(file), "status": plan.status, "ok": report.ok, "checks": checks}))
    else:
        out.print(escape(f"{file}: plan status {plan.status}"))
        out.print(escape(str(report)))
    raise typer.Exit(EXIT_OK if report.ok else EXIT_NO_SOLUTION)


def _same_plan(mission: Mission, logged: Mission, path: Path) -> Mission:
    """``mission`` if it has the logged mission's robots and activities in the same order (else MissionError)."""
    from ntgdsl.errors import MissionError, Problem

    shape = [(r.name, [a.name for a in r.activities]) for r in mission.robots]
    if shape != [(r.name, [a.name for a in r.activities]) for r in logged.robots]:
        raise MissionError(str(path), [Problem("robots", "not the robots and activities of the logged plan")])
    return mission
