"""The remaining mission of a re-solve at time ``at``: what is left to plan, with the past fixed.

:func:`remaining_mission` turns a plan (its segments and spline pieces), the mission now in effect,
a time ``at`` [s] and the robots' states then into

* a :class:`~ntgdsl.mission.Mission` whose clock starts at ``at`` (t' = t - at): every robot that still
  has something to do starts at its state then (position; velocity for a double integrator, heading for
  a unicycle), with its remaining activities; windows move by -at; an action under way keeps what is
  left of its ``min_duration`` / ``max_duration`` and comes without a transit (``resumed``), at its target
  as the plan had it if the target has moved away from the robot (``~was``); a held-up
  robot first waits, pinned, on a zero-radius target (``~hold``); a robot that has finished is parked,
  a keep-out circle of the mission's separation for the others;
* its temporal network: the mission's own rows, plus every relation's endpoint (in)equalities with
  the endpoints already past as fixed times (t_v - t_u <= w with u past at p is t_v <= w + p), those
  between two past endpoints dropped (decided); the remainder of a cut segment may last less than the
  temporal margin (down to :data:`MIN_PART`), so re-solving at any time keeps the plan;
* the time already spent in each cut segment (:attr:`~ntgdsl.transcription.Transcription.elapsed`),
  so the time cost stays that of whole segments;
* the warm start: the old plan's coefficients and durations, the remainder of a cut segment
  re-parameterized onto [0, 1] (:meth:`~ntgdsl.bspline.SplineBasis.restriction`), shifted to a
  measured start that differs from the plan's.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ntgdsl.bspline import spline_basis
from ntgdsl.dynamics import MODELS
from ntgdsl.errors import ReplanError, TemporalInconsistency
from ntgdsl.mission import Activity, Mission, Target, Zone
from ntgdsl.mission_change import relation_text
from ntgdsl.replanned import AnySolution, PlanPiece, ReplannedSolution
from ntgdsl.solution import RobotPlan, SegmentPlan
from ntgdsl.start_state import RobotState, inside_polygon, nudged_into, plan_state, start_for_plan
from ntgdsl.temporal import Edge, TemporalNetwork, negative_cycle, network_edges, relation_edges, shortest_paths
from ntgdsl.timeline import Timeline, build_timeline
from ntgdsl.transcription import Layout
from ntgdsl.warm_start import clear_zones, follow_targets

log = logging.getLogger(__name__)

HOLD = "~hold"
"""Activity name of a held-up robot's wait (not a name a mission file can use for a robot's activity)."""
WAS = "~was"
"""Target name prefix of a moved target as the plan had it, for the rest of an action under way there."""
MIN_PART = 1e-3
"""[s] Shortest remainder of a cut segment and shortest hold a re-solve plans."""
TIME_EPS = 1e-9
"""[s] A boundary this close after ``at`` is in the past."""


@dataclass(frozen=True)
class Origin:
    """Where a segment of the remaining mission comes from."""

    robot: str
    segment: SegmentPlan
    """The segment of the whole plan it draws (history times for one cut at ``at``)."""
    cut: bool = False
    """It continues the segment under way at ``at``."""
    hold: bool = False
    """It is a held-up robot's wait (part of the segment under way)."""


@dataclass
class Remaining:
    """What :func:`remaining_mission` builds (see the module docstring).

    Attributes
    ----------
    mission
        The remaining mission (clock from ``at``); ``None`` when no robot has anything left to do.
    network
        Its temporal network.
    elapsed
        Per segment, time spent in it before ``at`` (and waiting) [s].
    reference
        Per segment, the reference duration that scales its rows [s].
    v0
        Warm start in the transcription's layout.
    origins
        Per segment of the remaining mission, where it comes from.
    history
        Per robot of the mission in effect, its plan's pieces until ``at`` (cut there).
    done
        Per robot, its segments that ended by ``at``, and the one under way with its start (end unknown).
    notes
        What was moved or dropped, one sentence each.
    """

    mission: Mission | None
    network: TemporalNetwork | None
    elapsed: np.ndarray
    reference: np.ndarray
    v0: np.ndarray
    origins: list[Origin]
    history: list[list[PlanPiece]]
    done: list[list[SegmentPlan]]
    notes: list[str] = field(default_factory=list)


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


