"""What may change between a plan's mission and the mission a re-solve plans for (:func:`check_change`).

The world may change; the task may not. A re-solve accepts a new mission that differs from the old
one only in

* ``[[zones]]`` and ``[[targets]]``: added, moved, resized or removed (a target still visited must stay);
* activity windows and durations (``min_duration``, ``max_duration``, ``earliest_start``, ``latest_end``);
* robots removed: their remaining activities are dropped, and so are the relations and formations that
  name them (a warning each);
* ``[solver]``: how to solve, not what.

Anything else (a new or renamed robot, another start, model key or safety radius, an activity added,
renamed, reordered or sent to another target, other relations or formations, another ``[mission]``,
``[spline]`` or ``[cost]`` table) is a :class:`~ntgdsl.errors.ReplanError` naming what changed.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from ntgdsl.errors import ReplanError
from ntgdsl.mission.relations import Relation
from ntgdsl.mission.schema import Formation, Mission

log = logging.getLogger(__name__)

_ACTIVITY_TIMING = {"min_duration", "max_duration", "earliest_start", "latest_end"}
"""Activity keys a re-solve may see changed."""


@dataclass
class Change:
    """What changed, as far as the re-solve must know.

    Attributes
    ----------
    removed
        Names of the robots removed.
    dropped
        One sentence per relation or formation dropped with them.
    """

    removed: list[str] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)


def _names(rel: Relation) -> set[str]:
    return {rel.first.partition(".")[0], rel.second.partition(".")[0]}


def relation_text(rel: Relation) -> str:
    """``first relation second`` as in the mission file."""
    return f"{rel.first} {rel.relation} {rel.second}"


def without_robots(mission: Mission, names: set[str]) -> tuple[Mission, list[str]]:
    """``mission`` without the robots ``names``, the relations that name them and the formations they are in.

    Returns the mission and one sentence per relation or formation dropped.
    """
    dropped = []
    relations = []
    for rel in mission.relations:
        gone = sorted(_names(rel) & names)
        if gone:
            dropped.append(f"relation '{relation_text(rel)}' dropped: robot {', '.join(gone)} removed")
        else:
            relations.append(rel)
    formations = []
    for f in mission.formations:
        gone = sorted(set(f.robots) & names)
        if gone:
            dropped.append(f"formation '{f.name}' dropped: robot {', '.join(gone)} removed")
        else:
            formations.append(f)
    robots = [r for r in mission.robots if r.name not in names]
    return mission.model_copy(update={"robots": robots, "relations": relations, "formations": formations}), dropped


def _dump(items: list[Relation] | list[Formation]) -> list[str]:
    return sorted(x.model_dump_json() for x in items)


def check_change(old: Mission, new: Mission) -> Change:
    """Check that ``new`` differs from ``old`` only as a re-solve allows (see the module docstring).

    Raises
    ------
    ReplanError
        Every forbidden change, one line each, with the TOML key path and both values.
    """
    if new is old:
        return Change()
    problems: list[str] = []
    for table in ("mission", "spline", "cost"):
        a, b = getattr(old, table), getattr(new, table)
        for key in type(a).model_fields:
            va, vb = getattr(a, key), getattr(b, key)
            if va != vb and (table, key) not in (("mission", "name"), ("mission", "description")):
                problems.append(f"{table}.{key}: changed from {va!r} to {vb!r}")
    olds = {r.name: r for r in old.robots}
    removed = [r.name for r in old.robots if r.name not in {x.name for x in new.robots}]
    for i, robot in enumerate(new.robots):
        was = olds.get(robot.name)
        if was is None:
            problems.append(
                f"robots[{i}]: new robot '{robot.name}' (a re-solve cannot add robots; robots: {', '.join(olds)})"
            )
            continue
        for key in sorted(set(type(robot).model_fields) | set(type(was).model_fields)):
            if key == "activities":
                continue
            va, vb = getattr(was, key, None), getattr(robot, key, None)
            if va != vb:
                problems.append(f"robots[{i}].{key}: changed from {va!r} to {vb!r} ({robot.name})")
        a_old, a_new = [a.name for a in was.activities], [a.name for a in robot.activities]
        if a_old != a_new:
            problems.append(
                f"robots[{i}].activities: {robot.name}'s activities changed from {a_old} to {a_new} "
                "(a re-solve keeps every robot's activities, in order)"
            )
            continue
        for j, (x, y) in enumerate(zip(was.activities, robot.activities, strict=True)):
            for key in type(x).model_fields:
                if key not in _ACTIVITY_TIMING and getattr(x, key) != getattr(y, key):
                    problems.append(
                        f"robots[{i}].activities[{j}].{key}: changed from {getattr(x, key)!r} to "
                        f"{getattr(y, key)!r} ({robot.name}.{x.name}; only its timing may change)"
                    )
    expected, dropped = without_robots(old, set(removed))
    for what in ("relations", "formations"):
        have, want = _dump(getattr(new, what)), _dump(getattr(expected, what))
        if have != want:
            extra = [x for x in getattr(new, what) if x.model_dump_json() not in want]
            missing = [x for x in getattr(expected, what) if x.model_dump_json() not in have]
            show = lambda xs: ", ".join(relation_text(x) if isinstance(x, Relation) else f"'{x.name}'" for x in xs)  # noqa: E731
            parts = ([f"new: {show(extra)}"] if extra else []) + ([f"left out: {show(missing)}"] if missing else [])
            problems.append(
                f"{what}: changed ({'; '.join(parts)}); a re-solve keeps them, less those naming a removed robot"
            )
    if problems:
        raise ReplanError(
            f"{new.source}: the mission changed in ways a re-solve cannot follow (it may change "
            "zones, targets, activity windows and durations, and remove robots):\n"
            + "\n".join(f"{new.source}: {p}" for p in problems)
        )
    for text in dropped:
        log.warning("%s: %s", new.source, text)
    return Change(removed, dropped)
