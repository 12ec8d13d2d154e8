"""The mission schema (ntgdsl.mission.schema): one robot class per dynamics model, told apart by ``dynamics``.

The messages themselves are tested where users meet them (test_mission.py, test_dynamics.py); here,
the union: its classes, its JSON Schema branches, and that the loader and the schema agree on it.
"""

from __future__ import annotations

import copy
import pickle
import re

import jsonschema
import pytest
from pydantic import ValidationError

import missions as small
from ntgdsl.errors import MissionError
from ntgdsl.mission import (
    DEFAULT_DYNAMICS,
    ROBOT_CLASSES,
    DoubleIntegratorRobot,
    Mission,
    Robot,
    SingleIntegratorRobot,
    SpeedBoundedRobot,
    UnicycleRobot,
    loads_mission,
    mission_from_dict,
)
from ntgdsl.transcription.dynamics import MODELS

SRC = "bad.toml"

DI = {"dynamics": "double_integrator", "max_speed": 4.0, "max_accel": 2.0}
UNICYCLE = {"dynamics": "unicycle", "max_speed": 4.0, "max_turn_rate": 0.5}
"""The model keys of a valid robot of each model other than the default."""


def _schema() -> dict:
    return Mission.model_json_schema(mode="validation")


def _with_robot0(mission_dict, **keys) -> dict:
    """The conftest mission with r1's model keys replaced by ``keys`` (None: leave the key out)."""
    d = mission_dict()
    r = d["robots"][0]
    for k in ("dynamics", "max_input"):
        r.pop(k)
    r.update({k: v for k, v in keys.items() if v is not None})
    return d


def test_every_model_has_a_robot_class():
    """The schema's robot classes and the dynamics models are the same names, single_integrator the default."""
    assert set(ROBOT_CLASSES) == set(MODELS)
    assert DEFAULT_DYNAMICS == "single_integrator" and ROBOT_CLASSES[DEFAULT_DYNAMICS] is SingleIntegratorRobot


def test_the_json_schema_has_one_robot_branch_per_model():
    """`robots` items are one of a branch per model; each branch names its dynamics and lists only its keys."""
    schema = _schema()
    branches = schema["properties"]["robots"]["items"]["oneOf"]
    names = [b["$ref"].rsplit("/", 1)[1] for b in branches]
    assert names == [cls.__name__ for cls in ROBOT_CLASSES.values()]
    common = ["name", "dynamics", "start", "safety_radius", "activities"]
    for (dyn, cls), name in zip(ROBOT_CLASSES.items(), names, strict=True):
        branch = schema["$defs"][name]
        assert branch["properties"]["dynamics"]["const"] == dyn
        assert list(branch["properties"]) == common + cls.own_keys()
        assert branch["additionalProperties"] is False
        assert set(cls.required_keys) <= set(branch["required"])
        for key in cls.required_keys:  # a number or a vector, never null
            assert "anyOf" not in branch["properties"][key] and "default" not in branch["properties"][key], key
        # only the default model may leave dynamics out
        assert ("dynamics" in branch["required"]) == (dyn != DEFAULT_DYNAMICS)
    assert schema["$defs"]["DoubleIntegratorRobot"]["required"] == [
        "name",
        "dynamics",
        "start",
        "max_speed",
        "max_accel",
    ]


@pytest.mark.parametrize(
    ("keys", "valid"),
    [
        ({"max_input": [10.0, 10.0]}, True),  # no dynamics: single_integrator
        ({"dynamics": "single_integrator"}, False),  # max_input missing
        (DI, True),
        ({**DI, "max_input": [1.0, 1.0]}, False),  # a key of another model
        ({**DI, "max_accel": None}, False),
        ({"max_speed": 4.0, "max_accel": 2.0}, False),  # no dynamics: a single integrator has neither key
        (UNICYCLE, True),
        ({**UNICYCLE, "start_velocity": [0.0, 0.0]}, False),
        ({**UNICYCLE, "dynamics": "tank"}, False),
    ],
)
def test_the_json_schema_and_the_loader_agree_on_robots(mission_dict, to_toml, keys: dict, valid: bool):
    """A robot's model keys that one of the two accepts, the other accepts too."""
    d = _with_robot0(mission_dict, **keys)
    assert jsonschema.Draft202012Validator(_schema()).is_valid(d) == valid
    if valid:
        assert type(loads_mission(to_toml(d)).robots[0]) is ROBOT_CLASSES[keys.get("dynamics", DEFAULT_DYNAMICS)]
    else:
        with pytest.raises(MissionError):
            loads_mission(to_toml(d))


@pytest.mark.parametrize(
    ("dyn", "key"), [(dyn, key) for dyn, cls in ROBOT_CLASSES.items() for key in cls.required_keys]
)
def test_every_required_key_is_reported_when_missing(mission_dict, to_toml, dyn: str, key: str):
    """Each model's required keys (those the JSON Schema requires) are reported at their path when left out."""
    keys = {
        "dynamics": dyn,
        **{"single_integrator": {"max_input": [10.0, 10.0]}, "double_integrator": DI, "unicycle": UNICYCLE}[dyn],
    }
    keys[key] = None
    with pytest.raises(MissionError, match=re.escape(f"{SRC}: robots[0].{key}: required for ")) as info:
        loads_mission(to_toml(_with_robot0(mission_dict, **keys)), source=SRC)
    assert len(info.value.problems) == 1


