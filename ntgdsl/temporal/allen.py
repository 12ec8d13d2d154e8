r"""Allen's interval algebra: the 13 basic relations, their composition table, path consistency.

Each basic relation of intervals X = [x-, x+], Y = [y-, y+] is a *sign pattern* of the four endpoint
differences

.. math:: \big(\operatorname{sign}(x^- - y^-),\ \operatorname{sign}(x^- - y^+),\ \operatorname{sign}(x^+ - y^-),
          \ \operatorname{sign}(x^+ - y^+)\big) \in \{-1, 0, 1\}^4

(:data:`SIGN_PATTERNS`; ``before`` is all -1, ``equals`` is (0, -1, 1, 0)). The composition
r1 ∘ r2 is the set of relations r such that some intervals X, Y, Z have X r1 Y, Y r2 Z and X r Z
(Allen 1983, Fig. 4). Only the order of the six endpoints matters, and every order with ties is the
order of six integer ranks in 0..5, so :func:`composition_table` enumerates all of them: the table is
exact by construction, not copied.

A set of basic relations (a disjunction: "X before or after Y") is a 13-bit mask, bit i for
``BASIC[i]``; :data:`ALL` is the universal relation (no information), 0 the empty one (a contradiction).

:class:`QualitativeNetwork` holds one set per ordered pair of nodes (intervals) and runs Allen's
path-consistency algorithm: for every triangle i, j, k it narrows R(i, k) to R(i, k) ∩ R(i, j) ∘ R(j, k)
until nothing changes. Each set carries the *atoms* (numbered statements) that narrowed it, so an empty
set comes with the statements that produced it. Path consistency is sound (it removes only relations no
solution has) but, for the full algebra, not complete: a network it leaves non-empty may still have no
solution (a choice of one relation per pair that holds together).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from itertools import combinations, product

from ntgdsl.mission.relations import ALLEN_RELATIONS

BASIC: tuple[str, ...] = ALLEN_RELATIONS
"""The 13 basic relations, in mask bit order."""
ALL: int = (1 << len(BASIC)) - 1
"""The universal relation: every basic relation possible."""
BIT: dict[str, int] = {name: 1 << i for i, name in enumerate(BASIC)}
"""Mask of each basic relation."""

SIGN_PATTERNS: dict[str, tuple[int, int, int, int]] = {
    #               x-:y-  x-:y+  x+:y-  x+:y+
    "before": (-1, -1, -1, -1),
    "after": (1, 1, 1, 1),
    "meets": (-1, -1, 0, -1),
    "met_by": (1, 0, 1, 1),
    "overlaps": (-1, -1, 1, -1),
    "overlapped_by": (1, -1, 1, 1),
    "starts": (0, -1, 1, -1),
    "started_by": (0, -1, 1, 1),
    "during": (1, -1, 1, -1),
    "contains": (-1, -1, 1, 1),
    "finishes": (1, -1, 1, 0),
    "finished_by": (-1, -1, 1, 0),
    "equals": (0, -1, 1, 0),
}
"""X r Y as the signs of x- - y-, x- - y+, x+ - y-, x+ - y+ (-1: less, 0: equal, 1: greater)."""

_BY_PATTERN = {p: name for name, p in SIGN_PATTERNS.items()}


def _sign(v: float) -> int:
    return (v > 0) - (v < 0)


def relation_of(x: tuple[float, float], y: tuple[float, float]) -> str:
    """The basic relation of intervals x = (start, end), y = (start, end), start < end (textbook reading)."""
    return _BY_PATTERN[(_sign(x[0] - y[0]), _sign(x[0] - y[1]), _sign(x[1] - y[0]), _sign(x[1] - y[1]))]


def mask(names: Iterable[str]) -> int:
    """The mask of a set of basic relation names."""
    out = 0
    for name in names:
        out |= BIT[name]
    return out


def names(m: int) -> tuple[str, ...]:
    """The basic relations of a mask, in :data:`BASIC` order."""
    return tuple(name for i, name in enumerate(BASIC) if m >> i & 1)


def text(m: int) -> str:
    """``before``, ``{before, after}``, or ``{}`` for the empty relation."""
    ns = names(m)
    return ns[0] if len(ns) == 1 else "{" + ", ".join(ns) + "}"


def _converse_name(name: str) -> str:
    a, b, c, d = SIGN_PATTERNS[name]
    return _BY_PATTERN[(-a, -c, -b, -d)]  # y- : x-, y- : x+, y+ : x-, y+ : x+


_CONVERSE_BIT = tuple(BIT[_converse_name(name)] for name in BASIC)


def converse(m: int) -> int:
    """The converse set: Y r' X for every X r Y in ``m``."""
    out = 0
    for i in range(len(BASIC)):
        if m >> i & 1:
            out |= _CONVERSE_BIT[i]
    return out


@cache
def composition_table() -> tuple[tuple[int, ...], ...]:
    """``table[i][j]``: the mask of ``BASIC[i] ∘ BASIC[j]``, from every order of six endpoints.

    X r1 Y and Y r2 Z admit X r Z iff some ranks x- < x+, y- < y+, z- < z+ in 0..5 realize all three
    (six points take at most six distinct values, so ranks 0..5 give every order with ties).
    """
    table = [[0] * len(BASIC) for _ in BASIC]
    index = {name: i for i, name in enumerate(BASIC)}
    spans = list(combinations(range(6), 2))
    for x, y, z in product(spans, repeat=3):
        table[index[relation_of(x, y)]][index[relation_of(y, z)]] |= BIT[relation_of(x, z)]
    return tuple(tuple(row) for row in table)


