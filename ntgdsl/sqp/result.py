"""What a run of the trust-region SQP (:mod:`ntgdsl.sqp.trust_region`) reports: how it ended, each iteration, the
result."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class Status(Enum):
    """How an SQP solve ended (values are the JSON spellings)."""

    CONVERGED = "converged"
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration_limit"
    TIME_LIMIT = "time_limit"
    BACKEND_ERROR = "backend_error"
    INTERRUPTED = "interrupted"

    @property
    def message(self) -> str:
        """Human sentence."""
        return {
            "converged": "converged to a feasible local optimum",
            "infeasible": "no feasible trajectory found (locally infeasible)",
            "iteration_limit": "stopped at the iteration limit",
            "time_limit": "stopped at the time limit",
            "backend_error": "the QP backend failed",
            "interrupted": "interrupted: the plan is the last accepted iterate",
        }[self.value]


@dataclass(frozen=True)
class Iteration:
    """One SQP iteration (units: cost as the mission's, violation [m], times [s]).

    ``accepted``: the QP's step became the iterate. ``stopped``: the SQP ended at the iterate, as the QP's step
    would decrease the merit by a negligible amount (:attr:`ntgdsl.sqp.trust_region.Sqp.negligible`); that step is not
    taken
    (``accepted`` False) and its merit is not evaluated (``actual`` and ``ratio`` 0).
    """

    k: int
    cost: float
    violation: float
    merit: float
    penalty: float
    trust_radius: float
    step: float
    predicted: float
    actual: float
    ratio: float
    accepted: bool
    qp_status: str
    qp_iterations: int
    qp_time: float
    build_time: float
    rows: int
    stopped: bool = False


@dataclass
class SqpResult:
    """Outcome of :meth:`ntgdsl.sqp.trust_region.Sqp.solve`."""

    status: Status
    v: np.ndarray
    cost: float
    violation: float
    history: list[Iteration]
    violations: list[str]
    backend: str
    solve_time: float
    build_time: float = 0.0
    qp_time: float = 0.0
    qp_iterations: int = 0
    setups: int = 0
    message: str = ""
    extras: dict = field(default_factory=dict)

    @property
    def iterations(self) -> int:
        """Number of SQP iterations (QPs solved)."""
        return len(self.history)