@pytest.mark.parametrize(
    ("keys", "cls"),
    [
        ({"max_input": (1.0, 2.0)}, SingleIntegratorRobot),
        ({"dynamics": "single_integrator", "max_input": (1.0, 2.0)}, SingleIntegratorRobot),
        ({"dynamics": "double_integrator", "max_speed": 3.0}, DoubleIntegratorRobot),
        ({"dynamics": "unicycle", "max_turn_rate": 0.5}, UnicycleRobot),
    ],
)
def test_robot_builds_the_class_of_its_dynamics(keys: dict, cls: type):
    """Robot(...) in Python, like a [[robots]] table, gives the robot class of its dynamics."""
    r = Robot(name="r", start=(0.0, 0.0), **keys)
    assert type(r) is cls and isinstance(r, Robot)
    assert Robot.model_validate({"name": "r", "start": (0.0, 0.0), **keys}) == r
    assert copy.deepcopy(r) == r and pickle.loads(pickle.dumps(r)) == r  # compare's worker processes
    assert r.model_copy(update={"name": "s"}).name == "s"


@pytest.mark.parametrize(
    "keys",
    [
        {"dynamics": "tank"},
        {"dynamics": "double_integrator", "max_input": (1.0, 1.0)},
        {"max_speed": 3.0},
    ],
)
def test_robot_rejects_an_unknown_model_or_a_key_of_another(keys: dict):
    """Robot(...) with an unknown dynamics, or a key its model does not have, is a ValidationError."""
    with pytest.raises(ValidationError):
        Robot(name="r", start=(0.0, 0.0), **keys)


def test_the_base_classes_are_not_robots_of_their_own():
    """SpeedBoundedRobot is only shared keys: it cannot be built (no model would read it)."""
    with pytest.raises(TypeError):
        SpeedBoundedRobot(name="r", start=(0.0, 0.0), max_speed=1.0)


def test_spline_requirements_follow_the_models_derivatives():
    """A model that keeps d derivatives continuous needs smoothness d + 1 and order d + 2 (at least 2, 1)."""
    for name, model in MODELS.items():
        d = model.continuous_derivatives
        assert ROBOT_CLASSES[name].spline_requirements == (max(d + 2, 2), d + 1), name


# --------------------------------------------------------------------------- unknown dynamics, with other problems


def test_unknown_dynamics_is_reported_with_the_other_problems(mission_dict, to_toml):
    """An unknown dynamics does not hide the mission's other problems, nor the robot's own (common) ones."""
    d = mission_dict()
    d["robots"][0].update(dynamics="tank", safety_radius=-1.0)
    d["robots"][1]["activities"][0]["target"] = "t9"
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    assert [(p.path, p.message) for p in info.value.problems] == [
        ("robots[0].dynamics", "unknown dynamics 'tank' (available: double_integrator, single_integrator, unicycle)"),
        ("robots[0].safety_radius", "must be >= 0 [m], got -1.0"),
        ("robots[1].activities[0].target", "unknown target 't9' (declared: t1, t2)"),
    ]


def test_unknown_dynamics_keeps_its_activities_known(mission_dict, to_toml):
    """A relation to an activity of a robot with an unknown dynamics is not reported as unknown."""
    d = mission_dict()
    d["robots"][0]["dynamics"] = "tank"
    d["robots"][1]["dynamics"] = "hovercraft"
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    assert [p.path for p in info.value.problems] == ["robots[0].dynamics", "robots[1].dynamics"]


def test_unknown_dynamics_needs_no_spline_of_the_default_model():
    """The stand-in for a robot of unknown dynamics asks nothing of the spline: order 1 is reported once."""
    text = small.di_two_targets().replace('dynamics = "double_integrator"', 'dynamics = "tank"')
    text = text.replace("order = 6", "order = 1").replace("smoothness = 3", "smoothness = 0")
    with pytest.raises(MissionError) as info:
        loads_mission(text, source=SRC)
    messages = [f"{p.path}: {p.message}" for p in info.value.problems]
    assert (
        "robots[0].dynamics: unknown dynamics 'tank' (available: double_integrator, single_integrator, unicycle)"
        in messages
    )
    assert "spline.order: must be >= 2 (k), got 1" in messages
    assert not [m for m in messages if "dynamics 'single_integrator'" in m], messages


@pytest.mark.parametrize("value", [5, ["unicycle"], True])
def test_dynamics_not_a_string(mission_dict, value):
    """dynamics = 5 (or an array, a flag) is a type error at its path, not an unknown model."""
    d = mission_dict()
    d["robots"][1]["dynamics"] = value
    with pytest.raises(MissionError) as info:
        mission_from_dict(d, source=SRC)
    assert [(p.path, p.message) for p in info.value.problems] == [
        ("robots[1].dynamics", f"input should be a valid string, got {value!r}")
    ]
