"""Loading a mission from TOML text, a file or nested dicts, with pydantic's errors as problems.

:func:`load_mission` reads a TOML file, :func:`loads_mission` a string, :func:`mission_from_dict`
the tables as dicts; each returns a validated :class:`~ntgdsl.mission.schema.Mission` or raises
:class:`~ntgdsl.errors.MissionError` listing *every* problem: pydantic's type errors, each as the
TOML key path, the bad value and the valid choices (the keys of that table, the models of a robot),
and in the same pass, where the type errors leave a usable mission, the checks of
:mod:`ntgdsl.mission.checks`.
"""

from __future__ import annotations

import copy
import json
import os
import re
import tomllib
import warnings
from pathlib import Path
from typing import Any, get_args

from pydantic import BaseModel, ValidationError

from ntgdsl.errors import MissionError, Problem
from ntgdsl.mission.checks import mission_problems, validate_mission
from ntgdsl.mission.examples import close_examples
from ntgdsl.mission.geo import resolve_positions
from ntgdsl.mission.geojson_zones import expand_geojson_zones
from ntgdsl.mission.relations import ALLEN_RELATIONS, RELATION_ERROR
from ntgdsl.mission.schema import DEFAULT_DYNAMICS, ROBOT_CLASSES, Mission, Robot
from ntgdsl.mission.zones import PolygonZone, Zone


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission TOML file.

    Parameters
    ----------
    path
        The file.

    Raises
    ------
    MissionError
        The file cannot be read, is not TOML, or the mission is invalid; every
        problem is listed.
    """
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MissionError(source, [Problem("", "no such file" + _example_hint(path))]) from None
    except IsADirectoryError:
        raise MissionError(source, [Problem("", "is a directory, expected a mission .toml file")]) from None
    except OSError as e:
        raise MissionError(source, [Problem("", f"cannot read: {e.strerror}")]) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise MissionError(source, [Problem("", f"not a UTF-8 text file (byte {e.start}); expected TOML")]) from None
    return loads_mission(text, source=source)


def as_mission(mission: object, entry: str, validate: bool = True) -> Mission:
    """The mission an entry point was given: a :class:`Mission`, validated as a mission file is
    (:func:`~ntgdsl.mission.checks.validate_mission`, unless not ``validate``), or the mission file at a path.

    Raises
    ------
    MissionError
        The mission is invalid, or its file cannot be read (every problem, with its key path).
    TypeError
        ``mission`` is neither a Mission nor a path (``entry`` names the function that was called).
    """
    if isinstance(mission, Mission):
        if not validate:
            return mission
        try:
            return validate_mission(mission)
        except MissionError:
            raise
        except (AttributeError, TypeError):  # a table set to a dict by model_copy(update=...), which pydantic lets in
            return _revalidated(mission)
    if isinstance(mission, str | os.PathLike):
        return load_mission(os.fspath(mission))
    raise TypeError(
        f"{entry} takes a Mission (ntgdsl.load_mission, or built with ntgdsl.mission's classes) or the path of a "
        f"mission .toml file, not {type(mission).__name__}"
    )


def _revalidated(mission: Mission) -> Mission:
    """A mission whose values pydantic never checked (``model_copy(update=...)`` takes them as given), validated from
    its tables: the same mission as a proper model, or a :class:`MissionError` with every problem's key path."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the serializer's notes on the very values being checked
        data = mission.model_dump(exclude={"source", "text"})
    return mission_from_dict(data, source=mission.source)


def _example_hint(path: Path) -> str:
    """For a missing mission file: the bundled examples of a name like it, or where to find them."""
    like = close_examples(path.name)
    if like:
        return f" (bundled examples of a name like it: {', '.join(like)}; `ntg examples --copy DIR` copies them)"
    return " (`ntg examples` lists the bundled example missions)"


