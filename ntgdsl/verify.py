r"""An independent check of a solved mission against the mission's own statements.

:func:`verify` does not use the transcription's matrices, its constraint terms
or :meth:`~ntgdsl.transcription.Transcription.positions`. It rebuilds every
robot's trajectory from :meth:`ntgdsl.solution.Solution.spline_pieces` with
:class:`scipy.interpolate.BSpline` on a clamped knot vector it builds itself
(order k, l uniform intervals, interior breakpoints of multiplicity k - m),
evaluates it on a fine absolute-time grid and checks, each reporting the worst
value and where it occurs:

* segment durations are positive;
* every robot starts at its ``start`` at t = 0;
* position is continuous between consecutive segments;
* the input bounds of the robot's dynamics (dispatched on ``robot.dynamics``
  through :data:`INPUT_CHECKERS`; dynamics without a checker are reported as
  skipped);
* during every action the robot is within the target's radius;
* no robot is ever inside a keep-out zone;
* every pair of robots keeps the mission's separation and, when set, stays
  within the communication range (a finished robot stays at its last position);
* every Allen relation, written here from the textbook definitions, with the
  mission's ``temporal_margin`` making strict inequalities strict, and the
  relations' ``min_gap`` / ``max_gap``;
* activity ``min_duration``, ``max_duration``, ``earliest_start`` and ``latest_end``.

A check's ``worst`` is its largest signed excess over the bound, in the check's
unit (metres, metres per second or seconds): positive means violated, zero or
negative means satisfied with that much to spare.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations
from typing import TYPE_CHECKING, Callable

import numpy as np
from scipy.interpolate import BSpline

if TYPE_CHECKING:
    from ntgdsl.mission import Mission, Robot
    from ntgdsl.solution import Solution

POSITION_TOL = 1e-5
"""Absolute tolerance on positions and distances [m]."""
SPEED_RTOL = 1e-6
"""Relative tolerance on input (speed) bounds [-]."""
TIME_TOL = 1e-6
"""Absolute tolerance on times and durations [s]."""


# --------------------------------------------------------------------------- report


@dataclass(frozen=True)
class Check:
    """The outcome of one kind of check over the whole solution.

    Attributes
    ----------
    name
        What was checked, e.g. ``"separation"``.
    ok
        Whether it holds within its tolerance.
    worst
        Largest signed excess over the bound [m], [m/s] or [s] (see ``unit``);
        positive means violated. ``-inf`` when there was nothing to compare.
    detail
        The worst case in mission terms: robot(s), segment or activity, time.
    unit
        Unit of ``worst``: ``"m"``, ``"m/s"`` or ``"s"``.
    robots
        The robot(s) of the worst case.
    where
        Segment, activity or relation of the worst case.
    time
        Absolute time of the worst case [s], when it has one.
    skipped
        True when the check could not be carried out (e.g. dynamics without a checker).
    """

    name: str
    ok: bool
    worst: float
    detail: str
    unit: str = "m"
    robots: tuple[str, ...] = ()
    where: str = ""
    time: float | None = None
    skipped: bool = False


@dataclass
class Report:
    """All checks of one solution.

    Attributes
    ----------
    mission
        Name of the mission.
    checks
        One :class:`Check` per kind of check (and per robot for skipped input checks).
    """

    mission: str
    checks: list[Check] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether every check passed."""
        return all(c.ok for c in self.checks)

    @property
    def max_violation(self) -> float:
        """Largest excess of a failed check [m], [m/s] or [s]; 0 when all pass."""
        return max([c.worst for c in self.checks if not c.ok] + [0.0])

    @property
    def failed(self) -> list[Check]:
        """The checks that did not pass."""
        return [c for c in self.checks if not c.ok]

    def check(self, name: str) -> Check:
        """The check called ``name`` (the first one, if several robots skipped it).

        Raises
        ------
        KeyError
            No check of that name was run (e.g. ``keep_out`` without zones).
        """
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check '{name}' (ran: {', '.join(c.name for c in self.checks)})")

    def __getitem__(self, name: str) -> Check:
        return self.check(name)

    def __contains__(self, name: object) -> bool:
        return any(c.name == name for c in self.checks)

    def __str__(self) -> str:
        head = (f"verify {self.mission}: {'OK' if self.ok else 'FAILED'} "
                f"({len(self.checks) - len(self.failed)}/{len(self.checks)} checks passed"
                + ("" if self.ok else f", max violation {self.max_violation:.3g}") + ")")
        lines = [head]
        for c in self.checks:
            mark = "skip" if c.skipped else ("ok" if c.ok else "FAIL")
            worst = "" if c.skipped or not math.isfinite(c.worst) else f" worst {c.worst:+.3g} {c.unit}:"
            lines.append(f"  [{mark:>4}] {c.name}:{worst} {c.detail}")
        return "\n".join(lines)


