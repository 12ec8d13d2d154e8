"""The JSON Schema of the mission format (``ntg schema``), with the value ranges the format has and the robot models
told apart by ``dynamics``, for editors that validate TOML as it is typed (taplo / Even Better TOML: a first line
``#:schema ./mission.schema.json``).

The ranges are stated once here, by the models' field names; :mod:`ntgdsl.mission.checks` enforces them with messages
in mission terms, and a test holds the two to the same bounds (a value just outside each bound fails both, one on it
passes the schema).
"""

from __future__ import annotations

import copy
from typing import Any

from ntgdsl.mission.schema import ROBOT_CLASSES, Mission
from ntgdsl.mission.settings import POSITIVE_SOLVER_KEYS

Bound = dict[str, float]
"""One JSON Schema bound of a number: ``{"minimum": 0}`` or ``{"exclusiveMinimum": 0}``."""

POSITIVE: Bound = {"exclusiveMinimum": 0}
NON_NEGATIVE: Bound = {"minimum": 0}
ROBOT: dict[str, Bound] = {"safety_radius": NON_NEGATIVE}

BOUNDS: dict[str, dict[str, Bound]] = {
    "MissionHeader": {"separation": NON_NEGATIVE, "communication_range": POSITIVE, "temporal_margin": POSITIVE},
    "SplineSettings": {"order": {"minimum": 2.0}, "intervals": {"minimum": 1.0}, "smoothness": {"minimum": 1.0}},
    "CostWeights": {"time": NON_NEGATIVE, "effort": NON_NEGATIVE},
    "SolverSettings": {
        "region_facets": {"minimum": 3.0},
        "max_iterations": {"minimum": 1.0},
        "samples_per_segment": {"minimum": 2.0},
        "max_branches": {"minimum": 1.0},
        "max_rounds": {"minimum": 1.0},
        "margin": NON_NEGATIVE,
        **{key: POSITIVE for key in (*POSITIVE_SOLVER_KEYS, "time_limit")},
    },
    "Target": {"radius": POSITIVE},
    "Zone": {"radius": POSITIVE},
    "Activity": {
        "min_duration": NON_NEGATIVE,
        "max_duration": POSITIVE,
        "earliest_start": NON_NEGATIVE,
        "latest_end": POSITIVE,
    },
    "Relation": {"min_gap": NON_NEGATIVE, "max_gap": NON_NEGATIVE},
    "Formation": {"min_distance": NON_NEGATIVE, "max_distance": POSITIVE},
    "SingleIntegratorRobot": {**ROBOT, "max_input": POSITIVE},
    "DoubleIntegratorRobot": {**ROBOT, "max_speed": POSITIVE, "max_accel": POSITIVE},
    "UnicycleRobot": {**ROBOT, "max_speed": POSITIVE, "max_turn_rate": POSITIVE, "min_speed": POSITIVE},
}
"""Per model (its ``$defs`` name) and key: the JSON Schema bounds of its numbers (of each element of a vector)."""


def _bound(prop: dict[str, Any], bound: Bound) -> None:
    """Put ``bound`` on every number the property holds: itself, an optional's number, each element of a vector."""
    if prop.get("type") in ("number", "integer"):
        prop.update(bound)
    for branch in prop.get("anyOf", []):
        _bound(branch, bound)
    for item in prop.get("prefixItems", []):
        _bound(item, bound)
    if isinstance(prop.get("items"), dict):
        _bound(prop["items"], bound)


def _dispatch(defs: dict[str, Any]) -> dict[str, Any]:
    """A ``[[robots]]`` entry's schema chosen by its ``dynamics`` (absent: the default model), as nested
    ``if`` / ``then`` / ``else`` (JSON Schema's discriminator), with OpenAPI's ``discriminator`` beside it."""
    default = next(name for name, cls in ROBOT_CLASSES.items() if cls.model_fields["dynamics"].default == name)
    mapping = {name: f"#/$defs/{cls.__name__}" for name, cls in ROBOT_CLASSES.items()}
    out: dict[str, Any] = {"$ref": mapping[default]}
    for name in [n for n in ROBOT_CLASSES if n != default][::-1]:
        out = {
            "if": {"properties": {"dynamics": {"const": name}}, "required": ["dynamics"]},
            "then": {"$ref": mapping[name]},
            "else": out,
        }
    out["discriminator"] = {"propertyName": "dynamics", "mapping": mapping}
    assert set(mapping.values()) <= {f"#/$defs/{k}" for k in defs}
    return out


GEO_POINT = {"$ref": "#/$defs/GeoPoint"}
GEOJSON_ZONES: dict[str, Any] = {
    "type": "object",
    "description": "Keep-out polygons from a GeoJSON file (a path relative to the mission file): every Polygon and "
    "MultiPolygon feature, named by its 'name' property. Needs [mission] origin.",
    "properties": {
        "geojson": {"type": "string", "description": "A .geojson file (RFC 7946, lon/lat)."},
        "name": {"type": "string", "description": "Names the file's features that have no 'name' (name#index)."},
    },
    "required": ["geojson"],
    "additionalProperties": False,
}


def _geographic(schema: dict[str, Any]) -> None:
    """Positions as ``[x, y]`` or ``{ lat, lon }`` (:mod:`ntgdsl.mission.geo`), and ``[[zones]] geojson = ...``."""
    defs = schema["$defs"]
    slots = [(cls.__name__, "start") for cls in ROBOT_CLASSES.values()] + [("Target", "position"), ("Zone", "center")]
    for model, key in slots:
        prop = defs[model]["properties"][key]
        defs[model]["properties"][key] = {"description": prop.get("description", ""), "anyOf": [prop, GEO_POINT]}
    vertices = defs["PolygonZone"]["properties"]["polygon"]
    vertices["items"] = {"anyOf": [vertices["items"], GEO_POINT]}
    zones = schema["properties"]["zones"]
    zones["items"] = {"anyOf": [zones["items"], GEOJSON_ZONES]}


def mission_json_schema() -> dict[str, Any]:
    """The JSON Schema of a mission file (draft 2020-12), with :data:`BOUNDS`, the ``dynamics`` dispatch and the
    geographic forms of positions and zones."""
    schema = copy.deepcopy(Mission.model_json_schema(mode="validation"))
    defs = schema["$defs"]
    for model, keys in BOUNDS.items():
        for key, bound in keys.items():
            _bound(defs[model]["properties"][key], bound)
    schema["properties"]["robots"]["items"] = _dispatch(defs)
    _geographic(schema)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema


__all__ = ["BOUNDS", "mission_json_schema"]
