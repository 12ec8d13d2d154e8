"""Comparison metrics (ntgdsl.report.metrics) on synthetic runs with known answers."""

from __future__ import annotations

import math

import pytest
from synthetic_runs import LIMIT, bad, ok, synthetic

from ntgdsl.report import normalised_by_best, relative_gap, shifted_geometric_mean, summarise


def test_shifted_geometric_mean_known_value():
    """sgm([1, 2, 3], shift 10) = (11 * 12 * 13)^(1/3) - 10."""
    assert shifted_geometric_mean([1, 2, 3], 10.0) == pytest.approx(1716 ** (1 / 3) - 10)


def test_shifted_geometric_mean_of_equal_values_is_the_value():
    """A constant sample has that constant as its shifted geometric mean, whatever the shift."""
    for shift in (1.0, 10.0, 1e3):
        assert shifted_geometric_mean([7.5] * 4, shift) == pytest.approx(7.5)


def test_shift_damps_small_outliers():
    """With a larger shift, a tiny outlier pulls the mean down less (it tends to the arithmetic mean)."""
    v = [0.001, 100.0]
    assert shifted_geometric_mean(v, 1.0) < shifted_geometric_mean(v, 10.0) < shifted_geometric_mean(v, 1e6)
    assert shifted_geometric_mean(v, 1e9) == pytest.approx(sum(v) / 2, rel=1e-6)


def test_shifted_geometric_mean_rejects_bad_input():
    """Negative or NaN values, a shift below 1 and an empty sample are errors."""
    for values, shift in (([-1.0], 10.0), ([math.nan], 10.0), ([1.0], 0.5), ([], 10.0)):
        with pytest.raises(ValueError):
            shifted_geometric_mean(values, shift)


def test_normalised_by_best():
    """The best value maps to 1 and the others to their ratio to it."""
    assert normalised_by_best({"a": 2.0, "b": 5.0, "c": 2.0}) == {"a": 1.0, "b": 2.5, "c": 1.0}


def test_relative_gap():
    """(cost - best) / |best|, absolute near a zero best, NaN without a cost."""
    assert relative_gap(101.0, 100.0) == pytest.approx(0.01)
    assert relative_gap(-99.0, -100.0) == pytest.approx(0.01)
    assert relative_gap(0.5, 0.0) == 0.5
    assert math.isnan(relative_gap(math.nan, 1.0))


def test_summary_runtime_means_count_failures_at_the_time_limit():
    """Cell runtimes are medians [ms]; a failed run counts as the limit; normalised by the best backend."""
    s = summarise(synthetic(), LIMIT)
    a, b, c = (s.backend(x) for x in "ABC")
    assert s.cell("m1", "A").runtime == pytest.approx(0.1)
    assert s.cell("m2", "B").runtime == pytest.approx(LIMIT)  # failed: at the limit, not its 0.5 s
    assert a.sgm_ms == pytest.approx(math.sqrt(110 * 1010) - 10)
    assert b.sgm_ms == pytest.approx(math.sqrt(60 * 10010) - 10)
    assert c.sgm_ms == pytest.approx(LIMIT * 1e3)
    assert a.sgm_normalised == 1.0
    assert b.sgm_normalised == pytest.approx((math.sqrt(60 * 10010) - 10) / (math.sqrt(110 * 1010) - 10))
    assert c.sgm_normalised == pytest.approx(1e4 / (math.sqrt(110 * 1010) - 10))
    # qpbenchmark's variant: seconds, shift 10 s
    sa = math.sqrt(10.1 * 11.0) - 10
    assert a.sgm_s10_normalised == pytest.approx(1.0)
    assert b.sgm_s10_normalised == pytest.approx((math.sqrt(10.05 * 20.0) - 10) / sa)


def test_summary_success_rate_and_solved_missions():
    """Success rate = successful runs / runs; a mission is solved when every repeat succeeded."""
    s = summarise(synthetic(), LIMIT)
    assert [(x.backend, x.success_rate, x.missions_solved) for x in s.backends] == [
        ("A", 1.0, 2),
        ("B", 0.5, 1),
        ("C", 0.0, 0),
    ]


def test_summary_cost_gap_to_best_successful_run():
    """The gap is to the lowest cost of a *successful* run: an infeasible lower cost does not set the best."""
    s = summarise(synthetic(), LIMIT)
    assert s.best_cost == {"m1": 100.0, "m2": 200.0}
    assert s.cell("m1", "A").gap == 0.0
    assert s.cell("m1", "B").gap == pytest.approx(0.01)
    assert s.cell("m2", "B").gap == pytest.approx(-0.75)
    assert math.isnan(s.cell("m1", "C").gap)


def test_summary_cell_statistics():
    """Median and min-max of the wall times, and the time split as medians [s]."""
    c = summarise(synthetic(), LIMIT).cell("m1", "A")
    assert (c.wall_median, c.wall_min, c.wall_max) == (0.1, 0.09, 0.2)
    assert c.qp == pytest.approx(0.05) and c.build == pytest.approx(0.03)
    assert c.rest == pytest.approx(0.01) and c.pre == pytest.approx(0.01)
    assert c.status == "converged" and c.success


def test_one_failed_repeat_enters_the_median_at_the_limit():
    """Repeats 0.09 s, 0.1 s and a time-out give a cell runtime of 0.1 s (median of 0.09, 0.1, 10)."""
    runs = [ok("m", "A", 0.09, 1.0, 1), ok("m", "A", 0.1, 1.0, 2), bad("m", "A", "time_limit", 12.0, repeat=3)]
    s = summarise(runs, LIMIT)
    c = s.cell("m", "A")
    assert c.runtime == pytest.approx(0.1)
    assert c.status.startswith("mixed") and not c.success
    assert s.backend("A").success_rate == pytest.approx(2 / 3)
