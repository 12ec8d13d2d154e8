"""The mission schema: the pydantic models of a mission file's tables.

The types here are what pydantic checks (and what ``ntg schema`` prints as JSON Schema);
value ranges, names and cross-references are checked by :mod:`ntgdsl.mission.checks`, and
:mod:`ntgdsl.mission.loading` turns pydantic's errors into problems with TOML key paths.

A ``[[robots]]`` table is one of the robot classes below, chosen by its ``dynamics`` (a
discriminated union; ``single_integrator`` when left out): each class declares the keys of
its model, so a key of another model is an unknown key, and the JSON Schema has one branch
per model. The schema needs nothing of :mod:`ntgdsl.transcription.dynamics`, which reads these keys.
The ``[[relations]]`` table and the names of Allen's relations are :mod:`ntgdsl.mission.relations`.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Collection
from html import escape
from typing import Annotated, Any, ClassVar, Literal, get_args

from pydantic import ConfigDict, Discriminator, Field, Tag, TypeAdapter
from pydantic.json_schema import SkipJsonSchema

from ntgdsl.mission.base import Table as _Model
from ntgdsl.mission.base import Vec2
from ntgdsl.mission.geo import GeoPoint
from ntgdsl.mission.relations import Relation
from ntgdsl.mission.settings import REFERENCE_LENGTH, CostWeights, SolverScales, SolverSettings, SplineSettings
from ntgdsl.mission.toml_writer import mission_to_toml
from ntgdsl.mission.zones import AnyZone


class MissionHeader(_Model):
    """The ``[mission]`` table."""

    name: str = Field(description="Mission name.")
    description: str = Field(default="", description="Free text.")
    separation: float = Field(
        default=0.0, description="Minimum distance between any two robots at all times [m]; 0 = none."
    )
    communication_range: float | None = Field(
        default=None, description="Maximum distance between any two robots at all times [m]; unset = none."
    )
    origin: GeoPoint | None = Field(
        default=None,
        description="Where the local frame's x = y = 0 is on the map ({ lat, lon } [deg], alt [m]): makes the mission "
        "geographic, so positions may be written { lat = ..., lon = ... } and zones read from GeoJSON files.",
    )
    temporal_margin: float = Field(
        default=0.1,
        description="Margin [s] that makes Allen's strict inequalities strict (a before b: a ends at least this "
        "long before b starts); also the shortest allowed segment.",
    )


class Target(_Model):
    """A ``[[targets]]`` entry."""

    name: str
    position: Vec2 = Field(description="Centre [x, y] [m].")
    radius: float = Field(description="Radius of the region a robot must stay in during an action [m].")


class Activity(_Model):
    """An activity of a robot: an action interval spent inside a target's radius."""

    name: str
    target: str
    min_duration: float = Field(default=0.0, description="Shortest duration of the action [s].")
    max_duration: float | None = Field(default=None, description="Longest duration of the action [s].")
    earliest_start: float | None = Field(default=None, description="Earliest start of the action [s].")
    latest_end: float | None = Field(default=None, description="Latest end of the action [s].")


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
    safety_radius: float = Field(
        default=0.0, description="The robot's own safety radius r_S [m]: keep-out zones are inflated by it."
    )
    activities: list[Activity] = Field(default_factory=list, description="Ordered activities.")

    required_keys: ClassVar[tuple[str, ...]] = ()
    """Keys of the model that the mission must give (reported by :meth:`key_problems` when left out)."""
    spline_requirements: ClassVar[tuple[int, int]] = (2, 1)
    """Least spline (order, smoothness) the model needs: z^(d) must exist and be continuous inside a
    segment for every derivative d the model constrains or keeps continuous across segments."""
    moves_in_actions: ClassVar[bool] = False
    """Whether the robot cannot hover (it circles inside a target during an action)."""

    def __new__(cls, *args: Any, **data: Any) -> Robot:
        if cls is not Robot:
            return super().__new__(cls)
        # the class of the model named by ``dynamics``
        name = _dynamics_of(data)
        model = ROBOT_CLASSES.get(name) if name is not None else None
        if model is None:
            _ROBOTS.validate_python(data)  # raises, naming the models
        assert model is not None  # validation raised for a table of no model
        return super().__new__(model)

    @classmethod
    def model_validate(cls, obj: Any, **kwargs: Any) -> Robot:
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

    def speed_bound(self) -> float:
        """An upper bound on the robot's speed [m/s], implied by its limits."""
        raise NotImplementedError

    def min_travel_time(self, delta: Collection[float], slack: float) -> float:
        """A lower bound [s] on the time to move by ``delta`` [m], less ``slack`` [m] of freedom."""
        return max(math.hypot(*delta) - slack, 0.0) / self.speed_bound()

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
        default="single_integrator",
        description="Flat model of the robot: single_integrator (the default), double_integrator "
        "or unicycle (see README).",
    )
    max_input: Vec2 | None = Field(default=None, description="Input bound [ux, uy]: |u_x| <= ux, |u_y| <= uy [m/s].")

    required_keys: ClassVar[tuple[str, ...]] = ("max_input",)

    def speed_bound(self) -> float:
        """|u| <= hypot(ux, uy) [m/s]."""
        assert self.max_input is not None
        return math.hypot(*self.max_input)

    def min_travel_time(self, delta: Collection[float], slack: float) -> float:
        """The slower of the axis-by-axis bound and the Euclidean one [s]."""
        assert self.max_input is not None
        per_axis = max(max(abs(d) - slack, 0.0) / u for d, u in zip(delta, self.max_input, strict=True))
        return max(per_axis, super().min_travel_time(delta, slack))

    def _own_key_problems(self) -> list[tuple[str, str]]:
        if self.max_input is None:
            return [("max_input", "required for single_integrator: [ux, uy] [m/s]")]
        return [(f"max_input[{i}]", f"must be > 0 [m/s], got {v}") for i, v in enumerate(self.max_input) if v <= 0]


