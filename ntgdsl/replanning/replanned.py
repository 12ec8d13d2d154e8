"""A plan stitched from history and a re-solve: what :func:`ntgdsl.replanning.replan.replan` returns.

A plan is, per robot, a timeline of segments (transit, action, …) with start and end times [s]
and the spline *pieces* that draw it. A :class:`~ntgdsl.solution.solution.Solution` has one piece per
segment. After a re-solve at time ``at``, the segment in progress at ``at`` is drawn by several
pieces: the old plan's, valid until ``at`` (each piece keeps its own coefficients and duration, so
history is exact, never refitted), then the re-solve's from ``at`` on. A piece is therefore a spline
on tau in [0, 1] mapped to [start, start + duration], valid on [start, until] with
``until <= start + duration``; a later piece of the same robot starts where an earlier one stops.

:class:`ReplannedSolution` offers what the outputs use of a solution (``robots()``, ``sample()``,
``to_dict()``, ``cost``, ``status``, ``result``, ``horizon``, ``mission``), so logs, plots and
exports take it as they take a :class:`~ntgdsl.solution.solution.Solution`, and it can be replanned again.
The independent checker :func:`ntgdsl.verify.verify` reads one piece per segment: check the
re-solve itself with ``verify(replanned.future)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ntgdsl.mission import Mission, Relation, Target
from ntgdsl.solution.solution import RobotPlan, SegmentPlan, Solution
from ntgdsl.solution.table import DEFAULT_RATE, sample_table, scalar_sample, to_pandas
from ntgdsl.sqp.result import SqpResult, Status
from ntgdsl.temporal.choices import Choice, resolved_relations
from ntgdsl.transcription.bspline import SplineBasis, spline_basis
from ntgdsl.transcription.dynamics import MODELS


@dataclass(frozen=True)
class PlanPiece:
    """One spline piece of a robot's plan.

    Attributes
    ----------
    segment
        Name of the segment it draws (``to_<activity>`` or ``<activity>``).
    start, duration
        The spline's tau = 0 time and its duration T [s]: t = start + T tau.
    until
        End of the time it is in effect [s], <= start + duration (earlier for history cut by a re-solve).
    cx, cy
        B-spline coefficients of x and y [m] in the mission's basis.
    hold
        Whether the robot stands still here, held up (:attr:`ntgdsl.replanning.remaining.RobotState.hold`).
    """

    segment: str
    start: float
    duration: float
    until: float
    cx: np.ndarray
    cy: np.ndarray
    hold: bool = False

    def tau(self, t: np.ndarray | float) -> np.ndarray:
        """Rescaled time of absolute times ``t`` [s], clipped to [0, 1]."""
        return np.clip((np.asarray(t, dtype=float) - self.start) / self.duration, 0.0, 1.0)

    def effort(self, basis: SplineBasis) -> float:
        r""":math:`\int |dz/dt|^2 dt` over [start, until] [m^2/s], exact (Gauss-Legendre per knot interval)."""
        u = min((self.until - self.start) / self.duration, 1.0)
        if u >= 1.0:
            G = basis.gram1
            return float((self.cx @ G @ self.cx + self.cy @ G @ self.cy) / self.duration)
        if u <= 0.0:
            return 0.0
        xg, wg = np.polynomial.legendre.leggauss(max(basis.order - 1, 1))
        edges = np.unique(np.concatenate([basis.breaks[basis.breaks < u], [u]]))
        a, b = edges[:-1, None], edges[1:, None]
        tq = (0.5 * (b - a) * xg + 0.5 * (a + b)).ravel()
        wq = (0.5 * (b - a) * wg).ravel()
        B1 = basis.collocation_dense(tq, 1)
        return float(wq @ ((B1 @ self.cx) ** 2 + (B1 @ self.cy) ** 2) / self.duration)


def plan_segments(solution: AnySolution) -> list[RobotPlan]:
    """Every robot's segments with start and end [s] (:meth:`Solution.robots`)."""
    return solution.robots()


