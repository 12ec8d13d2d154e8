"""What the SQP tries on a step that would be rejected, before its trust region shrinks."""

from __future__ import annotations

import importlib

import pytest

import ntgdsl
from ntgdsl.mission import scenarios
from ntgdsl.sqp.iterate import Iterate, Trial
from ntgdsl.sqp.trust_region import Sqp
from ntgdsl.verify import verify


@pytest.mark.slow
def test_corrections_from_the_last_correction_converge_onto_a_unicycles_turn_rate(monkeypatch) -> None:
    """Three unicycles round a pond: steps that reshape a turn break its turn-rate rows (bilinear in the spline
    coefficients) by more than one second-order correction mends, as a correction leaves each row's error at the
    step it corrected, not at its own. Corrected again from the last correction, the SQP reaches the same optimum in
    under half the iterations. Both plans pass the independent verifier, and every accepted step decreased the merit
    by more than ``eta_accept`` of its model's prediction."""
    mission = scenarios.pond_patrol(3, 3, 5)
    taken: list[tuple[float, float]] = []

    class Watched(Sqp):
        def _take(self, it: Iterate, trial: Trial, step: float) -> bool:
            accepted = super()._take(it, trial, step)
            if accepted:
                taken.append((trial.actual, trial.ratio))
            return accepted

    monkeypatch.setattr(importlib.import_module("ntgdsl.solve"), "Sqp", Watched)
    solved = {}
    for passes in (1, Sqp.soc_passes):
        monkeypatch.setattr(Sqp, "soc_passes", passes)
        sol = ntgdsl.solve(mission, "piqp")
        assert sol.converged and verify(sol).ok
        solved[passes] = sol.result
    assert Sqp.soc_passes > 1
    many, one = solved[Sqp.soc_passes], solved[1]
    assert many.iterations <= 0.5 * one.iterations, (many.iterations, one.iterations)
    assert many.cost == pytest.approx(one.cost, rel=1e-6)
    assert all(actual >= 0 and ratio > Sqp.eta_accept for actual, ratio in taken)
