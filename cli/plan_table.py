"""The table of a plan that ``ntg solve`` prints for each mission and ``ntg inspect`` for a log's ``/plan``."""

from __future__ import annotations

from typing import Any

from rich.markup import escape
from rich.table import Table

from .disjunctive import choices_caption


def plan_table(d: dict[str, Any], title: str) -> Table:
    """A row per segment of every robot (start, end, duration [s]), the plan's status, cost, iterations, time,
    backend, chosen relations and distributed rounds as its caption.

    Parameters
    ----------
    d
        The plan's ``--json`` object (:meth:`ntgdsl.solution.solution.Solution.to_dict`).
    title
        The table's title (not markup).
    """
    ok = d["status"] == "converged"
    style = "green" if ok else "red"
    cost = "n/a" if d.get("cost") is None else f"{d['cost']:.6g}"
    table = Table(
        title=escape(title),
        title_justify="left",
        caption=f"status [{style}]{d['status']}[/{style}] · cost {cost} · {d['iterations']} SQP iterations · "
        f"{d['solve_time'] * 1e3:.0f} ms · backend {d['backend']}"
        + choices_caption(d)
        + (
            f" · distributed: {len(d['modules'])} modules, {len(d['rounds']) - 1} rounds"
            if d.get("mode") == "distributed"
            else ""
        ),
        caption_justify="left",
    )
    for col in ("robot", "segment", "kind", "target", "start [s]", "end [s]", "duration [s]"):
        table.add_column(escape(col), justify="right" if "[s]" in col else "left")  # "[s]" is rich markup
    for r in d["robots"]:
        for i, s in enumerate(r["segments"]):
            table.add_row(
                escape(r["name"]) if i == 0 else "",
                escape(s["name"]),
                s["kind"],
                escape(s["target"]),
                f"{s['start']:.2f}",
                f"{s['end']:.2f}",
                f"{s['end'] - s['start']:.2f}",
                end_section=i == len(r["segments"]) - 1,
            )
    return table