_COMPOSE_CACHE: dict[int, int] = {}


def compose(a: int, b: int) -> int:
    """The composition of two sets: the union of ``r1 ∘ r2`` over r1 in ``a``, r2 in ``b``."""
    key = a << len(BASIC) | b
    got = _COMPOSE_CACHE.get(key)
    if got is None:
        table = composition_table()
        got = 0
        for i in range(len(BASIC)):
            if a >> i & 1:
                row = table[i]
                for j in range(len(BASIC)):
                    if b >> j & 1:
                        got |= row[j]
                        if got == ALL:
                            break
        _COMPOSE_CACHE[key] = got
    return got


@dataclass(frozen=True)
class Conflict:
    """An empty set found by path consistency: the pair (i, j) and the atoms (a bit per atom id) behind it."""

    i: int
    j: int
    atoms: int

    def atom_ids(self) -> list[int]:
        """The ids of the atoms, increasing."""
        return [k for k in range(self.atoms.bit_length()) if self.atoms >> k & 1]


class QualitativeNetwork:
    """One set of basic relations per ordered pair of ``n`` intervals, with the atoms behind each.

    ``R[i][j]`` is the mask of X_i r X_j; ``R[j][i]`` is always its converse. ``why[i][j]`` is a bit mask
    of atom ids (statements) whose sets narrowed ``R[i][j]``.

    Parameters
    ----------
    n
        Number of intervals.
    justify
        Whether to track the atoms (off: faster, for the many small propagations of a search).
    """

    def __init__(self, n: int, justify: bool = True) -> None:
        self.n = n
        self.R = [[ALL] * n for _ in range(n)]
        for i in range(n):
            self.R[i][i] = BIT["equals"]
        self.why: list[list[int]] | None = [[0] * n for _ in range(n)] if justify else None
        self._pending: set[tuple[int, int]] = set()

    def copy(self, justify: bool = False) -> QualitativeNetwork:
        """A copy of the sets (and of the atoms when ``justify`` and they are tracked)."""
        out = QualitativeNetwork.__new__(QualitativeNetwork)
        out.n = self.n
        out.R = [row[:] for row in self.R]
        out.why = [row[:] for row in self.why] if justify and self.why is not None else None
        out._pending = set(self._pending)
        return out

    def reasons(self, i: int, j: int) -> int:
        """The bit mask of the atoms that narrowed X_i r X_j (a network that tracks them: ``justify``)."""
        if self.why is None:
            raise ValueError("this network does not track atoms (built without justify)")
        return self.why[i][j]

    def constrain(self, i: int, j: int, m: int, atom: int | None = None) -> bool:
        """Narrow X_i r X_j to ``m`` (intersect); ``atom`` is the id of the statement that says so.

        Returns whether the set is still non-empty (propagation is left to :meth:`propagate`).
        """
        new = self.R[i][j] & m
        if self.why is not None and atom is not None and new != self.R[i][j]:
            self.why[i][j] |= 1 << atom
            self.why[j][i] = self.why[i][j]
        if new != self.R[i][j]:
            self._set(i, j, new)
        return new != 0

    def _set(self, i: int, j: int, new: int) -> None:
        self.R[i][j] = new
        self.R[j][i] = converse(new)
        self._pending.add((i, j) if i < j else (j, i))

    def propagate(self) -> Conflict | None:
        """Allen's path consistency from the pairs changed since the last call; the first empty set, or None.

        For each changed pair (i, j) and every k: R(i, k) ∩= R(i, j) ∘ R(j, k) and R(k, j) ∩= R(k, i) ∘ R(i, j)
        (with the converses, every triangle through (i, j)); a narrowed pair is queued in turn.
        """
        R, why, n = self.R, self.why, self.n
        for i in range(n):
            for j in range(n):
                if R[i][j] == 0:
                    return Conflict(i, j, why[i][j] if why is not None else 0)
        queue = deque(sorted(self._pending))
        queued = set(queue)
        self._pending.clear()
        while queue:
            i, j = queue.popleft()
            queued.discard((i, j))
            for k in range(n):
                if k == i or k == j:
                    continue
                for a, b, c in ((i, j, k), (k, i, j)):  # narrow (a, c) by (a, b) ∘ (b, c)
                    rab, rbc = R[a][b], R[b][c]
                    if rab == ALL or rbc == ALL:
                        continue
                    new = R[a][c] & compose(rab, rbc)
                    if new == R[a][c]:
                        continue
                    if why is not None:
                        why[a][c] |= why[a][b] | why[b][c]
                        why[c][a] = why[a][c]
                    R[a][c] = new
                    R[c][a] = converse(new)
                    if new == 0:
                        self._pending.clear()
                        return Conflict(a, c, why[a][c] if why is not None else 0)
                    pair = (a, c) if a < c else (c, a)
                    if pair not in queued:
                        queued.add(pair)
                        queue.append(pair)
        return None
