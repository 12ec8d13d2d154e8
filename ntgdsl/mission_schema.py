"""The mission schema: the pydantic models of a mission file's tables.

The types here are what pydantic checks (and what ``ntg schema`` prints as JSON Schema);
value ranges, names and cross-references are checked by :mod:`ntgdsl.mission_checks`, and
:mod:`ntgdsl.mission_loading` turns pydantic's errors into problems with TOML key paths.

A ``[[robots]]`` table is one of the robot classes below, chosen by its ``dynamics`` (a
discriminated union; ``single_integrator`` when left out): each class declares the keys of
its model, so a key of another model is an unknown key, and the JSON Schema has one branch
per model. The schema needs nothing of :mod:`ntgdsl.dynamics`, which reads these keys.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Annotated, Any, ClassVar, Literal, get_args

from pydantic import BeforeValidator, ConfigDict, Discriminator, Field, Tag, TypeAdapter, WithJsonSchema
from pydantic.json_schema import SkipJsonSchema
from pydantic_core import PydanticCustomError

from ntgdsl.mission_base import Table as _Model
from ntgdsl.mission_base import Vec2
from ntgdsl.mission_settings import REFERENCE_LENGTH, CostWeights, SolverScales, SolverSettings, SplineSettings

RelationName = Literal["before", "after", "meets", "met_by", "overlaps", "overlapped_by", "starts", "started_by",
                       "during", "contains", "finishes", "finished_by", "equals"]
"""A basic relation's name, as spelled in mission files."""
ALLEN_RELATIONS: tuple[str, ...] = get_args(RelationName)
"""Allen's thirteen interval relations, as spelled in mission files."""


class MissionHeader(_Model):
    """The ``[mission]`` table."""

    name: str = Field(description="Mission name.")
    description: str = Field("", description="Free text.")
    separation: float = Field(0.0, description="Minimum distance between any two robots at all times [m]; 0 = none.")
    communication_range: float | None = Field(
        None, description="Maximum distance between any two robots at all times [m]; unset = none."
    )
    temporal_margin: float = Field(
        0.1,
        description="Margin [s] that makes Allen's strict inequalities strict (a before b: a ends at least this "
        "long before b starts); also the shortest allowed segment.",
    )


class Target(_Model):
    """A ``[[targets]]`` entry."""

    name: str
    position: Vec2 = Field(description="Centre [x, y] [m].")
    radius: float = Field(description="Radius of the region a robot must stay in during an action [m].")


class Zone(_Model):
    """A ``[[zones]]`` entry: a keep-out circle."""

    name: str
    center: Vec2 = Field(description="Centre [x, y] [m].")
    radius: float = Field(description="Keep-out radius [m].")


class Activity(_Model):
    """An activity of a robot: an action interval spent inside a target's radius."""

    name: str
    target: str
    min_duration: float = Field(0.0, description="Shortest duration of the action [s].")
    max_duration: float | None = Field(None, description="Longest duration of the action [s].")
    earliest_start: float | None = Field(None, description="Earliest start of the action [s].")
    latest_end: float | None = Field(None, description="Latest end of the action [s].")


# --------------------------------------------------------------------------- robots, one class per model

DEFAULT_DYNAMICS = "single_integrator"
"""The model of a ``[[robots]]`` table without a ``dynamics`` key."""


def _required_keys_schema(schema: dict[str, Any], cls: type) -> None:
    """JSON Schema of a robot class: its :attr:`Robot.required_keys` required, as numbers or vectors.

    In Python they are optional (None), so that a missing one is reported with the other value
    problems of the mission (:meth:`Robot.key_problems`) rather than alone by pydantic.
    """
    for key in getattr(cls, "required_keys", ()):
        prop = schema["properties"][key]
        kinds = [s for s in prop.pop("anyOf", []) if s != {"type": "null"}]
        if len(kinds) == 1:
            prop.update(kinds[0])
        prop.pop("default", None)
        schema.setdefault("required", []).append(key)


