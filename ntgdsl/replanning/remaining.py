"""The remaining mission of a re-solve at time ``at``: what is left to plan, with the past fixed.

:func:`remaining_mission` turns a plan (its segments and spline pieces), the mission now in effect,
a time ``at`` [s] and the robots' states then into

* a :class:`~ntgdsl.mission.Mission` whose clock starts at ``at`` (t' = t - at): every robot that still
  has something to do starts at its state then (position; velocity for a double integrator, heading for
  a unicycle), with its remaining activities; windows move by -at; an action under way keeps what is
  left of its ``min_duration`` / ``max_duration`` and comes without a transit (``resumed``), at its target
  as the plan had it if the target has moved away from the robot (:attr:`Remaining.kept`); a held-up
  robot first waits, pinned, on a zero-radius target (:mod:`ntgdsl.replanning.rest`); a robot that has
  finished is parked, a keep-out circle of the mission's separation for the others;
* its temporal network: the mission's own rows, plus every relation's endpoint (in)equalities with
  the endpoints already past as fixed times (t_v - t_u <= w with u past at p is t_v <= w + p), those
  between two past endpoints dropped (decided); the remainder of a cut segment may last less than the
  temporal margin (down to :data:`MIN_PART`), so re-solving at any time keeps the plan;
* the time already spent in each cut segment (:attr:`~ntgdsl.transcription.transcription.Transcription.elapsed`),
  so the time cost stays that of whole segments;
* the warm start: the old plan's coefficients and durations, the remainder of a cut segment
  re-parameterized onto [0, 1] (:meth:`~ntgdsl.transcription.bspline.SplineBasis.restriction`), shifted to a
  measured start that differs from the plan's.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ntgdsl.errors import TemporalInconsistency
from ntgdsl.mission import AnyRobot, Mission, Target, Zone
from ntgdsl.mission.change import relation_text
from ntgdsl.replanning.replanned import AnySolution, PlanPiece, ReplannedSolution
from ntgdsl.replanning.rest import MIN_PART, TIME_EPS, First, Rest, _cut_piece, fresh_name, into_formations, robot_rest
from ntgdsl.replanning.start_state import RobotState, plan_state
from ntgdsl.replanning.warm_start import clear_zones, follow_targets
from ntgdsl.solution.solution import RobotPlan, SegmentPlan
from ntgdsl.temporal.network import Edge, TemporalNetwork, negative_cycle, network_edges, relation_edges, shortest_paths
from ntgdsl.temporal.timeline import Segment, Timeline, build_timeline
from ntgdsl.transcription.bspline import SplineBasis, spline_basis
from ntgdsl.transcription.discretization import Layout

log = logging.getLogger(__name__)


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
    kept
        Per robot, where its action under way finishes at its target's old place (a re-solve of this plan keeps
        it there too: :func:`kept_places`).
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
    kept: dict[str, tuple[str, Target]] = field(default_factory=dict)
    """Per robot, (activity, target) where its action under way finishes at its target's old place."""