# --------------------------------------------------------------------------- trajectories


def clamped_knots(order: int, intervals: int, smoothness: int) -> np.ndarray:
    """Clamped knot vector on [0, 1]: ends of multiplicity k, interior breakpoints of multiplicity k - m.

    Parameters
    ----------
    order
        k, the B-spline order (degree k - 1).
    intervals
        l, uniform knot intervals.
    smoothness
        m, continuity conditions at interior breakpoints.
    """
    inner = [i / intervals for i in range(1, intervals)]
    return np.array([0.0] * order + [b for b in inner for _ in range(order - smoothness)] + [1.0] * order)


@dataclass(frozen=True)
class Piece:
    """One segment of a robot's trajectory as scipy B-splines on tau in [0, 1].

    Attributes
    ----------
    name
        Segment name (``<activity>`` for an action, ``to_<activity>`` for a transit).
    start, duration
        Absolute start time and duration [s].
    x, y
        Position splines of tau [m].
    dx, dy
        Their tau-derivatives [m] (divide by ``duration`` for velocity [m/s]).
    kind, activity
        ``"transit"`` or ``"action"``, and the activity it performs or leads to.
    """

    name: str
    start: float
    duration: float
    x: BSpline
    y: BSpline
    dx: BSpline
    dy: BSpline
    kind: str = ""
    activity: str = ""

    @property
    def end(self) -> float:
        """End time [s]."""
        return self.start + self.duration

    def tau(self, t: np.ndarray) -> np.ndarray:
        """Rescaled time of absolute times ``t`` [s], clipped to [0, 1]."""
        if self.duration <= 0:
            return np.ones_like(np.asarray(t, dtype=float))
        return np.clip((np.asarray(t, dtype=float) - self.start) / self.duration, 0.0, 1.0)

    def position(self, tau: np.ndarray) -> np.ndarray:
        """(K, 2) positions [m] at rescaled times ``tau``."""
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        return np.stack([self.x(tau), self.y(tau)], axis=1)

    def velocity(self, tau: np.ndarray) -> np.ndarray:
        """(K, 2) velocities [m/s] at rescaled times ``tau``."""
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        T = self.duration if self.duration > 0 else math.inf
        return np.stack([self.dx(tau), self.dy(tau)], axis=1) / T


@dataclass(frozen=True)
class Trajectory:
    """A robot's whole trajectory; before t = 0 it is at its start, after its last segment it stays put."""

    robot: str
    pieces: tuple[Piece, ...]

    @property
    def end(self) -> float:
        """When the robot finishes its last segment [s]."""
        return self.pieces[-1].end

    def _locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.array([p.start for p in self.pieces])
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        parked = t >= self.end
        return t, k, parked

    def position(self, t: np.ndarray) -> np.ndarray:
        """(K, 2) positions [m] at absolute times ``t`` [s]."""
        t, k, _ = self._locate(t)
        out = np.empty((len(t), 2))
        for i, piece in enumerate(self.pieces):
            sel = k == i
            if sel.any():
                out[sel] = piece.position(piece.tau(t[sel]))
        return out

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """(K, 2) velocities [m/s] at absolute times ``t`` [s] (zero once parked)."""
        t, k, parked = self._locate(t)
        out = np.zeros((len(t), 2))
        for i, piece in enumerate(self.pieces):
            sel = (k == i) & ~parked
            if sel.any():
                out[sel] = piece.velocity(piece.tau(t[sel]))
        return out

    def segment_at(self, t: float) -> str:
        """Name of the segment at time ``t`` [s] (``parked after <last>`` once finished)."""
        _, k, parked = self._locate(np.array([t]))
        name = self.pieces[int(k[0])].name
        return f"parked after {name}" if parked[0] else name