class Robot(_Model):
    """A ``[[robots]]`` entry: the keys of every model; one subclass per model adds its own.

    ``Robot(dynamics=..., ...)`` builds the subclass of that model (``single_integrator`` by
    default), as a ``[[robots]]`` table does.
    """

    model_config = ConfigDict(json_schema_extra=_required_keys_schema)

    name: str
    dynamics: str = Field(description="Flat model of the robot (see README).")
    start: Vec2 = Field(description="Start position [x, y] [m] at t = 0.")
    safety_radius: float = Field(0.0, description="The robot's own safety radius r_S [m]: keep-out zones are inflated by it.")
    activities: list[Activity] = Field(default_factory=list, description="Ordered activities.")

    required_keys: ClassVar[tuple[str, ...]] = ()
    """Keys of the model that the mission must give (reported by :meth:`key_problems` when left out)."""
    spline_requirements: ClassVar[tuple[int, int]] = (2, 1)
    """Least spline (order, smoothness) the model needs: z^(d) must exist and be continuous inside a
    segment for every derivative d the model constrains or keeps continuous across segments."""

    def __new__(cls, *args: Any, **data: Any) -> Robot:
        if cls is Robot:  # the class of the model named by ``dynamics``
            cls = ROBOT_CLASSES.get(_dynamics_of(data))  # type: ignore[assignment]
            if cls is None:
                _ROBOTS.validate_python(data)  # raises, naming the models
        return super().__new__(cls)

    @classmethod
    def model_validate(cls, obj: Any, **kwargs: Any) -> Robot:  # type: ignore[override]
        """Validate a robot table: on :class:`Robot` itself, as the robot of its ``dynamics``."""
        if cls is Robot:
            return _ROBOTS.validate_python(obj, **kwargs)
        return super().model_validate(obj, **kwargs)

    @classmethod
    def own_keys(cls) -> list[str]:
        """The model's own keys, in order (those every robot has left out)."""
        return [k for k in cls.model_fields if k not in Robot.model_fields]

    def model_keys(self) -> set[str]:
        """Keys set in the mission file (or constructor)."""
        return set(self.model_fields_set)

    def key_problems(self) -> list[tuple[str, str]]:
        """Problems with the values of the robot's keys: (key path below the robot, message)."""
        out = []
        if self.safety_radius < 0:
            out.append(("safety_radius", f"must be >= 0 [m], got {self.safety_radius}"))
        return out + self._own_key_problems()

    @abstractmethod
    def _own_key_problems(self) -> list[tuple[str, str]]:
        """Problems with the values of the model's own keys."""

    def _positive(self, key: str, unit: str) -> list[tuple[str, str]]:
        v = getattr(self, key)
        if v is None:
            return [(key, f"required for dynamics '{self.dynamics}' [{unit}]")]
        if v <= 0:
            return [(key, f"must be > 0 [{unit}], got {v}")]
        return []


class SingleIntegratorRobot(Robot):
    """A robot with ``dynamics = "single_integrator"`` (the default): dx/dt = u_x, dy/dt = u_y,
    |u_x| <= ux, |u_y| <= uy (the paper's eq. 15)."""

    dynamics: Literal["single_integrator"] = Field(
        "single_integrator", description="Flat model of the robot: single_integrator (the default), double_integrator "
        "or unicycle (see README).")
    max_input: Vec2 | None = Field(None, description="Input bound [ux, uy]: |u_x| <= ux, |u_y| <= uy [m/s].")

    required_keys: ClassVar[tuple[str, ...]] = ("max_input",)

    def _own_key_problems(self) -> list[tuple[str, str]]:
        if self.max_input is None:
            return [("max_input", "required for single_integrator: [ux, uy] [m/s]")]
        return [(f"max_input[{i}]", f"must be > 0 [m/s], got {v}") for i, v in enumerate(self.max_input) if v <= 0]


class SpeedBoundedRobot(Robot):
    """A robot whose model bounds the speed |v| and keeps the velocity continuous (z'' must exist,
    z' be continuous inside a segment)."""

    max_speed: float | None = Field(None, description="Bound on the speed |v| [m/s].")

    spline_requirements: ClassVar[tuple[int, int]] = (3, 2)