class SpeedBoundedRobot(Robot):
    """A robot whose model bounds the speed |v| and keeps the velocity continuous (z'' must exist,
    z' be continuous inside a segment)."""

    max_speed: float | None = Field(default=None, description="Bound on the speed |v| [m/s].")

    spline_requirements: ClassVar[tuple[int, int]] = (3, 2)

    def speed_bound(self) -> float:
        """``max_speed`` [m/s]."""
        assert self.max_speed is not None
        return float(self.max_speed)


class DoubleIntegratorRobot(SpeedBoundedRobot):
    """A robot with ``dynamics = "double_integrator"``: state (position, velocity), input the
    acceleration; |v| <= max_speed, |a| <= max_accel, velocity continuous across segments."""

    dynamics: Literal["double_integrator"] = Field(description="Flat model of the robot (see README).")
    max_accel: float | None = Field(default=None, description="Bound on the acceleration |a| [m/s^2].")
    start_velocity: Vec2 | None = Field(default=None, description="Velocity at t = 0 [m/s]; default at rest.")
    end_at_rest: bool | None = Field(default=None, description="Stop at the end (default true).")

    required_keys: ClassVar[tuple[str, ...]] = ("max_speed", "max_accel")

    def _own_key_problems(self) -> list[tuple[str, str]]:
        out = self._positive("max_speed", "m/s") + self._positive("max_accel", "m/s^2")
        if self.start_velocity is not None and self.max_speed and math.hypot(*self.start_velocity) > self.max_speed:
            out.append(
                (
                    "start_velocity",
                    f"speed {math.hypot(*self.start_velocity):.3g} m/s exceeds max_speed {self.max_speed} m/s",
                )
            )
        return out


class UnicycleRobot(SpeedBoundedRobot):
    """A robot with ``dynamics = "unicycle"``: a kinematic unicycle, |v| <= max_speed,
    |turn rate| <= max_turn_rate, |v| >= min_speed, heading continuous across segments."""

    dynamics: Literal["unicycle"] = Field(description="Flat model of the robot (see README).")
    max_turn_rate: float | None = Field(default=None, description="Bound on the turn rate |d heading/dt| [rad/s].")
    start_heading: float | None = Field(default=None, description="Heading at t = 0 [rad] from +x; default 0.")
    min_speed: float | None = Field(
        default=None, description="Least speed [m/s] (keeps the heading defined); default 0.2 max_speed."
    )

    required_keys: ClassVar[tuple[str, ...]] = ("max_speed", "max_turn_rate")
    moves_in_actions: ClassVar[bool] = True

    def _own_key_problems(self) -> list[tuple[str, str]]:
        out = self._positive("max_speed", "m/s") + self._positive("max_turn_rate", "rad/s")
        if self.min_speed is not None and self.max_speed is not None:
            if self.min_speed <= 0:
                out.append(
                    ("min_speed", f"must be > 0 [m/s] (a unicycle at rest has no heading), got {self.min_speed}")
                )
            elif self.min_speed >= self.max_speed:
                out.append(("min_speed", f"must be less than max_speed ({self.max_speed} m/s), got {self.min_speed}"))
        return out


