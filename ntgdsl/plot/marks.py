"""What a picture marks besides paths and bars, read from the plan: an infeasible plan's worst
violations (:func:`violation_marks`) and the spans during which formations hold (:func:`formation_spans`).

Both work on the plan's JSON form (``Solution.to_dict()``, the MCAP ``/plan`` message), so a
solution and a log read back are drawn alike.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ntgdsl.mission import Mission

MAX_MARKED = 5
"""Violations marked on the map and the timeline (the worst first); the rest are counted."""

_TIME = re.compile(r"\bat t = (-?[0-9]+(?:\.[0-9]+)?) s\b")
_WORD = re.compile(r"[^\s,:;()'\"]+")


@dataclass(frozen=True)
class ViolationMark:
    """One violation of an infeasible plan, as the picture marks it.

    Attributes
    ----------
    label
        Its mark, ``"V1"`` for the worst, ``"V2"``, …
    text
        The solver's line, in mission terms.
    robots
        Robots it names, in order of appearance.
    time
        The time it names [s], or ``None``.
    """

    label: str
    text: str
    robots: tuple[str, ...]
    time: float | None


def violation_marks(plan: dict[str, Any], limit: int = MAX_MARKED) -> tuple[list[ViolationMark], int]:
    """The worst ``limit`` violations of the plan that name a robot, and how many lines there are in all.

    The solver lists violations worst first, one per run of violated rows, as
    ``"<kind>: <robots> … at t = <time> s …"``; the robots are the words of the line's head
    (before its time) that are robot names of the plan.
    """
    names = {r["name"] for r in plan.get("robots", [])}
    lines = list(plan.get("violations") or [])
    out: list[ViolationMark] = []
    for text in lines:
        if len(out) >= limit:
            break
        m = _TIME.search(text)
        head = text[: m.start()] if m else text
        robots: list[str] = []
        for w in _WORD.findall(head):
            if w in names and w not in robots:
                robots.append(w)
        if not robots:
            continue
        out.append(ViolationMark(f"V{len(out) + 1}", text, tuple(robots), float(m.group(1)) if m else None))
    return out, len(lines)


@dataclass(frozen=True)
class FormationSpan:
    """When a formation holds: its members move together over [start, end] [s]."""

    name: str
    robots: tuple[str, ...]
    start: float
    end: float


def formation_spans(plan: dict[str, Any], mission: Mission | None) -> list[FormationSpan]:
    """Each formation of the mission with the time span of its phase (the members' segments of its
    activity: the transit to it, the action, or both), from the first member's schedule."""
    if mission is None:
        return []
    segs = {r["name"]: r["segments"] for r in plan.get("robots", [])}
    out = []
    for f in mission.formations:
        kinds = {"transit": {"transit"}, "action": {"action"}, "both": {"transit", "action"}}[f.phase]
        own = [s for s in segs.get(f.robots[0], []) if s["activity"] == f.activity and s["kind"] in kinds]
        if own:
            out.append(FormationSpan(f.name, tuple(f.robots), min(s["start"] for s in own), max(s["end"] for s in own)))
    return out
