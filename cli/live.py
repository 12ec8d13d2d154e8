"""``--live`` of ``ntg solve`` and ``ntg simulate``: the options, the server's start and errors, waiting for a
viewer, playing the log and lingering (the library: :mod:`ntgdsl.io.live`).

Ctrl+C stops the command and the live view cleanly (exit 130, :func:`cli.console.ctrl_c_exits` around it); a log being
written is finished or not written at all, as
without ``--live``, and playback only starts once the log is complete.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Annotated

import typer

from ntgdsl.io.live import DEFAULT_HOST, DEFAULT_PORT, check_speed  # standard library only: `ntg --help` stays fast

from .console import EXIT_BAD_INPUT, err, error

if TYPE_CHECKING:
    from pathlib import Path

    from ntgdsl.io.live import LiveServer
    from ntgdsl.io.mcap_.messages import Channel
    from ntgdsl.solution.solution import Solution
    from ntgdsl.sqp.result import Iteration

__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "check_live_options",
    "live_view",
    "play",
    "wait_for_viewer",
    "waits_for_a_viewer",
    "with_default_port",
]
CONNECT = "Foxglove or Lichtblick: Open connection → Foxglove WebSocket →"

LiveOption = Annotated[
    int | None,
    typer.Option(
        "--live",
        metavar="[PORT]",
        min=0,
        max=65535,
        show_default=False,
        rich_help_panel="Live view",
        help=f"Stream to a live view on PORT (default {DEFAULT_PORT}; 0 picks a free one): "
        f"{CONNECT} ws://127.0.0.1:PORT. "
        "Waits for a viewer, then plays the log in real time.",
    ),
]
HostOption = Annotated[
    str,
    typer.Option(
        "--host",
        rich_help_panel="Live view",
        help="Address the live view listens on; 0.0.0.0 exposes it to the network.",
    ),
]
SpeedOption = Annotated[
    float | None,
    typer.Option(
        "--speed",
        show_default=False,
        rich_help_panel="Live view",
        help="Playback speed of the live view: 1 real time (default), 10 ten times faster.",
    ),
]
LingerOption = Annotated[
    float | None,
    typer.Option(
        "--linger",
        show_default=False,
        rich_help_panel="Live view",
        help="Keep the live view up this long after playing [s] (default 0).",
    ),
]


def with_default_port(argv: list[str]) -> list[str]:
    """``argv`` with :data:`DEFAULT_PORT` after every ``--live`` that no port follows (typer has no options with an
    optional value): ``--live`` alone, before another option or before a file name."""
    out: list[str] = []
    for i, a in enumerate(argv):
        out.append(a)
        if a == "--":
            return out + argv[i + 1 :]
        if a == "--live" and not (i + 1 < len(argv) and argv[i + 1].isdigit()):
            out.append(str(DEFAULT_PORT))
    return out


def check_live_options(live: int | None, speed: float | None, linger: float | None) -> tuple[float, float]:
    """The playback speed (1 by default) and the linger time [s] (0 by default); exits 2 on a bad --speed or
    --linger, or either without --live."""
    if live is None:
        for name, given in (("--speed", speed is not None), ("--linger", linger is not None)):
            if given:
                error(f"{name} is for the live view; add --live [PORT]")
                raise typer.Exit(EXIT_BAD_INPUT)
        return 1.0, 0.0
    try:
        speed = check_speed(1.0 if speed is None else speed, "--speed")
    except ValueError as e:
        error(str(e))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    linger = 0.0 if linger is None else linger
    if not (math.isfinite(linger) and linger >= 0):
        error(f"--linger must be a number >= 0 [s], got {linger:g}")
        raise typer.Exit(EXIT_BAD_INPUT)
    return speed, linger


@contextmanager
def live_view(port: int | None, host: str, channels: Iterable[Channel] = ()) -> Iterator[LiveServer | None]:
    """The live server on ``host``:``port`` advertising ``channels`` for the ``with`` block (None without
    ``--live``); exits 2 when it cannot start (foxglove-sdk missing, port in use), and stops it in any case (Ctrl+C
    is the command's: :func:`cli.console.ctrl_c_exits`)."""
    if port is None:
        yield None
        return
    from ntgdsl.errors import LiveViewError
    from ntgdsl.io.live import LiveServer

    try:
        server = LiveServer(host, port, channels)
    except LiveViewError as e:
        error(f"--live: {e}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    err.print(f"live view: {server.url}  ({CONNECT} {server.url})", highlight=False, markup=False)
    try:
        yield server
    finally:
        server.close()


def wait_for_viewer(server: LiveServer) -> None:
    """Block until a viewer subscribes (saying so on stderr when none has yet)."""
    if not server.wait_for_viewer(timeout=0.0):
        err.print(f"waiting for a viewer to connect to {server.url} (Ctrl+C to stop) …", highlight=False, markup=False)
    server.wait_for_viewer()


def waits_for_a_viewer(
    server: LiveServer, view: Callable[[Iteration, Solution], None]
) -> Callable[[Iteration, Solution], None]:
    """``view`` that first waits for a viewer, at the solve's first iteration: whatever fails before it (a bad
    mission, timing that cannot hold, a backend not installed) is reported at once, not after a viewer came."""
    waited = False

    def first_waits(it: Iteration, plan: Solution) -> None:
        nonlocal waited
        if not waited:
            wait_for_viewer(server)
            waited = True
        view(it, plan)

    return first_waits


def play(server: LiveServer, log: Path, speed: float, linger: float, skip: Iterable[str] = ()) -> None:
    """Play a written log on the live view at ``speed`` once a viewer is there, then keep the server up ``linger``
    [s]."""
    from ntgdsl.io.live import play_log

    wait_for_viewer(server)
    err.print(f"live view: playing {log} at {speed:g}x", highlight=False, markup=False)
    sent = play_log(server, log, speed, skip)
    err.print(
        f"live view: {sent} messages sent" + (f"; up for {linger:g} s more" if linger > 0 else ""),
        highlight=False,
        markup=False,
    )
    if linger > 0:
        time.sleep(linger)
