"""Fuzzing the mission loader (ntgdsl.mission): any TOML-shaped input is a Mission or a MissionError.

Kept apart from ``test_mission.py`` because its strategies (TOML values, random paths into the
paper mission) are a module of their own; the property is the loader's promise that a user never
sees a traceback.
"""

from __future__ import annotations

import copy
import datetime as dt
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from ntg_cli.main import app
from ntgdsl import loads_mission
from ntgdsl.errors import MissionError, TemporalInconsistency
from ntgdsl.mission import (
    ALLEN_RELATIONS,
    ROBOT_CLASSES,
    Activity,
    CostWeights,
    Formation,
    Mission,
    MissionHeader,
    Relation,
    Robot,
    SolverSettings,
    SplineSettings,
    Target,
    Zone,
    mission_from_dict,
)
from ntgdsl.temporal.network import check_temporal

PAPER_PATH = Path(__file__).resolve().parents[2] / "missions" / "lian_murray_2003.toml"
PAPER: dict[str, Any] = tomllib.loads(PAPER_PATH.read_text(encoding="utf-8"))

_MODELS = (
    Mission,
    MissionHeader,
    SplineSettings,
    CostWeights,
    SolverSettings,
    Target,
    Zone,
    Robot,
    *ROBOT_CLASSES.values(),
    Activity,
    Relation,
    Formation,
)
SCHEMA_KEYS = sorted({k for m in _MODELS for k in m.model_fields} - {"source", "text"})
"""Every key of the mission format, so that random keys also land on real ones at every level."""


def _strings(obj: Any) -> set[str]:
    if isinstance(obj, str):
        return {obj}
    if isinstance(obj, dict):
        return set().union(*(_strings(v) for v in obj.values())) if obj else set()
    if isinstance(obj, list):
        return set().union(*(_strings(v) for v in obj)) if obj else set()
    return set()


WORDS = sorted(
    _strings(PAPER)
    | set(ALLEN_RELATIONS)
    | {"double_integrator", "unicycle", "transit", "action", "both", "uav1.look_a", "uav3.patrol_e", "", " "}
)
"""Names, references and choices of the paper mission and the format: values that get past the type checks."""

keys = st.one_of(st.sampled_from(SCHEMA_KEYS), st.text(max_size=8))
scalars = st.one_of(
    st.sampled_from(WORDS),
    st.text(max_size=10),
    st.integers(-(2**63), 2**63 - 1),  # TOML's 64-bit integers
    st.floats(),  # nan, inf, -0.0, subnormals
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, -1e300, 1.7976931348623157e308, math.inf, math.nan]),
    st.booleans(),
    st.datetimes(timezones=st.sampled_from([None, dt.UTC, dt.timezone(dt.timedelta(hours=-5))])),
    st.dates(),
    st.times(),  # TOML local times carry no offset
)
toml_values = st.recursive(
    scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=4), max_leaves=10
)
"""Any value a TOML document can hold: strings, integers, floats, booleans, date-times, arrays, tables."""


def _node(doc: Any, path: tuple) -> Any:
    """The value at ``path`` in ``doc``, or None when the path no longer exists."""
    for part in path:
        try:
            doc = doc[part]
        except (KeyError, IndexError, TypeError):
            return None
    return doc


@st.composite
def _path_into(draw, doc: dict[str, Any], start: tuple = ()) -> tuple:
    """A key path into ``doc`` below ``start``, descending one level at a time with probability 3/4
    (so shallow paths, such as one element of an array of tables, are drawn as often as deep ones)."""
    path, node = start, _node(doc, start)
    while isinstance(node, (dict, list)) and node and draw(st.integers(0, 3)) > 0:
        part = draw(st.sampled_from(list(node) if isinstance(node, dict) else range(len(node))))
        path, node = path + (part,), node[part]
    return path


