"""Nonlinear constraint terms, one file each; :func:`build_terms` picks those a mission needs."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ntgdsl.dynamics import MODELS
from ntgdsl.terms.base import Linearization, Term
from ntgdsl.terms.formation import FormationDistanceTerm
from ntgdsl.terms.keep_out import KeepOutTerm
from ntgdsl.terms.separation import SeparationTerm

if TYPE_CHECKING:
    from ntgdsl.transcription import Transcription


def build_terms(tr: Transcription) -> list[Term]:
    """The nonlinear terms of a transcribed mission."""
    m = tr.mission
    terms: list[Term] = []
    if m.zones:
        terms.append(KeepOutTerm(tr))
    if len(m.robots) > 1 and m.mission.separation > 0:
        terms.append(SeparationTerm(tr, m.mission.separation, 1.0))
    if len(m.robots) > 1 and m.mission.communication_range is not None:
        terms.append(SeparationTerm(tr, m.mission.communication_range, -1.0))
    for f in m.formations:
        if f.offsets is None:
            terms.append(FormationDistanceTerm(tr, f))
    for ri, robot in enumerate(m.robots):
        terms += MODELS[robot.dynamics].terms(tr, ri)
    return terms


__all__ = ["FormationDistanceTerm", "KeepOutTerm", "Linearization", "SeparationTerm", "Term", "build_terms"]
