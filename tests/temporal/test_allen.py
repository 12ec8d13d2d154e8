"""Allen's interval algebra: the composition table against Allen (1983), its algebraic laws, path consistency."""

from __future__ import annotations

from itertools import product

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ntgdsl.temporal import allen
from ntgdsl.temporal.network import relation_holds

# Allen's own abbreviations (CACM 26(11), 1983, Fig. 2): < > m mi o oi s si d di f fi =
ALLEN = {
    "<": "before",
    ">": "after",
    "m": "meets",
    "mi": "met_by",
    "o": "overlaps",
    "oi": "overlapped_by",
    "s": "starts",
    "si": "started_by",
    "d": "during",
    "di": "contains",
    "f": "finishes",
    "fi": "finished_by",
    "=": "equals",
}

# Entries of the transitivity table, Allen 1983, Fig. 4 (row r1, column r2: the relations r such that
# X r1 Y and Y r2 Z allow X r Z), typed from the published table, not computed.
PUBLISHED = [
    ("<", "<", "<"),
    ("d", "d", "d"),
    ("m", "mi", "f fi ="),
    ("o", "o", "< o m"),
    ("<", ">", "< > d di o oi m mi s si f fi ="),
    ("<", "d", "< o m d s"),
    ("d", "<", "<"),
    ("d", "di", "< > d di o oi m mi s si f fi ="),
    ("o", "d", "o d s"),
    ("o", "oi", "o oi d di s si f fi ="),
    ("o", "di", "< o m di fi"),
    ("m", "m", "<"),
    ("m", "d", "o d s"),
    ("s", "si", "s si ="),
    ("f", "fi", "f fi ="),
    ("mi", "m", "s si ="),
    ("di", "d", "o oi d di s si f fi ="),
    ("oi", "o", "o oi d di s si f fi ="),
    ("si", "f", "oi"),
    ("s", "mi", "mi"),
    ("f", "m", "m"),
    ("d", "m", "<"),
    ("=", "o", "o"),
]


@pytest.mark.parametrize("r1, r2, published", PUBLISHED, ids=[f"{a}.{b}" for a, b, _ in PUBLISHED])
def test_composition_matches_allen_1983(r1: str, r2: str, published: str) -> None:
    """r1 ∘ r2 from the six-endpoint enumeration equals the entry of Allen's published table."""
    got = set(allen.names(allen.compose(allen.BIT[ALLEN[r1]], allen.BIT[ALLEN[r2]])))
    assert got == {ALLEN[r] for r in published.split()}


def test_table_laws() -> None:
    """Every entry is non-empty; equals is the identity; conv(r1 ∘ r2) = conv(r2) ∘ conv(r1)."""
    table = allen.composition_table()
    eq = allen.BIT["equals"]
    for a, b in product(allen.BASIC, repeat=2):
        ab = allen.compose(allen.BIT[a], allen.BIT[b])
        assert ab, (a, b)
        assert allen.converse(ab) == allen.compose(allen.converse(allen.BIT[b]), allen.converse(allen.BIT[a])), (a, b)
    for a in allen.BASIC:
        assert allen.compose(eq, allen.BIT[a]) == allen.compose(allen.BIT[a], eq) == allen.BIT[a]
        assert allen.converse(allen.converse(allen.BIT[a])) == allen.BIT[a]
    assert len(table) == 13 and all(len(row) == 13 for row in table)


def test_converse_pairs() -> None:
    """The converses Allen lists: before/after, meets/met_by, ..., equals its own."""
    pairs = [
        ("before", "after"),
        ("meets", "met_by"),
        ("overlaps", "overlapped_by"),
        ("starts", "started_by"),
        ("during", "contains"),
        ("finishes", "finished_by"),
        ("equals", "equals"),
    ]
    for a, b in pairs:
        assert allen.converse(allen.BIT[a]) == allen.BIT[b] and allen.converse(allen.BIT[b]) == allen.BIT[a]


@given(st.lists(st.integers(0, 6), min_size=4, max_size=4))
def test_sign_patterns_are_the_planners_definitions(t: list[int]) -> None:
    """The sign pattern of X, Y names the one relation the planner's endpoint definitions accept."""
    x, y = (t[0], t[0] + 1 + t[1]), (t[2], t[2] + 1 + t[3])
    assert [r for r in allen.BASIC if relation_holds(r, x, y)] == [allen.relation_of(x, y)]


def test_sets_and_text() -> None:
    """Masks round-trip through names; text shows one name bare, a set in braces."""
    m = allen.mask(["after", "before"])
    assert allen.names(m) == ("before", "after") and allen.text(m) == "{before, after}"
    assert allen.text(allen.BIT["meets"]) == "meets" and allen.names(allen.ALL) == allen.BASIC


def test_path_consistency_tightens() -> None:
    """A during B and B before C leave only 'before' of A {before, after} C; the narrowing names both."""
    qn = allen.QualitativeNetwork(3)
    qn.constrain(0, 1, allen.BIT["during"], atom=0)
    qn.constrain(1, 2, allen.BIT["before"], atom=1)
    qn.constrain(0, 2, allen.mask(["before", "after"]), atom=2)
    assert qn.propagate() is None
    assert qn.R[0][2] == allen.BIT["before"] and qn.R[2][0] == allen.BIT["after"]
    assert qn.why is not None and qn.why[0][2] == 0b111


def test_path_consistency_finds_the_conflict_and_its_statements() -> None:
    """A {before, meets} B, B before C, C {before, meets} A: empty, from exactly those three atoms; an unrelated
    fourth interval and atom stay out of it."""
    qn = allen.QualitativeNetwork(4)
    qn.constrain(0, 1, allen.mask(["before", "meets"]), atom=0)
    qn.constrain(3, 0, allen.BIT["contains"], atom=1)
    qn.constrain(1, 2, allen.BIT["before"], atom=2)
    qn.constrain(2, 0, allen.mask(["before", "meets"]), atom=3)
    conflict = qn.propagate()
    assert conflict is not None
    assert set(conflict.atom_ids()) == {0, 2, 3}
