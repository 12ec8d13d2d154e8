"""``ntg inspect``: an MCAP log as stored (the library: :func:`ntgdsl.io.mcap_.inspect_mcap`).

Exit codes: 0 shown, 2 not a readable ntg log.
"""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape
from rich.table import Table

from .console import EXIT_BAD_INPUT, error, out
from .plan_table import plan_table

if TYPE_CHECKING:
    from ntgdsl.io.mcap_ import McapSummary


def inspect_log(file: Annotated[Path, typer.Argument(help="An MCAP log written by `ntg solve`.")]) -> None:
    """Show an MCAP log as stored: channels, message counts, time range, metadata and the plan."""
    from ntgdsl.io.mcap_ import LogFileError, inspect_mcap

    try:
        s = inspect_mcap(file)
    except LogFileError as e:
        error(e)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    out.print(_head_table(file, s))
    out.print(_channel_table(s))
    out.print(_metadata_table(s))
    out.print(plan_table(s.plan, f"/plan: {s.plan.get('mission', '?')}"))


def _wall(ns: int) -> str:
    """A log time [ns since the Unix epoch] as UTC, to the millisecond: ``2000-01-01T00:00:00.000Z``."""
    return (
        datetime.fromtimestamp(ns // 1_000_000_000, tz=UTC).strftime("%Y-%m-%dT%H:%M:%S")
        + f".{ns % 1_000_000_000 // 1_000_000:03d}Z"
    )


def _head_table(file: Path, s: McapSummary) -> Table:
    """The log's library, chunks, message count, time range (wall and mission time [s]) and attachments."""
    from ntgdsl.io.mcap_ import EPOCH_NS

    head = Table(title=escape(str(file)), title_justify="left", show_header=False)
    head.add_column("key")
    head.add_column("value")
    head.add_row("library", s.library)
    head.add_row("chunks", f"{s.chunks} ({s.compression})")
    head.add_row("messages", str(s.messages))
    head.add_row("time range", f"{_wall(s.start_ns)} … {_wall(s.end_ns)}")
    head.add_row(escape("mission time [s]"), f"{s.start:.3f} … {s.end:.3f}  (t = 0 at {_wall(EPOCH_NS)})")
    head.add_row("attachments", ", ".join(f"{n} ({t}, {size} B)" for n, t, size in s.attachments) or "none")
    return head


def _channel_table(s: McapSummary) -> Table:
    """A row per channel: topic, schema, encoding, messages."""
    ch = Table(title="channels", title_justify="left")
    for col in ("topic", "schema", "encoding", "messages"):
        ch.add_column(col, justify="right" if col == "messages" else "left")
    for c in s.channels:
        ch.add_row(escape(c.topic), escape(c.schema), c.encoding, str(c.messages))
    return ch


def _metadata_table(s: McapSummary) -> Table:
    """A row per key of every metadata record; a long or multi-line value as its size only."""
    md = Table(title="metadata", title_justify="left")
    md.add_column("record")
    md.add_column("key")
    md.add_column("value", overflow="fold")
    for name, rec in s.metadata.items():
        for i, (k, v) in enumerate(rec.items()):
            lines = len(v.splitlines())
            shown = v if len(v) <= 100 and lines <= 1 else f"({lines} line{'s' * (lines != 1)}, {len(v)} characters)"
            md.add_row(escape(name) if i == 0 else "", escape(k), escape(shown), end_section=i == len(rec) - 1)
    return md
