"""The checks of a solution against its mission (:func:`verify`): durations, start, continuity, the
dynamics' bounds, target regions, keep-out zones, separation and range, formations, activity timing
and Allen relations, and the user's constraints by name (:mod:`ntgdsl.verify.user`), each reporting its
worst case."""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from ntgdsl.mission import Mission, PolygonZone
from ntgdsl.verify.allen import allen_excess
from ntgdsl.verify.dynamics import INPUT_CHECKERS, Excess, input_tolerance
from ntgdsl.verify.formations import formation_checks
from ntgdsl.verify.plan import VerifiablePlan
from ntgdsl.verify.report import Check, Report, Worst, xy
from ntgdsl.verify.tolerances import POSITION_TOL, TIME_TOL
from ntgdsl.verify.trajectory import Piece, Trajectory, time_grid, trajectories
from ntgdsl.verify.user import user_checks


def verify(solution: VerifiablePlan, rate: float = 50.0) -> Report:
    """Check a solution against its mission, independently of the transcription.

    Parameters
    ----------
    solution
        A solved mission (any status), or a plan read back from its log (:func:`ntgdsl.io.logged_plan.plan_from_log`).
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
    sched = _schedule(solution)
    report.checks += [_durations(trajs), _starts(mission, trajs), _continuity(trajs)]
    report.checks += _dynamics(mission, trajs, grid)
    report.checks.append(_target_regions(mission, trajs, grid))
    if mission.zones:
        report.checks.append(_keep_out(mission, trajs, grid))
    if len(trajs) > 1:
        report.checks += _pairs(mission, trajs, grid)
    if mission.formations:
        report.checks += formation_checks(mission, trajs, grid)
    report.checks += _timing(mission, sched)
    if mission.relations:
        report.checks += _relations(solution, sched)
    # constraints added in Python (ntgdsl.Model), one check per name: user:<name>
    report.checks += user_checks(solution)
    return report


def _durations(trajs: list[Trajectory]) -> Check:
    """Every segment lasts a positive time."""
    w = Worst("durations", "s", 0.0)
    for traj in trajs:
        for piece in traj.pieces:
            w.offer(
                -piece.duration,
                f"{traj.robot} {piece.name} lasts {piece.duration:.6g} s",
                (traj.robot,),
                piece.name,
                piece.start,
            )
    return w.check()


def _starts(mission: Mission, trajs: list[Trajectory]) -> Check:
    """Every robot starts at its start position."""
    w = Worst("start", "m", POSITION_TOL)
    for robot, traj in zip(mission.robots, trajs, strict=True):
        p0 = traj.pieces[0].position(np.array([0.0]))[0]
        e = float(np.hypot(*(p0 - np.asarray(robot.start))))
        w.offer(
            e,
            f"{robot.name} starts at {xy(p0)}, {e:.3g} m from its start {xy(robot.start)}",
            (robot.name,),
            traj.pieces[0].name,
            0.0,
        )
    return w.check()


def _continuity(trajs: list[Trajectory]) -> Check:
    """Consecutive segments of a robot meet."""
    w = Worst("continuity", "m", POSITION_TOL)
    for traj in trajs:
        for a, b in zip(traj.pieces[:-1], traj.pieces[1:], strict=True):
            pa, pb = a.position(np.array([1.0]))[0], b.position(np.array([0.0]))[0]
            e = float(np.hypot(*(pa - pb)))
            w.offer(
                e,
                f"{traj.robot} jumps {e:.3g} m from {a.name} to {b.name} at t = {a.end:.3f} s",
                (traj.robot,),
                f"{a.name}->{b.name}",
                a.end,
            )
    return w.check()


def _dynamics(mission: Mission, trajs: list[Trajectory], grid: np.ndarray) -> list[Check]:
    """Bounds and boundary conditions of the dynamics: one check per name over all robots (after a skipped check
    for every robot whose model has no checker)."""
    out: list[Check] = []
    dyn: dict[str, Worst] = {}
    for robot, traj in zip(mission.robots, trajs, strict=True):
        checker = INPUT_CHECKERS.get(robot.dynamics)
        if checker is None:
            out.append(
                Check(
                    "input_bounds",
                    True,
                    -math.inf,
                    f"skipped for {robot.name}: no input checker for dynamics '{robot.dynamics}'",
                    "m/s",
                    (robot.name,),
                    skipped=True,
                )
            )
            continue
        found = checker(robot, traj, grid)
        for ex in [found] if isinstance(found, Excess) else found:
            w = dyn.setdefault(ex.check, Worst(ex.check, ex.unit, 0.0))
            w.offer(
                ex.worst,
                f"{robot.name} in {ex.segment} at t = {_t(ex.time)}: {ex.detail}",
                (robot.name,),
                ex.segment,
                ex.time,
                tol=input_tolerance(robot) if ex.tol is None else ex.tol,
            )
    return out + [w.check() for w in dyn.values()]


def _target_regions(mission: Mission, trajs: list[Trajectory], grid: np.ndarray) -> Check:
    """Every action stays in its target's disc."""
    targets = {t.name: t for t in mission.targets}
    w = Worst("target_region", "m", POSITION_TOL)
    for robot, traj in zip(mission.robots, trajs, strict=True):
        acts = {a.name: a for a in robot.activities}
        for piece in traj.pieces:
            if piece.kind != "action":
                continue
            tgt = targets[acts[piece.activity].target]
            t = _piece_times(grid, piece)
            d = np.hypot(*(piece.position(piece.tau(t)) - np.asarray(tgt.position)).T) - tgt.radius
            k = int(np.argmax(d))
            w.offer(
                float(d[k]),
                f"{robot.name}.{piece.name} at t = {t[k]:.3f} s is {d[k] + tgt.radius:.6g} m "
                f"from target '{tgt.name}' (radius {tgt.radius:g} m)",
                (robot.name,),
                piece.name,
                float(t[k]),
            )
    return w.check()


