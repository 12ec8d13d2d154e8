"""The state of one run of the trust-region SQP (:class:`Iterate`) and of one trial step (:class:`Trial`).

:class:`~ntgdsl.sqp.trust_region.Sqp` drives the loop and applies its rules; these records hold what changes
from one iteration to the next: the point and its merit, the penalty and radius, the stall test's progress,
the timers and the history.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ntgdsl.sqp.merit import Values
from ntgdsl.sqp.qp import QPResult
from ntgdsl.sqp.result import Iteration, Status


@dataclass
class Trial:
    """One trial step d from the iterate, and the merit there."""

    d: np.ndarray
    v: np.ndarray
    phi: float
    J: float
    V: float
    vals: Values
    actual: float
    """Actual decrease of the merit."""
    ratio: float
    """Actual over predicted decrease."""
    predicted: float
    """The decrease the QP's model predicted."""
    res: QPResult
    """The QP result the step came from."""
    x_scaled: np.ndarray | None
    """Its scaled solution (the next QP's warm start)."""
    new_rows: bool = False
    """Rows violated at the trial that the QP did not hold, and that d breaks (they enter the next QP)."""


@dataclass
class Iterate:
    """The SQP loop's state (see the module docstring)."""

    v: np.ndarray
    mu: float
    mu_max: float
    radius: float
    on_iteration: Callable[[Iteration], None] | None = None
    t_start: float = field(default_factory=time.perf_counter)
    history: list[Iteration] = field(default_factory=list)
    projected: bool = False
    """Whether the point was projected onto the linear rows (the start is not, unless the first QP says so)."""
    phi: float = 0.0
    J: float = 0.0
    V: float = 0.0
    vals: Values = field(default_factory=list)
    feasible: bool = False
    x_prev: np.ndarray | None = None
    """The last accepted QP's scaled solution (the next QP's warm start)."""
    last_d: np.ndarray | None = None
    """The last accepted step."""
    build_t: float = 0.0
    qp_t: float = 0.0
    qp_iters: int = 0
    fails: int = 0
    """Unusable QPs in a row."""
    progress: list[tuple[float, bool]] = field(default_factory=list)
    """(merit, feasible) after each accepted step since the last reset: the stall test's record."""
    timing_floor: float = 0.0
    """Least timing allowance from now on: 0 until a step is rejected for a poor model, then
    :attr:`ntgdsl.sqp.trust_region.Sqp.timing_floor`."""
    polishing: bool = False
    """The end game: every step is modelled with the whole timing allowance, so lands feasible."""
    status: Status = Status.ITERATION_LIMIT
    message: str = ""
    done: bool = False

    def record(self, it: Iteration) -> None:
        """Append an iteration to the history and tell the caller."""
        self.history.append(it)
        if self.on_iteration is not None:
            self.on_iteration(it)

    def record_qp(
        self,
        k: int,
        violation: float,
        qp_rows: int,
        res: QPResult,
        build_time: float,
        trial: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
        accepted: bool = False,
        stopped: bool = False,
    ) -> None:
        """Record iteration k at the point as it now is (largest row ``violation``): its QP of ``qp_rows`` rows, that
        QP's ``res`` and ``build_time`` [s] before the backend's set-up, and ``trial`` = (step, predicted, actual,
        ratio) of its step."""
        step, predicted, actual, ratio = trial
        self.record(
            Iteration(
                k,
                self.J,
                violation,
                self.phi,
                self.mu,
                self.radius,
                step,
                predicted,
                actual,
                ratio,
                accepted,
                res.status.value,
                res.iterations,
                res.solve_time,
                build_time + res.setup_time,
                qp_rows,
                stopped=stopped,
            )
        )