def trajectories(solution: Solution) -> list[Trajectory]:
    """Every robot's trajectory rebuilt from :meth:`~ntgdsl.solution.Solution.spline_pieces` with scipy."""
    sp = solution.mission.spline
    knots = clamped_knots(sp.order, sp.intervals, sp.smoothness)
    degree = sp.order - 1
    out = []
    plans = solution.robots()
    for ri, robot in enumerate(solution.mission.robots):
        pieces = []
        for (name, start, duration, cx, cy), plan in zip(solution.spline_pieces(ri), plans[ri].segments):
            assert plan.name == name, (plan.name, name)
            bx = BSpline(knots, np.asarray(cx, dtype=float), degree, extrapolate=False)
            by = BSpline(knots, np.asarray(cy, dtype=float), degree, extrapolate=False)
            pieces.append(Piece(name, float(start), float(duration), bx, by, bx.derivative(), by.derivative(),
                                plan.kind, plan.activity))
        out.append(Trajectory(robot.name, tuple(pieces)))
    return out


def time_grid(trajs: list[Trajectory], rate: float) -> np.ndarray:
    """Sorted absolute times [s] from 0 to the last finish, >= ``rate`` per second, with every boundary."""
    horizon = max((tr.end for tr in trajs), default=0.0)
    n = max(int(math.ceil(horizon * rate)), 1) + 1
    bounds = [p.start for tr in trajs for p in tr.pieces] + [p.end for tr in trajs for p in tr.pieces]
    return np.unique(np.concatenate([np.linspace(0.0, horizon, n), bounds]))


# --------------------------------------------------------------------------- input checkers


@dataclass(frozen=True)
class Excess:
    """The worst excess of one robot's input bound: value [m/s] and where."""

    worst: float
    segment: str
    time: float | None
    detail: str


InputChecker = Callable[["Robot", Trajectory, np.ndarray], Excess]
"""(robot, trajectory, absolute times [s]) -> worst excess over the input bound."""


def _single_integrator(robot: Robot, traj: Trajectory, grid: np.ndarray) -> Excess:
    """|vx| <= max_input[0], |vy| <= max_input[1] [m/s] during every segment."""
    umax = np.asarray(robot.max_input, dtype=float)
    best = Excess(-math.inf, "", None, "no samples")
    for piece in traj.pieces:
        t = grid[(grid >= piece.start) & (grid <= piece.end)]
        t = np.unique(np.concatenate([t, [piece.start, piece.end]]))
        vel = piece.velocity(piece.tau(t))
        excess = np.abs(vel) - umax[None, :]
        k, ax = np.unravel_index(int(np.argmax(excess)), excess.shape)
        if excess[k, ax] > best.worst:
            best = Excess(float(excess[k, ax]), piece.name, float(t[k]),
                          f"|v{'xy'[ax]}| = {abs(vel[k, ax]):.6g} m/s vs max_input[{ax}] = {umax[ax]:g} m/s")
    return best


INPUT_CHECKERS: dict[str, InputChecker] = {"single_integrator": _single_integrator}
"""Input-bound checkers by dynamics name; add an entry to check another model."""


def _input_tolerance(robot: Robot) -> float:
    bound = max((abs(u) for u in (robot.max_input or ())), default=1.0)
    return SPEED_RTOL * max(bound, 1.0)


# --------------------------------------------------------------------------- Allen relations

