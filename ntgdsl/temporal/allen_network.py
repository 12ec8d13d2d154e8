"""A mission's activities as a qualitative network, tightened by Allen's path consistency (`ntg check`).

The nodes are the activities (action intervals). Three kinds of statement (*atoms*) constrain pairs:

* **statement**: every ``[[relations]]`` entry, a basic relation or a list of them;
* **order**: a robot's own activities run in list order, each before the next (a transit lies between);
* **timing**: what the timing network fixes. From the minimal network of every difference constraint
  (durations, windows, travel times, the basic relations, formations; :mod:`ntgdsl.temporal.network`), each
  endpoint difference t_b - t_a of two activities lies in [-d(b, a), d(a, b)]. A basic relation whose
  endpoint order needs a difference outside that range is impossible (the planner's ``a < b`` means
  ``t_b - t_a >= temporal_margin``); so, e.g., ``latest_end = 10`` on one activity and
  ``earliest_start = 20`` on another leave only ``before`` between them.

:func:`allen_network` runs path consistency (:class:`ntgdsl.temporal.allen.QualitativeNetwork`) over all atoms.
An empty set is a :class:`~ntgdsl.errors.TemporalInconsistency` naming a minimal chain of statements
(each atom of the conflict is dropped in turn, latest first, while the rest still conflict; a timing atom
is named by the statements on its shortest paths in the timing network).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import pairwise
from typing import Literal, NamedTuple

import numpy as np

from ntgdsl.errors import TemporalInconsistency
from ntgdsl.mission import Mission, Relation
from ntgdsl.temporal import allen
from ntgdsl.temporal.choices import resolved_mission
from ntgdsl.temporal.network import Edge, TemporalNetwork, check_temporal, statement_paths

log = logging.getLogger(__name__)

AtomKind = Literal["statement", "order", "timing"]
_TOL = 1e-9


@dataclass(frozen=True)
class Atom:
    """One statement about one pair of activities: X_i r X_j for r in ``mask``.

    ``bounds`` (timing atoms): the (u, v) time points whose distance d(u, v) in the timing network
    excludes the relations outside ``mask``.
    """

    kind: AtomKind
    label: str
    i: int
    j: int
    mask: int
    bounds: tuple[tuple[int, int], ...] = ()


@dataclass(frozen=True)
class TightenedStatement:
    """A ``[[relations]]`` entry before and after path consistency."""

    index: int
    relation: Relation
    written: tuple[str, ...]
    tightened: tuple[str, ...]

    @property
    def narrowed(self) -> bool:
        """Whether path consistency removed a relation the statement allowed."""
        return len(self.tightened) < len(self.written)


class _Limit(Exception):
    """The search of :meth:`AllenNetwork.consistent_choice` reached its limit."""


class ChoiceCheck(NamedTuple):
    """:meth:`AllenNetwork.with_choices`: the remaining relations of every disjunctive statement, or None and
    the statements that cannot all hold."""

    domains: dict[int, tuple[str, ...]] | None
    conflict: list[str]


@dataclass
class AllenNetwork:
    """The qualitative network of a mission after path consistency.

    Attributes
    ----------
    activities
        ``robot.activity`` of every node, in mission order.
    atoms
        Every atom, statements first (in file order), then the robots' orders, then the timing atoms.
    network
        The sets after path consistency (atoms tracked).
    statements
        Each ``[[relations]]`` entry with its tightened set.
    temporal
        The timing network the timing atoms come from (disjunctive statements left out).
    """

    mission: Mission
    activities: tuple[str, ...]
    atoms: list[Atom]
    network: allen.QualitativeNetwork
    statements: tuple[TightenedStatement, ...]
    temporal: TemporalNetwork

    @property
    def disjunctive(self) -> tuple[TightenedStatement, ...]:
        """The statements written as a list of two or more relations."""
        return tuple(s for s in self.statements if s.relation.disjunctive)

    def with_choices(self, decided: dict[int, str]) -> ChoiceCheck:
        """Path consistency with some disjunctive statements decided (statement index -> basic relation).

        Returns every disjunctive statement's remaining relations (a decided one: its choice), or, when a
        set becomes empty, a minimal list of statements (the decided ones among them) that cannot all hold.
        """
        qn = self.network.copy(justify=True)
        index = {a: k for k, a in enumerate(self.activities)}
        extra = []
        conflict = None
        for k, r in decided.items():
            rel = self.statements[k].relation
            atom = Atom("statement", rel.resolved(r).statement, index[rel.first], index[rel.second], allen.BIT[r])
            extra.append(atom)
            if not qn.constrain(atom.i, atom.j, atom.mask, len(self.atoms) + len(extra) - 1):
                conflict = allen.Conflict(atom.i, atom.j, qn.reasons(atom.i, atom.j))
                break
        conflict = conflict or qn.propagate()
        if conflict is not None:
            atoms = self.atoms + extra
            return ChoiceCheck(None, _explain(atoms, self.temporal, _minimal(atoms, conflict.atom_ids(), qn.n)))
        out = {}
        for s in self.disjunctive:
            m = qn.R[index[s.relation.first]][index[s.relation.second]]
            out[s.index] = tuple(r for r in s.written if m & allen.BIT[r])
        return ChoiceCheck(out, [])

    def consistent_choice(self, limit: int = 10_000) -> dict[int, str] | None:
        """A choice of one relation per disjunctive statement whose timing network is consistent.

        Depth first over the statements, path consistency after each decision, the timing network at
        each full choice (no SQP). Returns None when ``limit`` networks were tried without an answer.

        Raises
        ------
        TemporalInconsistency
            No choice is consistent; the message names the statements of every rejection.
        """
        reasons: list[str] = []
        tried = 0

        def dive(decided: dict[int, str]) -> dict[int, str] | None:
            nonlocal tried
            tried += 1
            check = self.with_choices(decided)
            if check.domains is None:
                reasons.extend(check.conflict)
                return None
            decided = {**decided, **{k: v[0] for k, v in check.domains.items() if len(v) == 1}}
            open_ = [k for k in check.domains if k not in decided]
            if not open_:
                try:
                    check_temporal(resolved_mission(self.mission, decided))
                except TemporalInconsistency as e:
                    reasons.extend(e.cycle)
                    return None
                return decided
            for r in check.domains[open_[0]]:
                if tried >= limit:
                    raise _Limit
                found = dive({**decided, open_[0]: r})
                if found is not None:
                    return found
            return None

        try:
            found = dive({})
        except _Limit:
            return None
        if found is None:
            labels = list(dict.fromkeys(reasons))
            raise TemporalInconsistency(self.mission.source, labels, statement_paths(self.mission, labels))
        return found

    def explain(self, atom_ids: list[int]) -> list[str]:
        """The mission statements of some atoms, in atom order (timing atoms by their shortest paths)."""
        return _explain(self.atoms, self.temporal, atom_ids)


def allen_network(mission: Mission, temporal: TemporalNetwork | None = None) -> AllenNetwork:
    """Build the mission's qualitative network and tighten it by path consistency.

    Parameters
    ----------
    mission
        A validated mission.
    temporal
        Its timing network (:func:`ntgdsl.temporal.network.check_temporal`, computed when not given).

    Raises
    ------
    TemporalInconsistency
        The timing network has a negative cycle, or path consistency empties a set: the message names
        the statements that together cannot hold.
    """
    temporal = temporal or check_temporal(mission)
    activities = tuple(f"{r.name}.{a.name}" for r in mission.robots for a in r.activities)
    atoms = _atoms(mission, temporal, activities)
    qn = allen.QualitativeNetwork(len(activities))
    conflict = None
    for k, a in enumerate(atoms):
        if not qn.constrain(a.i, a.j, a.mask, k):
            conflict = allen.Conflict(a.i, a.j, qn.reasons(a.i, a.j))
            break
    conflict = conflict or qn.propagate()
    if conflict is not None:
        labels = _explain(atoms, temporal, _minimal(atoms, conflict.atom_ids(), len(activities)))
        log.info(
            "path consistency of %s: empty relation between %s and %s: %s",
            mission.source,
            activities[conflict.i],
            activities[conflict.j],
            labels,
        )
        raise TemporalInconsistency(mission.source, labels, statement_paths(mission, labels))
    index = {a: k for k, a in enumerate(activities)}
    statements = []
    for k, rel in enumerate(mission.relations):
        m = qn.R[index[rel.first]][index[rel.second]]
        statements.append(
            TightenedStatement(k, rel, rel.alternatives, tuple(r for r in rel.alternatives if m & allen.BIT[r]))
        )
    log.debug(
        "path consistency of %s: %d activities, %d atoms, %d statements narrowed",
        mission.source,
        len(activities),
        len(atoms),
        sum(s.narrowed for s in statements),
    )
    return AllenNetwork(mission, activities, atoms, qn, tuple(statements), temporal)


def _atoms(mission: Mission, temporal: TemporalNetwork, activities: tuple[str, ...]) -> list[Atom]:
    index = {a: k for k, a in enumerate(activities)}
    atoms = [
        Atom("statement", rel.statement, index[rel.first], index[rel.second], allen.mask(rel.alternatives))
        for rel in mission.relations
    ]
    for r in mission.robots:
        for a, b in pairwise(r.activities):
            atoms.append(
                Atom(
                    "order",
                    f"{r.name}.{a.name} before {r.name}.{b.name} ({r.name}'s activities run in list order)",
                    index[f"{r.name}.{a.name}"],
                    index[f"{r.name}.{b.name}"],
                    allen.BIT["before"],
                )
            )
    tl, D = temporal.timeline, temporal.distance
    margin = mission.mission.temporal_margin
    ends = []
    for name in activities:
        robot, _, act = name.partition(".")
        s = tl.action(robot, act)
        ends.append((s.start_node, s.end_node))
    for i in range(len(activities)):
        for j in range(i + 1, len(activities)):
            m, bounds = _timing_mask(D, ends[i], ends[j], margin)
            if m != allen.ALL:
                atoms.append(Atom("timing", f"timing of {activities[i]} and {activities[j]}", i, j, m, bounds))
    return atoms


def _timing_mask(
    D: np.ndarray, x: tuple[int, int], y: tuple[int, int], margin: float
) -> tuple[int, tuple[tuple[int, int], ...]]:
    """The relations X r Y the minimal network allows, and the distances that exclude the others.

    For each endpoint pair (a of X, b of Y), in :data:`ntgdsl.temporal.allen.SIGN_PATTERNS` order, the signs of
    a - b that d(a, b) (largest t_b - t_a) and d(b, a) (largest t_a - t_b) leave possible.
    """
    allowed: list[set[int]] = []
    bounds: list[tuple[int, int]] = []
    for a, b in ((x[0], y[0]), (x[0], y[1]), (x[1], y[0]), (x[1], y[1])):
        hi, lo = D[a, b], -D[b, a]  # t_b - t_a in [lo, hi]
        signs = {
            s
            for s, possible in (
                (-1, hi >= margin - _TOL),  # a < b: t_b - t_a >= margin
                (0, lo <= _TOL and hi >= -_TOL),
                (1, lo <= -margin + _TOL),
            )
            if possible
        }  # a > b
        why = ([(a, b)] if -1 not in signs else []) + ([(b, a)] if 1 not in signs else [])
        if 0 not in signs:
            why.append((a, b) if hi < -_TOL else (b, a))
        bounds += [w for w in why if w not in bounds]
        allowed.append(signs)
    m = 0
    for name, pattern in allen.SIGN_PATTERNS.items():
        if all(s in ok for s, ok in zip(pattern, allowed, strict=True)):
            m |= allen.BIT[name]
    return m, tuple(bounds)


def _minimal(atoms: list[Atom], ids: list[int], n: int) -> list[int]:
    """An irreducible subset of conflicting atoms: each dropped in turn (latest first) if the rest conflict."""
    keep = list(ids)
    for k in sorted(ids, reverse=True):
        trial = [a for a in keep if a != k]
        if _conflicts([atoms[a] for a in trial], n):
            keep = trial
    return keep


def _conflicts(atoms: list[Atom], n: int) -> bool:
    qn = allen.QualitativeNetwork(n, justify=False)
    for a in atoms:
        if not qn.constrain(a.i, a.j, a.mask):
            return True
    return qn.propagate() is not None


def _explain(atoms: list[Atom], temporal: TemporalNetwork, atom_ids: list[int]) -> list[str]:
    labels: list[str] = []
    for k in atom_ids:
        a = atoms[k]
        for label in [a.label] if a.kind != "timing" else _bound_labels(temporal, a.bounds):
            if label not in labels:
                labels.append(label)
    return labels


def _bound_labels(temporal: TemporalNetwork, bounds: tuple[tuple[int, int], ...]) -> list[str]:
    """The statements on a shortest path u -> v of the timing network, for each bound (u, v)."""
    out: list[str] = []
    adjacency: dict[int, list[Edge]] = {}
    for e in temporal.edges:
        adjacency.setdefault(e.u, []).append(e)
    D = temporal.distance
    for u, v in bounds:
        for label in _path(adjacency, D, u, v):
            if label not in out:
                out.append(label)
    return out


def _path(adjacency: dict[int, list[Edge]], D: np.ndarray, u: int, v: int) -> list[str]:
    """Labels of a shortest path u -> v: a walk along tight edges (w + d(head, v) = d(tail, v)), depth first."""
    stack: list[tuple[int, Iterator[Edge], str | None]] = [(u, iter(adjacency.get(u, [])), None)]
    seen = {u}
    labels: list[str | None] = []
    while stack:
        node, edges, label = stack[-1]
        if node == v:
            return [lb for lb in labels if lb is not None]
        for e in edges:
            if e.v not in seen and e.w + D[e.v, v] <= D[node, v] + 1e-7:
                seen.add(e.v)
                stack.append((e.v, iter(adjacency.get(e.v, [])), e.label))
                labels.append(e.label)
                break
        else:
            stack.pop()
            if labels:
                labels.pop()
    return []
