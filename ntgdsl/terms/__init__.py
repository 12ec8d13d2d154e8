"""Nonlinear constraint terms, one file each; :func:`build_terms` picks those a mission needs."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ntgdsl.dynamics import MODELS
from ntgdsl.terms.base import Linearization, Term
from ntgdsl.terms.formation import FormationDistanceTerm, member_pairs
from ntgdsl.terms.keep_out import KeepOutTerm
from ntgdsl.terms.separation import SeparationTerm, SimultaneousDistanceTerm, simultaneous_segments

if TYPE_CHECKING:
    from ntgdsl.transcription import Transcription


def _both_ways(pairs) -> set[tuple[int, int]]:
    return {(a, b) for a, b in pairs} | {(b, a) for a, b in pairs}


def build_terms(tr: Transcription) -> list[Term]:
    """The nonlinear terms of a transcribed mission."""
    m = tr.mission
    terms: list[Term] = []
    if m.zones:
        terms.append(KeepOutTerm(tr))
    # formations: a min distance above the separation gets rows of its own at common tau (one no larger
    # adds nothing: the separation's rows on the same segments require it); members held at offsets are
    # translates at the constant distance |o_i - o_j| (linear rows), where distance rows would be copies
    formations: list[Term] = []
    rigid: set[tuple[int, int]] = set()  # segment pairs of offset formations: no distance rows at all
    stricter: set[tuple[int, int]] = set()  # segment pairs with a formation min distance above the separation
    for f in m.formations:
        if f.offsets is not None:
            rigid |= _both_ways((gi, gj) for _, _, gi, gj in member_pairs(tr, f))
            continue
        term = FormationDistanceTerm(tr, f)
        if term.items and term.dmin > m.mission.separation:
            formations.append(term)
            stricter |= _both_ways((it.gi, it.gj) for it in term.items)
    together = [p for p in simultaneous_segments(tr) if (p[2], p[3]) not in rigid] if len(m.robots) > 1 else []
    for distance, sign in ((m.mission.separation, 1.0), (m.mission.communication_range, -1.0)):
        if len(m.robots) > 1 and distance is not None and (distance > 0 or sign < 0):
            terms.append(SeparationTerm(tr, distance, sign))
            # the same bound again at common tau where two robots keep one schedule
            mine = [p for p in together if sign < 0 or (p[2], p[3]) not in stricter]
            if mine:
                terms.append(SimultaneousDistanceTerm(tr, mine, distance, sign))
    terms += formations
    for ri, robot in enumerate(m.robots):
        terms += MODELS[robot.dynamics].terms(tr, ri)
    return terms


__all__ = ["FormationDistanceTerm", "KeepOutTerm", "Linearization", "SeparationTerm", "SimultaneousDistanceTerm", "Term",
           "build_terms"]
