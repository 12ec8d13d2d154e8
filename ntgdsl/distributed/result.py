"""What distributed planning gives (:func:`ntgdsl.distributed.planner.solve_distributed`): the joint plan and its
rounds."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

# the types of Solution's fields, which the dataclass's __init__ names here (typing.get_type_hints)
from ntgdsl.mission import Mission  # noqa: F401
from ntgdsl.solution.solution import Solution
from ntgdsl.sqp.result import SqpResult  # noqa: F401
from ntgdsl.temporal.choices import Choice, Search  # noqa: F401
from ntgdsl.transcription.transcription import Transcription  # noqa: F401


@dataclass(frozen=True)
class Round:
    """One round of distributed planning (the figures of ``--json`` and MCAP ``/solver/rounds``).

    Attributes
    ----------
    k
        Round number (0: the coordinator's initial guess, nothing solved).
    disagreement
        Largest difference between a module's coupled time and the coordinator's [s].
    separation
        Largest shortfall of the separation between robots of different modules on the coordinator's grid [m]
        (0: kept).
    cost
        The joint plan's cost.
    iterations
        SQP iterations of all modules.
    messages
        Messages exchanged: a proposal to each module and its plan back (round 0: the initial guess sent out).
    pinned
        Whether the coupled times were pinned.
    rho
        The ADMM penalty weight [cost/s^2].
    converged
        How many modules' SQPs converged.
    seconds
        Wall time of the round [s].
    """

    k: int
    disagreement: float
    separation: float
    cost: float
    iterations: int
    messages: int
    pinned: bool
    rho: float
    converged: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe figures."""
        return {
            "round": self.k,
            "disagreement": self.disagreement,
            "separation": self.separation,
            "cost": self.cost,
            "iterations": self.iterations,
            "messages": self.messages,
            "pinned": self.pinned,
            "rho": self.rho,
            "converged": self.converged,
            "seconds": self.seconds,
        }


@dataclass(repr=False)
class DistributedSolution(Solution):
    """A plan made by one module per robot: the joint plan over the whole mission's transcription.

    ``result.history`` holds every module's SQP iterations, round after round; ``rounds`` the coordinator's.
    """

    rounds: list[Round] = field(default_factory=list)
    modules: tuple[str, ...] = ()

    mode: ClassVar[str] = "distributed"

    def to_dict(self) -> dict[str, Any]:
        """:meth:`Solution.to_dict` with the modules and the figures of every round."""
        d = super().to_dict()
        d["modules"] = list(self.modules)
        d["rounds"] = [r.to_dict() for r in self.rounds]
        return d
