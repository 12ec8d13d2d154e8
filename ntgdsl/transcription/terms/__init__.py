"""Nonlinear constraint terms, one file each; :func:`build_terms` picks those a mission needs.

A robot model declares the nonlinear bounds it imposes as data (:class:`~ntgdsl.transcription.dynamics.NonlinearBound`);
this package turns each into its term, so models never import terms.
"""

from __future__ import annotations

from collections.abc import Callable

from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.dynamics import MODELS, Bound, NonlinearBound
from ntgdsl.transcription.terms.acceleration import AccelerationTerm
from ntgdsl.transcription.terms.base import Linearization, Term
from ntgdsl.transcription.terms.boundary import HeadingContinuityTerm, VelocityContinuityTerm
from ntgdsl.transcription.terms.formation import FormationDistanceTerm
from ntgdsl.transcription.terms.keep_out import KeepOutTerm
from ntgdsl.transcription.terms.separation import SeparationTerm
from ntgdsl.transcription.terms.turn_rate import MinSpeedTerm, TurnRateTerm


def _value(b: NonlinearBound) -> float:
    assert b.value is not None, f"{b.bound.value} needs a value"
    return b.value


_BOUND_TERMS: dict[Bound, Callable[[Discretization, int, NonlinearBound], Term]] = {
    Bound.ACCELERATION: lambda d, ri, b: AccelerationTerm(d, ri, _value(b)),
    Bound.VELOCITY_CONTINUITY: lambda d, ri, b: VelocityContinuityTerm(d, ri),
    Bound.TURN_RATE: lambda d, ri, b: TurnRateTerm(d, ri, _value(b)),
    Bound.MIN_SPEED: lambda d, ri, b: MinSpeedTerm(d, ri, _value(b)),
    Bound.HEADING_CONTINUITY: lambda d, ri, b: HeadingContinuityTerm(d, ri),
}
"""The term of each bound a model may declare."""


def build_terms(d: Discretization) -> list[Term]:
    """The nonlinear terms of a discretized mission: keep-out zones, separation and range, formation distances,
    then each robot's model bounds."""
    m = d.mission
    terms: list[Term] = []
    if m.zones:
        terms.append(KeepOutTerm(d))
    for distance, sign in ((m.mission.separation, 1.0), (m.mission.communication_range, -1.0)):
        if len(m.robots) > 1 and distance is not None and (distance > 0 or sign < 0):
            terms.append(SeparationTerm(d, distance, sign))
    # formations: a min distance above the separation gets rows of its own at common tau (one no larger
    # adds nothing: the separation's rows on the same segments require it); members held at offsets are
    # translates at the constant distance |o_i - o_j| (linear rows)
    for f in m.formations:
        if f.offsets is None:
            term = FormationDistanceTerm(d, f)
            if term.items and term.dmin > m.mission.separation:
                terms.append(term)
    for ri, robot in enumerate(m.robots):
        n_segments = len(d.timeline.robot_segments[ri])
        for b in MODELS[robot.dynamics].nonlinear_bounds(robot, n_segments):
            terms.append(_BOUND_TERMS[b.bound](d, ri, b))
    return terms


__all__ = ["FormationDistanceTerm", "KeepOutTerm", "Linearization", "SeparationTerm", "Term", "build_terms"]
