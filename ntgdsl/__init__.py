"""ntg: cooperative trajectory generation for robot teams with spatial and Allen-style temporal constraints.

The pipeline is plain functions: :func:`load_mission` -> :func:`check_temporal`
-> :func:`transcribe` -> :class:`Sqp` -> :class:`Solution` (or :func:`solve` for all of it);
:func:`replan` re-solves a plan from mid-mission when the world changes, :func:`simulate` runs the
closed loop, :func:`solve_distributed` plans with one NTG module per robot.

The names below are imported on first use, so ``import ntgdsl.errors`` (or a batch's client, which
only sends missions to workers) does not load numpy, scipy and the QP solvers, and :class:`Model`
(the Python modeling API: a mission's variables as CVXPY expressions) loads CVXPY only when used.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

_EXPORTS: dict[str, str] = {
    "BackendError": "ntgdsl.errors",
    "DistributedSolution": "ntgdsl.distributed_result",
    "Event": "ntgdsl.events",
    "EventsError": "ntgdsl.errors",
    "Mission": "ntgdsl.mission",
    "MissionError": "ntgdsl.errors",
    "Model": "ntgdsl.model",
    "ModelError": "ntgdsl.errors",
    "NtgError": "ntgdsl.errors",
    "Problem": "ntgdsl.errors",
    "ReplanError": "ntgdsl.errors",
    "ReplannedSolution": "ntgdsl.replanned",
    "RobotState": "ntgdsl.start_state",
    "Simulation": "ntgdsl.simulate",
    "Solution": "ntgdsl.solution",
    "SplineBasis": "ntgdsl.bspline",
    "Sqp": "ntgdsl.sqp",
    "SqpResult": "ntgdsl.sqp_result",
    "Status": "ntgdsl.sqp_result",
    "TemporalInconsistency": "ntgdsl.errors",
    "TemporalNetwork": "ntgdsl.temporal",
    "Transcription": "ntgdsl.transcription",
    "UnknownBackend": "ntgdsl.errors",
    "available_backends": "ntgdsl.backends",
    "check_temporal": "ntgdsl.temporal",
    "load_mission": "ntgdsl.mission",
    "load_events": "ntgdsl.events",
    "loads_mission": "ntgdsl.mission",
    "make_backend": "ntgdsl.backends",
    "replan": "ntgdsl.replan",
    "simulate": "ntgdsl.simulate",
    "solve": "ntgdsl.solve",
    "solve_distributed": "ntgdsl.distributed",
    "transcribe": "ntgdsl.transcription",
    "validate_mission": "ntgdsl.mission",
}
"""Exported name -> the module that defines it."""

__all__ = sorted(_EXPORTS)


class _Package(types.ModuleType):
    """The package: exports resolved on first use. ``ntgdsl.solve`` stays the function even once the
    submodule ``ntgdsl.solve`` is imported (the import system would set the attribute to the module)."""

    def __getattr__(self, name: str) -> Any:
        if name not in _EXPORTS:
            raise AttributeError(f"module 'ntgdsl' has no attribute {name!r}")
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        self.__dict__[name] = value
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _EXPORTS and isinstance(value, types.ModuleType) and value.__name__ == _EXPORTS[name]:
            return  # the submodule named like its function (ntgdsl.solve): keep the function
        super().__setattr__(name, value)

    def __dir__(self) -> list[str]:
        return sorted(set(self.__dict__) | set(_EXPORTS))


sys.modules[__name__].__class__ = _Package

if TYPE_CHECKING:
    from ntgdsl.backends import available_backends, make_backend
    from ntgdsl.bspline import SplineBasis
    from ntgdsl.distributed import solve_distributed
    from ntgdsl.distributed_result import DistributedSolution
    from ntgdsl.errors import (BackendError, EventsError, MissionError, ModelError, NtgError, Problem, ReplanError,
                               TemporalInconsistency, UnknownBackend)
    from ntgdsl.events import Event, load_events
    from ntgdsl.replan import replan
    from ntgdsl.replanned import ReplannedSolution
    from ntgdsl.simulate import Simulation, simulate
    from ntgdsl.start_state import RobotState
    from ntgdsl.model import Model
    from ntgdsl.mission import Mission, load_mission, loads_mission, validate_mission
    from ntgdsl.solution import Solution
    from ntgdsl.solve import solve
    from ntgdsl.sqp import Sqp
    from ntgdsl.sqp_result import SqpResult, Status
    from ntgdsl.temporal import TemporalNetwork, check_temporal
    from ntgdsl.transcription import Transcription, transcribe
