"""A mission written back as TOML (:meth:`ntgdsl.mission.schema.Mission.to_toml`).

The text holds the keys that were set, in the file the mission came from or in the Python
constructors (pydantic's ``exclude_unset``; a key left out takes its default again on loading),
in the schema's order, so that :func:`ntgdsl.loads_mission` reads back an equal mission. Tables
are ``[mission]``, ``[spline]``, … and arrays of tables ``[[targets]]``, ``[[robots]]``, …;
a robot's activities are an array of inline tables, one per line, after its other keys, as in the
shipped missions. Floats are written with Python's shortest repr that reads back to the same double;
comments of a loaded file are not kept. Nothing here knows the schema: any model of tables and
arrays works.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

from pydantic import BaseModel

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def mission_to_toml(model: BaseModel) -> str:
    """TOML text of a pydantic model whose fields are tables, arrays of tables and TOML values.

    Raises
    ------
    ValueError
        A value TOML cannot hold (a non-finite float, a None inside an array).
    """
    data = model.model_dump(mode="python", exclude_unset=True, exclude_none=True)
    head: list[str] = []
    body: list[str] = []
    for key, value in data.items():
        if isinstance(value, dict):
            body += ["", f"[{_key(key)}]", *_pairs(value, key)]
        elif isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
            for item in value:
                body += ["", f"[[{_key(key)}]]", *_pairs(item, key)]
        else:  # plain values (an empty array) must come before the first table header
            head.append(f"{_key(key)} = {_value(value, key)}")
    text = "\n".join(head + body).lstrip("\n")
    return text + "\n"


def _pairs(table: dict[str, Any], path: str) -> list[str]:
    """``key = value`` lines of one table; arrays of tables (a robot's activities) last, one inline table a line."""
    out, arrays = [], []
    for key, value in table.items():
        where = f"{path}.{key}"
        if isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
            arrays += [f"{_key(key)} = [", *(f"  {_value(x, where)}," for x in value), "]"]
        else:
            out.append(f"{_key(key)} = {_value(value, where)}")
    return out + arrays


def _value(x: Any, where: str) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            raise ValueError(f"{where}: {x!r} is not a finite number (TOML missions take finite numbers only)")
        return repr(x)
    if isinstance(x, str):
        return _string(x)
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_value(e, where) for e in x) + "]"
    if isinstance(x, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(v, f'{where}.{k}')}" for k, v in x.items()) + " }"
    raise ValueError(f"{where}: cannot write {type(x).__name__} {x!r} as TOML")


def _string(text: str) -> str:
    """A TOML basic string: JSON's escapes are TOML's, except that TOML also escapes DEL."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007F")


def _key(key: Any) -> str:
    text = str(key)
    return text if _BARE_KEY.fullmatch(text) else _string(text)
