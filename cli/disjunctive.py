"""What `ntg check` and `ntg solve` print for disjunctive relations: the tightened statements, the choices."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.markup import escape
from rich.table import Table

if TYPE_CHECKING:
    from ntgdsl.mission import Mission
    from ntgdsl.temporal.network import TemporalNetwork


def tightened_relations(path: Path, mission: Mission, net: TemporalNetwork) -> Table | None:
    """For a mission with disjunctive relations: every statement before and after Allen's path consistency
    (raises TemporalInconsistency when a set empties or no choice is consistent)."""
    if not any(rel.disjunctive for rel in mission.relations):
        return None
    from ntgdsl.temporal.allen_network import allen_network

    algebra = allen_network(mission, net)
    example = algebra.consistent_choice()
    table = Table(title=f"{path}: relations after path consistency", title_justify="left")
    for col in ("key", "as written", "tightened"):
        table.add_column(col)
    for s in algebra.statements:
        tight = s.tightened[0] if len(s.tightened) == 1 else "{" + ", ".join(s.tightened) + "}"
        table.add_row(
            f"relations[{s.index}]", escape(s.relation.statement), escape(tight), style="bold" if s.narrowed else None
        )
    if example is not None:
        table.caption = "a consistent choice: " + escape(
            "; ".join(
                f"{mission.relations[k].first} {r} {mission.relations[k].second}" for k, r in sorted(example.items())
            )
        )
        table.caption_justify = "left"
    return table


def choices_caption(d: dict[str, Any]) -> str:
    """The chosen relations and the branch and bound's summary, for a plan with disjunctive relations."""
    if "choices" not in d:
        return ""
    lines = [
        f"\nchose: {escape(c['first'])} [bold]{c['relation']}[/bold] {escape(c['second'])} "
        f"(of {escape(', '.join(c['allowed']))})"
        for c in d["choices"]
    ]
    b = d["branches"]
    verdict = (
        "optimal among the choices: proven"
        if b["proven"]
        else f"optimal among the choices: not proven (stopped by {b['stopped']})"
        if b["stopped"]
        else "optimal among the choices: not proven (inexact bounds)"
    )
    lines.append(
        f"\nbranch and bound: {b['explored']} nodes, {b['solves']} SQP solves, {b['inconsistent']} rejected "
        f"without SQP, {b['pruned']} pruned · {verdict}"
    )
    return "".join(lines)
