"""``ntg plot``: a picture of a plan, solved from a mission or read from a log (the library:
:mod:`ntgdsl.plot.picture`).

Exit codes: 0 drawn, 1 drawn from a mission whose solve did not converge (its last iterate), 2 bad input or usage
(bad --at, a file that is neither a mission nor a readable log, an image that cannot be written).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ntgdsl.errors import NtgError

from .console import EXIT_BAD_INPUT, EXIT_NO_SOLUTION, EXIT_OK, err, error, out


def plot(
    file: Annotated[Path, typer.Argument(help="A mission .toml (solved first) or an MCAP log .mcap.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Image to write (.png, .pdf, .svg).")],
    at: Annotated[
        str | None,
        typer.Option(
            "--at",
            help="Comma-separated mission times [s] at which to mark robot "
            "positions, within [0, horizon], e.g. 17.45,26.5; default: mid-mission and the end.",
        ),
    ] = None,
    backend: Annotated[str | None, typer.Option("--backend", "-b", help="QP backend for a .toml.")] = "piqp",
) -> None:
    """Draw a plan: paths over targets and zones, robot positions at chosen times, and the activity timeline."""
    times = None if at is None else parse_times(at)
    suffix = file.suffix.lower()
    if suffix not in (".toml", ".mcap"):
        error(f"{file}: expected a mission .toml or an MCAP log .mcap")
        raise typer.Exit(EXIT_BAD_INPUT)
    if output.suffix.lower() not in (".png", ".pdf", ".svg"):
        error(f"--output {output}: expected a .png, .pdf or .svg file name")
        raise typer.Exit(EXIT_BAD_INPUT)
    try:
        code = _draw(file, output, times, backend)
    except (
        NtgError
    ) as e:  # MissionError, TemporalInconsistency, UnknownBackend, LogFileError, MarkedTimeError: bad input
        error(e)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except OSError as e:
        error(f"{output}: cannot write: {e.strerror or e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    out.print(f"wrote {output}", highlight=False, markup=False)
    raise typer.Exit(code)


def parse_times(at: str) -> list[float]:
    """The times [s] of ``--at`` (comma-separated); exits 2 when one is not a number, not finite or negative."""
    try:
        times = [float(x) for x in at.split(",") if x.strip()]
    except ValueError:
        error(f"--at: expected comma-separated times [s], e.g. 17.45,26.5; got {at!r}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    if any(not math.isfinite(t) or t < 0 for t in times):
        error(f"--at: times must be finite and >= 0 [s], got {at!r}")
        raise typer.Exit(EXIT_BAD_INPUT)
    return times


def _draw(file: Path, output: Path, times: list[float] | None, backend: str | None) -> int:
    """Draw a mission (``.toml``, solved with ``backend``) or a log (``.mcap``) into ``output``, marking ``times``
    [s]; the exit code: 1 when the mission's solve did not converge (its last iterate is drawn), else 0.

    Raises
    ------
    NtgError
        A bad mission, log, backend or marked time.
    OSError
        The image cannot be written.
    """
    from ntgdsl.plot import picture as plotting

    if file.suffix.lower() != ".toml":
        from ntgdsl.io.mcap_ import read_mcap

        plotting.plot_log(read_mcap(file), output, times)
        return EXIT_OK
    from ntgdsl.mission import load_mission
    from ntgdsl.solve import solve as solve_mission

    sol = solve_mission(load_mission(file), backend)
    code = EXIT_OK
    if not sol.converged:
        err.print(f"{file}: {sol.result.message}; drawing the last iterate", style="red", highlight=False, markup=False)
        code = EXIT_NO_SOLUTION
    plotting.plot_solution(sol, output, times)
    return code
