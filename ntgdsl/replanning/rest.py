"""What is left of each robot at a re-solve's time ``at`` (:func:`robot_rest`): its segment under way, its state
then, a wait if it is held up, and its remaining activities on the re-solve's clock (times from ``at``).

A wait is an activity of its own, at a zero-radius target where the robot stands (:attr:`Rest.hold`); an action
under way whose target has moved away from the robot finishes at the target as the plan had it (a copy of the old
target, :attr:`Rest.kept`). Both get names no activity or target of the mission has (:func:`fresh_name`); what
they are is said by the fields that hold them, not by their names.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ntgdsl.errors import ReplanError
from ntgdsl.mission import Activity, AnyRobot, Mission, Target
from ntgdsl.replanning.replanned import PlanPiece
from ntgdsl.replanning.start_state import RobotState, inside_polygon, nudged_into, start_for_plan
from ntgdsl.solution.solution import SegmentPlan

MIN_PART = 1e-3
"""[s] Shortest remainder of a cut segment and shortest hold a re-solve plans."""
TIME_EPS = 1e-9
"""[s] A boundary this close after ``at`` is in the past."""


def fresh_name(base: str, taken: Iterable[str]) -> str:
    """``base``, or ``base #2``, ``base #3``, ...: the first that is not ``taken``."""
    used = set(taken)
    name, k = base, 1
    while name in used:
        k += 1
        name = f"{base} #{k}"
    return name


class First(NamedTuple):
    """A robot's first segment of the re-solve: the plan's segment under way at ``at`` and how it is resumed."""

    seg: SegmentPlan
    """The plan's segment under way."""
    state: RobotState
    """The robot's state at ``at`` (where the re-solve starts it)."""
    hold: float
    """How long it waits first [s] (0: no wait)."""
    spent: float
    """Time already spent in the segment, the wait included [s]."""


@dataclass
class Rest:
    """What is left of one robot (see the module docstring)."""

    robot: AnyRobot
    """The robot on the re-solve's clock: its start the state at ``at``, its activities those left."""
    first: First
    hold: str | None = None
    """The name of its wait activity, if it is held up."""
    kept: tuple[str, Target] | None = None
    """(activity, target) when its action under way finishes at its target's old place."""
    targets: list[Target] = field(default_factory=list)
    """Targets the re-solve adds for it (its wait's, its old place's)."""
    resumed: list[str] = field(default_factory=list)
    """Its activities that continue without a transit (the wait, the action under way)."""


def _shift(a: Activity, at: float, spent: float | None = None) -> Activity:
    """The activity on the remaining mission's clock; ``spent`` [s]: its action is under way, that long."""
    upd: dict = {"latest_end": None if a.latest_end is None else a.latest_end - at}
    if spent is None:
        es = a.earliest_start
        upd["earliest_start"] = es - at if es is not None and es - at > 0 else None
    else:
        upd["earliest_start"] = None
        upd["min_duration"] = max(a.min_duration - spent, 0.0)
        upd["max_duration"] = None if a.max_duration is None else a.max_duration - spent
    return a.model_copy(update=upd)


def _cut_piece(pieces: list[PlanPiece], at: float) -> list[PlanPiece]:
    """The pieces in effect before ``at``, the last one cut there."""
    out = []
    for p in pieces:
        if p.start < at - TIME_EPS:
            out.append(PlanPiece(p.segment, p.start, p.duration, min(p.until, at), p.cx, p.cy, p.hold))
    return out


def robot_rest(
    robot: AnyRobot,
    segs: list[SegmentPlan],
    k: int,
    pcs: list[PlanPiece],
    mission: Mission,
    at: float,
    measured: RobotState | None,
    plan_mission: Mission | None,
    kept: tuple[str, Target] | None,
    notes: list[str],
) -> Rest:
    """What is left of ``robot``, whose segment ``segs[k]`` is under way at ``at`` (``pcs``: its plan's pieces;
    ``measured``: its measured state, if any; ``kept``: where the old plan already kept its action under way)."""
    targets = {t.name: t for t in mission.targets}
    seg = segs[k]
    state, moved = start_for_plan(robot, pcs, seg, targets, mission, at, measured)
    notes += moved
    acts = list(robot.activities)
    j = next(i for i, a in enumerate(acts) if a.name == seg.activity)
    out = Rest(robot, First(seg, state, 0.0, 0.0))
    new_acts = []
    hold = state.hold if state.hold > MIN_PART else 0.0
    if hold:
        if robot.moves_in_actions:
            raise ReplanError(f"{robot.name}: a {robot.dynamics} cannot stand still (hold {hold:g} s)")
        out.hold = fresh_name("hold", [a.name for a in acts])
        where = fresh_name(f"{robot.name} holds", targets)
        out.targets.append(Target(name=where, position=state.position, radius=0.0))
        new_acts.append(Activity(name=out.hold, target=where, min_duration=hold, max_duration=hold))
        out.resumed.append(out.hold)
    spent = at - seg.start + hold
    if seg.kind == "action":
        act = _shift(acts[j], at, spent)
        was, state = _place_kept(robot.name, seg, state, targets, plan_mission, kept, at, notes)
        if was is not None:
            out.targets.append(was)
            act = act.model_copy(update={"target": was.name})
            out.kept = (act.name, was)
        new_acts.append(act)
        out.resumed.append(acts[j].name)
    else:
        new_acts.append(_shift(acts[j], at))
    new_acts += [_shift(a, at) for a in acts[j + 1 :]]
    upd: dict = {"start": state.position, "activities": new_acts}
    if "start_velocity" in type(robot).model_fields:
        upd["start_velocity"] = (0.0, 0.0) if hold else state.velocity
    if "start_heading" in type(robot).model_fields:
        upd["start_heading"] = state.heading
    out.robot = robot.model_copy(update=upd)
    out.first = First(seg, state, hold, spent)
    return out


