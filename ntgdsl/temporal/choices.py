"""What the branch and bound chose and explored: :class:`Choice`, :class:`SearchNode`, :class:`Search`.

A mission with disjunctive relations (``relation = ["before", "after"]``) is planned for one *choice*
of one basic relation per such statement (:mod:`ntgdsl.solution.branch_and_bound`); these records travel with
the :class:`~ntgdsl.solution.solution.Solution` into ``ntg solve --json``, the MCAP log and the pictures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, StrEnum
from typing import Any

from ntgdsl.mission import Mission, Relation
from ntgdsl.temporal.network import relation_excess


@dataclass(frozen=True)
class Choice:
    """The basic relation chosen for one disjunctive ``[[relations]]`` statement.

    Attributes
    ----------
    index
        The statement's position in ``[[relations]]``.
    first, second
        Its activities (``robot.activity``).
    relation
        The chosen basic relation.
    allowed
        The relations the statement lists, as written.
    """

    index: int
    first: str
    second: str
    relation: str
    allowed: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``"choices"`` of ``ntg solve --json``)."""
        return {
            "first": self.first,
            "second": self.second,
            "relation": self.relation,
            "allowed": list(self.allowed),
            "index": self.index,
        }


def resolved_relations(mission: Mission, decided: dict[int, str], keep_undecided: bool = True) -> list[Relation]:
    """The mission's ``[[relations]]`` with some disjunctive statements decided (index -> basic relation).

    Undecided disjunctive statements are kept as written, or left out (``keep_undecided=False``: the
    relaxation of every choice that extends ``decided``).
    """
    out = []
    for k, rel in enumerate(mission.relations):
        if k in decided:
            out.append(rel.resolved(decided[k]))
        elif keep_undecided or not rel.disjunctive:
            out.append(rel)
    return out


def resolved_mission(mission: Mission, decided: dict[int, str], keep_undecided: bool = False) -> Mission:
    """The mission with some disjunctive statements decided and (by default) the others left out."""
    return mission.model_copy(update={"relations": resolved_relations(mission, decided, keep_undecided)})


def carried_choices(
    choices: tuple[Choice, ...], mission: Mission, schedule: dict[str, tuple[float, float]], margin: float
) -> tuple[Choice, ...]:
    """A plan's choices for ``mission``'s disjunctive statements (a re-solve's mission: some may be gone).

    Each statement keeps the relation the plan chose for it (matched by its activities and allowed
    relations, not by position: a removed robot's statements drop out of the list). A statement the plan
    had not decided gets the allowed relation its schedule breaks least (``schedule``: ``robot.activity``
    -> (start, end) [s]; ``margin`` [s]: the mission's temporal margin).
    """
    chosen = {(c.first, c.second, c.allowed): c.relation for c in choices}
    out = []
    for k, rel in enumerate(mission.relations):
        if not rel.disjunctive:
            continue
        relation = chosen.get((rel.first, rel.second, rel.alternatives))
        if relation is None:
            x, y = schedule[rel.first], schedule[rel.second]
            relation = min(rel.alternatives, key=lambda r: relation_excess(r, x, y, margin, rel.min_gap))
        out.append(Choice(k, rel.first, rel.second, relation, rel.alternatives))
    return tuple(out)


class Outcome(Enum):
    """What happened at a search node (values are the JSON spellings)."""

    RELAXED = "relaxed"
    LEAF = "leaf"
    PRUNED = "pruned"
    INCONSISTENT = "inconsistent"
    IMPOSSIBLE = "impossible"
    FAILED = "failed"

    @property
    def message(self) -> str:
        """Human sentence."""
        return {
            "relaxed": "its relaxation was solved; its children follow, unless its bound closed it",
            "leaf": "a choice, solved",
            "pruned": "its relaxation costs no less than the best choice found",
            "inconsistent": "rejected before any SQP: its timing cannot hold",
            "impossible": "rejected: a load-time check, or its relaxation, shows it cannot hold",
            "failed": "the SQP did not converge",
        }[self.value]