@st.composite
def mutated_paper(draw) -> dict[str, Any]:
    """The paper mission with 1-4 values replaced, deleted or added at random key paths; each path after
    the first starts, half the time, inside the table of the one before (so that one array of tables
    gets several problems: a bad element and a bad key in a later one broke the loader)."""
    doc = copy.deepcopy(PAPER)
    path: tuple = ()
    for _ in range(draw(st.integers(1, 4))):
        near = path[: draw(st.integers(0, len(path)))] if path and draw(st.booleans()) else ()
        path = draw(_path_into(doc, near if _node(doc, near) is not None else ()))
        node = _node(doc, path)
        op = draw(st.sampled_from(["replace", "delete", "add"]))
        if op == "add" or not path:
            if isinstance(node, dict):
                node[draw(keys)] = draw(toml_values)
            elif isinstance(node, list):
                node.insert(draw(st.integers(0, len(node))), draw(toml_values))
            continue
        parent = _node(doc, path[:-1])
        if op == "delete":
            del parent[path[-1]]
        else:
            parent[path[-1]] = draw(toml_values)
    return doc


random_documents = st.dictionaries(keys, toml_values, max_size=6)
"""Whole documents of random tables and values (mostly rejected early; some keys are real)."""


def _load_or_reject(doc: dict[str, Any]) -> Mission | None:
    """mission_from_dict gives a valid Mission (whose timing check also ends in a result or the
    project's error) or a MissionError with at least one problem; anything else fails the test."""
    try:
        mission = mission_from_dict(doc, source="fuzz.toml")
    except MissionError as e:
        assert e.problems and all(p.message for p in e.problems), "a MissionError lists its problems"
        return None
    assert isinstance(mission, Mission)
    try:
        check_temporal(mission)
    except TemporalInconsistency:
        pass
    return mission


_ROBOT2 = copy.deepcopy(PAPER["robots"][1])


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=mutated_paper())
@example(doc={**PAPER, "robots": [-0.0, _ROBOT2]})
@example(doc={**PAPER, "robots": [-0.0, {**_ROBOT2, "colour": "red"}]})  # was KeyError: 'robots'
@example(doc={**PAPER, "targets": ["a", *PAPER["targets"][1:]]})
@example(doc={**PAPER, "robots": [{**PAPER["robots"][0], "activities": [1, {"name": 2}]}, _ROBOT2]})
def test_mutated_paper_mission_loads_or_is_rejected(doc: dict[str, Any]) -> None:
    """The paper mission with any values at any key paths loads or raises MissionError, never anything else."""
    _load_or_reject(doc)


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(doc=random_documents)
def test_random_document_loads_or_is_rejected(doc: dict[str, Any]) -> None:
    """A random document of TOML values is rejected with a MissionError (or, by chance, loads)."""
    _load_or_reject(doc)


@pytest.mark.slow
@settings(max_examples=100, deadline=None)
@given(doc=mutated_paper())
def test_mutated_paper_mission_as_toml_text(doc: dict[str, Any], to_toml) -> None:
    """The same through the TOML text: loads_mission gives a Mission or a MissionError."""
    text = to_toml(doc)
    try:
        assert isinstance(loads_mission(text, source="fuzz.toml"), Mission)
    except MissionError as e:
        assert e.problems


def test_cli_reports_a_non_table_in_an_array_of_tables(tmp_path: Path, to_toml) -> None:
    """`ntg check` and `ntg solve` on robots = [-0.0, {...}] exit 2 naming file and key path, no traceback."""
    doc = {**PAPER, "robots": [-0.0, {**_ROBOT2, "colour": "red"}]}
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(doc), encoding="utf-8")
    runner = CliRunner()
    for cmd in (["check", str(path)], ["solve", "--no-log", str(path)]):
        r = runner.invoke(app, cmd)
        assert r.exit_code == 2, (cmd, r.output)
        assert isinstance(r.exception, SystemExit), r.exception
        assert "Traceback" not in r.output
        assert f"{path}: robots[0]: expected a table, got -0.0" in r.stderr
        assert f"{path}: robots[1].colour: unknown key 'colour'" in r.stderr
        assert r.stdout == ""