def _remainders(basis, cuts: dict[str, tuple[list[PlanPiece], SegmentPlan]],
                at: float) -> dict[str, tuple[np.ndarray, float] | None]:
    """Per robot, coefficients (2, p) and duration [s] of the old plan's segment under way (``cuts``: the robot's
    pieces and that segment) from ``at`` on, held parts left out; None when only a hold is left of it."""
    out: dict[str, tuple[np.ndarray, float] | None] = {}
    parts = {}
    for robot, (pieces, seg) in cuts.items():
        live = [p for p in pieces if p.segment == seg.name and not p.hold and p.until > at + TIME_EPS]
        if not live:
            out[robot] = None
            continue
        p = live[-1] if len(live) == 1 or live[-1].start >= at else live[0]
        parts[robot] = (p, max((at - p.start) / p.duration, 0.0))
    tau0 = np.array([t for _, t in parts.values()])
    R = basis.restrictions(np.where(tau0 > 1e-12, tau0, 0.0)) if len(tau0) else []
    for (robot, (p, t)), R_ in zip(parts.items(), R):
        out[robot] = np.stack([R_ @ p.cx, R_ @ p.cy]), p.duration * (1.0 - t)
    return out


def _set_min(edges: list[Edge], lo: np.ndarray, tl: Timeline, g: int, value: float, label: str) -> None:
    """Replace segment g's lower bound (the edge end -> start that network_edges made) by ``value`` [s]."""
    s = tl.segments[g]
    for i, e in enumerate(edges):
        if e.u == s.end_node and e.v == s.start_node and e.w == -lo[g]:
            edges[i] = Edge(e.u, e.v, -value, label)
            break
    lo[g] = value


def kept_places(solution: AnySolution) -> dict[str, tuple[str, Target]]:
    """Per robot, (activity, target) where the plan's last re-solve kept an action under way at its target's old
    place (``~was``, :func:`remaining_mission`), so that later re-solves keep it there too."""
    future = solution.future if isinstance(solution, ReplannedSolution) else None
    if future is None:
        return {}
    m = future.mission
    return {r.name: (a.name, m.target(a.target)) for r in m.robots for a in r.activities
            if a.target.startswith(f"{WAS}:")}


