"""The mission: its schema, loading it from TOML, and its checks (one import for all three).

A mission is robots, targets, keep-out zones, activities and Allen relations
between activities. :func:`load_mission` reads a TOML file, :func:`loads_mission`
a string; both return a validated :class:`Mission` or raise
:class:`~ntgdsl.errors.MissionError` listing *every* problem, each with the key
path, the bad value and the valid choices. The same models can be built in
Python and checked with :func:`validate_mission`.

Each part is a module of its own, from the bottom up:

* :mod:`ntgdsl.mission.relations`: Allen's relation names and the ``[[relations]]`` table;
* :mod:`ntgdsl.mission.schema`: the pydantic models of the other tables, a robot class per dynamics
  model (a discriminated union on ``dynamics``);
* :mod:`ntgdsl.mission.checks`: value ranges, names, cross-references and model keys, then the
  contradictions of :mod:`ntgdsl.mission.static_checks`;
* :mod:`ntgdsl.mission.loading`: TOML text, files or dicts to a :class:`Mission`, pydantic's
  errors as problems with TOML key paths.
"""

from ntgdsl.mission.checks import validate_mission
from ntgdsl.mission.loading import load_mission, loads_mission, mission_from_dict
from ntgdsl.mission.relations import ALLEN_RELATIONS, Relation, RelationName
from ntgdsl.mission.schema import (
    DEFAULT_DYNAMICS,
    ROBOT_CLASSES,
    Activity,
    AnyRobot,
    CostWeights,
    DoubleIntegratorRobot,
    Formation,
    Mission,
    MissionHeader,
    Robot,
    SingleIntegratorRobot,
    SolverSettings,
    SpeedBoundedRobot,
    SplineSettings,
    Target,
    UnicycleRobot,
    Vec2,
)
from ntgdsl.mission.zones import AnyZone, PolygonZone, Zone

__all__ = [
    "ALLEN_RELATIONS",
    "DEFAULT_DYNAMICS",
    "ROBOT_CLASSES",
    "Activity",
    "AnyRobot",
    "AnyZone",
    "CostWeights",
    "DoubleIntegratorRobot",
    "Formation",
    "Mission",
    "MissionHeader",
    "PolygonZone",
    "Relation",
    "RelationName",
    "Robot",
    "SingleIntegratorRobot",
    "SolverSettings",
    "SpeedBoundedRobot",
    "SplineSettings",
    "Target",
    "UnicycleRobot",
    "Vec2",
    "Zone",
    "load_mission",
    "loads_mission",
    "mission_from_dict",
    "validate_mission",
]
