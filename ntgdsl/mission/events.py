"""Events of a closed-loop simulation (``ntg simulate --events FILE``): the file, its checks, their effect.

An events file is an array of tables, each an ``at`` [s] and one change of the world::

    [[events]]
    at = 5.0
    add_zone = { name = "popup", center = [90.0, 160.0], radius = 10.0 }   # a keep-out zone appears
    [[events]]
    at = 8.0
    delay = { robot = "uav3", seconds = 2.0 }      # the robot stands still that long
    # also: move_target = { name = "c", position = [x, y] }, remove_zone = "sam", remove_robot = "uav3"

In a geographic mission (``[mission] origin``) positions may be ``{ lat = ..., lon = ... }`` as in the mission.

Events apply in time order (the file's order among equal times). :func:`load_events` checks every
event against the mission and the events before it (a zone removed must exist then, a robot delayed
must not have been removed, ...) and reports every problem at once, each with the file, the key path,
the bad value and the valid choices, as :class:`~ntgdsl.errors.EventsError`. :func:`apply_event` gives
the mission after an event (a delay leaves it as it is: it holds a robot up, see
:mod:`ntgdsl.replanning.simulate`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any, TypeGuard

from ntgdsl.errors import EventsError, Problem
from ntgdsl.mission.change import without_robots
from ntgdsl.mission.geo import resolve_event_positions
from ntgdsl.mission.polygon import polygon_problems
from ntgdsl.mission.schema import Mission
from ntgdsl.mission.zones import AnyZone, PolygonZone, Zone


class EventKind(StrEnum):
    """What an event changes (values are the keys of an events file)."""

    ADD_ZONE = "add_zone"
    REMOVE_ZONE = "remove_zone"
    MOVE_TARGET = "move_target"
    DELAY = "delay"
    REMOVE_ROBOT = "remove_robot"


KINDS: dict[EventKind, str] = {
    EventKind.ADD_ZONE: "{ name, center = [x, y], radius } or { name, polygon = [[x, y], ...] } [m]: a keep-out zone "
    "appears",
    EventKind.REMOVE_ZONE: '"name": a keep-out zone vanishes',
    EventKind.MOVE_TARGET: "{ name, position = [x, y] } [m]: a target moves",
    EventKind.DELAY: "{ robot, seconds } [s]: the robot stands still that long",
    EventKind.REMOVE_ROBOT: '"name": the robot is lost (its remaining activities, and relations naming it, dropped)',
}
"""Every kind of event and what its value is."""


@dataclass(frozen=True)
class Event:
    """One change of the world at time ``at`` [s].

    Attributes
    ----------
    at
        When [s], >= 0.
    kind
        One of :data:`KINDS`.
    value
        Its value as checked: a dict for tables (floats and ``(x, y)`` tuples), a string for names.
    index
        Its position in the file (``events[index]``).
    """

    at: float
    kind: EventKind
    value: Any
    index: int

    def describe(self) -> str:
        """One sentence, for logs."""
        v = self.value
        if self.kind == EventKind.ADD_ZONE and "polygon" in v:
            return f"zone '{v['name']}' appears (a polygon of {len(v['polygon'])} vertices)"
        if self.kind == EventKind.ADD_ZONE:
            return f"zone '{v['name']}' appears at [{v['center'][0]:g}, {v['center'][1]:g}] (radius {v['radius']:g} m)"
        if self.kind == EventKind.REMOVE_ZONE:
            return f"zone '{v}' vanishes"
        if self.kind == EventKind.MOVE_TARGET:
            return f"target '{v['name']}' moves to [{v['position'][0]:g}, {v['position'][1]:g}]"
        if self.kind == EventKind.DELAY:
            return f"{v['robot']} is held up for {v['seconds']:g} s"
        return f"robot '{v}' is lost"


def load_events(path: str | Path, mission: Mission) -> list[Event]:
    """Read and check an events file against ``mission``; the events in time order.

    Raises
    ------
    EventsError
        The file cannot be read, is not TOML, or has invalid events (every problem listed).
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise EventsError(str(path), [Problem("", "no such file")]) from None
    except IsADirectoryError:
        raise EventsError(str(path), [Problem("", "is a directory, expected an events .toml file")]) from None
    except UnicodeDecodeError as e:
        raise EventsError(str(path), [Problem("", f"not a UTF-8 text file (byte {e.start}); expected TOML")]) from None
    except OSError as e:
        raise EventsError(str(path), [Problem("", f"cannot read: {e.strerror}")]) from None
    return loads_events(text, mission, source=str(path))


