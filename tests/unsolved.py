"""Plans that are not solved: a :class:`~ntgdsl.solution.solution.Solution` at a mission's (projected) initial guess.

Pictures, logs and layouts of large teams need a plan, not an optimal one: a 64-robot swap takes
minutes to solve and a fraction of a second to guess. The result says what it is: status
``iteration_limit``, zero iterations, backend ``"none (initial guess)"``.
"""

from __future__ import annotations

from ntgdsl.mission import Mission
from ntgdsl.solution.solution import Solution
from ntgdsl.sqp.backends import make_backend
from ntgdsl.sqp.result import SqpResult, Status
from ntgdsl.sqp.trust_region import Sqp
from ntgdsl.temporal.network import check_temporal
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.transcription import transcribe


def guessed(mission: Mission) -> Solution:
    """The mission's initial guess, projected onto its linear rows, as an (unsolved) solution."""
    tr = transcribe(mission, check_temporal(mission))
    v = Sqp(tr, make_backend("piqp")).project(initial_guess(tr))
    result = SqpResult(
        Status.ITERATION_LIMIT,
        v,
        tr.cost(v),
        0.0,
        [],
        [],
        "none (initial guess)",
        0.0,
        message="initial guess, not solved",
    )
    return Solution(mission, tr, result, 0.0)
