"""The checks of a mission that its types cannot express, and :func:`validate_mission`.

Value ranges (a separation >= 0, a positive radius, ...), unique names, cross-references (an
activity's target, a relation's activities, a formation's robots), the keys of each robot's model
(:meth:`~ntgdsl.mission.schema.Robot.key_problems`) and the spline each model needs; then the
contradictions the file already shows (:mod:`ntgdsl.mission.static_checks`). Every problem is collected,
with its key path, the bad value and the valid choices.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ntgdsl.errors import MissionError, Problem
from ntgdsl.mission.polygon import polygon_problems
from ntgdsl.mission.relations import GAP_RELATIONS
from ntgdsl.mission.schema import Mission, Robot
from ntgdsl.mission.settings import POSITIVE_SOLVER_KEYS
from ntgdsl.mission.static_checks import static_problems
from ntgdsl.mission.zones import AnyZone, PolygonZone


def validate_mission(mission: Mission) -> Mission:
    """Check the cross-references and physical sense of a mission, and the contradictions it already
    shows (two starts closer than the separation, a start in a keep-out zone, ...: see
    :mod:`ntgdsl.mission.static_checks`).

    Returns the mission unchanged when it is valid.

    Raises
    ------
    MissionError
        Listing every problem found.
    """
    problems = mission_problems(mission)
    if problems:
        raise MissionError(mission.source, problems)
    return mission


def mission_problems(m: Mission) -> list[Problem]:
    """The schema's cross-references and value ranges, then the contradictions the file already shows
    (:mod:`ntgdsl.mission.static_checks`: starts, shared places and distance rules)."""
    return _value_problems(m) + static_problems(m)


def _value_problems(m: Mission) -> list[Problem]:
    """Value ranges, names, cross-references, the robots' model keys and the spline their models need."""
    robots: dict[str, Robot] = {}
    for r in m.robots:  # the first of duplicate names is the real one ("already robots[i]")
        robots.setdefault(r.name, r)
    return (
        _header(m)
        + _spline(m)
        + _cost(m)
        + _solver(m)
        + _names(m)
        + _places(m)
        + _robots(m)
        + _model_splines(m)
        + _relations(m, robots)
        + _formations(m, robots)
    )


def _adder(P: list[Problem]) -> Callable[[str, str], None]:
    """``add(path, message)``: append a problem to ``P``."""
    return lambda path, msg: P.append(Problem(path, msg))


def _duplicates(P: list[Problem], items: list[Any], table: str) -> None:
    """Empty and duplicate names of a table's entries."""
    seen: dict[str, int] = {}
    for i, it in enumerate(items):
        if not it.name.strip():
            P.append(Problem(f"{table}[{i}].name", "must not be empty"))
        elif it.name in seen:
            P.append(Problem(f"{table}[{i}].name", f"duplicate name '{it.name}' (already {table}[{seen[it.name]}])"))
        else:
            seen[it.name] = i


def _header(m: Mission) -> list[Problem]:
    """The ``[mission]`` table's values."""
    P: list[Problem] = []
    add = _adder(P)
    hdr = m.mission
    if not hdr.name.strip():
        add("mission.name", "must not be empty")
    if hdr.separation < 0:
        add("mission.separation", f"must be >= 0 [m], got {hdr.separation}")
    if hdr.communication_range is not None:
        if hdr.communication_range <= 0:
            add("mission.communication_range", f"must be > 0 [m], got {hdr.communication_range}")
        elif hdr.communication_range <= hdr.separation:
            add(
                "mission.communication_range",
                f"must exceed separation ({hdr.separation} m), got {hdr.communication_range}",
            )
    if hdr.temporal_margin <= 0:
        add("mission.temporal_margin", f"must be > 0 [s], got {hdr.temporal_margin}")
    return P