def loads_events(text: str, mission: Mission, source: str = "<string>") -> list[Event]:
    """:func:`load_events` from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise EventsError(source, [Problem("", f"not valid TOML: {e}")]) from None
    return events_from_dict(data, mission, source)


def _number(v: Any) -> TypeGuard[float]:
    """Whether ``v`` is a finite number (an int or a float, not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _vec2(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_number(x) for x in v)


def _table(raw: Any, path: str, keys: dict[str, str], problems: list[Problem]) -> dict[str, Any] | None:
    """A table with exactly ``keys`` (name -> 'str' | 'number' | 'positive' | 'vec2' | 'polygon'); None if
    unusable."""
    if not isinstance(raw, dict):
        problems.append(Problem(path, f"expected a table {{ {', '.join(keys)} }}, got {raw!r}"))
        return None
    ok = True
    for k in raw:
        if k not in keys:
            problems.append(Problem(f"{path}.{k}", f"unknown key '{k}' (valid: {', '.join(keys)})"))
            ok = False
    out: dict[str, Any] = {}
    for k, kind in keys.items():
        if k not in raw:
            problems.append(Problem(f"{path}.{k}", "required key is missing"))
            ok = False
            continue
        v = raw[k]
        if kind == "str" and not isinstance(v, str):
            problems.append(Problem(f"{path}.{k}", f"expected a name (string), got {v!r}"))
            ok = False
        elif kind == "vec2" and not _vec2(v):
            problems.append(Problem(f"{path}.{k}", f"expected [x, y] (2 finite numbers) [m], got {v!r}"))
            ok = False
        elif kind == "polygon" and (not isinstance(v, list) or not all(_vec2(p) for p in v) or polygon_problems(v)):
            why = polygon_problems(v) if isinstance(v, list) and all(_vec2(p) for p in v) else []
            problems.append(Problem(f"{path}.{k}", why[0] if why else f"expected [[x, y], ...] [m], got {v!r}"))
            ok = False
        elif kind == "positive" and not (_number(v) and v > 0):
            problems.append(Problem(f"{path}.{k}", f"must be a number > 0, got {v!r}"))
            ok = False
        else:
            out[k] = (
                tuple(float(x) for x in v)
                if kind == "vec2"
                else float(v)
                if kind == "positive"
                else tuple(tuple(float(x) for x in p) for p in v)
                if kind == "polygon"
                else v
            )
    return out if ok else None


def events_from_dict(data: dict[str, Any], mission: Mission, source: str = "<dict>") -> list[Event]:
    """Check events given as the TOML file's tables against ``mission`` (see :func:`load_events`); in a geographic
    mission, positions may be ``{ lat, lon }`` (:mod:`ntgdsl.mission.geo`)."""
    if isinstance(data, dict):
        data, geo_problems = resolve_event_positions(data, mission.mission.origin)
        if geo_problems:
            raise EventsError(source, geo_problems)
    problems: list[Problem] = []
    for k in data:
        if k != "events":
            problems.append(Problem(k, f"unknown key '{k}' (valid: events, an array of tables [[events]])"))
    raw = data.get("events", [])
    if not isinstance(raw, list):
        problems.append(Problem("events", f"expected an array of tables [[events]], got {raw!r}"))
        raw = []
    parsed: list[Event] = []
    for i, ev in enumerate(raw):
        path = f"events[{i}]"
        if not isinstance(ev, dict):
            problems.append(Problem(path, f"expected a table, got {ev!r}"))
            continue
        for k in ev:
            if k != "at" and k not in KINDS:
                problems.append(Problem(f"{path}.{k}", f"unknown key '{k}' (valid: at, {', '.join(KINDS)})"))
        at = ev.get("at")
        if "at" not in ev:
            problems.append(Problem(f"{path}.at", "required key is missing (when the event happens [s])"))
        elif not (_number(at) and at >= 0):
            problems.append(Problem(f"{path}.at", f"must be a number >= 0 [s], got {at!r}"))
            at = None
        kinds = [k for k in ev if k in KINDS]
        if len(kinds) != 1:
            got = f"got {', '.join(kinds)}" if kinds else "got none"
            problems.append(Problem(path, f"needs exactly one of {', '.join(KINDS)} ({got})"))
            continue
        kind = kinds[0]
        v = ev[kind]
        if kind == EventKind.ADD_ZONE:
            shape = (
                {"polygon": "polygon"}
                if isinstance(v, dict) and "polygon" in v
                else {"center": "vec2", "radius": "positive"}
            )
            value: Any = _table(v, f"{path}.{kind}", {"name": "str", **shape}, problems)
        elif kind == EventKind.MOVE_TARGET:
            value = _table(v, f"{path}.{kind}", {"name": "str", "position": "vec2"}, problems)
        elif kind == EventKind.DELAY:
            value = _table(v, f"{path}.{kind}", {"robot": "str", "seconds": "positive"}, problems)
        elif isinstance(v, str):
            value = v
        else:
            problems.append(Problem(f"{path}.{kind}", f"expected a name (string), got {v!r}"))
            value = None
        if value is not None and at is not None:
            parsed.append(Event(float(at), EventKind(kind), value, i))
    parsed.sort(key=lambda e: (e.at, e.index))
    problems += _check_names(parsed, mission)
    if problems:
        raise EventsError(source, problems)
    return parsed


def _check_names(events: list[Event], mission: Mission) -> list[Problem]:
    """Every name an event uses, against the world as the events before it left it."""
    zones = [z.name for z in mission.zones]
    targets = [t.name for t in mission.targets]
    robots = [r.name for r in mission.robots]
    out = []

    def one_of(name: str, have: list[str], what: str, path: str, at: float) -> bool:
        if name in have:
            return True
        out.append(
            Problem(path, f"unknown {what} '{name}' at t = {at:g} s ({what}s then: {', '.join(have) or 'none'})")
        )
        return False

    for ev in events:
        path, v = f"events[{ev.index}].{ev.kind}", ev.value
        if ev.kind == EventKind.ADD_ZONE:
            if v["name"] in zones or v["name"] in targets:
                out.append(
                    Problem(
                        f"{path}.name",
                        f"'{v['name']}' is taken at t = {ev.at:g} s (zones: "
                        f"{', '.join(zones) or 'none'}; targets: {', '.join(targets)})",
                    )
                )
            else:
                zones.append(v["name"])
        elif ev.kind == EventKind.REMOVE_ZONE:
            if one_of(v, zones, "zone", path, ev.at):
                zones.remove(v)
        elif ev.kind == EventKind.MOVE_TARGET:
            one_of(v["name"], targets, "target", f"{path}.name", ev.at)
        elif ev.kind == EventKind.DELAY:
            if one_of(v["robot"], robots, "robot", f"{path}.robot", ev.at):
                robot = mission.robot(v["robot"])
                if robot.moves_in_actions:
                    out.append(
                        Problem(
                            f"{path}.robot",
                            f"'{v['robot']}' is a {robot.dynamics}, which cannot stand "
                            "still (min_speed); delay robots of other models",
                        )
                    )
        elif ev.kind == EventKind.REMOVE_ROBOT:
            if one_of(v, robots, "robot", path, ev.at):
                robots.remove(v)
                if not robots:
                    out.append(Problem(path, f"removes the last robot at t = {ev.at:g} s"))
    return out


def apply_event(mission: Mission, event: Event) -> tuple[Mission, list[str]]:
    """The mission after ``event``, and a sentence per relation or formation it drops (a delay: unchanged)."""
    v = event.value
    if event.kind == EventKind.ADD_ZONE:
        zone: AnyZone = (
            PolygonZone(name=v["name"], polygon=v["polygon"])
            if "polygon" in v
            else Zone(name=v["name"], center=v["center"], radius=v["radius"])
        )
        return mission.model_copy(update={"zones": [*mission.zones, zone]}), []
    if event.kind == EventKind.REMOVE_ZONE:
        return mission.model_copy(update={"zones": [z for z in mission.zones if z.name != v]}), []
    if event.kind == EventKind.MOVE_TARGET:
        targets = [
            t.model_copy(update={"position": v["position"]}) if t.name == v["name"] else t for t in mission.targets
        ]
        return mission.model_copy(update={"targets": targets}), []
    if event.kind == EventKind.REMOVE_ROBOT:
        return without_robots(mission, {v})
    return mission, []
