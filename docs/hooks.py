"""MkDocs hook: the mission language's reference tables, generated from the schema's pydantic models when the site
is built (so the page cannot drift from the code). A page asks for them with the line ``<!-- mission-reference -->``."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from ntgdsl.mission import schema
from ntgdsl.mission.relations import Relation
from ntgdsl.mission.settings import CostWeights, SolverSettings, SplineSettings
from ntgdsl.mission.zones import PolygonZone, Zone

MARKER = "<!-- mission-reference -->"

TABLES: list[tuple[str, type[BaseModel]]] = [
    ("[mission]", schema.MissionHeader),
    ("[spline]", SplineSettings),
    ("[cost]", CostWeights),
    ("[solver]", SolverSettings),
    ("[[targets]]", schema.Target),
    ("[[zones]] (a disc)", Zone),
    ("[[zones]] (a polygon)", PolygonZone),
    ("[[robots]] (every model)", schema.Robot),
    *[(f'[[robots]] dynamics = "{name}"', cls) for name, cls in schema.ROBOT_CLASSES.items()],
    ("[[robots.activities]]", schema.Activity),
    ("[[relations]]", Relation),
    ("[[formations]]", schema.Formation),
]


def _type(annotation: Any) -> str:
    text = getattr(annotation, "__name__", None) or str(annotation)
    return text.replace("typing.", "").replace("ntgdsl.mission.", "").replace("|", "\\|")


def _bounds(field: Any) -> str:
    out = []
    for m in field.metadata:
        for key, sign in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="), ("min_length", "length >=")):
            if getattr(m, key, None) is not None:
                out.append(f"{sign} {getattr(m, key)}")
    return ", ".join(out)


def _default(field: Any) -> str:
    if field.is_required():
        return "required"
    if field.default is PydanticUndefined or field.default_factory is not None:
        return "empty"
    return f"`{field.default!r}`"


def table(cls: type[BaseModel], inherited: set[str]) -> str:
    """The keys of one TOML table: key, type, default, bounds, meaning (with its unit)."""
    rows = ["| key | type | default | bounds | meaning |", "|---|---|---|---|---|"]
    for name, field in cls.model_fields.items():
        if name in inherited or field.exclude:
            continue
        # brackets escaped: "[x, y] [m]" would read as a reference link to "m"
        desc = (field.description or "").replace("|", "\\|").replace("\n", " ").replace("[", "\\[")
        rows.append(f"| `{name}` | {_type(field.annotation)} | {_default(field)} | {_bounds(field)} | {desc} |")
    return "\n".join(rows)


def reference() -> str:
    """Every table of the mission file, as Markdown."""
    parts = []
    base = set(schema.Robot.model_fields)
    for title, cls in TABLES:
        inherited = base if cls is not schema.Robot and issubclass(cls, schema.Robot) else set()
        if cls is schema.Robot:
            inherited = set()
        parts.append(f"### `{title}`\n\n{(cls.__doc__ or '').strip().splitlines()[0]}\n\n{table(cls, inherited)}\n")
    return "\n".join(parts)


def on_page_markdown(markdown: str, **_: Any) -> str:
    """Replace the marker line with the generated tables."""
    return markdown.replace(MARKER, reference()) if MARKER in markdown else markdown
