"""Formation distances between member robots during a shared activity.

Members' formation segments start and end together (the temporal network enforces it), so
on those segments the relative position r(tau) = p_i(tau) - p_j(tau) compares the robots at
the same instant for every tau, whatever the durations:

* max distance: r is itself a B-spline on the same knots with control points
  R_k = C_i,k - C_j,k; every R_k inside a regular polygon inscribed in the circle of radius
  d_max (linear rows, built in :mod:`ntgdsl.transcription`) keeps r in the circle at every tau;
* min distance: ``d_min + max(delta, beta T) - |r(tau_k)| <= 0`` at fixed samples tau_k, with a
  margin that covers the motion between samples (:class:`FormationDistanceTerm`, the rows of
  :class:`~ntgdsl.terms.separation.SimultaneousDistanceTerm`); its half-plane linearization is a
  convex inner approximation.
"""

from __future__ import annotations

from itertools import combinations
from typing import ClassVar

from ntgdsl.terms.separation import SimultaneousDistanceTerm


def formation_segments(tr, formation) -> list[list[int]]:
    """Per member robot, the segment gids the formation holds in (same order for every member)."""
    out = []
    for rn in formation.robots:
        ri = next(i for i, r in enumerate(tr.mission.robots) if r.name == rn)
        gids = [g for g in tr.timeline.robot_segments[ri]
                if tr.timeline.segments[g].activity == formation.activity
                and formation.phase in ("both", tr.timeline.segments[g].kind)]
        out.append(gids)
    return out


def member_pairs(tr, formation) -> list[tuple[int, int, int, int]]:
    """(robot i, robot j, segment of i, segment of j), i < j, for every two members on each formation segment."""
    segs = formation_segments(tr, formation)
    index = {r.name: i for i, r in enumerate(tr.mission.robots)}
    pairs = []
    for a, b in combinations(range(len(formation.robots)), 2):
        ri, rj = index[formation.robots[a]], index[formation.robots[b]]
        for gi, gj in zip(segs[a], segs[b]):
            pairs.append((ri, rj, gi, gj) if ri < rj else (rj, ri, gj, gi))
    return pairs


class FormationDistanceTerm(SimultaneousDistanceTerm):
    r"""``d_min + margin - |p_i(tau_k) - p_j(tau_k)| <= 0`` for every two members on their formation segments.

    Rows [m]; see :class:`~ntgdsl.terms.separation.SimultaneousDistanceTerm` for the sampling and
    the margin.
    """

    kind: ClassVar[str] = "formation"

    def __init__(self, tr, formation) -> None:
        self.f = formation
        self.dmin = formation.min_distance if formation.min_distance is not None else tr.mission.mission.separation
        super().__init__(tr, member_pairs(tr, formation) if self.dmin > 0 else [], self.dmin, 1.0, kind="formation")

    def describe(self, v, row_id, value):
        names, segs, t, dist, margin = self.where(v, row_id)
        return (f"formation '{self.f.name}': {names} at t = {t:.2f} s ({segs}): distance {dist:.3g} m "
                f"< min_distance {self.dmin:g} m + {margin:.2g} m sampling margin")