def _keep_out(mission: Mission, trajs: list[Trajectory], grid: np.ndarray) -> Check:
    """Keep-out zones inflated by the robot's safety radius, all robots at all times (parked robots sit at their
    last point, which is sampled)."""
    w = Worst("keep_out", "m", POSITION_TOL)
    for robot, traj in zip(mission.robots, trajs, strict=True):
        r_s = robot.safety_radius
        for piece in traj.pieces:
            t = _piece_times(grid, piece)
            pos = piece.position(piece.tau(t))
            for zone in mission.zones:
                d = r_s - zone.clearance(pos)
                k = int(np.argmax(d))
                where = (
                    f"{r_s - d[k]:.6g} m from zone '{zone.name}' (a polygon; safety radius {r_s:g} m)"
                    if isinstance(zone, PolygonZone)
                    else f"{zone.radius + r_s - d[k]:.6g} m from the centre of zone '{zone.name}' (radius "
                    f"{zone.radius:g} m + safety radius {r_s:g} m)"
                )
                w.offer(
                    float(d[k]),
                    f"{traj.robot} in {piece.name} at t = {t[k]:.3f} s is {where}",
                    (traj.robot,),
                    piece.name,
                    float(t[k]),
                )
    return w.check()


def _pairs(mission: Mission, trajs: list[Trajectory], grid: np.ndarray) -> list[Check]:
    """Separation and communication range, every pair at every grid time."""
    hdr = mission.mission
    pos = [traj.position(grid) for traj in trajs]
    checks = []
    if hdr.separation > 0:
        checks.append(("separation", 1.0, hdr.separation))
    if hdr.communication_range is not None:
        checks.append(("communication_range", -1.0, hdr.communication_range))
    out = []
    for name, sign, bound in checks:
        what = "separation" if sign > 0 else "communication range"
        w = Worst(name, "m", POSITION_TOL)
        for i, j in combinations(range(len(trajs)), 2):
            dist = np.hypot(*(pos[i] - pos[j]).T)
            e = sign * (bound - dist)
            k = int(np.argmax(e))
            a, b = trajs[i], trajs[j]
            tk = float(grid[k])
            w.offer(
                float(e[k]),
                f"{a.robot} ({a.segment_at(tk)}) and {b.robot} ({b.segment_at(tk)}) at "
                f"t = {tk:.3f} s are {dist[k]:.6g} m apart ({what} {bound:g} m)",
                (a.robot, b.robot),
                f"{a.segment_at(tk)} / {b.segment_at(tk)}",
                tk,
            )
        out.append(w.check())
    return out