def plan_pieces(solution: AnySolution) -> list[list[PlanPiece]]:
    """Every robot's pieces in time order (one per segment for a :class:`Solution`)."""
    if isinstance(solution, ReplannedSolution):
        return [list(p) for p in solution.pieces]
    out = []
    for ri in range(len(solution.mission.robots)):
        out.append(
            [PlanPiece(name, start, T, start + T, cx, cy) for name, start, T, cx, cy in solution.spline_pieces(ri)]
        )
    return out


def plan_references(solution: AnySolution) -> dict[str, dict[str, tuple[float, float]]]:
    """Per robot and segment still to be flown in the plan's last solve: (reference duration [s] that scaled
    its rows, its duration then [s]) (:attr:`~ntgdsl.transcription.transcription.Transcription.reference_durations`)."""
    if isinstance(solution, ReplannedSolution):
        return {r: dict(d) for r, d in solution.references.items()}
    tr = solution.transcription
    T = solution.durations
    return {
        robot.name: {
            tr.timeline.segments[g].name: (float(tr.reference_durations[g]), float(T[g]))
            for g in tr.timeline.robot_segments[ri]
        }
        for ri, robot in enumerate(solution.mission.robots)
    }


def sample_pieces(
    mission: Mission, pieces: list[list[PlanPiece]], segments: list[RobotPlan], times: np.ndarray
) -> dict[str, dict[str, np.ndarray]]:
    """State of every robot at absolute times [s], as :meth:`Solution.sample`: x, y [m], vx, vy [m/s] (and the
    model's other states), segment (name, or 'done' after the last one), t. Before t = 0 a robot is at its
    start, after its last piece at its end, at rest."""
    times = np.asarray(times, dtype=float)
    sp = mission.spline
    basis = spline_basis(sp.order, sp.intervals, sp.smoothness)
    out = {}
    for robot, ps in zip(mission.robots, pieces, strict=True):
        model = MODELS[robot.dynamics]
        starts = np.array([p.start for p in ps])
        k = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(ps) - 1)
        parked = times >= ps[-1].until
        still = parked.copy()  # at rest: after the last piece, and on a hold
        st: dict[str, Any] = {}
        for i in np.unique(k):
            sel = k == i
            p = ps[i]
            tau = p.tau(np.where(parked[sel], p.until, times[sel]))
            s = model.state(robot, basis, p.cx, p.cy, p.duration, tau)
            if p.hold:  # standing still exactly where it is (a basis row's sum is 1 only to rounding)
                s = {**s, "x": np.full(len(tau), p.cx[0]), "y": np.full(len(tau), p.cy[0])}
                still[sel] = True
            for key, val in s.items():
                st.setdefault(key, np.zeros(len(times)))[sel] = val
        for key in ("vx", "vy", "ax", "ay", "turn_rate"):
            if key in st:
                st[key][still] = 0.0
        names = np.array([ps[i].segment for i in k], dtype=object)
        names[parked] = "done"
        st["segment"] = names
        st["t"] = times
        out[robot.name] = st
    return out