def remaining_mission(mission: Mission, segments: dict[str, RobotPlan], pieces: dict[str, list[PlanPiece]],
                      at: float, states: dict[str, RobotState] | None = None, plan_mission: Mission | None = None,
                      references: dict[str, dict[str, tuple[float, float]]] | None = None,
                      places: dict[str, tuple[str, Target]] | None = None) -> Remaining:
    """Build the remaining mission of a re-solve at ``at`` (see the module docstring).

    Parameters
    ----------
    mission
        The mission in effect from ``at`` on (already checked by :func:`ntgdsl.mission_change.check_change`).
    segments, pieces
        The old plan's segments and pieces, by robot name.
    at
        Re-solve time [s].
    states
        Measured states by robot name; a robot left out is where the plan has it.
    plan_mission
        The old plan's mission: the warm start is mended for zones and targets that differ
        (:mod:`ntgdsl.warm_start`).
    references
        Per robot and segment, the old problem's (reference duration, duration) [s]
        (:func:`~ntgdsl.replanned.plan_references`): the remaining problem's rows are scaled and sampled
        alike (a cut segment's in proportion to what is left of it); default the warm start's durations.
    places
        Per robot, (activity, target) where the old plan keeps an action under way at its target's old place
        (:func:`kept_places`); default none.

    Raises
    ------
    TemporalInconsistency
        What is left cannot meet the timing (an equality with a past time point, a window gone by, ...).
    """
    states = dict(states or {})
    basis = spline_basis(mission.spline.order, mission.spline.intervals, mission.spline.smoothness)
    margin = mission.mission.temporal_margin
    targets = {t.name: t for t in mission.targets}
    robots, extra_targets, parked, resumed, firsts = [], [], [], [], {}
    history, done, notes = [], [], []
    for robot in mission.robots:
        segs, pcs = list(segments[robot.name].segments), pieces[robot.name]
        history.append(_cut_piece(pcs, at))
        k = next((i for i, s in enumerate(segs) if s.end > at + TIME_EPS), None)
        if k is None:
            done.append(segs)
            parked.append((robot, plan_state(mission, pcs, at).position))
            continue
        seg = segs[k]
        done.append(segs[:k] + [seg])
        state, moved = start_for_plan(robot, pcs, seg, targets, mission, at, states.get(robot.name))
        notes += moved
        acts = list(robot.activities)
        j = next(i for i, a in enumerate(acts) if a.name == seg.activity)
        new_acts = []
        hold = state.hold if state.hold > MIN_PART else 0.0
        if hold:
            if MODELS[robot.dynamics].moves_in_actions:
                raise ReplanError(f"{robot.name}: a {robot.dynamics} cannot stand still (hold {hold:g} s)")
            name = f"{HOLD}:{robot.name}"
            extra_targets.append(Target(name=name, position=state.position, radius=0.0))
            new_acts.append(Activity(name=HOLD, target=name, min_duration=hold, max_duration=hold))
            resumed.append((robot.name, HOLD))
        spent = at - seg.start + hold
        if seg.kind == "action":
            act = _shift(acts[j], at, spent)
            was, state = _place_kept(robot.name, seg, state, targets, plan_mission, (places or {}).get(robot.name), at,
                                     notes)
            if was is not None:
                extra_targets.append(was)
                act = act.model_copy(update={"target": was.name})
            new_acts.append(act)
            resumed.append((robot.name, acts[j].name))
        else:
            new_acts.append(_shift(acts[j], at))
        new_acts += [_shift(a, at) for a in acts[j + 1:]]
        upd: dict = {"start": state.position, "activities": new_acts}
        if "start_velocity" in type(robot).model_fields:
            upd["start_velocity"] = (0.0, 0.0) if hold else state.velocity
        if "start_heading" in type(robot).model_fields:
            upd["start_heading"] = state.heading
        robots.append(robot.model_copy(update=upd))
        firsts[robot.name] = (seg, state, hold, spent)
    if not robots:
        return Remaining(None, None, np.zeros(0), np.zeros(0), np.zeros(0), [], history, done, notes)
    robots = _into_formations(mission, robots, firsts, at, notes)

    zones = list(mission.zones)
    sep = mission.mission.separation
    if sep > 0 and parked:
        r_min = min(r.safety_radius for r in robots)
        for robot, pos in parked:
            zones.append(Zone(name=f"~parked:{robot.name}", center=pos, radius=max(sep - r_min, 1e-6)))
    active = {r.name for r in robots}
    rem = mission.model_copy(update={"robots": robots, "targets": list(mission.targets) + extra_targets, "zones": zones,
                                     "relations": [], "formations": []})
    tl = build_timeline(rem, resumed)
    formations = []
    for f in mission.formations:
        ok = set(f.robots) <= active
        if ok:
            counts = {len([g for g in tl.robot_segments[[r.name for r in robots].index(m)]
                           if tl.segments[g].activity == f.activity and f.phase in ("both", tl.segments[g].kind)])
                      for m in f.robots}
            ok = len(counts) == 1 and counts != {0}
        if ok:
            formations.append(f)
        else:
            notes.append(f"formation '{f.name}' left out of the re-solve at t = {at:.2f} s: its members are not all "
                         "still on their way to it or in it together")
    # solver lengths as the whole mission's (the remaining legs are shorter than the mission's own length)
    rem = rem.model_copy(update={"formations": formations, "solver": mission.solver_with_scales()})

    # origins, elapsed time and the warm start, segment by segment
    p = basis.n_coefficients
    L = Layout(p, tl.n_segments)
    v0 = np.zeros(L.n)
    elapsed = np.zeros(tl.n_segments)
    reference = np.zeros(tl.n_segments)
    refs = references or {}
    origins: list[Origin] = []
    edges, lo, hi = network_edges(rem, tl)
    lefts = _remainders(basis, {r.name: (pieces[r.name], firsts[r.name][0]) for r in robots}, at)
    for ri, robot in enumerate(robots):
        seg, state, hold, spent = firsts[robot.name]
        by_name = {s.name: s for s in segments[robot.name].segments}
        pcs = pieces[robot.name]
        for g in tl.robot_segments[ri]:
            s = tl.segments[g]
            c = L.cols(g)
            if s.activity == HOLD:
                origins.append(Origin(robot.name, seg, cut=True, hold=True))
                v0[c.x], v0[c.y], v0[c.T] = state.position[0], state.position[1], hold
                reference[g] = hold
                _set_min(edges, lo, tl, g, hold, f"{robot.name} waits {hold:.3g} s (held up)")
                continue
            old = by_name[s.name]
            if old.name != seg.name:
                origins.append(Origin(robot.name, old))
                piece = next(q for q in pcs if q.segment == old.name)
                v0[c.x], v0[c.y], v0[c.T] = piece.cx, piece.cy, piece.duration
                reference[g] = refs.get(robot.name, {}).get(old.name, (piece.duration,))[0]
                continue
            origins.append(Origin(robot.name, seg, cut=True))
            elapsed[g] = spent
            left = lefts[robot.name]
            if left is None:  # only a wait was left of it: a short piece at rest
                C, T = np.repeat(np.asarray(state.position, dtype=float)[:, None], p, axis=1), MIN_PART
            else:
                C, T = left
            # start where the robot is: shift the old curve, fading out along it
            C = C + (np.asarray(state.position) - C[:, 0])[:, None] * (1.0 - basis.greville)[None, :]
            C[:, 0] = state.position  # exactly (C0 + (x - C0) may round off x): the start rows hold at the warm start
            v0[c.x], v0[c.y], v0[c.T] = C[0], C[1], T
            ref, was = refs.get(robot.name, {}).get(seg.name, (T, T))
            reference[g] = ref * T / was if left is not None and was > 0 else T
            model = MODELS[robot.dynamics]
            if s.kind == "transit":
                tgt = rem.target(s.target)
                need = model.min_travel_time(robot, np.asarray(tgt.position) - np.asarray(robot.start), tgt.radius)
            else:
                need = robot.activities[[a.name for a in robot.activities].index(s.activity)].min_duration
            floor = max(need, min(margin, max(T, MIN_PART)))
            if floor < lo[g]:
                _set_min(edges, lo, tl, g, floor, f"{robot.name} {s.name} lasts >= {floor:.3g} s (the rest of it "
                         f"after t = {at:.2f} s)")
    if plan_mission is not None:
        new_zones = [z for z in mission.zones if z not in plan_mission.zones]
        clear_zones(v0, L, tl, rem, new_zones, basis.greville)
        was = {t.name: np.asarray(t.position, dtype=float) for t in plan_mission.targets}
        follow_targets(v0, L, tl, {t.name: np.asarray(t.position) - was[t.name] for t in mission.targets
                                   if t.name in was and np.any(np.asarray(t.position) != was[t.name])}, basis.greville)
    edges += _relation_edges(mission, tl, robots, segments, at, notes)
    source = f"{mission.source} (re-solve at t = {at:.2f} s; times from then)"
    cycle = negative_cycle(tl.n_nodes, edges)
    if cycle is not None:
        labels = list(dict.fromkeys(e.label for e in cycle))
        raise TemporalInconsistency(source, labels)
    network = TemporalNetwork(tl, tuple(edges), shortest_paths(tl.n_nodes, edges), lo, hi)
    return Remaining(rem, network, elapsed, reference, v0, origins, history, done, notes)


