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
    "Activity": "ntgdsl.mission.schema",
    "BackendError": "ntgdsl.errors",
    "DistributedSolution": "ntgdsl.distributed.result",
    "DoubleIntegratorRobot": "ntgdsl.mission.schema",
    "Event": "ntgdsl.mission.events",
    "EventsError": "ntgdsl.errors",
    "Formation": "ntgdsl.mission.schema",
    "Interrupted": "ntgdsl.errors",
    "Mission": "ntgdsl.mission.schema",
    "MissionError": "ntgdsl.errors",
    "MissionHeader": "ntgdsl.mission.schema",
    "Model": "ntgdsl.model.model",
    "ModelError": "ntgdsl.errors",
    "NtgError": "ntgdsl.errors",
    "Problem": "ntgdsl.errors",
    "Relation": "ntgdsl.mission.relations",
    "ReplanError": "ntgdsl.errors",
    "ReplannedSolution": "ntgdsl.replanning.replanned",
    "Report": "ntgdsl.verify.report",
    "PolygonZone": "ntgdsl.mission.zones",
    "Robot": "ntgdsl.mission.schema",
    "RobotState": "ntgdsl.replanning.start_state",
    "Simulation": "ntgdsl.replanning.simulation",
    "SingleIntegratorRobot": "ntgdsl.mission.schema",
    "Solution": "ntgdsl.solution.solution",
    "SplineBasis": "ntgdsl.transcription.bspline",
    "Sqp": "ntgdsl.sqp.trust_region",
    "SqpResult": "ntgdsl.sqp.result",
    "Status": "ntgdsl.sqp.result",
    "Target": "ntgdsl.mission.schema",
    "TemporalInconsistency": "ntgdsl.errors",
    "TemporalNetwork": "ntgdsl.temporal.network",
    "Transcription": "ntgdsl.transcription.transcription",
    "UnicycleRobot": "ntgdsl.mission.schema",
    "UnknownBackend": "ntgdsl.errors",
    "Zone": "ntgdsl.mission.zones",
    "available_backends": "ntgdsl.sqp.backends",
    "check_temporal": "ntgdsl.temporal.network",
    "load_events": "ntgdsl.mission.events",
    "load_mission": "ntgdsl.mission.loading",
    "loads_mission": "ntgdsl.mission.loading",
    "make_backend": "ntgdsl.sqp.backends",
    "mission_from_dict": "ntgdsl.mission.loading",
    "plot_solution": "ntgdsl.plot.picture",
    "read_mcap": "ntgdsl.io.mcap_.reader",
    "replan": "ntgdsl.replanning.replan",
    "sample_log": "ntgdsl.io.export.table",
    "simulate": "ntgdsl.replanning.simulate",
    "solve": "ntgdsl.solve",
    "solve_distributed": "ntgdsl.distributed.planner",
    "transcribe": "ntgdsl.transcription.transcription",
    "validate_mission": "ntgdsl.mission.checks",
    "verify": "ntgdsl.verify.checks",
    "write_mcap": "ntgdsl.io.mcap_.writer",
}
"""Exported name -> the module that defines it."""

__all__ = [
    "Activity",
    "BackendError",
    "DistributedSolution",
    "DoubleIntegratorRobot",
    "Event",
    "EventsError",
    "Formation",
    "Interrupted",
    "Mission",
    "MissionError",
    "MissionHeader",
    "Model",
    "ModelError",
    "NtgError",
    "PolygonZone",
    "Problem",
    "Relation",
    "ReplanError",
    "ReplannedSolution",
    "Report",
    "Robot",
    "RobotState",
    "Simulation",
    "SingleIntegratorRobot",
    "Solution",
    "SplineBasis",
    "Sqp",
    "SqpResult",
    "Status",
    "Target",
    "TemporalInconsistency",
    "TemporalNetwork",
    "Transcription",
    "UnicycleRobot",
    "UnknownBackend",
    "Zone",
    "available_backends",
    "check_temporal",
    "load_events",
    "load_mission",
    "loads_mission",
    "make_backend",
    "mission_from_dict",
    "plot_solution",
    "read_mcap",
    "replan",
    "sample_log",
    "simulate",
    "solve",
    "solve_distributed",
    "transcribe",
    "validate_mission",
    "verify",
    "write_mcap",
]
"""The public names, the keys of ``_EXPORTS`` (a test holds the two equal)."""


class _Package(types.ModuleType):
    """The package: exports resolved on first use. ``ntgdsl.solve`` and ``ntgdsl.verify`` stay the functions even once
    the submodules of those names are imported (the import system would set the attributes to the modules)."""

    def __getattr__(self, name: str) -> Any:
        if name not in _EXPORTS:
            raise AttributeError(f"module 'ntgdsl' has no attribute {name!r}")
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        self.__dict__[name] = value
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _EXPORTS and isinstance(value, types.ModuleType) and value.__name__ == f"{__name__}.{name}":
            return  # a submodule named like an export (ntgdsl.solve, ntgdsl.verify): keep the export
        super().__setattr__(name, value)

    def __dir__(self) -> list[str]:
        return sorted(set(self.__dict__) | set(_EXPORTS))


sys.modules[__name__].__class__ = _Package

if TYPE_CHECKING:
    from ntgdsl.distributed.planner import solve_distributed
    from ntgdsl.distributed.result import DistributedSolution
    from ntgdsl.errors import (
        BackendError,
        EventsError,
        Interrupted,
        MissionError,
        ModelError,
        NtgError,
        Problem,
        ReplanError,
        TemporalInconsistency,
        UnknownBackend,
    )
    from ntgdsl.io.export import sample_log
    from ntgdsl.io.mcap_.reader import read_mcap
    from ntgdsl.io.mcap_.writer import write_mcap
    from ntgdsl.mission.checks import validate_mission
    from ntgdsl.mission.events import (
        Event,
        load_events,
    )
    from ntgdsl.mission.loading import (
        load_mission,
        loads_mission,
        mission_from_dict,
    )
    from ntgdsl.mission.relations import Relation
    from ntgdsl.mission.schema import (
        Activity,
        DoubleIntegratorRobot,
        Formation,
        Mission,
        MissionHeader,
        Robot,
        SingleIntegratorRobot,
        Target,
        UnicycleRobot,
    )
    from ntgdsl.mission.zones import PolygonZone, Zone
    from ntgdsl.model.model import Model
    from ntgdsl.plot.picture import plot_solution
    from ntgdsl.replanning.replan import replan
    from ntgdsl.replanning.replanned import ReplannedSolution
    from ntgdsl.replanning.simulate import simulate
    from ntgdsl.replanning.simulation import Simulation
    from ntgdsl.replanning.start_state import RobotState
    from ntgdsl.solution.solution import Solution
    from ntgdsl.solve import solve
    from ntgdsl.sqp.backends import (
        available_backends,
        make_backend,
    )
    from ntgdsl.sqp.result import (
        SqpResult,
        Status,
    )
    from ntgdsl.sqp.trust_region import Sqp
    from ntgdsl.temporal.network import (
        TemporalNetwork,
        check_temporal,
    )
    from ntgdsl.transcription.bspline import SplineBasis
    from ntgdsl.transcription.transcription import (
        Transcription,
        transcribe,
    )
    from ntgdsl.verify.checks import verify
    from ntgdsl.verify.report import Report
