"""Nonlinear constraint terms, one file each; :func:`build_terms` picks those a mission needs."""

from __future__ import annotations

from itertools import combinations
from typing import TYPE_CHECKING

from ntgdsl.dynamics import MODELS
from ntgdsl.terms.base import Linearization, Term
from ntgdsl.terms.formation import FormationDistanceTerm, formation_segments
from ntgdsl.terms.keep_out import KeepOutTerm
from ntgdsl.terms.separation import SeparationTerm, SimultaneousDistanceTerm, simultaneous_segments

if TYPE_CHECKING:
    from ntgdsl.transcription import Transcription


def build_terms(tr: Transcription) -> list[Term]:
    """The nonlinear terms of a transcribed mission."""
    m = tr.mission
    terms: list[Term] = []
    if m.zones:
        terms.append(KeepOutTerm(tr))
    together = simultaneous_segments(tr) if len(m.robots) > 1 else []
    # members of a formation with offsets are translates of each other (linear rows): their distance is
    # the constant |o_i - o_j|, so rows between them would be a plateau of identical copies
    rigid: set[tuple[int, int]] = set()
    for f in m.formations:
        if f.offsets is not None:
            segs = formation_segments(tr, f)
            for a, b in combinations(range(len(f.robots)), 2):
                rigid |= {(ga, gb) for ga, gb in zip(segs[a], segs[b])} | {(gb, ga) for ga, gb in zip(segs[a], segs[b])}
    together = [p for p in together if (p[2], p[3]) not in rigid]
    for distance, sign in ((m.mission.separation, 1.0), (m.mission.communication_range, -1.0)):
        if len(m.robots) > 1 and distance is not None and (distance > 0 or sign < 0):
            terms.append(SeparationTerm(tr, distance, sign))
            if together:  # the same bound again at common tau where two robots keep one schedule
                terms.append(SimultaneousDistanceTerm(tr, together, distance, sign))
    for f in m.formations:
        if f.offsets is not None:
            continue
        term = FormationDistanceTerm(tr, f)
        # a min distance no larger than the separation adds nothing: the separation's rows on the same
        # simultaneous segments already require it (and identical rows would make the QP degenerate)
        if term.items and term.dmin > m.mission.separation:
            terms.append(term)
    for ri, robot in enumerate(m.robots):
        terms += MODELS[robot.dynamics].terms(tr, ri)
    return terms


__all__ = ["FormationDistanceTerm", "KeepOutTerm", "Linearization", "SeparationTerm", "SimultaneousDistanceTerm", "Term",
           "build_terms"]
