"""One solve of the comparison as a record: :class:`Run`, its statuses and the columns of ``results.csv``."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from ntgdsl.mission import Mission

# statuses: the SQP's own (converged, infeasible, iteration_limit, time_limit, backend_error) and more
TIME_LIMIT = "time_limit"
UNKNOWN_BACKEND = "unknown_backend"
CRASHED = "crashed"


@dataclass
class Run:
    """One solve of one mission with one backend.

    Attributes
    ----------
    mission
        Label of the mission (its name; ``name (file)`` when two files share a name).
    source
        File the mission came from.
    backend
        Backend name as given (``piqp``, ``qpsolvers:clarabel``, …).
    repeat
        1-based repeat number.
    status
        The SQP's status value (``converged``, ``infeasible``, ``iteration_limit``, ``time_limit``,
        ``backend_error``), or ``unknown_backend``, ``crashed: <exception>``.
    message
        Longer explanation (the SQP's message, the exception, why a repeat was skipped).
    success
        Converged, verified, and within the time limit.
    converged
        The SQP reported ``converged``.
    verified
        :func:`ntgdsl.verify.verify` passed; ``None`` when there was no solution to check.
    wall_time
        Wall time of :func:`ntgdsl.solve` [s] (backend setup, temporal check, transcription,
        initial guess, SQP); NaN when nothing was timed.
    sqp_time
        Wall time of the SQP loop alone [s].
    build_time
        Building/updating QPs: screening, linearization, assembly and the backend's setup or update [s].
    qp_time
        Inside the QP solver calls [s].
    sqp_iterations, qp_iterations, qp_setups
        SQP iterations, QP solver iterations summed over them (0 when the backend does not report
        them), backend setups (a new sparsity pattern needs one).
    cost
        Final objective value (mission's cost units); NaN without a solution.
    sqp_violation
        Largest constraint violation the SQP saw at the end [m].
    max_violation
        Largest excess of a failed independent check [m], [m/s] or [s]; 0 when all checks pass.
    skipped
        True for a repeat not run because an earlier repeat of the same cell hit the time limit.
    mode
        ``centralized`` (one NLP) or ``distributed`` (one NTG module per robot; ``backend`` then reads
        ``<backend> (distributed)``).
    rounds, messages
        Distributed mode: the coordinator's rounds and the messages exchanged with the modules (0 otherwise).
    history
        Per SQP iteration: ``k, cost, violation, merit, penalty, trust_radius, accepted, stopped, qp_status,
        qp_iterations, qp_time, build_time, rows`` (see :class:`ntgdsl.sqp.result.Iteration`).
    """

    mission: str
    source: str
    backend: str
    repeat: int
    status: str
    message: str = ""
    success: bool = False
    converged: bool = False
    verified: bool | None = None
    wall_time: float = math.nan
    sqp_time: float = math.nan
    build_time: float = math.nan
    qp_time: float = math.nan
    sqp_iterations: int = 0
    qp_iterations: int = 0
    qp_setups: int = 0
    cost: float = math.nan
    sqp_violation: float = math.nan
    max_violation: float = math.nan
    skipped: bool = False
    mode: str = "centralized"
    rounds: int = 0
    messages: int = 0
    history: list[dict[str, Any]] = field(default_factory=list)

    @property
    def rest_time(self) -> float:
        """SQP time outside building and solving QPs: merit evaluations, acceptance, bookkeeping [s]."""
        return self.sqp_time - self.build_time - self.qp_time

    @property
    def pre_time(self) -> float:
        """Wall time before the SQP loop: backend creation, temporal check, transcription, initial guess [s]."""
        return self.wall_time - self.sqp_time

    def row(self) -> dict[str, Any]:
        """The flat record of ``results.csv`` (no history)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "history"}
        d["rest_time"] = self.rest_time
        d["pre_time"] = self.pre_time
        return d

    def to_dict(self) -> dict[str, Any]:
        """The record of ``results.json`` (with history)."""
        d = self.row()
        d["history"] = self.history
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Run:
        """Inverse of :meth:`to_dict` (``null`` numbers become NaN)."""
        kw: dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in d:
                continue
            v = d[f.name]
            if v is None and f.type in ("float",):
                v = math.nan
            kw[f.name] = v
        return cls(**kw)


CSV_COLUMNS = [f.name for f in fields(Run) if f.name != "history"] + ["rest_time", "pre_time"]
"""Columns of ``results.csv``, in order."""


def plain(v: Any) -> Any:
    """numpy scalars to Python ones."""
    if hasattr(v, "item") and not isinstance(v, (list, dict, str)):
        return v.item()
    return v


def mission_labels(missions: Sequence[Mission]) -> list[str]:
    """Names of the missions, with the file added where two share a name."""
    counts = Counter(m.name for m in missions)
    return [m.name if counts[m.name] == 1 else f"{m.name} ({m.source})" for m in missions]