def _place_kept(robot: str, seg: SegmentPlan, state: RobotState, targets: dict[str, Target],
                plan_mission: Mission | None, kept: tuple[str, Target] | None, at: float,
                notes: list[str]) -> tuple[Target | None, RobotState]:
    """The target as the plan had it, for the rest of an action under way at ``at`` whose target has moved away
    from the robot (it is outside the target's region as it is now, in or next to the region as it was): the
    action finishes where it started (``~was:<robot>``), and the target's later visits go to where it is now.
    A start a noise step (:data:`~ntgdsl.start_state.NUDGE` of the radius) outside the old region is moved into
    it, as :func:`~ntgdsl.start_state.start_for_plan` does for a target that has not moved. Returns (the target, or None
    where the action can go on at the target as it is or the robot is in neither region, which the re-solve then
    reports; the start state). ``kept``: (activity, target) where the old plan already kept an action there
    (:func:`kept_places`)."""
    if plan_mission is None:
        return None, state
    facets = plan_mission.solver.region_facets
    now = targets.get(seg.target or "")
    again = kept is not None and kept[0] == seg.activity
    old = (kept[1] if again and kept is not None
           else next((t for t in plan_mission.targets if t.name == seg.target), None))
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
        notes.append(f"{robot} starts the re-solve at t = {at:.2f} s {off:.3g} m from where it is, inside target "
                     f"'{now.name}' as it was (its action is under way there)")
        state = RobotState((float(q[0]), float(q[1])), state.velocity, state.heading, state.hold)
    if again:
        return old, state
    notes.append(f"{robot} finishes {seg.name} where it started it: target '{now.name}' moved away from it by "
                 f"t = {at:.2f} s (its later visits go to where it is now)")
    return old.model_copy(update={"name": f"{WAS}:{robot}"}), state