def loads_mission(text: str, source: str = "<string>") -> Mission:
    """Parse and validate a mission from TOML text.

    Parameters
    ----------
    text
        TOML source.
    source
        Name used in error messages.
    """
    if not text.strip():
        raise MissionError(
            source, [Problem("", "empty file; a mission needs at least [mission] name = ... and [[robots]]")]
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise MissionError(source, [Problem("", f"not valid TOML: {e}")]) from None
    return mission_from_dict(data, source=source, text=text)


def mission_from_dict(data: dict[str, Any], source: str = "<dict>", text: str = "") -> Mission:
    """Validate a mission given as nested dicts (the shape of the TOML file)."""
    if not isinstance(data, dict):
        raise MissionError(source, [Problem("", f"expected a table of mission keys, got {type(data).__name__}")])
    if "source" in data or "text" in data:
        bad = "source" if "source" in data else "text"
        raise MissionError(source, [Problem(bad, f"unknown key '{bad}' (valid: {', '.join(_keys(Mission))})")])
    # a geographic mission's zone files and { lat, lon } positions, as local tables (ntgdsl.mission.geo)
    data, zone_problems, expanded = expand_geojson_zones(data, _base_dir(source))
    data, geo_problems = resolve_positions(data)
    if zone_problems or geo_problems:
        raise MissionError(source, zone_problems + geo_problems)
    try:
        mission = Mission.model_validate({**data, "source": source, "text": text})
    except ValidationError as e:
        problems = [_problem_from_pydantic(err) for err in e.errors()]
        # report the cross-reference problems in the same pass where the type errors allow it
        raise MissionError(source, problems + _semantic_problems_despite(data, e.errors(), source)) from None
    validate_mission(mission)
    if expanded:  # the mission as it stands (its zone files read): what a log stores can be read without them
        mission = mission.model_copy(update={"text": mission.to_toml()})
    return mission


def _base_dir(source: str) -> Path:
    """The folder that paths in a mission are relative to: its file's, or the working directory."""
    return Path(source).parent if source and not source.startswith("<") else Path.cwd()


def _semantic_problems_despite(data: dict[str, Any], errors: list, source: str) -> list[Problem]:
    """Semantic problems of the mission with its unknown keys and badly typed optional values removed.

    Only leaves are removed: an unknown key, or an optional number, vector or flag. Empty (the
    cross-references are not guessed at) when a required key is missing or wrong, or when a table or
    an array of tables is unusable (not a table, or one of its elements not a table): without it,
    every name it declares would be reported as unknown. Problems at or below a removed key are left
    out, since they would only repeat the type error. A robot of an unknown ``dynamics`` keeps the
    keys every model has (name, start, activities, ...), checked as a robot of the default model;
    its model's own keys cannot be judged and are left out.
    """
    fixed = copy.deepcopy(data)
    removed: list[tuple[Any, ...]] = []
    stand_ins = 0
    for err in errors:
        loc, holder = _locate(err)
        if err["type"] in _TAG_ERRORS:
            robots, robot = _raw_at(fixed, loc[:-1]), _raw_at(fixed, loc)
            if not isinstance(robots, list) or not isinstance(robot, dict):
                return []
            robots[loc[-1]] = {k: v for k, v in robot.items() if k in Robot.model_fields and k != "dynamics"}
            removed += [loc + (k,) for k in ("dynamics", *ROBOT_CLASSES[DEFAULT_DYNAMICS].own_keys())]
            stand_ins += 1
            continue
        # the deepest table key on the path (elements of a vector, like start[1], belong to their key)
        key_loc = loc
        while key_loc and isinstance(key_loc[-1], int):
            key_loc = key_loc[:-1]
        if not key_loc or err["type"] == "missing":
            return []
        if err["type"] != "extra_forbidden":
            field = holder.model_fields.get(key_loc[-1]) if holder is not None else None
            if field is None or field.is_required() or _nested_model(field.annotation) is not None:
                return []
        parent = _raw_at(fixed, key_loc[:-1])
        if not isinstance(parent, dict) or key_loc[-1] not in parent:
            return []  # the error does not point into the data as read: do not guess
        del parent[key_loc[-1]]
        removed.append(key_loc)
    try:
        mission = Mission.model_validate({**fixed, "source": source, "text": ""})
    except ValidationError:
        return []
    prefixes = {_path(loc) for loc in removed}
    problems = [
        p
        for p in mission_problems(mission)
        if not any(p.path == q or p.path.startswith(q + ".") or p.path.startswith(q + "[") for q in prefixes)
    ]
    if stand_ins and sum(r.dynamics == DEFAULT_DYNAMICS for r in mission.robots) == stand_ins:
        # no robot of the default model but the stand-ins: its spline requirements are nobody's
        problems = [p for p in problems if not p.message.startswith(f"dynamics '{DEFAULT_DYNAMICS}' needs")]
    return problems


def _raw_at(data: Any, path: tuple[Any, ...]) -> Any:
    """The value at ``path`` (table keys and array indices) in the raw data; None where it does not lead."""
    for part in path:
        if isinstance(data, dict) and isinstance(part, str) and part in data:
            data = data[part]
        elif isinstance(data, list) and isinstance(part, int) and 0 <= part < len(data):
            data = data[part]
        else:
            return None
    return data


# --------------------------------------------------------------------------- pydantic errors


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")

_TAG_ERRORS = ("union_tag_invalid", "union_tag_not_found")
"""pydantic's errors for a robot whose ``dynamics`` names no model (or is not a string)."""

_MODEL_OF = {cls: name for name, cls in ROBOT_CLASSES.items()}
_MODEL_KEYS = {k for cls in ROBOT_CLASSES.values() for k in cls.own_keys()}
"""Robot keys that belong to one model or another."""


def _keys(model: type[BaseModel]) -> list[str]:
    return [k for k, f in model.model_fields.items() if not f.exclude]


ZONE_CLASSES: dict[str, type[BaseModel]] = {"disc": Zone, "polygon": PolygonZone}
"""The zone classes by their tag (:data:`ntgdsl.mission.zones.AnyZone`)."""


def _nested_model(annotation: Any) -> type[BaseModel] | dict[str, type[BaseModel]] | None:
    """What a field holds below it: a model class (itself, or the element of a list or optional), the
    robot classes by ``dynamics`` for the robots, the zone classes by kind for the zones, None for leaves."""
    for arg in _types_in(annotation):
        if isinstance(arg, type) and issubclass(arg, Robot):
            return dict(ROBOT_CLASSES)
        if isinstance(arg, type) and issubclass(arg, (Zone, PolygonZone)):
            return ZONE_CLASSES
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            return arg
    return None


def _types_in(annotation: Any) -> list[Any]:
    """The annotation and everything inside it (list, optional, union, annotated), outermost first."""
    return [annotation, *(t for arg in get_args(annotation) for t in _types_in(arg))]


def _locate(err: Any) -> tuple[tuple[Any, ...], type[BaseModel] | None]:
    """A pydantic error's location as TOML keys and array indices (validator names and the robots'
    ``dynamics`` tags left out), and the model class that holds its last key (None if none does)."""
    loc: list[Any] = []
    holder: type[BaseModel] | None = None
    node: Any = Mission  # what the next key is looked up in: a model class, the robot classes by tag, None
    for part in err["loc"]:
        if isinstance(part, str) and part.startswith("function-"):
            continue
        if isinstance(node, dict) and isinstance(part, str) and part in node:  # robots[i]'s tag: its class
            node = node[part]
            continue
        loc.append(part)
        if isinstance(part, int):  # an element of an array holds what the array holds
            continue
        holder = node if isinstance(node, type) else None
        field = holder.model_fields.get(part) if holder is not None else None
        node = _nested_model(field.annotation) if field is not None else None
    return tuple(loc), holder


def _key(part: Any) -> str:
    """A TOML key as written in a file: bare when it can be, else quoted (one line whatever it holds)."""
    text = str(part)
    return text if _BARE_KEY.fullmatch(text) else json.dumps(text, ensure_ascii=False)


def _path(loc: tuple[Any, ...]) -> str:
    """``robots[1].activities[0].target`` for a location of table keys and array indices."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + _key(part)
    return out


def _problem_from_pydantic(err: Any) -> Problem:
    loc, holder = _locate(err)
    # tuple[float, float] puts the element index last; keep it ("start[1]")
    path = _path(loc)
    kind = err["type"]
    value = err.get("input")
    if kind in _TAG_ERRORS:
        name = value.get("dynamics") if isinstance(value, dict) else getattr(value, "dynamics", None)
        if isinstance(name, str):
            return Problem(
                _path((*loc, "dynamics")), f"unknown dynamics '{name}' (available: {', '.join(sorted(ROBOT_CLASSES))})"
            )
        return Problem(_path((*loc, "dynamics")), f"input should be a valid string, got {name!r}")
    if kind == "extra_forbidden":
        key = _key(loc[-1])  # quoted when not bare
        if holder in _MODEL_OF and loc[-1] in _MODEL_KEYS:
            own = ", ".join(holder.own_keys())
            return Problem(path, f"'{key}' is not a key of dynamics '{_MODEL_OF[holder]}' (its keys: {own})")
        valid = ", ".join(_keys(holder)) if holder else "?"
        shown = key if key.startswith('"') else f"'{key}'"
        return Problem(path, f"unknown key {shown} (valid: {valid})")
    if kind == "missing":
        return Problem(path, "required key is missing")
    if kind == RELATION_ERROR:  # a bad relation name, list or list member (ntgdsl.mission.relations._relation_set)
        ctx = err.get("ctx", {})
        at = _path((*loc, ctx["index"])) if "index" in ctx else path
        return Problem(at, str(ctx.get("message", err["msg"])))
    if kind == "literal_error":
        if loc and loc[-1] == "relation":
            return Problem(path, f"unknown relation {value!r} (valid: {', '.join(ALLEN_RELATIONS)})")
        expected = str(err.get("ctx", {}).get("expected", "?")).replace("'", "").replace(" or ", ", ")
        return Problem(path, f"unknown {loc[-1] if loc else 'value'} {value!r} (valid: {expected})")
    if kind == "model_type":  # pydantic: "valid dictionary or instance of Robot"
        return Problem(path, f"expected a table, got {value!r}")
    if kind == "list_type":
        return Problem(path, f"expected an array, got {value!r}")
    if kind == "finite_number":
        return Problem(path, f"must be a finite number, got {value!r}")
    if kind == "value_error":
        msg = str(err.get("ctx", {}).get("error", err["msg"]))
        return Problem(path, msg)
    msg = err["msg"]
    return Problem(path, f"{msg[0].lower()}{msg[1:]}, got {value!r}")