def _remainders(
    basis: SplineBasis, cuts: dict[str, tuple[list[PlanPiece], SegmentPlan]], at: float
) -> dict[str, tuple[np.ndarray, float] | None]:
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
    R: list[np.ndarray] | np.ndarray = basis.restrictions(np.where(tau0 > 1e-12, tau0, 0.0)) if len(tau0) else []
    for (robot, (p, t)), R_ in zip(parts.items(), R, strict=True):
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
    place (:attr:`Remaining.kept`), so that later re-solves keep it there too."""
    return dict(solution.kept_places) if isinstance(solution, ReplannedSolution) else {}


def remaining_mission(
    mission: Mission,
    segments: dict[str, RobotPlan],
    pieces: dict[str, list[PlanPiece]],
    at: float,
    states: dict[str, RobotState] | None = None,
    plan_mission: Mission | None = None,
    references: dict[str, dict[str, tuple[float, float]]] | None = None,
    places: dict[str, tuple[str, Target]] | None = None,
) -> Remaining:
    """Build the remaining mission of a re-solve at ``at`` (see the module docstring).

    Parameters
    ----------
    mission
        The mission in effect from ``at`` on (already checked by :func:`ntgdsl.mission.change.check_change`).
    segments, pieces
        The old plan's segments and pieces, by robot name.
    at
        Re-solve time [s].
    states
        Measured states by robot name; a robot left out is where the plan has it.
    plan_mission
        The old plan's mission: the warm start is mended for zones and targets that differ
        (:mod:`ntgdsl.replanning.warm_start`).
    references
        Per robot and segment, the old problem's (reference duration, duration) [s]
        (:func:`~ntgdsl.replanning.replanned.plan_references`): the remaining problem's rows are scaled and sampled
        alike (a cut segment's in proportion to what is left of it); default the warm start's durations.
    places
        Per robot, (activity, target) where the old plan keeps an action under way at its target's old place
        (:func:`kept_places`); default none.

    Raises
    ------
    TemporalInconsistency
        What is left cannot meet the timing (an equality with a past time point, a window gone by, ...).
    """
    cut = _cut(mission, segments, pieces, at, dict(states or {}), plan_mission, places or {})
    rests, parked, history, done, notes = cut
    if not rests:
        return Remaining(None, None, np.zeros(0), np.zeros(0), np.zeros(0), [], history, done, notes)
    firsts = {r.robot.name: r.first for r in rests}
    robots = into_formations(mission, [r.robot for r in rests], firsts, at, notes)
    rem, tl = _rest_mission(mission, robots, rests, parked, at, notes)
    basis = spline_basis(mission.spline.order, mission.spline.intervals, mission.spline.smoothness)
    edges, lo, hi = network_edges(rem, tl)
    warm = _WarmStart(basis, Layout(basis.n_coefficients, tl.n_segments), tl, rem, edges, lo, at)
    lefts = _remainders(basis, {r.name: (pieces[r.name], firsts[r.name].seg) for r in robots}, at)
    holds = {r.robot.name: r.hold for r in rests}
    for ri, robot in enumerate(robots):
        warm.robot(
            ri,
            robot,
            firsts[robot.name],
            holds[robot.name],
            segments[robot.name],
            pieces[robot.name],
            lefts[robot.name],
            (references or {}).get(robot.name, {}),
        )
    if plan_mission is not None:
        warm.mend(mission, plan_mission)
    edges += _relation_edges(mission, tl, robots, segments, at, notes)
    network = _checked_network(f"{mission.source} (re-solve at t = {at:.2f} s; times from then)", tl, edges, lo, hi)
    kept = {r.robot.name: r.kept for r in rests if r.kept is not None}
    return Remaining(rem, network, warm.elapsed, warm.reference, warm.v0, warm.origins, history, done, notes, kept)


class _Cut(NamedTuple):
    """The old plan cut at the re-solve time (:func:`_cut`)."""

    rests: list[Rest]
    """The robots with something left to do, in the mission's order."""
    parked: list[tuple[AnyRobot, tuple[float, float]]]
    """The robots done by then, each with where it stays [m]."""
    history: list[list[PlanPiece]]
    done: list[list[SegmentPlan]]
    notes: list[str]


def _cut(
    mission: Mission,
    segments: dict[str, RobotPlan],
    pieces: dict[str, list[PlanPiece]],
    at: float,
    states: dict[str, RobotState],
    plan_mission: Mission | None,
    places: dict[str, tuple[str, Target]],
) -> _Cut:
    """Per robot, its history until ``at``, its segments done, and what is left of it (:func:`robot_rest`)."""
    cut = _Cut([], [], [], [], [])
    for robot in mission.robots:
        segs, pcs = list(segments[robot.name].segments), pieces[robot.name]
        cut.history.append(_cut_piece(pcs, at))
        k = next((i for i, s in enumerate(segs) if s.end > at + TIME_EPS), None)
        if k is None:
            cut.done.append(segs)
            cut.parked.append((robot, plan_state(mission, pcs, at).position))
            continue
        cut.done.append(segs[:k] + [segs[k]])
        rest = robot_rest(
            robot, segs, k, pcs, mission, at, states.get(robot.name), plan_mission, places.get(robot.name), cut.notes
        )
        cut.rests.append(rest)
    return cut


def _checked_network(source: str, tl: Timeline, edges: list[Edge], lo: np.ndarray, hi: np.ndarray) -> TemporalNetwork:
    """The remaining temporal network; raises :class:`TemporalInconsistency` (naming the relations of a negative
    cycle) when what is left cannot meet the timing."""
    cycle = negative_cycle(tl.n_nodes, edges)
    if cycle is not None:
        labels = list(dict.fromkeys(e.label for e in cycle))
        raise TemporalInconsistency(source, labels)
    return TemporalNetwork(tl, tuple(edges), shortest_paths(tl.n_nodes, edges), lo, hi)


def _rest_mission(
    mission: Mission,
    robots: list[AnyRobot],
    rests: list[Rest],
    parked: list[tuple[AnyRobot, tuple[float, float]]],
    at: float,
    notes: list[str],
) -> tuple[Mission, Timeline]:
    """The remaining mission (without its relations: the network holds them) and its timeline."""
    zones = list(mission.zones)
    sep = mission.mission.separation
    if sep > 0 and parked:
        r_min = min(r.safety_radius for r in robots)
        for robot, pos in parked:
            name = fresh_name(f"{robot.name} (parked)", [z.name for z in zones])
            zones.append(Zone(name=name, center=pos, radius=max(sep - r_min, 1e-6)))
    active = {r.name for r in robots}
    extra = [t for r in rests for t in r.targets]
    resumed = [(r.robot.name, a) for r in rests for a in r.resumed]
    rem = mission.model_copy(
        update={
            "robots": robots,
            "targets": list(mission.targets) + extra,
            "zones": zones,
            "relations": [],
            "formations": [],
        }
    )
    tl = build_timeline(rem, resumed)
    names = [r.name for r in robots]
    formations = []
    for f in mission.formations:
        ok = set(f.robots) <= active
        if ok:
            counts = {
                len(
                    [
                        g
                        for g in tl.robot_segments[names.index(m)]
                        if tl.segments[g].activity == f.activity and f.phase in ("both", tl.segments[g].kind)
                    ]
                )
                for m in f.robots
            }
            ok = len(counts) == 1 and counts != {0}
        if ok:
            formations.append(f)
        else:
            notes.append(
                f"formation '{f.name}' left out of the re-solve at t = {at:.2f} s: its members are not all "
                "still on their way to it or in it together"
            )
    # solver lengths as the whole mission's (the remaining legs are shorter than the mission's own length)
    return rem.model_copy(update={"formations": formations, "solver": mission.solver_with_scales()}), tl


class _WarmStart:
    """The remaining problem's warm start, segment by segment: origins, elapsed time, reference durations, and the
    network's lower bounds of cut segments (they may last less than the temporal margin)."""

    def __init__(
        self, basis: SplineBasis, L: Layout, tl: Timeline, rem: Mission, edges: list[Edge], lo: np.ndarray, at: float
    ) -> None:
        self.basis, self.L, self.tl, self.rem, self.edges, self.lo, self.at = basis, L, tl, rem, edges, lo, at
        self.v0 = np.zeros(L.n)
        self.elapsed = np.zeros(tl.n_segments)
        self.reference = np.zeros(tl.n_segments)
        self.origins: list[Origin] = []

    def robot(
        self,
        ri: int,
        robot: AnyRobot,
        first: First,
        hold_name: str | None,
        plan: RobotPlan,
        pcs: list[PlanPiece],
        left: tuple[np.ndarray, float] | None,
        refs: dict[str, tuple[float, float]],
    ) -> None:
        """Every segment of robot ``ri`` (``left``: the rest of its segment under way; ``refs``: the old problem's
        (reference, duration) by segment)."""
        seg, state, hold, spent = first
        by_name = {s.name: s for s in plan.segments}
        v0, tl = self.v0, self.tl
        for g in tl.robot_segments[ri]:
            s = tl.segments[g]
            c = self.L.cols(g)
            if hold_name is not None and s.activity == hold_name:
                self.origins.append(Origin(robot.name, seg, cut=True, hold=True))
                v0[c.x], v0[c.y], v0[c.T] = state.position[0], state.position[1], hold
                self.reference[g] = hold
                _set_min(self.edges, self.lo, tl, g, hold, f"{robot.name} waits {hold:.3g} s (held up)")
                continue
            old = by_name[s.name]
            if old.name != seg.name:
                self.origins.append(Origin(robot.name, old))
                piece = next(q for q in pcs if q.segment == old.name)
                v0[c.x], v0[c.y], v0[c.T] = piece.cx, piece.cy, piece.duration
                self.reference[g] = refs.get(old.name, (piece.duration,))[0]
                continue
            self._cut(g, robot, s, first, left, refs)

    def _cut(
        self,
        g: int,
        robot: AnyRobot,
        s: Segment,
        first: First,
        left: tuple[np.ndarray, float] | None,
        refs: dict[str, tuple[float, float]],
    ) -> None:
        """Segment g continues the plan's segment under way: its rest, started where the robot is."""
        seg, state, hold, spent = first
        basis, p = self.basis, self.basis.n_coefficients
        c = self.L.cols(g)
        self.origins.append(Origin(robot.name, seg, cut=True))
        self.elapsed[g] = spent
        if left is None:  # only a wait was left of it: a short piece at rest
            C, T = np.repeat(np.asarray(state.position, dtype=float)[:, None], p, axis=1), MIN_PART
        else:
            C, T = left
        # start where the robot is: shift the old curve, fading out along it
        C = C + (np.asarray(state.position) - C[:, 0])[:, None] * (1.0 - basis.greville)[None, :]
        C[:, 0] = state.position  # exactly (C0 + (x - C0) may round off x): the start rows hold at the warm start
        self.v0[c.x], self.v0[c.y], self.v0[c.T] = C[0], C[1], T
        ref, was = refs.get(seg.name, (T, T))
        self.reference[g] = ref * T / was if left is not None and was > 0 else T
        if s.kind == "transit":
            tgt = self.rem.target(s.target)
            need = robot.min_travel_time(np.asarray(tgt.position) - np.asarray(robot.start), tgt.radius)
        else:
            need = robot.activities[[a.name for a in robot.activities].index(s.activity)].min_duration
        floor = max(need, min(self.rem.mission.temporal_margin, max(T, MIN_PART)))
        if floor < self.lo[g]:
            _set_min(
                self.edges,
                self.lo,
                self.tl,
                g,
                floor,
                f"{robot.name} {s.name} lasts >= {floor:.3g} s (the rest of it after t = {self.at:.2f} s)",
            )

    def mend(self, mission: Mission, plan_mission: Mission) -> None:
        """Mend the warm start for zones and targets that changed since the old plan's mission."""
        new_zones = [z for z in mission.zones if z not in plan_mission.zones]
        clear_zones(self.v0, self.L, self.tl, self.rem, new_zones, self.basis.greville)
        was = {t.name: np.asarray(t.position, dtype=float) for t in plan_mission.targets}
        moved = {
            t.name: np.asarray(t.position) - was[t.name]
            for t in mission.targets
            if t.name in was and np.any(np.asarray(t.position) != was[t.name])
        }
        follow_targets(self.v0, self.L, self.tl, moved, self.basis.greville)


def _relation_edges(
    mission: Mission, tl: Timeline, robots: list, segments: dict[str, RobotPlan], at: float, notes: list[str]
) -> list[Edge]:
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
        assert isinstance(rel.relation, str)  # the remaining mission's statements are decided (resolved_mission)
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