def _timing(mission: Mission, sched: dict[str, tuple[float, float]]) -> list[Check]:
    """Activity durations and windows (a bound's check only where some activity has that bound)."""
    w_min = Worst("min_duration", "s", TIME_TOL)
    w_max = Worst("max_duration", "s", TIME_TOL)
    w_es = Worst("earliest_start", "s", TIME_TOL)
    w_le = Worst("latest_end", "s", TIME_TOL)
    for robot in mission.robots:
        for act in robot.activities:
            ref = f"{robot.name}.{act.name}"
            s, e = sched[ref]
            where = ((robot.name,), act.name)
            w_min.offer(
                act.min_duration - (e - s), f"{ref} lasts {e - s:.6g} s, min_duration {act.min_duration:g} s", *where, s
            )
            if act.max_duration is not None:
                w_max.offer(
                    (e - s) - act.max_duration,
                    f"{ref} lasts {e - s:.6g} s, max_duration {act.max_duration:g} s",
                    *where,
                    s,
                )
            if act.earliest_start is not None:
                w_es.offer(
                    act.earliest_start - s,
                    f"{ref} starts at {s:.6g} s, earliest_start {act.earliest_start:g} s",
                    *where,
                    s,
                )
            if act.latest_end is not None:
                w_le.offer(e - act.latest_end, f"{ref} ends at {e:.6g} s, latest_end {act.latest_end:g} s", *where, e)
    return [w_min.check()] + [w.check() for w in (w_max, w_es, w_le) if math.isfinite(w.worst)]


def _relations(solution: VerifiablePlan, sched: dict[str, tuple[float, float]]) -> list[Check]:
    """Allen relations and gaps (a disjunctive statement: the relation chosen for it, else its best member)."""
    w = Worst("relations", "s", TIME_TOL)
    wg = Worst("relation_gaps", "s", TIME_TOL)
    margin = solution.mission.mission.temporal_margin
    for rel in solution.relations:
        x, y = sched[rel.first], sched[rel.second]
        e, what = min(allen_excess(r, x, y, margin, rel.min_gap) for r in rel.alternatives)
        robots = (rel.first.partition(".")[0], rel.second.partition(".")[0])
        text = f"{rel.first} {rel.relation_text} {rel.second}"
        w.offer(e, f"{text}: {what}", robots, text, None)
        if rel.relation in ("before", "after"):
            gap = y[0] - x[1] if rel.relation == "before" else x[0] - y[1]
            if rel.min_gap is not None:
                wg.offer(rel.min_gap - gap, f"{text}: gap {gap:.6g} s, min_gap {rel.min_gap:g} s", robots, text)
            if rel.max_gap is not None:
                wg.offer(gap - rel.max_gap, f"{text}: gap {gap:.6g} s, max_gap {rel.max_gap:g} s", robots, text)
    return [w.check()] + ([wg.check()] if math.isfinite(wg.worst) else [])


def _schedule(solution: VerifiablePlan) -> dict[str, tuple[float, float]]:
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


def _t(t: float | None) -> str:
    return "?" if t is None else f"{t:.3f} s"
