"""Contradictions a mission file already shows: found at load time, before any solve.

Two robots must be at given places at one instant in these cases, and the mission's distance
rules must hold between them there:

* at t = 0 every robot is at its start;
* at the end every robot is at the end of its last action, inside that target (a robot that has
  finished stays where it ended, and the separation and range hold until the last one finishes);
* an Allen relation other than ``before`` / ``after`` makes two actions share at least one instant;
* a formation's segments start and end together, so its members start their formation actions
  at one instant; members held at ``offsets`` are exact translates of each other.

The rules are ``mission.separation`` and ``communication_range`` between any two robots, and a
formation's own ``min_distance`` / ``max_distance`` or ``offsets`` between its members. Besides
these: a start inside a keep-out zone, and a target that lies wholly inside one.

Every check is certain: it reports only what no trajectory the planner can produce satisfies, never
a mission that could be solvable. The geometry is the planner's: a robot in an action keeps its
whole curve in the regular polygon of ``solver.region_facets`` facets inscribed in the target
circle (so two robots in one target are at most the polygon's diameter apart: 2 r for an even
number of facets, 2 r cos(pi / 2N) for an odd one), and a keep-out zone is inflated by the robot's
``safety_radius``. Between two different targets the circles are used (the polygons lie inside
them, so the bound is safe). A shortfall up to the feasibility tolerance [m] (``Mission.solver_scales``) is not
reported:
the solver accepts it.
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import NamedTuple

import numpy as np

from ntgdsl.errors import Problem
from ntgdsl.mission.polygon import polygon_problems
from ntgdsl.mission.schema import Activity, Formation, Mission, Robot, Target
from ntgdsl.mission.zones import PolygonZone

OVERLAPPING = (
    "meets",
    "met_by",
    "overlaps",
    "overlapped_by",
    "starts",
    "started_by",
    "during",
    "contains",
    "finishes",
    "finished_by",
    "equals",
)
"""Allen relations that make two intervals share at least one instant (all but before / after)."""


def static_problems(m: Mission) -> list[Problem]:
    """Every contradiction between the mission's places and distance rules that shows without solving.

    Values that are invalid for other reasons (unknown names, non-positive radii) are skipped here:
    :func:`ntgdsl.mission.validate_mission` reports them.

    Parameters
    ----------
    m
        The mission (already type-checked).

    Returns
    -------
    list of Problem
        Grouped by check: starts, activities, relations, formations.
    """
    c = _Checks(m)
    return c.starts() + c.activities() + c.relations() + c.formations()


def _m(x: float) -> str:
    """A computed length [m] for a message."""
    return f"{x:.4g}"


def polygon_diameter(radius: float, facets: int | None) -> float:
    """Largest distance [m] between two points of the regular polygon of ``facets`` facets inscribed in
    a circle of ``radius`` [m] (opposite vertices for an even number; the circle's 2 r for ``None``)."""
    if facets is None or facets % 2 == 0:
        return 2 * radius
    return 2 * radius * math.cos(math.pi / (2 * facets))


def _nearest_cos(angle: float, offset: float, step: float) -> float:
    """cos of the angle [rad] from ``angle`` to the nearest of ``offset + k step``."""
    d = (angle - offset) % step
    return math.cos(min(d, step - d))


def offset_fits(delta: tuple[float, float], a: Target, b: Target, facets: int | None, tol: float = 0.0) -> bool:
    """Whether a point p of target ``a``'s polygon has p + ``delta`` [m] in target ``b``'s polygon.

    That is: delta - (c_b - c_a) lies in r_b P + r_a (-P), with P the unit polygon of the planner
    (a facet facing +x, vertices at pi/N + 2 pi k / N). That Minkowski sum has the facet normals
    of P (support r_b cos(pi/N) + r_a h(-n)) and of -P (r_b h(-n) + r_a cos(pi/N)), with
    h(-n) = cos(pi/N) for an even N and 1 (a vertex) for an odd one; in each family the binding
    normal is the nearest in angle. Circles for ``facets = None``.
    """
    x = (delta[0] - (b.position[0] - a.position[0]), delta[1] - (b.position[1] - a.position[1]))
    rho = math.hypot(*x)
    if facets is None:
        return rho <= a.radius + b.radius + tol
    N = facets
    phi, step, c = math.atan2(x[1], x[0]), 2 * math.pi / N, math.cos(math.pi / N)
    back = c if N % 2 == 0 else 1.0  # support of P opposite a facet normal
    return (
        rho * _nearest_cos(phi, 0.0, step) <= b.radius * c + a.radius * back + tol
        and rho * _nearest_cos(phi, math.pi, step) <= b.radius * back + a.radius * c + tol
    )


class _Span(NamedTuple):
    """How far apart [m] two robots can be at one instant, and how a message names their places."""

    near: float
    far: float
    place: str = ""
    far_why: str = ""
    near_why: str = ""


def _exactly(d: float) -> _Span:
    """Two robots at known points, ``d`` [m] apart."""
    return _Span(d, d)


class _Checks:
    """The checks, sharing the mission's lookups; each method returns its problems."""

    def __init__(self, m: Mission) -> None:
        self.m = m
        hdr, sv = m.mission, m.solver
        self.sep = hdr.separation if hdr.separation > 0 else 0.0
        rng = hdr.communication_range
        self.range = rng if rng is not None and rng > self.sep else None
        tol = (
            sv.feasibility_tolerance if sv.feasibility_tolerance is not None else m.solver_scales.feasibility_tolerance
        )
        self.tol = tol if tol > 0 else 0.0
        self.facets = sv.region_facets if sv.region_facets >= 3 else None
        self.robots: dict[str, tuple[int, Robot]] = {}
        for i, r in enumerate(m.robots):
            self.robots.setdefault(r.name, (i, r))
        self.targets: dict[str, Target] = {}
        for t in m.targets:
            if t.radius > 0:
                self.targets.setdefault(t.name, t)

    # ------------------------------------------------------------------ helpers

    def _activity(self, robot: Robot, name: str) -> tuple[int, Activity] | None:
        return next(((j, a) for j, a in enumerate(robot.activities) if a.name == name), None)

    def _places(self, a: Target, b: Target) -> _Span:
        """How far apart a point of target a and one of target b can be."""
        if a is b:
            far = polygon_diameter(a.radius, self.facets)
            if self.facets is None:
                why = f" and two points of it are at most {_m(far)} m apart"
            else:
                why = (
                    f" and two points of its inscribed {self.facets}-gon (solver.region_facets) are at most "
                    f"{_m(far)} m apart"
                )
                if self.facets % 2:
                    why += f" (an even region_facets allows {_m(2 * a.radius)} m)"
            return _Span(0.0, far, f"target '{a.name}' (radius {a.radius:g} m)", why)
        d = math.dist(a.position, b.position)
        near, far = max(d - a.radius - b.radius, 0.0), d + a.radius + b.radius
        place = f"targets '{a.name}' and '{b.name}' (radii {a.radius:g} and {b.radius:g} m, centres {_m(d)} m apart)"
        return _Span(
            near,
            far,
            place,
            f" and their points are at most {_m(far)} m apart",
            f" and their points are at least {_m(near)} m apart",
        )

    def _rules(self, span: _Span, lower: list[tuple[float, str]], upper: list[tuple[float, str]]) -> list[str]:
        """The distance rules (value [m], name) that no two points ``span.near``..``span.far`` apart meet."""
        out = [f"{name} is {v:g} m{span.far_why}" for v, name in lower if v > span.far + self.tol]
        out += [f"{name} is {v:g} m{span.near_why}" for v, name in upper if span.near > v + self.tol]
        return out

    def _team_rules(self) -> tuple[list[tuple[float, str]], list[tuple[float, str]]]:
        lower = [(self.sep, "mission.separation")] if self.sep > 0 else []
        upper = [(self.range, "mission.communication_range")] if self.range is not None else []
        return lower, upper

    # ------------------------------------------------------------------ checks

    def starts(self) -> list[Problem]:
        """Starts inside a keep-out zone (inflated by the safety radius); two starts that break the
        separation or the communication range at t = 0."""
        P: list[Problem] = []
        for i, r in enumerate(self.m.robots):
            r_s = max(r.safety_radius, 0.0)
            for z in self.m.zones:
                if isinstance(z, PolygonZone):
                    c = float(z.clearance(np.array([r.start]))[0]) if not polygon_problems(z.polygon) else np.inf
                    if c < r_s - self.tol:
                        P.append(Problem(f"robots[{i}].start", self._start_in_polygon(r.start, z.name, c, r_s)))
                    continue
                d, R = math.dist(r.start, z.center), z.radius + r_s
                if z.radius > 0 and d < R - self.tol:
                    P.append(
                        Problem(
                            f"robots[{i}].start",
                            f"start {list(r.start)} is inside keep-out zone '{z.name}' "
                            f"({_m(d)} m from its centre, closer than its radius {z.radius:g} m + the robot's "
                            f"safety_radius {r_s:g} m)",
                        )
                    )
        lower, upper = self._team_rules()
        for (_, a), (j, b) in combinations(enumerate(self.m.robots), 2):
            d = math.dist(a.start, b.start)
            for rule in self._rules(_exactly(d), lower, upper):
                P.append(
                    Problem(
                        f"robots[{j}].start",
                        f"robots '{a.name}' and '{b.name}' start {_m(d)} m apart "
                        f"({list(a.start)} and {list(b.start)}), but {rule} (every robot is at its start "
                        "at t = 0)",
                    )
                )
        return P

    @staticmethod
    def _start_in_polygon(start: tuple[float, float], zone: str, c: float, r_s: float) -> str:
        """The message of a start at clearance c [m] from polygon zone ``zone``, with safety radius r_s [m]."""
        if c < 0:
            return f"start {list(start)} is inside keep-out zone '{zone}' (a polygon: {_m(-c)} m inside it)"
        return (
            f"start {list(start)} is inside keep-out zone '{zone}' inflated by the robot's safety_radius {r_s:g} m "
            f"(a polygon: {_m(c)} m from it)"
        )

    def _target_in_polygon(self, i: int, j: int, r: Robot, t: Target, z: PolygonZone) -> list[Problem]:
        """Robot i's activity j at target t, if t lies wholly inside polygon zone z inflated by r's safety radius:
        every point of the target is within ``clearance(centre) + radius`` of the polygon (the clearance changes
        by at most the distance moved). A centre inside the polygon itself is reported at targets[..] already."""
        if polygon_problems(z.polygon):
            return []
        c = float(z.clearance(np.array([t.position]))[0])
        r_s = max(r.safety_radius, 0.0)
        if c < 0.0 or c + t.radius >= r_s - self.tol:
            return []
        return [
            Problem(
                f"robots[{i}].activities[{j}].target",
                f"target '{t.name}' lies wholly inside keep-out zone '{z.name}' inflated by {r.name}'s "
                f"safety_radius: its farthest point is {_m(c + t.radius)} m from the polygon, within "
                f"{r.safety_radius:g} m",
            )
        ]

    def activities(self) -> list[Problem]:
        """A target that lies wholly inside a keep-out zone inflated by the visiting robot's safety radius;
        two robots whose last targets cannot hold them by the separation and range rules, where they stay."""
        P: list[Problem] = []
        for i, r in enumerate(self.m.robots):
            for j, act in enumerate(r.activities):
                t = self.targets.get(act.target)
                if t is None:
                    continue
                for z in self.m.zones:
                    if isinstance(z, PolygonZone):
                        P += self._target_in_polygon(i, j, r, t, z)
                        continue
                    d, R = math.dist(t.position, z.center), z.radius + max(r.safety_radius, 0.0)
                    # a centre inside the zone itself is reported at targets[..].position already
                    if z.radius > 0 and z.radius <= d and d + t.radius < R - self.tol:
                        P.append(
                            Problem(
                                f"robots[{i}].activities[{j}].target",
                                f"target '{t.name}' lies wholly inside keep-out zone '{z.name}' inflated by "
                                f"{r.name}'s safety_radius: its farthest point is {_m(d + t.radius)} m from "
                                f"the zone's centre, within {z.radius:g} + {r.safety_radius:g} m",
                            )
                        )
        lower, upper = self._team_rules()
        last = [
            (i, r, len(r.activities) - 1, self.targets.get(r.activities[-1].target))
            for i, r in enumerate(self.m.robots)
            if r.activities
        ]
        for (_, a, _, ta), (j, b, k, tb) in combinations(last, 2):
            if ta is None or tb is None:
                continue
            span = self._places(ta, tb)
            for rule in self._rules(span, lower, upper):
                P.append(
                    Problem(
                        f"robots[{j}].activities[{k}].target",
                        f"robots '{a.name}' and '{b.name}' end in {span.place}, where a robot that has "
                        f"finished stays until the last one finishes, but {rule}",
                    )
                )
        return P

    def relations(self) -> list[Problem]:
        """Two actions that share an instant (any relation but before / after; for a list of relations, every
        member one of those) at places that cannot hold their robots by the separation and range rules."""
        P: list[Problem] = []
        lower, upper = self._team_rules()
        for k, rel in enumerate(self.m.relations):
            if not all(r in OVERLAPPING for r in rel.alternatives):
                continue
            first, second = self._ref(rel.first), self._ref(rel.second)
            if first is None or second is None or first[0] is second[0]:
                continue  # unknown (reported elsewhere), or one robot's own activities (the timing check's)
            (ra, ta), (rb, tb) = first, second
            span = self._places(ta, tb)
            for rule in self._rules(span, lower, upper):
                P.append(
                    Problem(
                        f"relations[{k}]",
                        f"{rel.first} {rel.relation_text} {rel.second} puts {ra.name} and "
                        f"{rb.name} in {span.place} at one instant, but {rule}",
                    )
                )
        return P

    def _ref(self, ref: str) -> tuple[Robot, Target] | None:
        robot, _, act = ref.partition(".")
        r = self.robots.get(robot)
        if r is None:
            return None
        found = self._activity(r[1], act)
        t = self.targets.get(found[1].target) if found is not None else None
        return (r[1], t) if t is not None else None

    def formations(self) -> list[Problem]:
        """A formation's own rules against the separation and range, against the starts when it holds from
        t = 0, and against the targets where its members start their formation actions together."""
        P: list[Problem] = []
        team_lower, team_upper = self._team_rules()
        for k, f in enumerate(self.m.formations):
            base = f"formations[{k}]"
            members: list[tuple[int, Robot, Target | None]] = []
            for j, name in enumerate(f.robots):
                found = self.robots.get(name)
                act = self._activity(found[1], f.activity) if found is not None else None
                if found is None or act is None or any(r.name == name for _, r, _ in members):
                    continue  # unknown robot or activity, or listed twice: reported elsewhere
                members.append((j, found[1], self.targets.get(act[1].target)))
            if f.offsets is not None:
                if len(f.offsets) == len(f.robots) and f.min_distance is None and f.max_distance is None:
                    P += self._offsets(f, f.offsets, base, members, team_lower, team_upper)
                continue
            dmin = f.min_distance if f.min_distance is not None else self.sep
            if dmin < 0 or (f.max_distance is not None and f.max_distance <= 0):
                continue  # reported elsewhere
            lower = team_lower + ([(dmin, "its min_distance")] if dmin > self.sep else [])
            upper = team_upper + ([(f.max_distance, "its max_distance")] if f.max_distance is not None else [])
            if (
                f.max_distance is not None
                and f.min_distance is not None
                and f.min_distance < f.max_distance
                and self.sep > f.max_distance + self.tol
            ):  # (max_distance <= min_distance is reported already)
                P.append(
                    Problem(
                        f"{base}.max_distance",
                        f"max_distance {f.max_distance:g} m is less than "
                        f"mission.separation {self.sep:g} m, which holds between the members too",
                    )
                )
                continue
            from_start = f.phase in ("transit", "both") and all(
                r.activities[0].name == f.activity for _, r, _ in members
            )
            for (_, a, ta), (j, b, tb) in combinations(members, 2):
                if from_start:
                    d = math.dist(a.start, b.start)
                    for rule in self._rules(_exactly(d), lower[len(team_lower) :], upper[len(team_upper) :]):
                        P.append(
                            Problem(
                                f"{base}.robots[{j}]",
                                f"formation '{f.name}' holds from t = 0 (phase "
                                f"'{f.phase}' of every member's first activity), but '{a.name}' and "
                                f"'{b.name}' start {_m(d)} m apart and {rule}",
                            )
                        )
                if ta is None or tb is None:
                    continue
                span = self._places(ta, tb)
                for rule in self._rules(span, lower, upper):
                    P.append(
                        Problem(
                            base,
                            f"formation '{f.name}' starts the '{f.activity}' actions of '{a.name}' and "
                            f"'{b.name}' at one instant, in {span.place}, but {rule}",
                        )
                    )
        return P

    def _offsets(
        self,
        f: Formation,
        offsets: list[tuple[float, float]],
        base: str,
        members: list[tuple[int, Robot, Target | None]],
        lower: list[tuple[float, str]],
        upper: list[tuple[float, str]],
    ) -> list[Problem]:
        """Members held at fixed offsets (``f.offsets``, [m]): their constant distances against the separation and
        range rules (``lower``, ``upper``: distance [m] and the rule's name), and whether their formation targets
        admit the offset."""
        P: list[Problem] = []
        for (i, a, ta), (j, b, tb) in combinations(members, 2):
            delta = (offsets[j][0] - offsets[i][0], offsets[j][1] - offsets[i][1])
            d = math.hypot(*delta)
            for rule in self._rules(_exactly(d), lower, upper):
                P.append(
                    Problem(
                        f"{base}.offsets[{j}]",
                        f"formation '{f.name}' holds '{a.name}' and '{b.name}' "
                        f"{_m(d)} m apart (offsets {list(offsets[i])} and {list(offsets[j])}), but {rule}",
                    )
                )
            if ta is None or tb is None or offset_fits(delta, ta, tb, self.facets, self.tol):
                continue
            gon = f"inscribed {self.facets}-gon of solver.region_facets" if self.facets is not None else ""
            if ta is tb:
                why = (
                    f"no two points of target '{ta.name}' (radius {ta.radius:g} m{'; its ' + gon if gon else ''}) "
                    "are that far apart in that direction"
                )
            else:
                why = f"no point of target '{ta.name}' has one of target '{tb.name}' there"
                why += f" (each its {gon})" if gon else ""
            P.append(
                Problem(
                    f"{base}.offsets[{j}]",
                    f"formation '{f.name}' starts the '{f.activity}' actions of "
                    f"'{a.name}' and '{b.name}' at one instant, '{b.name}' at [{_m(delta[0])}, {_m(delta[1])}] "
                    f"m from '{a.name}', but {why}",
                )
            )
        return P