class DoubleIntegratorRobot(SpeedBoundedRobot):
    """A robot with ``dynamics = "double_integrator"``: state (position, velocity), input the
    acceleration; |v| <= max_speed, |a| <= max_accel, velocity continuous across segments."""

    dynamics: Literal["double_integrator"] = Field(description="Flat model of the robot (see README).")
    max_accel: float | None = Field(None, description="Bound on the acceleration |a| [m/s^2].")
    start_velocity: Vec2 | None = Field(None, description="Velocity at t = 0 [m/s]; default at rest.")
    end_at_rest: bool | None = Field(None, description="Stop at the end (default true).")

    required_keys: ClassVar[tuple[str, ...]] = ("max_speed", "max_accel")

    def _own_key_problems(self) -> list[tuple[str, str]]:
        out = self._positive("max_speed", "m/s") + self._positive("max_accel", "m/s^2")
        if self.start_velocity is not None and self.max_speed and math.hypot(*self.start_velocity) > self.max_speed:
            out.append(("start_velocity", f"speed {math.hypot(*self.start_velocity):.3g} m/s exceeds max_speed "
                        f"{self.max_speed} m/s"))
        return out


class UnicycleRobot(SpeedBoundedRobot):
    """A robot with ``dynamics = "unicycle"``: a kinematic unicycle, |v| <= max_speed,
    |turn rate| <= max_turn_rate, |v| >= min_speed, heading continuous across segments."""

    dynamics: Literal["unicycle"] = Field(description="Flat model of the robot (see README).")
    max_turn_rate: float | None = Field(None, description="Bound on the turn rate |d heading/dt| [rad/s].")
    start_heading: float | None = Field(None, description="Heading at t = 0 [rad] from +x; default 0.")
    min_speed: float | None = Field(
        None, description="Least speed [m/s] (keeps the heading defined); default 0.2 max_speed.")

    required_keys: ClassVar[tuple[str, ...]] = ("max_speed", "max_turn_rate")

    def _own_key_problems(self) -> list[tuple[str, str]]:
        out = self._positive("max_speed", "m/s") + self._positive("max_turn_rate", "rad/s")
        if self.min_speed is not None and self.max_speed is not None:
            if self.min_speed <= 0:
                out.append(("min_speed", f"must be > 0 [m/s] (a unicycle at rest has no heading), got {self.min_speed}"))
            elif self.min_speed >= self.max_speed:
                out.append(("min_speed", f"must be less than max_speed ({self.max_speed} m/s), got {self.min_speed}"))
        return out


ROBOT_CLASSES: dict[str, type[Robot]] = {
    get_args(cls.model_fields["dynamics"].annotation)[0]: cls
    for cls in (SingleIntegratorRobot, DoubleIntegratorRobot, UnicycleRobot)
}
"""The robot class of each ``dynamics`` name (:data:`ntgdsl.dynamics.MODELS` has a model for each)."""


def _dynamics_of(table: Any) -> str | None:
    """The tag of a robot table: its ``dynamics``, :data:`DEFAULT_DYNAMICS` when left out, None when
    not a string. A value that is not a table goes to the default model, which reports it."""
    if isinstance(table, dict):
        name = table.get("dynamics", DEFAULT_DYNAMICS)
        return name if isinstance(name, str) else None
    return getattr(table, "dynamics", DEFAULT_DYNAMICS)


AnyRobot = Annotated[
    Annotated[SingleIntegratorRobot, Tag("single_integrator")]
    | Annotated[DoubleIntegratorRobot, Tag("double_integrator")]
    | Annotated[UnicycleRobot, Tag("unicycle")],
    Discriminator(_dynamics_of),
]
"""A ``[[robots]]`` entry of any model, told apart by ``dynamics``."""

_ROBOTS: TypeAdapter[Robot] = TypeAdapter(AnyRobot)


# --------------------------------------------------------------------------- relations, formations, mission


RELATION_ERROR = "relation_set"
"""pydantic error type of a bad ``relation`` value; its context holds the ``message`` and, for a bad member
of a list, its ``index`` (:mod:`ntgdsl.mission_loading` makes the key path ``relation[index]``)."""


