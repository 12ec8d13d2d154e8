"""Shared fixtures: a small valid mission to mutate, a TOML writer, the paper's mission file.

The factories are session-scoped fixtures returning plain functions (no state), so
hypothesis tests can use them without the function-scoped-fixture health check.
"""

from __future__ import annotations

import copy
import datetime as dt
import json
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings

# no timing assertions: hypothesis' per-example deadline is switched off
settings.register_profile("ntg", deadline=None)
settings.register_profile("thorough", max_examples=1000, deadline=None)
"""``pytest --hypothesis-profile=thorough`` for a longer search than the default 100 examples."""
settings.load_profile("ntg")

TESTS_DIR = Path(__file__).resolve().parent
REPO_DIR = TESTS_DIR.parent

_BASE_MISSION: dict[str, Any] = {
    "mission": {"name": "tiny", "description": "two robots, two targets"},
    "targets": [
        {"name": "t1", "position": [100.0, 0.0], "radius": 5.0},
        {"name": "t2", "position": [0.0, 100.0], "radius": 5.0},
    ],
    "robots": [
        {
            "name": "r1",
            "dynamics": "single_integrator",
            "start": [0.0, 0.0],
            "max_input": [10.0, 10.0],
            "activities": [{"name": "a1", "target": "t1", "min_duration": 1.0}],
        },
        {
            "name": "r2",
            "dynamics": "single_integrator",
            "start": [10.0, 0.0],
            "max_input": [10.0, 10.0],
            "activities": [{"name": "a2", "target": "t2", "min_duration": 1.0}],
        },
    ],
    "relations": [{"first": "r1.a1", "relation": "before", "second": "r2.a2"}],
}
"""r1 at the origin goes to t1 = (100, 0); r2 at (10, 0) goes to t2 = (0, 100); r1.a1 before r2.a2."""

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, (dt.datetime, dt.date, dt.time)):
        return v.isoformat()  # RFC 3339: TOML's offset / local date-time, local date, local time
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are valid TOML basic-string escapes
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def dump_toml(data: dict[str, Any]) -> str:
    """Write nested dicts as TOML: dicts become [tables], lists of dicts [[arrays of tables]]."""
    lines: list[str] = []
    for k, v in data.items():
        if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v)):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{_key(k)}]"] + [f"{_key(kk)} = {_value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for item in v:
                lines += ["", f"[[{_key(k)}]]"] + [f"{_key(kk)} = {_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


def make_mission_dict(**overrides: Any) -> dict[str, Any]:
    """A deep copy of the small valid mission with top-level overrides.

    A dict override is merged into the table of that name (a ``None`` value deletes
    the key); any other override replaces the entry; ``key=None`` deletes a table.
    """
    data = copy.deepcopy(_BASE_MISSION)
    for key, val in overrides.items():
        if val is None:
            data.pop(key, None)
        elif isinstance(val, dict) and isinstance(data.get(key), dict):
            for kk, vv in val.items():
                if vv is None:
                    data[key].pop(kk, None)
                else:
                    data[key][kk] = copy.deepcopy(vv)
        else:
            data[key] = copy.deepcopy(val)
    return data


def make_mission_toml(**overrides: Any) -> str:
    """TOML text of :func:`make_mission_dict`."""
    return dump_toml(make_mission_dict(**overrides))


@pytest.fixture(scope="session")
def mission_dict() -> Callable[..., dict[str, Any]]:
    """Factory: ``mission_dict(**overrides)`` -> dict of a small valid mission (see :func:`make_mission_dict`)."""
    return make_mission_dict


@pytest.fixture(scope="session")
def mission_toml() -> Callable[..., str]:
    """Factory: ``mission_toml(**overrides)`` -> TOML text of a small valid mission."""
    return make_mission_toml


@pytest.fixture(scope="session")
def to_toml() -> Callable[[dict[str, Any]], str]:
    """The TOML writer, for tests that edit a mission dict in depth."""
    return dump_toml


@pytest.fixture(scope="session")
def paper_mission_path() -> Path:
    """Path to missions/lian_murray_2003.toml, independent of the working directory."""
    path = REPO_DIR / "missions" / "lian_murray_2003.toml"
    assert path.is_file(), path
    return path


@pytest.fixture(scope="session")
def dask_cluster():
    """A ``distributed.LocalCluster`` of two single-thread worker processes on 127.0.0.1 (allowed_failures 0:
    a task whose worker dies comes back at once), shared by the tests that need one; skipped without Dask."""
    pytest.importorskip("distributed", reason="dask[distributed] not installed (pip install 'ntg[cluster]')")
    from ntgdsl.batch.dask_ import local_cluster

    cluster = local_cluster(2)
    yield cluster
    cluster.close()
