"""A mission's qualitative network: statements, robot order and timing as atoms; path consistency; explanations."""

from __future__ import annotations

import pytest

import missions as small
import ntgdsl
from ntgdsl.errors import TemporalInconsistency
from ntgdsl.temporal.allen_network import allen_network


def _trio(**replace: str) -> ntgdsl.Mission:
    text = small.shared_target_trio()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    return ntgdsl.loads_mission(text, source="trio.toml")


def test_nothing_to_tighten_in_free_orders() -> None:
    """Three pairwise {before, after} statements over one target: every set stays, no atom but the statements'
    and the timing ones (which exclude nothing a statement allows)."""
    net = allen_network(_trio())
    assert [s.tightened for s in net.statements] == [("before", "after")] * 3
    assert not any(s.narrowed for s in net.statements)
    assert net.activities == ("r1.look", "r2.look", "r3.look")


def test_choices_propagate_and_cycles_are_rejected() -> None:
    """r1 after r2 and r1 before r3 leave only r2 before r3; a cyclic choice is rejected with its three statements;
    some choice is consistent."""
    net = allen_network(_trio())
    after = net.with_choices({0: "after", 2: "before"})  # r2 < r1 < r3: r2 before r3 follows
    assert after.domains == {0: ("after",), 1: ("before",), 2: ("before",)}
    cyclic = net.with_choices({0: "before", 1: "before", 2: "after"})  # r1 < r2 < r3 < r1
    assert cyclic.domains is None
    assert set(cyclic.conflict) == {
        "r1.look before r2.look",
        "r2.look before r3.look",
        "r1.look after r3.look (min_gap 0.5 s)",
    }
    choice = net.consistent_choice()
    assert choice is not None and set(choice) == {0, 1, 2}
    assert net.with_choices(choice).domains is not None


def test_windows_fix_what_they_fix() -> None:
    """r1 must be done by 8 s, r3 may start only at 12 s: r1 {before, after} r3 becomes 'before', from the windows."""
    net = allen_network(
        _trio(
            **{
                '{ name = "look", target = "t", min_duration = 2.0 }': (
                    '{ name = "look", target = "t", min_duration = 2.0, latest_end = 8.0 }'
                ),
                '{ name = "look", target = "t", min_duration = 2.5 }': (
                    '{ name = "look", target = "t", min_duration = 2.5, earliest_start = 12.0 }'
                ),
            }
        )
    )
    assert net.statements[2].tightened == ("before",) and net.statements[2].narrowed
    timing = [a for a in net.atoms if a.kind == "timing" and {a.i, a.j} == {0, 2}]
    assert timing and set(net.explain([net.atoms.index(timing[0])])) >= {
        "r1.look latest_end 8 s",
        "r3.look earliest_start 12 s",
    }


def test_own_order_is_a_statement() -> None:
    """A robot's activities run in list order: r1.go {before, meets} r1.look contradicts it, and the error names
    the statement and the order."""
    text = (
        small.shared_target_pair()
        + """
[[relations]]
first = "r1.go"
relation = ["before", "meets"]
second = "r1.look"
"""
    )
    with pytest.raises(TemporalInconsistency) as e:
        allen_network(ntgdsl.loads_mission(text, source="order.toml"))
    assert e.value.cycle == [
        "r1.go {before, meets} r1.look",
        "r1.look before r1.go (r1's activities run in list order)",
    ]
    assert str(e.value).startswith("order.toml: inconsistent timing, these statements cannot all hold: ")


def test_a_negative_cycle_is_reported_before_path_consistency() -> None:
    """A contradiction of the basic statements alone is the timing network's negative cycle, as without lists."""
    m = _trio(
        **{
            '{ name = "look", target = "t", min_duration = 2.0 }': (
                '{ name = "look", target = "t", min_duration = 2.0, latest_end = 3.0 }'
            )
        }
    )
    with pytest.raises(TemporalInconsistency) as e:
        allen_network(m)
    assert "r1.look latest_end 3 s" in e.value.cycle