def _relation_set(value: Any) -> Any:
    """A basic relation name, or a non-empty list of distinct names (a tuple; a one-name list is that name)."""
    def bad(message: str, **at: int) -> PydanticCustomError:
        return PydanticCustomError(RELATION_ERROR, "{message}", {"message": message, **at})

    valid = ", ".join(ALLEN_RELATIONS)
    if isinstance(value, str) and value not in ALLEN_RELATIONS:
        raise bad(f"unknown relation {value!r} (valid: {valid})")
    if isinstance(value, str):
        return value
    if not isinstance(value, (list, tuple)) or not value:
        raise bad(f"expected a relation name or a non-empty list of them, got {value!r} (valid: {valid})")
    for i, name in enumerate(value):
        if not isinstance(name, str) or name not in ALLEN_RELATIONS:
            raise bad(f"unknown relation {name!r} in {list(value)!r} (valid: {valid})", index=i)
        if name in value[:i]:
            raise bad(f"relation {name!r} listed twice in {list(value)!r}", index=i)
    return value[0] if len(value) == 1 else tuple(value)


_RELATION_JSON_SCHEMA: dict[str, Any] = {
    "anyOf": [
        {"type": "string", "enum": list(ALLEN_RELATIONS)},
        {"type": "array", "items": {"type": "string", "enum": list(ALLEN_RELATIONS)}, "minItems": 1, "uniqueItems": True},
    ],
    "title": "Relation",
    "description": "One of Allen's 13 basic relations, or a list of them (the statement holds if one of them does; "
                   "`ntg solve` picks the best by branch and bound).",
}

RelationSet = Annotated[RelationName | tuple[RelationName, ...], BeforeValidator(_relation_set),
                        WithJsonSchema(_RELATION_JSON_SCHEMA)]
"""A ``relation`` value: a basic relation name, or a tuple of two or more distinct names (a disjunction)."""

GAP_RELATIONS: tuple[str, ...] = ("before", "after")
"""The basic relations that ``min_gap`` and ``max_gap`` apply to."""


class Relation(_Model):
    """A ``[[relations]]`` entry: an Allen relation between two activities (``relation = "before"``), or a
    disjunction (``["before", "after"]``: one of them holds, the planner chooses which); ``min_gap`` /
    ``max_gap`` apply to the before/after members."""

    first: str = Field(description="'robot.activity'.")
    relation: RelationSet
    second: str = Field(description="'robot.activity'.")
    min_gap: float | None = Field(None, description="before/after (members) only: least gap between the two [s].")
    max_gap: float | None = Field(None, description="before/after (members) only: largest gap between the two [s].")

    @property
    def alternatives(self) -> tuple[str, ...]:
        """The basic relations the statement allows, as written."""
        return (self.relation,) if isinstance(self.relation, str) else tuple(self.relation)

    @property
    def disjunctive(self) -> bool:
        """Whether the statement allows more than one basic relation."""
        return not isinstance(self.relation, str)

    @property
    def relation_text(self) -> str:
        """``before``, or ``{before, after}`` for a disjunction."""
        return self.relation if isinstance(self.relation, str) else "{" + ", ".join(self.relation) + "}"

    @property
    def statement(self) -> str:
        """The statement as a sentence: ``r1.x {before, after} r2.y (min_gap 1 s)``."""
        gaps = [f"{k} {v:.3g} s" for k, v in (("min_gap", self.min_gap), ("max_gap", self.max_gap)) if v is not None]
        return f"{self.first} {self.relation_text} {self.second}" + (f" ({', '.join(gaps)})" if gaps else "")

    def resolved(self, relation: str) -> Relation:
        """This statement with one of its basic relations chosen (gaps kept for before/after only)."""
        if relation not in self.alternatives:
            raise ValueError(f"{relation!r} is not one of {self.relation_text}")
        gaps = relation in GAP_RELATIONS
        return self.model_copy(update={"relation": relation, "min_gap": self.min_gap if gaps else None,
                                       "max_gap": self.max_gap if gaps else None})


class Formation(_Model):
    """A ``[[formations]]`` entry: robots that move together during an activity each of them has.

    The named activity's segments (the transit to it, the action, or both) start and end
    at the same times on every member, and during them pairwise distances stay in
    [min_distance, max_distance] or, with ``offsets``, the relative positions are fixed.
    """

    name: str
    robots: list[str] = Field(description="Member robots (at least two).")
    activity: str = Field(description="Activity name that every member robot has.")
    phase: Literal["transit", "action", "both"] = Field(
        "both", description="Which segments of the activity the formation holds in: the transit to it, the action, or both."
    )
    min_distance: float | None = Field(None, description="Least pairwise distance [m] (r_S); default: mission separation.")
    max_distance: float | None = Field(None, description="Largest pairwise distance [m] (r_I).")
    offsets: list[Vec2] | None = Field(None, description="Fixed position [x, y] [m] of each member relative to the first.")