def _spline(m: Mission) -> list[Problem]:
    """The ``[spline]`` table's values."""
    P: list[Problem] = []
    add = _adder(P)
    sp = m.spline
    if sp.order < 2:
        add("spline.order", f"must be >= 2 (k), got {sp.order}")
    if sp.intervals < 1:
        add("spline.intervals", f"must be >= 1 (l), got {sp.intervals}")
    if sp.smoothness < 1:
        add("spline.smoothness", f"must be >= 1 (m, continuity of the curve), got {sp.smoothness}")
    if sp.smoothness >= sp.order:
        add("spline.smoothness", f"must be less than order ({sp.order}), got {sp.smoothness}")
    return P


def _cost(m: Mission) -> list[Problem]:
    """The ``[cost]`` table's weights."""
    P: list[Problem] = []
    add = _adder(P)
    if m.cost.time < 0:
        add("cost.time", f"must be >= 0, got {m.cost.time}")
    if m.cost.effort < 0:
        add("cost.effort", f"must be >= 0, got {m.cost.effort}")
    if m.cost.time == 0 and m.cost.effort == 0:
        add("cost", "time and effort weights are both 0: nothing to optimise")
    return P


def _solver(m: Mission) -> list[Problem]:
    """The ``[solver]`` table's values, the backend installed."""
    P: list[Problem] = []
    add = _adder(P)
    from ntgdsl.sqp.backends import known_backend_syntax  # lazy: the backends import numpy and scipy

    sv = m.solver
    bad_backend = known_backend_syntax(sv.backend)
    if bad_backend:
        add("solver.backend", bad_backend)
    if sv.region_facets < 3:
        add("solver.region_facets", f"must be >= 3, got {sv.region_facets}")
    for key in ("max_iterations", "samples_per_segment", "max_branches", "max_rounds"):
        if getattr(sv, key) < (2 if key == "samples_per_segment" else 1):
            add(f"solver.{key}", f"must be >= {2 if key == 'samples_per_segment' else 1}, got {getattr(sv, key)}")
    for key in POSITIVE_SOLVER_KEYS:
        if getattr(sv, key) is not None and getattr(sv, key) <= 0:
            add(f"solver.{key}", f"must be > 0, got {getattr(sv, key)}")
    if sv.time_limit is not None and sv.time_limit <= 0:
        add("solver.time_limit", f"must be > 0 [s], got {sv.time_limit}")
    if sv.margin < 0:
        add("solver.margin", f"must be >= 0 [m], got {sv.margin}")
    return P


def _names(m: Mission) -> list[Problem]:
    """Names: not empty, not twice in one table, no '.' in a robot's."""
    P: list[Problem] = []
    add = _adder(P)
    _duplicates(P, m.targets, "targets")
    _duplicates(P, m.zones, "zones")
    _duplicates(P, m.robots, "robots")
    for i, r in enumerate(m.robots):
        if "." in r.name:
            add(f"robots[{i}].name", f"must not contain '.', got '{r.name}'")
        _duplicates(P, r.activities, f"robots[{i}].activities")
    return P


def _places(m: Mission) -> list[Problem]:
    """Target and zone radii; no target centre inside a keep-out zone."""
    P: list[Problem] = []
    add = _adder(P)
    for i, t in enumerate(m.targets):
        if t.radius <= 0:
            add(f"targets[{i}].radius", f"must be > 0 [m], got {t.radius}")
    valid: list[AnyZone] = []  # zones whose shape is sound: only those are asked what lies inside them
    for i, z in enumerate(m.zones):
        if isinstance(z, PolygonZone):
            for problem in polygon_problems(z.polygon):
                add(f"zones[{i}].polygon", f"zone '{z.name}' {problem}")
            if not polygon_problems(z.polygon):
                valid.append(z)
        elif z.radius <= 0:
            add(f"zones[{i}].radius", f"must be > 0 [m], got {z.radius}")
        else:
            valid.append(z)

    def in_zone(pt: tuple[float, float]) -> str | None:
        for z in valid:
            if z.clearance(np.array([pt]))[0] < 0.0:
                return z.name
        return None

    for i, t in enumerate(m.targets):
        zone = in_zone(t.position)
        if zone:
            add(
                f"targets[{i}].position",
                f"target '{t.name}' centre {list(t.position)} is inside keep-out zone '{zone}'",
            )
    return P


