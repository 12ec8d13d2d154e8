"""Checks of the formations: members' segments start and end together; distances in their bounds, or
every member at its offset from the first."""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from ntgdsl.mission import Formation, Mission
from ntgdsl.verify.report import Check, Worst, xy
from ntgdsl.verify.tolerances import POSITION_TOL, TIME_TOL
from ntgdsl.verify.trajectory import Piece, Trajectory


def _formation_pieces(traj: Trajectory, formation: Formation) -> list[Piece]:
    """The pieces of one member that a formation holds in: its activity's segments in its phase."""
    return [p for p in traj.pieces if p.activity == formation.activity and formation.phase in ("both", p.kind)]


def formation_checks(mission: Mission, trajs: list[Trajectory], grid: np.ndarray) -> list[Check]:
    """formation_timing, and formation_distance / formation_offsets when some formation has them.

    Parameters
    ----------
    mission
        The mission whose ``[[formations]]`` are checked.
    trajs
        Every robot's trajectory (:func:`ntgdsl.verify.trajectory.trajectories`).
    grid
        The absolute-time grid [s] of the other checks; a formation's distances are checked on its
        times within the formation's segments, and at their ends.
    """
    by_name = {tr.robot: tr for tr in trajs}
    sep = mission.mission.separation
    wt = Worst("formation_timing", "s", TIME_TOL)
    wd = Worst("formation_distance", "m", POSITION_TOL)
    wo = Worst("formation_offsets", "m", POSITION_TOL)
    any_distance = any_offsets = False
    for f in mission.formations:
        members = [by_name[rn] for rn in f.robots]
        pieces = [_formation_pieces(tr, f) for tr in members]
        _timing(f, members, pieces, wt)
        t = _formation_times(pieces, grid)
        if t is None:
            continue
        pos = [tr.position(t) for tr in members]
        if f.offsets is not None:
            any_offsets = True
            _offsets(f, f.offsets, members, t, pos, wo)
            continue
        dmin = f.min_distance if f.min_distance is not None else sep
        any_distance = _distances(f, dmin, members, t, pos, wd) or any_distance
    out = [wt.check()]
    if any_distance:
        out.append(wd.check())
    if any_offsets:
        out.append(wo.check())
    return out


def _timing(f: Formation, members: list[Trajectory], pieces: list[list[Piece]], wt: Worst) -> None:
    """Offer to ``wt`` how far [s] each member's formation segments start and end from the first member's
    (infinitely far when they do not have as many)."""
    ref = members[0]
    for j in range(1, len(members)):
        if len(pieces[j]) != len(pieces[0]):
            wt.offer(
                math.inf,
                f"formation '{f.name}': {ref.robot} has {len(pieces[0])} formation segments, "
                f"{members[j].robot} {len(pieces[j])}",
                (ref.robot, members[j].robot),
                f.name,
            )
        for a, b in zip(pieces[0], pieces[j], strict=True):
            for what, ta, tb in (("starts", a.start, b.start), ("ends", a.end, b.end)):
                e = abs(ta - tb)
                wt.offer(
                    e,
                    f"formation '{f.name}': {members[j].robot}.{b.name} {what} at {tb:.6g} s, "
                    f"{ref.robot}.{a.name} at {ta:.6g} s",
                    (ref.robot, members[j].robot),
                    f"{f.name}: {a.name}",
                    ta,
                )


def _formation_times(pieces: list[list[Piece]], grid: np.ndarray) -> np.ndarray | None:
    """The times [s] a formation is checked at: those of ``grid`` within the formation's segments (the union
    of the members' windows) and the windows' ends, sorted; None when it has no segments."""
    windows = [(min(p.start for p in col), max(p.end for p in col)) for col in zip(*pieces, strict=True)]
    if not windows:
        return None
    return np.unique(
        np.concatenate(
            [grid[(grid >= s) & (grid <= e)] for s, e in windows] + [np.array([x for w in windows for x in w])]
        )
    )


def _offsets(
    f: Formation,
    offsets: list[tuple[float, float]],
    members: list[Trajectory],
    t: np.ndarray,
    pos: list[np.ndarray],
    wo: Worst,
) -> None:
    """Offer to ``wo`` each member's largest distance [m] from its offset (``offsets`` [m], relative to the first
    member's) at the times ``t`` [s], where the members are at ``pos`` [m] (one (K, 2) array each)."""
    ref = members[0]
    o = np.asarray(offsets, dtype=float)
    for j in range(1, len(members)):
        err = np.hypot(*(pos[j] - pos[0] - (o[j] - o[0])).T)
        k = int(np.argmax(err))
        tk = float(t[k])
        rel = pos[j][k] - pos[0][k]
        wo.offer(
            float(err[k]),
            f"formation '{f.name}': at t = {tk:.3f} s {members[j].robot} is at "
            f"{xy(rel)} from {ref.robot}, offset {xy(o[j] - o[0])} ({err[k]:.3g} m off)",
            (ref.robot, members[j].robot),
            f"{f.name}: {members[j].segment_at(tk)}",
            tk,
        )


def _distance_bounds(dmin: float, max_distance: float | None, dist: np.ndarray) -> list[tuple[float, np.ndarray, str]]:
    """The bounds [m] two members' distances ``dist`` [m] are held to, each with its excess [m] at every time and
    its name: ``min_distance`` unless ``dmin`` is 0 (none), ``max_distance`` when there is one."""
    out: list[tuple[float, np.ndarray, str]] = []
    excess_min = dmin - dist
    if not dmin <= 0:
        out.append((dmin, excess_min, "min_distance"))
    if max_distance is not None:
        out.append((max_distance, dist - max_distance, "max_distance"))
    return out


def _distances(
    f: Formation, dmin: float, members: list[Trajectory], t: np.ndarray, pos: list[np.ndarray], wd: Worst
) -> bool:
    """Offer to ``wd`` every two members' worst excess [m] over the formation's distance bounds (``dmin`` [m]:
    its min_distance, or the mission's separation) at the times ``t`` [s], where the members are at ``pos`` [m];
    whether the formation has a bound to check."""
    any_distance = False
    for i, j in combinations(range(len(members)), 2):
        dist = np.hypot(*(pos[i] - pos[j]).T)
        for bound, e, what in _distance_bounds(dmin, f.max_distance, dist):
            any_distance = True
            k = int(np.argmax(e))
            tk = float(t[k])
            a, b = members[i], members[j]
            wd.offer(
                float(e[k]),
                f"formation '{f.name}': {a.robot} and {b.robot} at t = {tk:.3f} s "
                f"({a.segment_at(tk)}) are {dist[k]:.6g} m apart ({what} {bound:g} m)",
                (a.robot, b.robot),
                f"{f.name}: {a.segment_at(tk)}",
                tk,
            )
    return any_distance
