"""Mending a re-solve's warm start where the world changed, so the SQP starts near the new optimum.

The old plan's remainder is a solution of the remaining mission when nothing changed. When a zone
pops up on a robot's way, or a target moves, it is not; the SQP repairs it, but a start that already
respects the change takes fewer iterations:

* :func:`clear_zones`: transit control points inside a new or changed keep-out zone (inflated by the
  robot's safety radius) move sideways, across the path, out to :data:`OUTSIDE` times its radius, all
  on the side the path passes it (a path through the centre: its left), so they keep their order
  along it (the initial guess's :func:`~ntgdsl.transcription.initial_guess.detour` does the like with polylines);
* :func:`follow_targets`: an action at a moved target moves with it, and the transits into and out of
  it bend along (the displacement fades linearly along them).

Neither moves a robot's first control point (where it is) or touches a segment that does not meet
the change, so with nothing changed the warm start is the old plan's.
"""

from __future__ import annotations

import numpy as np

from ntgdsl.mission import AnyZone, Mission
from ntgdsl.temporal.timeline import Timeline
from ntgdsl.transcription.transcription import Layout

OUTSIDE = 1.25
"""Moved control points land at this multiple of the inflated zone radius."""


def clear_zones(
    v0: np.ndarray, layout: Layout, timeline: Timeline, mission: Mission, zones: list[AnyZone], greville: np.ndarray
) -> int:
    """Move transit control points of ``v0`` (in place) out of ``zones`` (see the module docstring); returns
    how many moved."""
    C = layout.coefficients(v0)
    moved = 0
    for s in timeline.segments:
        if s.kind != "transit" or not zones:
            continue
        r_s = mission.robots[s.robot_index].safety_radius
        P = C[s.gid].T  # (p, 2)
        for z in zones:
            centre, radius = z.disc()  # a polygon's holding disc: its points moved out of that
            c, R = np.asarray(centre, dtype=float), radius + r_s
            d = P - c
            dist = np.hypot(d[:, 0], d[:, 1])
            inside = dist < OUTSIDE * R
            inside[0] = inside[-1] = False  # where the robot is, and where it must get to
            if not inside.any():
                continue
            ab = P[-1] - P[0]
            left = np.array([-ab[1], ab[0]]) / max(float(np.hypot(*ab)), 1e-12)
            # one side for the whole passage, away from the centre across the path (its left through the centre)
            k = int(np.argmin(np.where(inside, dist, np.inf)))
            across = float(left @ (P[k] - c))
            n = left if across >= 0 else -left
            for i in np.flatnonzero(inside):
                dn = float(d[i] @ n)  # the least shift s >= 0 along n with |d + s n| = OUTSIDE R
                P[i] = P[i] + (-dn + np.sqrt(max(dn * dn - (d[i] @ d[i] - (OUTSIDE * R) ** 2), 0.0))) * n
                moved += 1
        C[s.gid] = P.T
    return moved


def follow_targets(
    v0: np.ndarray, layout: Layout, timeline: Timeline, moved: dict[str, np.ndarray], greville: np.ndarray
) -> None:
    """Shift (in place) the actions at moved targets by their displacement [m], and bend the transits next
    to them: a transit into one ends shifted, a transit out of one starts shifted (never a first point)."""
    if not moved:
        return
    C = layout.coefficients(v0)
    for gids in timeline.robot_segments:
        segs = [timeline.segments[g] for g in gids]
        for i, s in enumerate(segs):
            if s.kind != "action" or s.target not in moved:
                continue
            delta = np.asarray(moved[s.target], dtype=float)[:, None]
            if i == 0:  # under way: its first point is where the robot is
                C[s.gid] += delta * greville[None, :]
            else:
                C[s.gid] += delta
                C[segs[i - 1].gid] += delta * greville[None, :]
            if i + 1 < len(segs):
                C[segs[i + 1].gid] += delta * (1.0 - greville)[None, :]