def _into_formations(mission: Mission, robots: list, firsts: dict, at: float, notes: list[str]) -> list:
    """Members of a fixed-offset formation under way at ``at`` start at their offsets: measured positions a
    noise step off them are moved, least-squares, onto the nearest formation (and share one velocity), else
    the offset rows and the start rows could not all hold."""
    by_name = {r.name: i for i, r in enumerate(robots)}
    for f in mission.formations:
        if f.offsets is None or not all(n in firsts for n in f.robots):
            continue
        if not all(firsts[n][0].activity == f.activity and f.phase in ("both", firsts[n][0].kind) and not firsts[n][2]
                   for n in f.robots):
            continue
        pos = np.array([firsts[n][1].position for n in f.robots], dtype=float)
        off = np.asarray(f.offsets, dtype=float) - np.asarray(f.offsets[0], dtype=float)
        lead = (pos - off).mean(axis=0)
        moved = float(np.hypot(*(lead + off - pos).T).max())
        if moved <= 1e-9:
            continue
        vel = np.array([firsts[n][1].velocity for n in f.robots], dtype=float).mean(axis=0)
        heading = float(np.arctan2(vel[1], vel[0])) if np.hypot(*vel) > 1e-9 else firsts[f.robots[0]][1].heading
        for n, q in zip(f.robots, lead + off):
            seg, state, hold, spent = firsts[n]
            state = RobotState((float(q[0]), float(q[1])), (float(vel[0]), float(vel[1])), heading, state.hold)
            firsts[n] = (seg, state, hold, spent)
            upd: dict = {"start": state.position}
            r = robots[by_name[n]]
            if "start_velocity" in type(r).model_fields:
                upd["start_velocity"] = state.velocity
            if "start_heading" in type(r).model_fields:
                upd["start_heading"] = heading
            robots[by_name[n]] = r.model_copy(update=upd)
        notes.append(f"formation '{f.name}' starts the re-solve at t = {at:.2f} s at its offsets (members moved by "
                     f"up to {moved:.3g} m)")
    return robots


def _relation_edges(mission: Mission, tl: Timeline, robots: list, segments: dict[str, RobotPlan], at: float,
                    notes: list[str]) -> list[Edge]:
    """Every relation's endpoint constraints on the remaining clock; past endpoints as fixed times."""
    margin = mission.mission.temporal_margin
    active = {r.name for r in robots}
    out: list[Edge] = []
    for rel in mission.relations:
        label = relation_text(rel)
        ends: list[tuple[int | None, float]] = []  # per endpoint X-, X+, Y-, Y+: (node, None) or (None, time)
        for ref in (rel.first, rel.second):
            robot, _, act = ref.partition(".")
            seg = next(s for s in segments[robot].segments if s.kind == "action" and s.activity == act)
            for t_old, which in ((seg.start, "start"), (seg.end, "end")):
                if robot not in active or t_old <= at + TIME_EPS:
                    ends.append((None, t_old - at))
                else:
                    node = tl.action(robot, act)
                    ends.append((node.start_node if which == "start" else node.end_node, 0.0))
        # the relation on four pseudo time points 0..3, then each one mapped to a node or a fixed time
        for e in relation_edges(rel.relation, (0, 1), (2, 3), margin, label, rel.min_gap, rel.max_gap):
            (nu, pu), (nv, pv) = ends[e.u], ends[e.v]
            if nu is not None and nv is not None:
                out.append(Edge(nu, nv, e.w, label))
            elif nu is None and nv is not None:  # t_v <= w + p_u
                out.append(Edge(0, nv, e.w + pu, f"{label} ({_when(pu, at)})"))
            elif nu is not None:  # t_u >= p_v - w
                out.append(Edge(nu, 0, e.w - pv, f"{label} ({_when(pv, at)})"))
            elif pv - pu > e.w + 1e-6:
                notes.append(f"relation '{label}' was broken before t = {at:.2f} s (by {pv - pu - e.w:.3g} s)")
    return out


def _when(p: float, at: float) -> str:
    return f"a time point already at t = {p + at:.3f} s"