@dataclass(frozen=True)
class SearchNode:
    """One node of the search: some disjunctive statements decided, and what became of it.

    Attributes
    ----------
    index, parent, depth
        Its number (in the order explored), its parent's (None at the root), decided statements.
    decided
        (statement index, relation) of every decided statement.
    outcome
        See :class:`Outcome`.
    bound
        Cost of its relaxation (the convex relaxation with the undecided statements left out), when solved.
    cost
        Cost of the choice's own plan (leaves), when solved.
    iterations
        SQP iterations at this node (relaxation and choice).
    time
        Wall time at this node [s].
    detail
        Why it was rejected or pruned, or how its SQP ended.
    incumbent
        Whether its plan became the best choice found so far.
    """

    index: int
    parent: int | None
    depth: int
    decided: tuple[tuple[int, str], ...]
    outcome: Outcome
    bound: float | None = None
    cost: float | None = None
    iterations: int = 0
    time: float = 0.0
    detail: str = ""
    incumbent: bool = False

    def to_dict(self, mission: Mission | None = None) -> dict[str, Any]:
        """The JSON form; with the mission, decided statements are also written out."""
        d: dict[str, Any] = {
            "index": self.index,
            "depth": self.depth,
            "decided": [{"index": k, "relation": r} for k, r in self.decided],
            "outcome": self.outcome.value,
            "iterations": self.iterations,
            "time": self.time,
            "detail": self.detail,
            "incumbent": self.incumbent,
        }
        for key in ("parent", "bound", "cost"):  # left out when unknown (JSON Schema: one type per field)
            if getattr(self, key) is not None:
                d[key] = getattr(self, key)
        if mission is not None:
            d["statements"] = [mission.relations[k].resolved(r).statement for k, r in self.decided]
        return d


class StopReason(StrEnum):
    """What stopped a branch and bound before it ran to the end (values are the JSON spellings)."""

    MAX_BRANCHES = "max_branches"
    TIME_LIMIT = "time_limit"


@dataclass
class Search:
    """The branch and bound over the choices of a mission, as explored.

    Attributes
    ----------
    nodes
        Every node, in the order explored.
    stopped
        None when the search ran to the end, else what stopped it (:class:`StopReason`).
    solves
        Problems handed to the SQP (relaxations and choices).
    convex
        Whether the mission is convex (then a node's relaxation is the mission with its undecided
        statements left out, and a leaf's relaxation is the choice's plan).
    bounds_exact
        Whether every relaxation solved was convex (so its optimum is a true lower bound).
    """

    nodes: list[SearchNode] = field(default_factory=list)
    stopped: StopReason | None = None
    solves: int = 0
    convex: bool = False
    bounds_exact: bool = True

    def count(self, outcome: Outcome) -> int:
        """Nodes with this outcome."""
        return sum(n.outcome is outcome for n in self.nodes)

    @property
    def proven(self) -> bool:
        """Whether optimality among the choices is proven: the search ran to the end with exact bounds.

        Every choice was then solved, rejected as impossible, or pruned by a lower bound (the global
        optimum of a convex relaxation) that no plan of a choice in its subtree can beat.
        """
        return not self.stopped and self.bounds_exact

    def to_dict(self, mission: Mission | None = None) -> dict[str, Any]:
        """The JSON form (``"branches"`` of ``ntg solve --json``)."""
        return {
            "explored": len(self.nodes),
            "solves": self.solves,
            "inconsistent": self.count(Outcome.INCONSISTENT) + self.count(Outcome.IMPOSSIBLE),
            "pruned": self.count(Outcome.PRUNED),
            "proven": self.proven,
            "stopped": self.stopped.value if self.stopped is not None else "",
            "nodes": [n.to_dict(mission) for n in self.nodes],
        }
