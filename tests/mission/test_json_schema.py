"""The JSON Schema of ``ntg schema`` carries the format's value ranges and tells the robot models apart, and it
agrees with the checks: a value just outside each bound fails both the schema and the validator (naming the key),
one on the bound passes the schema; every shipped mission validates."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from ntgdsl.errors import MissionError
from ntgdsl.mission import mission_from_dict
from ntgdsl.mission.json_schema import BOUNDS, mission_json_schema

REPO = Path(__file__).resolve().parents[2]
SCHEMA = mission_json_schema()
VALIDATOR = jsonschema.validators.validator_for(SCHEMA)(SCHEMA)

# one valid mission with every table and every bounded key set, so each bound can be broken where it lives
BASE: dict[str, Any] = {
    "mission": {"name": "all", "separation": 2.0, "communication_range": 500.0, "temporal_margin": 0.1},
    "spline": {"order": 6, "intervals": 4, "smoothness": 3},
    "cost": {"time": 1.0, "effort": 0.1},
    "solver": {"tolerance": 1e-6, "time_limit": 60.0, "trust_radius": 20.0, "penalty": 100.0, "max_rounds": 50},
    "targets": [{"name": "a", "position": [100.0, 0.0], "radius": 10.0}],
    "zones": [{"name": "z", "center": [50.0, 60.0], "radius": 5.0}],
    "robots": [
        {
            "name": "s",
            "start": [0.0, 0.0],
            "max_input": [10.0, 10.0],
            "safety_radius": 1.0,
            "activities": [
                {
                    "name": "go",
                    "target": "a",
                    "min_duration": 1.0,
                    "max_duration": 50.0,
                    "earliest_start": 1.0,
                    "latest_end": 200.0,
                }
            ],
        },
        {
            "name": "d",
            "dynamics": "double_integrator",
            "start": [0.0, 20.0],
            "max_speed": 10.0,
            "max_accel": 5.0,
            "activities": [{"name": "go", "target": "a", "min_duration": 1.0}],
        },
        {
            "name": "u",
            "dynamics": "unicycle",
            "start": [0.0, -20.0],
            "start_heading": 0.0,
            "max_speed": 10.0,
            "min_speed": 1.0,
            "max_turn_rate": 1.0,
            "activities": [{"name": "go", "target": "a", "min_duration": 1.0}],
        },
    ],
    "relations": [{"first": "s.go", "relation": "before", "second": "d.go", "min_gap": 0.5, "max_gap": 100.0}],
    "formations": [
        {
            "name": "pair",
            "robots": ["s", "d"],
            "activity": "go",
            "phase": "transit",
            "min_distance": 2.0,
            "max_distance": 60.0,
        }
    ],
}
WHERE = {  # $defs name -> where an instance is in BASE
    "MissionHeader": ("mission",),
    "SplineSettings": ("spline",),
    "CostWeights": ("cost",),
    "SolverSettings": ("solver",),
    "Target": ("targets", 0),
    "Zone": ("zones", 0),
    "Activity": ("robots", 0, "activities", 0),
    "Relation": ("relations", 0),
    "Formation": ("formations", 0),
    "SingleIntegratorRobot": ("robots", 0),
    "DoubleIntegratorRobot": ("robots", 1),
    "UnicycleRobot": ("robots", 2),
}
CASES = [(model, key, bound) for model, keys in BOUNDS.items() for key, bound in keys.items()]


def _at(data: dict[str, Any], where: tuple[Any, ...]) -> Any:
    for k in where:
        data = data[k]
    return data


def _path(where: tuple[Any, ...], key: str) -> str:
    text = ""
    for k in where:
        text += f"[{k}]" if isinstance(k, int) else (f".{k}" if text else k)
    return f"{text}.{key}"


def test_the_base_mission_is_valid_in_both() -> None:
    VALIDATOR.validate(BASE)
    mission_from_dict(copy.deepcopy(BASE))
    assert set(WHERE) == set(BOUNDS)


@pytest.mark.parametrize(("model", "key", "bound"), CASES, ids=[f"{m}.{k}" for m, k, _ in CASES])
def test_each_bound_holds_in_the_schema_and_in_the_checks(model: str, key: str, bound: dict[str, float]) -> None:
    ((kind, limit),) = bound.items()
    outside = limit - (1 if kind == "minimum" else 0)  # below a minimum, or on an exclusive one
    on = limit if kind == "minimum" else limit + 1e-3
    for value, ok in ((outside, False), (on, True)):
        data = copy.deepcopy(BASE)
        holder = _at(data, WHERE[model])
        holder[key] = [value, value] if isinstance(holder.get(key), list) else value
        assert VALIDATOR.is_valid(data) is ok, (model, key, value)
        if not ok:
            with pytest.raises(MissionError) as e:
                mission_from_dict(data)
            assert any(p.path.startswith(_path(WHERE[model], key)) for p in e.value.problems), e.value


def test_the_robot_models_are_told_apart_by_dynamics() -> None:
    data = copy.deepcopy(BASE)
    data["robots"][1]["max_input"] = [1.0, 1.0]  # a double integrator has no max_input
    assert not VALIDATOR.is_valid(data)
    data = copy.deepcopy(BASE)
    data["robots"][2]["dynamics"] = "hovercraft"
    assert not VALIDATOR.is_valid(data)
    assert SCHEMA["properties"]["robots"]["items"]["discriminator"]["propertyName"] == "dynamics"


@pytest.mark.parametrize("path", sorted((REPO / "missions").glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_mission_validates_against_the_schema(path: Path) -> None:
    VALIDATOR.validate(tomllib.loads(path.read_text(encoding="utf-8")))


def test_a_negative_radius_fails_the_schema_and_ntg_check(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from ntg_cli.main import app

    text = (REPO / "missions" / "lian_murray_2003.toml").read_text(encoding="utf-8")
    bad = text.replace("radius = 10.0", "radius = -10.0", 1)
    assert bad != text
    assert not VALIDATOR.is_valid(tomllib.loads(bad))
    f = tmp_path / "bad.toml"
    f.write_text(bad, encoding="utf-8")
    r = CliRunner().invoke(app, ["check", str(f)])
    assert r.exit_code == 2 and "radius: must be > 0 [m], got -10.0" in r.stderr