def _robots(m: Mission) -> list[Problem]:
    """Each robot's model keys and activities."""
    P: list[Problem] = []
    add = _adder(P)
    if not m.robots:
        add("robots", "a mission needs at least one [[robots]] entry")
    target_names = [t.name for t in m.targets]
    declared = ", ".join(target_names) if target_names else "none declared"
    for i, r in enumerate(m.robots):
        base = f"robots[{i}]"
        for path, msg in r.key_problems():  # its dynamics is one of the models: the schema saw to that
            add(f"{base}.{path}", msg)
        if not r.activities:
            add(f"{base}.activities", f"robot '{r.name}' needs at least one activity")
        names = {a.name for a in r.activities}
        for j, a in enumerate(r.activities):
            ap = f"{base}.activities[{j}]"
            if a.name.startswith("to_") and a.name[3:] in names:
                add(f"{ap}.name", f"'{a.name}' is the name of the transit to '{a.name[3:]}'; choose another name")
            if a.target not in target_names:
                add(f"{ap}.target", f"unknown target '{a.target}' (declared: {declared})")
            if a.min_duration < 0:
                add(f"{ap}.min_duration", f"must be >= 0 [s], got {a.min_duration}")
            if a.max_duration is not None:
                if a.max_duration <= 0:
                    add(f"{ap}.max_duration", f"must be > 0 [s], got {a.max_duration}")
                elif a.max_duration < a.min_duration:
                    add(
                        f"{ap}.max_duration",
                        f"max_duration {a.max_duration} is less than min_duration {a.min_duration}",
                    )
            if a.earliest_start is not None and a.earliest_start < 0:
                add(f"{ap}.earliest_start", f"must be >= 0 [s], got {a.earliest_start}")
            if a.latest_end is not None and a.latest_end <= 0:
                add(f"{ap}.latest_end", f"must be > 0 [s], got {a.latest_end}")
            if a.earliest_start is not None and a.latest_end is not None and a.latest_end < a.earliest_start:
                add(f"{ap}.latest_end", f"latest_end {a.latest_end} is before earliest_start {a.earliest_start}")
    return P


def _model_splines(m: Mission) -> list[Problem]:
    """The spline every robot's model needs."""
    P: list[Problem] = []
    add = _adder(P)
    for dyn, cls in sorted({r.dynamics: type(r) for r in m.robots}.items()):
        need_k, need_m = cls.spline_requirements
        if m.spline.order < need_k:
            add("spline.order", f"dynamics '{dyn}' needs order >= {need_k}, got {m.spline.order}")
        if m.spline.smoothness < need_m:
            add(
                "spline.smoothness",
                f"dynamics '{dyn}' needs smoothness >= {need_m} (continuous velocity), got {m.spline.smoothness}",
            )
    return P


def _relations(m: Mission, robots: dict[str, Robot]) -> list[Problem]:
    """Relations: known activities, gaps only where they apply."""
    P: list[Problem] = []
    add = _adder(P)
    robot_list = ", ".join(robots) if robots else "none declared"
    for i, rel in enumerate(m.relations):
        base = f"relations[{i}]"
        for key in ("first", "second"):
            ref = getattr(rel, key)
            robot, dot, act = ref.partition(".")
            if not dot or not robot or not act:
                add(f"{base}.{key}", f"expected 'robot.activity', got '{ref}'")
            elif robot not in robots:
                add(f"{base}.{key}", f"unknown activity '{ref}' (robots: {robot_list})")
            elif act not in [a.name for a in robots[robot].activities]:
                acts = ", ".join(a.name for a in robots[robot].activities) or "none"
                add(f"{base}.{key}", f"unknown activity '{ref}' ({robot} has: {acts})")
        if rel.first == rel.second:
            add(f"{base}.second", f"relation of activity '{rel.first}' with itself")
        for key in ("min_gap", "max_gap"):
            val = getattr(rel, key)
            if val is not None and not rel.disjunctive and rel.relation not in GAP_RELATIONS:
                add(f"{base}.{key}", f"only before/after take a gap, not '{rel.relation}'")
            elif val is not None and not set(rel.alternatives) & set(GAP_RELATIONS):
                add(
                    f"{base}.{key}",
                    f"applies to the before/after members of a relation list, and {rel.relation_text} has none",
                )
            elif val is not None and val < 0:
                add(f"{base}.{key}", f"must be >= 0 [s], got {val}")
        if rel.min_gap is not None and rel.max_gap is not None and rel.max_gap < rel.min_gap:
            add(f"{base}.max_gap", f"max_gap {rel.max_gap} is less than min_gap {rel.min_gap}")
    return P