class Mission(_Model):
    """A whole mission."""

    mission: MissionHeader
    spline: SplineSettings = SplineSettings()
    cost: CostWeights = CostWeights()
    solver: SolverSettings = SolverSettings()
    targets: list[Target] = Field(default_factory=list)
    zones: list[Zone] = Field(default_factory=list)
    robots: list[AnyRobot] = Field(default_factory=list)
    relations: list[Relation] = Field(default_factory=list)
    formations: list[Formation] = Field(default_factory=list)
    source: SkipJsonSchema[str] = Field("<string>", exclude=True, description="Where the mission came from (not a TOML key).")
    text: SkipJsonSchema[str] = Field("", exclude=True, description="The TOML source, when loaded from TOML (not a TOML key).")

    @property
    def name(self) -> str:
        """The mission's name."""
        return self.mission.name

    def to_toml(self) -> str:
        """The mission as TOML text that :func:`ntgdsl.loads_mission` reads back to an equal mission: the keys
        set (in its file, or in Python), in schema order (:mod:`ntgdsl.mission_toml`; comments are not kept)."""
        from ntgdsl.mission_toml import mission_to_toml

        return mission_to_toml(self)

    def __eq__(self, other: object) -> bool:
        """Equal statements (every TOML table): where a mission came from (``source``, ``text``) is no part of it."""
        if not isinstance(other, Mission):
            return NotImplemented
        return all(getattr(self, k) == getattr(other, k) for k in type(self).model_fields if k not in ("source", "text"))

    __hash__ = None  # type: ignore[assignment]  # as before: its lists made it unhashable

    @property
    def solver_scales(self) -> SolverScales:
        """The solver's lengths for this mission: each ``[solver]`` key as given, or its default scaled by
        :attr:`length_scale` (so a mission and its copy drawn 1000 times larger solve alike)."""
        f = self.length_scale / REFERENCE_LENGTH
        sv = self.solver
        return SolverScales(sv.trust_radius if sv.trust_radius is not None else 20.0 * f,
                            sv.penalty if sv.penalty is not None else 100.0 / f,
                            sv.feasibility_tolerance if sv.feasibility_tolerance is not None else 1e-4 * f)

    def solver_with_scales(self) -> SolverSettings:
        """The ``[solver]`` table with its lengths written in (:attr:`solver_scales`), for a part of this mission (a
        re-solve's remaining mission, one robot's module) to solve with the whole mission's lengths rather than
        those of its own, shorter legs."""
        sc = self.solver_scales
        return self.solver.model_copy(update={"trust_radius": sc.trust_radius, "penalty": sc.penalty,
                                              "feasibility_tolerance": sc.feasibility_tolerance})

    @property
    def length_scale(self) -> float:
        """The mission's own length [m]: the median leg of the robots' routes (start, then each activity's
        target, straight lines). The solver's lengths scale with it (its defaults are written for 100 m
        legs, :data:`REFERENCE_LENGTH`, the paper mission's), so a mission drawn in kilometres solves like
        its copy in metres; the reference length when there are no legs."""
        targets = {t.name: t.position for t in self.targets}
        legs = []
        for r in self.robots:
            here = r.start
            for a in r.activities:
                there = targets.get(a.target, here)
                legs.append(math.dist(here, there))
                here = there
        legs = sorted(x for x in legs if x > 0)
        if not legs:
            return REFERENCE_LENGTH
        mid = len(legs) // 2
        return legs[mid] if len(legs) % 2 else 0.5 * (legs[mid - 1] + legs[mid])

    def robot(self, name: str) -> Robot:
        """The robot called ``name``."""
        return next(r for r in self.robots if r.name == name)

    def target(self, name: str) -> Target:
        """The target called ``name``."""
        return next(t for t in self.targets if t.name == name)
