"""When the coordinator of distributed planning pins the coupled times (:mod:`ntgdsl.distributed.coordinator`).

Pinning ends the negotiation of the times that relations between modules name: every module then re-plans with them
as equality rows. The coordinator pins its proposal once the times agree and stand still, or once consensus ADMM has
stopped making progress while the separation's negotiation keeps moving the modules' preferred times.
"""

from __future__ import annotations

import math

PIN_TOLERANCE = 0.01
"""[s] Coupled times that agree to this are pinned (every module re-plans with them as equalities)."""
STALL_ROUNDS = 10
"""Rounds in which the proposal moved and neither ADMM residual (the disagreement, the drift of the proposal) reached
a new low by a tenth, after which the coordinator pins its proposal anyway, once the separation holds
(:class:`PinWatch`; 32 crossing robots: disagreement 0.03-0.2 s and drift 0.19 s a round for 80 rounds)."""


class PinWatch:
    """When the coordinator pins its proposal of the coupled times: once they agree and stand still (both ADMM
    residuals within :data:`PIN_TOLERANCE`), or once the negotiation has stalled: :data:`STALL_ROUNDS` rounds in which
    the proposal kept moving and neither residual reached a new low by a tenth, with the separation held.

    Parameters
    ----------
    start
        The round the negotiation (re)starts at.
    """

    def __init__(self, start: int = 0) -> None:
        self.lows = [math.inf, math.inf]
        """The lowest disagreement and drift [s] so far."""
        self.progress = start
        """The last round with a new low, or with the proposal standing still."""
        self.stalled = False
        """Whether the last :meth:`pin` pinned a stalled negotiation (the times did not agree)."""

    def pin(self, k: int, disagreement: float, drift: float, separated: bool) -> bool:
        """Whether to pin after round k, given its disagreement and drift [s] and whether the separation held."""
        for i, res in enumerate((disagreement, drift)):
            if res < 0.9 * self.lows[i]:
                self.lows[i], self.progress = res, k
        if drift <= PIN_TOLERANCE:
            self.progress = k  # the proposal stands still: consensus is not chasing anything
        agreed = disagreement <= PIN_TOLERANCE and drift <= PIN_TOLERANCE
        self.stalled = not agreed and separated and k - self.progress >= STALL_ROUNDS
        return agreed or self.stalled
