"""The one place the CLI talks to the user: its two consoles, error lines, JSON lines and exit codes.

Every command module prints through these, so an error looks the same whichever command raised it and
``--json`` output is valid JSON everywhere (non-finite floats become ``null``).
"""

from __future__ import annotations

import json
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

from rich.console import Console
from rich.text import Text

from ntgdsl.io.json_safe import json_safe

EXIT_OK, EXIT_NO_SOLUTION, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
"""0 ok, 1 no solution found, 2 bad input or usage, 130 stopped by Ctrl+C."""

out = Console(soft_wrap=True)
"""Standard output: results, tables, ``--json`` lines."""
err = Console(stderr=True, soft_wrap=True)
"""Standard error: errors, warnings, progress bars, log records."""


def error(message: object, console: Console | None = None) -> None:
    """Print ``error: <line>`` for every line of ``message`` (markup not interpreted).

    On standard error, or on ``console`` (a progress bar's, so the bar is redrawn below the line).
    """
    for line in str(message).splitlines():
        (console or err).print(Text.assemble(("error", "bold red"), ": ", line), highlight=False)


def print_json(d: dict[str, Any]) -> None:
    """Print ``d`` as one line of strict JSON on standard output."""
    out.print(json.dumps(json_safe(d), allow_nan=False), soft_wrap=True, highlight=False, markup=False)


def _terminate(signum: int, frame: FrameType | None) -> None:
    """SIGTERM as Ctrl-C: the solve under way keeps what it did (its last iterate) and the command exits 130."""
    raise KeyboardInterrupt


@contextmanager
def ctrl_c_exits(what: str) -> Iterator[None]:
    """Ctrl+C (or SIGTERM) in the block ends the command with ``interrupted: <what> stopped`` and exit code 130, no
    traceback (files being written are finished or not written at all: every writer is atomic). A solve interrupted
    in its SQP loop returns its last accepted iterate (status ``interrupted``), which is logged first."""
    import typer

    previous = signal.getsignal(signal.SIGTERM)
    in_main = threading.current_thread() is threading.main_thread()
    if in_main:
        signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    except KeyboardInterrupt:
        err.print(f"interrupted: {what} stopped", highlight=False, markup=False)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)
