"""Allen relations in a mission: the thirteen basic relations' names and the ``[[relations]]`` table.

A ``relation`` value is one basic relation (``"before"``) or a disjunction of several
(``["before", "after"]``: one of them holds, the planner chooses which). Its names are checked
here, as pydantic validates the table; :mod:`ntgdsl.mission.loading` turns a bad value's error
(:data:`RELATION_ERROR`) into a problem with its TOML key path.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, get_args

from pydantic import BeforeValidator, Field, WithJsonSchema
from pydantic_core import PydanticCustomError

from ntgdsl.mission.base import Table as _Model

RelationName = Literal[
    "before",
    "after",
    "meets",
    "met_by",
    "overlaps",
    "overlapped_by",
    "starts",
    "started_by",
    "during",
    "contains",
    "finishes",
    "finished_by",
    "equals",
]
"""A basic relation's name, as spelled in mission files."""
ALLEN_RELATIONS: tuple[str, ...] = get_args(RelationName)
"""Allen's thirteen interval relations, as spelled in mission files."""


RELATION_ERROR = "relation_set"
"""pydantic error type of a bad ``relation`` value; its context holds the ``message`` and, for a bad member
of a list, its ``index`` (:mod:`ntgdsl.mission.loading` makes the key path ``relation[index]``)."""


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
        {
            "type": "array",
            "items": {"type": "string", "enum": list(ALLEN_RELATIONS)},
            "minItems": 1,
            "uniqueItems": True,
        },
    ],
    "title": "Relation",
    "description": "One of Allen's 13 basic relations, or a list of them (the statement holds if one of them does; "
    "`ntg solve` picks the best by branch and bound).",
}

RelationSet = Annotated[
    RelationName | tuple[RelationName, ...], BeforeValidator(_relation_set), WithJsonSchema(_RELATION_JSON_SCHEMA)
]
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
    min_gap: float | None = Field(
        default=None, description="before/after (members) only: least gap between the two [s]."
    )
    max_gap: float | None = Field(
        default=None, description="before/after (members) only: largest gap between the two [s]."
    )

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
        return self.model_copy(
            update={
                "relation": relation,
                "min_gap": self.min_gap if gaps else None,
                "max_gap": self.max_gap if gaps else None,
            }
        )