# X relation Y as conditions on the endpoints xs, xe, ys, ye; ("lt", a, b) is a < b, ("eq", a, b) a = b.
_ALLEN: dict[str, tuple[tuple[str, str, str], ...]] = {
    "before": (("lt", "xe", "ys"),),
    "after": (("lt", "ye", "xs"),),
    "meets": (("eq", "xe", "ys"),),
    "met_by": (("eq", "ye", "xs"),),
    "overlaps": (("lt", "xs", "ys"), ("lt", "ys", "xe"), ("lt", "xe", "ye")),
    "overlapped_by": (("lt", "ys", "xs"), ("lt", "xs", "ye"), ("lt", "ye", "xe")),
    "starts": (("eq", "xs", "ys"), ("lt", "xe", "ye")),
    "started_by": (("eq", "xs", "ys"), ("lt", "ye", "xe")),
    "during": (("lt", "ys", "xs"), ("lt", "xe", "ye")),
    "contains": (("lt", "xs", "ys"), ("lt", "ye", "xe")),
    "finishes": (("eq", "xe", "ye"), ("lt", "ys", "xs")),
    "finished_by": (("eq", "xe", "ye"), ("lt", "xs", "ys")),
    "equals": (("eq", "xs", "ys"), ("eq", "xe", "ye")),
}


def allen_excess(relation: str, x: tuple[float, float], y: tuple[float, float], margin: float,
                 min_gap: float | None = None) -> tuple[float, str]:
    """Worst excess [s] of ``X relation Y`` for intervals x = (start, end), y = (start, end) [s].

    A strict ``a < b`` needs ``b - a >= margin`` (``min_gap`` instead, for before/after,
    when given): excess ``margin - (b - a)``. An equality ``a = b`` has excess ``|a - b|``.
    :func:`verify` accepts an excess up to :data:`TIME_TOL`.

    Returns
    -------
    (excess, condition)
        The worst condition's excess [s] and the condition as text.
    """
    pts = {"xs": x[0], "xe": x[1], "ys": y[0], "ye": y[1]}
    names = {"xs": "X.start", "xe": "X.end", "ys": "Y.start", "ye": "Y.end"}
    gap = min_gap if (min_gap is not None and relation in ("before", "after")) else margin
    worst, what = -math.inf, ""
    for op, a, b in _ALLEN[relation]:
        if op == "eq":
            e = abs(pts[a] - pts[b])
            txt = f"{names[a]} = {names[b]} ({pts[a]:.6g} vs {pts[b]:.6g} s)"
        else:
            e = gap - (pts[b] - pts[a])
            txt = f"{names[a]} + {gap:g} s <= {names[b]} ({pts[a]:.6g} vs {pts[b]:.6g} s)"
        if e > worst:
            worst, what = e, txt
    return worst, what


# --------------------------------------------------------------------------- verify


class _Worst:
    """Keeps the largest excess seen, its description, and whether any excess passed its tolerance."""

    def __init__(self, name: str, unit: str, tol: float) -> None:
        self.name, self.unit, self.tol = name, unit, tol
        self.worst = -math.inf
        self.bad = False
        self.detail = "nothing to check"
        self.robots: tuple[str, ...] = ()
        self.where = ""
        self.time: float | None = None

    def offer(self, excess: float, detail: str, robots: tuple[str, ...] = (), where: str = "",
              time: float | None = None, tol: float | None = None) -> None:
        if math.isnan(excess):
            excess = math.inf
        self.bad |= excess > (self.tol if tol is None else tol)
        if excess > self.worst:
            self.worst, self.detail, self.robots, self.where, self.time = excess, detail, robots, where, time

    def check(self) -> Check:
        return Check(self.name, not self.bad, float(self.worst), self.detail, self.unit, self.robots, self.where,
                     self.time)