def _place_kept(
    robot: str,
    seg: SegmentPlan,
    state: RobotState,
    targets: dict[str, Target],
    plan_mission: Mission | None,
    kept: tuple[str, Target] | None,
    at: float,
    notes: list[str],
) -> tuple[Target | None, RobotState]:
    """The target as the plan had it, for the rest of an action under way at ``at`` whose target has moved away
    from the robot (it is outside the target's region as it is now, in or next to the region as it was): the
    action finishes where it started (a copy of the old target under a fresh name), and the target's later visits
    go to where it is now. A start a noise step (:data:`~ntgdsl.replanning.start_state.NUDGE` of the radius)
    outside the old region is moved into it, as :func:`~ntgdsl.replanning.start_state.start_for_plan` does for a
    target that has not moved. Returns (the target, or None where the action can go on at the target as it is or the
    robot is in neither region, which the re-solve then
    reports; the start state). ``kept``: (activity, target) where the old plan already kept an action there
    (:func:`kept_places`)."""
    if plan_mission is None:
        return None, state
    facets = plan_mission.solver.region_facets
    now = targets.get(seg.target or "")
    again = kept is not None and kept[0] == seg.activity
    old = (
        kept[1] if again and kept is not None else next((t for t in plan_mission.targets if t.name == seg.target), None)
    )
    if now is None or old is None or (old.position, old.radius) == (now.position, now.radius):
        return None, state
    if inside_polygon(state.position, now, facets):
        return None, state
    pos = np.asarray(state.position, dtype=float)
    q = nudged_into(pos, old, facets)
    if q is None:
        return None, state
    off = float(np.hypot(*(q - pos)))
    if off > 0.0:
        notes.append(
            f"{robot} starts the re-solve at t = {at:.2f} s {off:.3g} m from where it is, inside target "
            f"'{now.name}' as it was (its action is under way there)"
        )
        state = RobotState((float(q[0]), float(q[1])), state.velocity, state.heading, state.hold)
    if again:
        return old, state
    notes.append(
        f"{robot} finishes {seg.name} where it started it: target '{now.name}' moved away from it by "
        f"t = {at:.2f} s (its later visits go to where it is now)"
    )
    return old.model_copy(update={"name": fresh_name(f"{now.name} (as it was, {robot})", targets)}), state


def into_formations(
    mission: Mission, robots: list[AnyRobot], firsts: dict[str, First], at: float, notes: list[str]
) -> list[AnyRobot]:
    """Members of a fixed-offset formation under way at ``at`` start at their offsets: measured positions a
    noise step off them are moved, least-squares, onto the nearest formation (and share one velocity), else
    the offset rows and the start rows could not all hold."""
    by_name = {r.name: i for i, r in enumerate(robots)}
    for f in mission.formations:
        if f.offsets is None or not all(n in firsts for n in f.robots):
            continue
        if not all(
            firsts[n][0].activity == f.activity and f.phase in ("both", firsts[n][0].kind) and not firsts[n][2]
            for n in f.robots
        ):
            continue
        pos = np.array([firsts[n][1].position for n in f.robots], dtype=float)
        off = np.asarray(f.offsets, dtype=float) - np.asarray(f.offsets[0], dtype=float)
        lead = (pos - off).mean(axis=0)
        moved = float(np.hypot(*(lead + off - pos).T).max())
        if moved <= 1e-9:
            continue
        vel = np.array([firsts[n][1].velocity for n in f.robots], dtype=float).mean(axis=0)
        heading = float(np.arctan2(vel[1], vel[0])) if np.hypot(*vel) > 1e-9 else firsts[f.robots[0]][1].heading
        for n, q in zip(f.robots, lead + off, strict=True):
            seg, state, hold, spent = firsts[n]
            state = RobotState((float(q[0]), float(q[1])), (float(vel[0]), float(vel[1])), heading, state.hold)
            firsts[n] = First(seg, state, hold, spent)
            upd: dict = {"start": state.position}
            r = robots[by_name[n]]
            if "start_velocity" in type(r).model_fields:
                upd["start_velocity"] = state.velocity
            if "start_heading" in type(r).model_fields:
                upd["start_heading"] = heading
            robots[by_name[n]] = r.model_copy(update=upd)
        notes.append(
            f"formation '{f.name}' starts the re-solve at t = {at:.2f} s at its offsets (members moved by "
            f"up to {moved:.3g} m)"
        )
    return robots