@dataclass(repr=False)
class ReplannedSolution:
    """A plan after a re-solve at ``at``: history before ``at`` (exactly as planned then), the re-solve after.

    Attributes
    ----------
    mission
        The mission in effect (the new one, if it changed; removed robots are left out).
    at
        Re-solve time [s].
    segments
        Every robot's whole timeline, history and future; the segment in progress at ``at`` starts when it
        started and ends when the re-solve ends it.
    pieces
        Every robot's spline pieces in time order (see the module docstring).
    future
        The re-solve of the remaining mission (its own :class:`Solution`, times from ``at``); ``None`` when
        no robot had anything left to do.
    result
        The re-solve's SQP result (``future.result``; a 0-iteration converged result when nothing was left).
    solve_time
        Wall time of the whole re-solve: remaining mission, transcription, SQP, stitching [s].
    warm
        Whether the SQP started from the old plan (False: from the initial guess of the remaining mission).
    notes
        What the re-solve changed or dropped, one sentence each (dropped relations, moved starts, …).
    references
        Per robot and segment the re-solve planned: (reference duration [s] of its rows, its duration [s]), so
        the next re-solve scales and samples them alike (:func:`plan_references`).
    choices
        With disjunctive relations: the basic relation each such statement keeps (the one the first plan's
        branch and bound chose; a re-solve does not re-decide them).
    """

    mission: Mission
    at: float
    segments: list[RobotPlan]
    pieces: list[list[PlanPiece]]
    future: Solution | None
    result: SqpResult
    solve_time: float
    warm: bool = True
    notes: list[str] = field(default_factory=list)
    references: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)
    choices: tuple[Choice, ...] = ()
    kept_places: dict[str, tuple[str, Target]] = field(default_factory=dict)
    """Per robot, (activity, target) where the re-solve finishes an action under way at its target's old place
    (:attr:`ntgdsl.replanning.remaining.Remaining.kept`); a re-solve of this plan keeps it there too."""

    @property
    def status(self) -> Status:
        """How the re-solve ended."""
        return self.result.status

    @property
    def converged(self) -> bool:
        """Whether the re-solve found a feasible local optimum."""
        return self.result.status is Status.CONVERGED

    @property
    def iterations(self) -> int:
        """SQP iterations of the re-solve."""
        return self.result.iterations

    @property
    def relations(self) -> list[Relation]:
        """The mission's ``[[relations]]`` as planned: each disjunctive statement with its chosen relation."""
        return resolved_relations(self.mission, {c.index: c.relation for c in self.choices})

    @property
    def horizon(self) -> float:
        """Time the last robot finishes [s]."""
        return float(max((rp.segments[-1].end for rp in self.segments if rp.segments), default=self.at))

    @property
    def cost(self) -> float:
        r"""The whole plan's objective in the mission's terms, history included:
        :math:`\alpha_T \sum_g T_g^2 + \alpha_u \int |dz/dt|^2 dt` over every segment and piece."""
        w = self.mission.cost
        sp = self.mission.spline
        basis = spline_basis(sp.order, sp.intervals, sp.smoothness)
        time = sum(s.duration**2 for rp in self.segments for s in rp.segments)
        effort = sum(p.effort(basis) for ps in self.pieces for p in ps)
        return float(w.time * time + w.effort * effort)

    def robots(self) -> list[RobotPlan]:
        """Every robot's segments with their start and end times [s]."""
        return list(self.segments)

    def sample(self, times: np.ndarray | Sequence[float] | float) -> dict[str, dict[str, Any]]:
        """State of every robot at absolute times [s] (see :func:`sample_pieces`): arrays, or numbers for one time."""
        if np.ndim(times) == 0:
            return scalar_sample(self.sample, float(np.asarray(times)))
        return sample_pieces(self.mission, self.pieces, self.segments, np.asarray(times, dtype=float).ravel())

    def to_numpy(self, times: np.ndarray | Sequence[float] | None = None, rate: float = DEFAULT_RATE) -> np.ndarray:
        """The whole plan's states as a record array (:meth:`ntgdsl.solution.solution.Solution.to_numpy`)."""
        return sample_table(self, self.segments, times, rate)

    def to_pandas(self, times: np.ndarray | Sequence[float] | None = None, rate: float = DEFAULT_RATE) -> Any:
        """:meth:`to_numpy` as a pandas DataFrame (needs the ``pandas`` extra)."""
        return to_pandas(self.to_numpy(times, rate))

    def __repr__(self) -> str:
        r = self.result
        return (
            f"ReplannedSolution({self.mission.name!r}, re-solved at {self.at:.3g} s, {r.status.value}, cost "
            f"{self.cost:.6g}, {r.iterations} iterations, {len(self.mission.robots)} robots)"
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``/plan`` (the schema of :meth:`Solution.to_dict`), for the whole plan."""
        r = self.result
        d: dict[str, Any] = {
            "mission": self.mission.name,
            "source": self.mission.source,
            "status": r.status.value,
            "message": r.message,
            "cost": self.cost,
            "iterations": r.iterations,
            "solve_time": float(self.solve_time),
            "backend": r.backend,
            "max_violation": float(r.violation),
            "horizon": self.horizon,
            "robots": [rp.to_dict() for rp in self.segments],
        }
        if self.choices:
            d["choices"] = [c.to_dict() for c in self.choices]
        if r.status is not Status.CONVERGED:
            d["violations"] = list(r.violations)
        return d


def as_replanned(solution: AnySolution) -> ReplannedSolution:
    """A plan as a :class:`ReplannedSolution` (a :class:`Solution` becomes one re-solved at 0, with no history)."""
    if isinstance(solution, ReplannedSolution):
        return solution
    return ReplannedSolution(
        solution.mission,
        0.0,
        solution.robots(),
        plan_pieces(solution),
        solution,
        solution.result,
        solution.solve_time,
        False,
        [],
        plan_references(solution),
        solution.choices,
    )


def postponed(solution: AnySolution, robot: str, t: float, d: float) -> ReplannedSolution:
    """The plan with ``robot`` standing still over [t, t + d] [s] where it is at t, and the rest of its plan d later
    (what it did when it stopped; no re-solve: the other robots' plans, and the relations, stay as they were)."""
    base = as_replanned(solution)
    ri = [r.name for r in base.mission.robots].index(robot)
    segs, pcs = base.segments[ri].segments, base.pieces[ri]
    if t >= segs[-1].end:
        return base
    sp = base.mission.spline
    basis = spline_basis(sp.order, sp.intervals, sp.smoothness)
    here = sample_pieces(
        base.mission.model_copy(update={"robots": [base.mission.robots[ri]]}), [pcs], [base.segments[ri]], np.array([t])
    )[robot]
    at_rest = np.array([[here["x"][0]], [here["y"][0]]]) * np.ones((1, basis.n_coefficients))
    under_way = next(s for s in segs if s.start <= t < s.end)
    out: list[PlanPiece] = []
    for p in pcs:
        if p.until <= t:
            out.append(p)
            continue
        if p.start < t:  # in effect at t: until t, then at rest, then the rest of it
            out.append(PlanPiece(p.segment, p.start, p.duration, t, p.cx, p.cy, p.hold))
            out.append(PlanPiece(under_way.name, t, d, t + d, at_rest[0], at_rest[1], True))
            tau = (t - p.start) / p.duration
            R = basis.restriction(tau) if tau > 0 else np.eye(basis.n_coefficients)
            cx, cy = R @ p.cx, R @ p.cy
            cx[0], cy[0] = at_rest[0, 0], at_rest[1, 0]  # on from exactly where it stood (R keeps it to rounding)
            out.append(PlanPiece(p.segment, t + d, p.duration * (1 - tau), p.until + d, cx, cy, p.hold))
            continue
        if p.start == t and (not out or out[-1].until <= t):
            out.append(PlanPiece(under_way.name, t, d, t + d, at_rest[0], at_rest[1], True))
        out.append(PlanPiece(p.segment, p.start + d, p.duration, p.until + d, p.cx, p.cy, p.hold))
    new_segs = tuple(
        s if s.end <= t else joined(s, end=s.end + d) if s.start <= t else joined(s, start=s.start + d, end=s.end + d)
        for s in segs
    )
    segments = list(base.segments)
    segments[ri] = RobotPlan(robot, new_segs)
    pieces = list(base.pieces)
    pieces[ri] = out
    return replace(base, segments=segments, pieces=pieces)


def joined(segment: SegmentPlan, start: float | None = None, end: float | None = None) -> SegmentPlan:
    """``segment`` with another start and/or end [s]."""
    return SegmentPlan(
        segment.name,
        segment.kind,
        segment.activity,
        segment.target,
        segment.start if start is None else start,
        segment.end if end is None else end,
    )


AnySolution = Solution | ReplannedSolution
"""What :func:`ntgdsl.replanning.replan.replan` accepts: a plan from :func:`ntgdsl.solve` or from an earlier
re-solve."""