def _formations(m: Mission, robots: dict[str, Robot]) -> list[Problem]:
    """Formations: known members and activity, distances or offsets, offsets that hold from the start."""
    P: list[Problem] = []
    add = _adder(P)
    robot_list = ", ".join(robots) if robots else "none declared"
    _duplicates(P, m.formations, "formations")
    for i, f in enumerate(m.formations):
        base = f"formations[{i}]"
        if len(f.robots) < 2:
            add(f"{base}.robots", f"a formation needs at least two robots, got {f.robots}")
        seen: set[str] = set()
        for j, rn in enumerate(f.robots):
            if rn not in robots:
                add(f"{base}.robots[{j}]", f"unknown robot '{rn}' (robots: {robot_list})")
            elif rn in seen:
                add(f"{base}.robots[{j}]", f"robot '{rn}' listed twice")
            elif f.activity not in [a.name for a in robots[rn].activities]:
                acts = ", ".join(a.name for a in robots[rn].activities) or "none"
                add(
                    f"{base}.activity",
                    f"activity '{f.activity}' is not an activity of member robot '{rn}' ({rn} has: {acts})",
                )
            seen.add(rn)
        if f.min_distance is not None and f.min_distance < 0:
            add(f"{base}.min_distance", f"must be >= 0 [m], got {f.min_distance}")
        if f.max_distance is not None:
            if f.max_distance <= 0:
                add(f"{base}.max_distance", f"must be > 0 [m], got {f.max_distance}")
            elif f.max_distance <= (f.min_distance if f.min_distance is not None else m.mission.separation):
                add(f"{base}.max_distance", f"must exceed min_distance, got {f.max_distance}")
        if f.offsets is not None:
            if len(f.offsets) != len(f.robots):
                add(f"{base}.offsets", f"expected one [x, y] per robot ({len(f.robots)}), got {len(f.offsets)}")
            elif tuple(f.offsets[0]) != (0.0, 0.0):
                add(
                    f"{base}.offsets[0]", f"the first robot is the reference: expected [0, 0], got {list(f.offsets[0])}"
                )
            if f.max_distance is not None or f.min_distance is not None:
                add(f"{base}.offsets", "give either offsets or min/max_distance, not both")
            elif (
                len(f.offsets) == len(f.robots)
                and f.phase in ("transit", "both")
                and all(rn in robots for rn in f.robots)
            ):
                # holding from t = 0 (the formation's activity is every member's first): starts must match
                members = [robots[rn] for rn in f.robots]
                if all(r.activities and r.activities[0].name == f.activity for r in members):
                    s0 = members[0].start
                    for j, r in enumerate(members[1:], start=1):
                        want = (s0[0] + f.offsets[j][0] - f.offsets[0][0], s0[1] + f.offsets[j][1] - f.offsets[0][1])
                        if math.dist(want, r.start) > 1e-9:
                            add(
                                f"{base}.offsets[{j}]",
                                f"the formation holds from t = 0 (phase '{f.phase}' of the first "
                                f"activity), so '{r.name}' must start at {list(want)}, not {list(r.start)}",
                            )
    return P
