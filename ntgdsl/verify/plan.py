"""What the verifier needs of a plan (:class:`VerifiablePlan`): a :class:`~ntgdsl.solution.solution.Solution`, or a
plan read back from its log (:class:`ntgdsl.io.logged_plan.LoggedPlan`)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ntgdsl.mission import Mission, Relation
from ntgdsl.solution.solution import RobotPlan


class VerifiablePlan(Protocol):
    """A plan as the independent checker reads it: its mission, schedule and B-spline pieces."""

    @property
    def mission(self) -> Mission:
        """The mission the plan is for."""
        ...

    @property
    def relations(self) -> list[Relation]:
        """The mission's relations as planned (each disjunction with its chosen relation)."""
        ...

    def robots(self) -> list[RobotPlan]:
        """Every robot's segments with their start and end times [s]."""
        ...

    def spline_pieces(self, robot_index: int) -> list[tuple[str, float, float, np.ndarray, np.ndarray]]:
        """Per segment of a robot: (name, start [s], duration [s], x and y B-spline coefficients [m])."""
        ...


__all__ = ["VerifiablePlan"]