def verify(solution: Solution, rate: float = 50.0) -> Report:
    """Check a solution against its mission, independently of the transcription.

    Parameters
    ----------
    solution
        A solved mission (any status).
    rate
        Sample rate of the absolute-time grid [Hz]; every segment boundary is
        added to the grid as well.

    Returns
    -------
    Report
        One :class:`Check` per kind of check; ``report.ok`` when all pass.
    """
    mission: Mission = solution.mission
    trajs = trajectories(solution)
    grid = time_grid(trajs, rate)
    report = Report(mission.name)
    add = report.checks.append
    hdr = mission.mission

    # durations
    w = _Worst("durations", "s", 0.0)
    for traj in trajs:
        for piece in traj.pieces:
            w.offer(-piece.duration, f"{traj.robot} {piece.name} lasts {piece.duration:.6g} s",
                    (traj.robot,), piece.name, piece.start)
    add(w.check())

    # start positions
    w = _Worst("start", "m", POSITION_TOL)
    for robot, traj in zip(mission.robots, trajs):
        p0 = traj.pieces[0].position(np.array([0.0]))[0]
        e = float(np.hypot(*(p0 - np.asarray(robot.start))))
        w.offer(e, f"{robot.name} starts at {_xy(p0)}, {e:.3g} m from its start {_xy(robot.start)}",
                (robot.name,), traj.pieces[0].name, 0.0)
    add(w.check())

    # continuity between consecutive segments
    w = _Worst("continuity", "m", POSITION_TOL)
    for traj in trajs:
        for a, b in zip(traj.pieces[:-1], traj.pieces[1:]):
            pa, pb = a.position(np.array([1.0]))[0], b.position(np.array([0.0]))[0]
            e = float(np.hypot(*(pa - pb)))
            w.offer(e, f"{traj.robot} jumps {e:.3g} m from {a.name} to {b.name} at t = {a.end:.3f} s",
                    (traj.robot,), f"{a.name}->{b.name}", a.end)
    add(w.check())

    # input bounds, by dynamics
    w = _Worst("input_bounds", "m/s", 0.0)
    checked = False
    for robot, traj in zip(mission.robots, trajs):
        checker = INPUT_CHECKERS.get(robot.dynamics)
        if checker is None:
            add(Check("input_bounds", True, -math.inf,
                      f"skipped for {robot.name}: no input checker for dynamics '{robot.dynamics}'",
                      "m/s", (robot.name,), skipped=True))
            continue
        checked = True
        ex = checker(robot, traj, grid)
        w.offer(ex.worst, f"{robot.name} in {ex.segment} at t = {_t(ex.time)}: {ex.detail}",
                (robot.name,), ex.segment, ex.time, tol=_input_tolerance(robot))
    if checked:
        add(w.check())

    # target regions during actions
    targets = {t.name: t for t in mission.targets}
    w = _Worst("target_region", "m", POSITION_TOL)
    for robot, traj in zip(mission.robots, trajs):
        acts = {a.name: a for a in robot.activities}
        for piece in traj.pieces:
            if piece.kind != "action":
                continue
            tgt = targets[acts[piece.activity].target]
            t = _piece_times(grid, piece)
            d = np.hypot(*(piece.position(piece.tau(t)) - np.asarray(tgt.position)).T) - tgt.radius
            k = int(np.argmax(d))
            w.offer(float(d[k]), f"{robot.name}.{piece.name} at t = {t[k]:.3f} s is {d[k] + tgt.radius:.6g} m "
                    f"from target '{tgt.name}' (radius {tgt.radius:g} m)", (robot.name,), piece.name, float(t[k]))
    add(w.check())

    # keep-out zones, all robots at all times (parked robots sit at their last point, which is sampled)
    if mission.zones:
        w = _Worst("keep_out", "m", POSITION_TOL)
        for traj in trajs:
            for piece in traj.pieces:
                t = _piece_times(grid, piece)
                pos = piece.position(piece.tau(t))
                for zone in mission.zones:
                    d = zone.radius - np.hypot(*(pos - np.asarray(zone.center)).T)
                    k = int(np.argmax(d))
                    w.offer(float(d[k]), f"{traj.robot} in {piece.name} at t = {t[k]:.3f} s is "
                            f"{zone.radius - d[k]:.6g} m from the centre of zone '{zone.name}' (radius {zone.radius:g} m)",
                            (traj.robot,), piece.name, float(t[k]))
        add(w.check())

    # separation and communication range, every pair at every grid time
    if len(trajs) > 1:
        pos = [traj.position(grid) for traj in trajs]
        checks = []
        if hdr.separation > 0:
            checks.append(("separation", 1.0, hdr.separation))
        if hdr.communication_range is not None:
            checks.append(("communication_range", -1.0, hdr.communication_range))
        for name, sign, bound in checks:
            what = "separation" if sign > 0 else "communication range"
            w = _Worst(name, "m", POSITION_TOL)
            for i, j in combinations(range(len(trajs)), 2):
                dist = np.hypot(*(pos[i] - pos[j]).T)
                e = sign * (bound - dist)
                k = int(np.argmax(e))
                a, b = trajs[i], trajs[j]
                tk = float(grid[k])
                w.offer(float(e[k]), f"{a.robot} ({a.segment_at(tk)}) and {b.robot} ({b.segment_at(tk)}) at "
                        f"t = {tk:.3f} s are {dist[k]:.6g} m apart ({what} {bound:g} m)",
                        (a.robot, b.robot), f"{a.segment_at(tk)} / {b.segment_at(tk)}", tk)
            add(w.check())

    # activity timing
    sched = _schedule(solution)
    w_min = _Worst("min_duration", "s", TIME_TOL)
    w_max = _Worst("max_duration", "s", TIME_TOL)
    w_es = _Worst("earliest_start", "s", TIME_TOL)
    w_le = _Worst("latest_end", "s", TIME_TOL)
    for robot in mission.robots:
        for act in robot.activities:
            ref = f"{robot.name}.{act.name}"
            s, e = sched[ref]
            w_min.offer(act.min_duration - (e - s), f"{ref} lasts {e - s:.6g} s, min_duration {act.min_duration:g} s",
                        (robot.name,), act.name, s)
            if act.max_duration is not None:
                w_max.offer((e - s) - act.max_duration, f"{ref} lasts {e - s:.6g} s, max_duration {act.max_duration:g} s",
                            (robot.name,), act.name, s)
            if act.earliest_start is not None:
                w_es.offer(act.earliest_start - s, f"{ref} starts at {s:.6g} s, earliest_start {act.earliest_start:g} s",
                           (robot.name,), act.name, s)
            if act.latest_end is not None:
                w_le.offer(e - act.latest_end, f"{ref} ends at {e:.6g} s, latest_end {act.latest_end:g} s",
                           (robot.name,), act.name, e)
    add(w_min.check())
    for w in (w_max, w_es, w_le):
        if math.isfinite(w.worst):
            add(w.check())

    # Allen relations and gaps
    if mission.relations:
        w = _Worst("relations", "s", TIME_TOL)
        wg = _Worst("relation_gaps", "s", TIME_TOL)
        margin = hdr.temporal_margin
        for rel in mission.relations:
            x, y = sched[rel.first], sched[rel.second]
            e, what = allen_excess(rel.relation, x, y, margin, rel.min_gap)
            robots = (rel.first.partition(".")[0], rel.second.partition(".")[0])
            text = f"{rel.first} {rel.relation} {rel.second}"
            w.offer(e, f"{text}: {what}", robots, text, None)
            if rel.relation in ("before", "after"):
                gap = y[0] - x[1] if rel.relation == "before" else x[0] - y[1]
                if rel.min_gap is not None:
                    wg.offer(rel.min_gap - gap, f"{text}: gap {gap:.6g} s, min_gap {rel.min_gap:g} s", robots, text)
                if rel.max_gap is not None:
                    wg.offer(gap - rel.max_gap, f"{text}: gap {gap:.6g} s, max_gap {rel.max_gap:g} s", robots, text)
        add(w.check())
        if math.isfinite(wg.worst):
            add(wg.check())
    return report


def _schedule(solution: Solution) -> dict[str, tuple[float, float]]:
    """'robot.activity' -> (start, end) [s] of its action segment."""
    out = {}
    for rp in solution.robots():
        for s in rp.segments:
            if s.kind == "action":
                out[f"{rp.name}.{s.activity}"] = (float(s.start), float(s.end))
    return out


def _piece_times(grid: np.ndarray, piece: Piece) -> np.ndarray:
    t = grid[(grid >= piece.start) & (grid <= piece.end)]
    return np.unique(np.concatenate([t, [piece.start, piece.end]]))


def _xy(p) -> str:
    return f"({float(p[0]):.6g}, {float(p[1]):.6g})"


def _t(t: float | None) -> str:
    return "?" if t is None else f"{t:.3f} s"


__all__ = ["Check", "INPUT_CHECKERS", "Piece", "Report", "Trajectory", "allen_excess", "clamped_knots",
           "time_grid", "trajectories", "verify"]