ROBOT_CLASSES: dict[str, type[Robot]] = {
    get_args(cls.model_fields["dynamics"].annotation)[0]: cls
    for cls in (SingleIntegratorRobot, DoubleIntegratorRobot, UnicycleRobot)
}
"""The robot class of each ``dynamics`` name (:data:`ntgdsl.transcription.dynamics.MODELS` has a model for each)."""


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


# --------------------------------------------------------------------------- formations, mission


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
        default="both",
        description="Which segments of the activity the formation holds in: the transit to it, the action, or both.",
    )
    min_distance: float | None = Field(
        default=None, description="Least pairwise distance [m] (r_S); default: mission separation."
    )
    max_distance: float | None = Field(default=None, description="Largest pairwise distance [m] (r_I).")
    offsets: list[Vec2] | None = Field(
        default=None, description="Fixed position [x, y] [m] of each member relative to the first."
    )


class Mission(_Model):
    """A whole mission."""

    mission: MissionHeader
    spline: SplineSettings = SplineSettings()
    cost: CostWeights = CostWeights()
    solver: SolverSettings = SolverSettings()
    targets: list[Target] = Field(default_factory=list)
    zones: list[AnyZone] = Field(default_factory=list)
    robots: list[AnyRobot] = Field(default_factory=list)
    relations: list[Relation] = Field(default_factory=list)
    formations: list[Formation] = Field(default_factory=list)
    source: SkipJsonSchema[str] = Field(
        default="<string>", exclude=True, description="Where the mission came from (not a TOML key)."
    )
    text: SkipJsonSchema[str] = Field(
        default="", exclude=True, description="The TOML source, when loaded from TOML (not a TOML key)."
    )

    @property
    def name(self) -> str:
        """The mission's name."""
        return self.mission.name

    def to_toml(self) -> str:
        """The mission as TOML text that :func:`ntgdsl.loads_mission` reads back to an equal mission: the keys
        set (in its file, or in Python), in schema order (:mod:`ntgdsl.mission.toml_writer`; comments are not kept)."""
        return mission_to_toml(self)

    def __eq__(self, other: object) -> bool:
        """Equal statements (every TOML table): where a mission came from (``source``, ``text``) is no part of it."""
        if not isinstance(other, Mission):
            return NotImplemented
        return all(
            getattr(self, k) == getattr(other, k) for k in type(self).model_fields if k not in ("source", "text")
        )

    __hash__ = None  # type: ignore[assignment]  # as before: its lists made it unhashable

    def __repr__(self) -> str:
        return (
            f"Mission({self.name!r}, {len(self.robots)} robots, {len(self.targets)} targets, {len(self.zones)} zones, "
            f"{len(self.relations)} relations)"
        )

    def _repr_html_(self) -> str:
        """A notebook's view: each robot's model, start [m] and activities."""
        rows = "".join(
            f"<tr><td>{escape(r.name)}</td><td>{escape(r.dynamics)}</td><td>({r.start[0]:g}, {r.start[1]:g})</td>"
            f"<td>{escape(', '.join(a.name for a in r.activities))}</td></tr>"
            for r in self.robots
        )
        caption = escape(repr(self))
        head = "<tr><th>robot</th><th>dynamics</th><th>start [m]</th><th>activities</th></tr>"
        return f"<table><caption>{caption}</caption>{head}{rows}</table>"

    @property
    def solver_scales(self) -> SolverScales:
        """The solver's lengths for this mission: each ``[solver]`` key as given, or its default scaled by
        :attr:`length_scale` (so a mission and its copy drawn 1000 times larger solve alike)."""
        f = self.length_scale / REFERENCE_LENGTH
        sv = self.solver
        return SolverScales(
            sv.trust_radius if sv.trust_radius is not None else 20.0 * f,
            sv.penalty if sv.penalty is not None else 100.0 / f,
            sv.feasibility_tolerance if sv.feasibility_tolerance is not None else 1e-4 * f,
        )

    def solver_with_scales(self) -> SolverSettings:
        """The ``[solver]`` table with its lengths written in (:attr:`solver_scales`), for a part of this mission (a
        re-solve's remaining mission, one robot's module) to solve with the whole mission's lengths rather than
        those of its own, shorter legs."""
        sc = self.solver_scales
        return self.solver.model_copy(
            update={
                "trust_radius": sc.trust_radius,
                "penalty": sc.penalty,
                "feasibility_tolerance": sc.feasibility_tolerance,
            }
        )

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
