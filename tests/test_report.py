"""Comparison metrics on synthetic runs with known answers, run classification, and report files."""

from __future__ import annotations

import csv
import json
import math

import missions as small
import pytest

import ntgdsl
from ntgdsl.report import (
    CSV_COLUMNS,
    Run,
    Worker,
    csv_text,
    json_text,
    normalised_by_best,
    relative_gap,
    run_comparison,
    run_once,
    shifted_geometric_mean,
    summarise,
    write_report,
)

LIMIT = 10.0  # [s]


def ok(mission: str, backend: str, wall: float, cost: float, repeat: int = 1) -> Run:
    """A successful synthetic run."""
    return Run(mission, f"{mission}.toml", backend, repeat, "converged", success=True, converged=True, verified=True,
               wall_time=wall, sqp_time=0.9 * wall, build_time=0.3 * wall, qp_time=0.5 * wall, sqp_iterations=10,
               qp_iterations=100, cost=cost, sqp_violation=0.0, max_violation=0.0)


def bad(mission: str, backend: str, status: str, wall: float = math.nan, cost: float = math.nan,
        repeat: int = 1) -> Run:
    """A failed synthetic run."""
    return Run(mission, f"{mission}.toml", backend, repeat, status, wall_time=wall, cost=cost,
               max_violation=0.5 if math.isfinite(cost) else math.nan)


def synthetic() -> list[Run]:
    """A: solves m1 in 0.1 s (median of 0.09, 0.1, 0.2) and m2 in 1 s; B: m1 in 0.05 s, fails m2; C unknown."""
    runs = [ok("m1", "A", w, 100.0, k) for k, w in enumerate((0.09, 0.1, 0.2), 1)]
    runs += [ok("m1", "B", 0.05, 101.0, k) for k in (1, 2, 3)]
    runs += [bad("m1", "C", "unknown_backend", repeat=k) for k in (1, 2, 3)]
    runs += [ok("m2", "A", 1.0, 200.0, k) for k in (1, 2, 3)]
    runs += [bad("m2", "B", "infeasible", wall=0.5, cost=50.0, repeat=k) for k in (1, 2, 3)]
    runs += [bad("m2", "C", "unknown_backend", repeat=k) for k in (1, 2, 3)]
    return runs


# --------------------------------------------------------------------------- metrics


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
        ("A", 1.0, 2), ("B", 0.5, 1), ("C", 0.0, 0)]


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


# --------------------------------------------------------------------------- runs


def test_run_once_converges_and_verifies():
    """A small mission with piqp: converged, verified, timed, with a history and a zero violation."""
    run = run_once(small.load("one_robot_one_target"), "piqp", 60.0)
    assert run.status == "converged" and run.success and run.verified
    assert run.sqp_iterations == len(run.history) > 0
    assert 0 < run.qp_time < run.sqp_time <= run.wall_time
    assert run.max_violation == 0.0


def test_run_once_records_a_time_out():
    """A time limit reached stops the SQP (iteration_limit); the run says time_limit and is no success."""
    run = run_once(small.load("two_robots_equals"), "piqp", 1e-9)
    assert run.status == "time_limit"
    assert not run.success and not run.converged


def test_run_once_unknown_backend_and_crash(monkeypatch):
    """An unknown backend and an exception in the solve are results with those statuses, not exceptions."""
    mission = small.load("one_robot_one_target")
    assert run_once(mission, "no_such_solver").status == "unknown_backend"

    def boom(mission, backend=None):
        raise RuntimeError("solver exploded\nsecond line")

    monkeypatch.setattr(ntgdsl, "solve", boom)
    run = run_once(mission, "piqp")
    assert run.status == "crashed: RuntimeError: solver exploded"
    assert "second line" in run.message and not run.success


def test_time_out_skips_the_remaining_repeats():
    """After a time-out the cell's other repeats are recorded as skipped time-outs, not run."""
    runs = run_comparison([small.load("one_robot_one_target")], ["piqp"], repeats=3, time_limit=1e-9, isolate=False)
    assert [(r.status, r.skipped) for r in runs] == [("time_limit", False), ("time_limit", True), ("time_limit", True)]


def test_worker_is_killed_past_the_hard_limit_and_restarts():
    """The isolated worker gives a time_limit run when it does not answer in time, then serves the next run."""
    mission = small.load("two_robots_equals")
    worker = Worker()
    try:
        late = worker.run(mission, "piqp", 1.0, mission.name, 1, hard_limit=0.001)
        assert late.status == "time_limit" and "killed" in late.message
        run = worker.run(mission, "piqp", 60.0, mission.name, 2, hard_limit=120.0)
        assert run.status == "converged" and run.success and run.repeat == 2
    finally:
        worker.close()


# --------------------------------------------------------------------------- files


def test_csv_and_json_have_one_record_per_run():
    """results.csv has CSV_COLUMNS and a row per run (NaN empty); results.json a run per object (NaN null)."""
    runs = synthetic()
    rows = list(csv.DictReader(csv_text(runs).splitlines()))
    assert len(rows) == len(runs) and list(rows[0]) == CSV_COLUMNS
    assert rows[6]["status"] == "unknown_backend" and rows[6]["wall_time"] == ""
    data = json.loads(json_text(runs, {"x": math.inf}))
    assert data["meta"] == {"x": None} and len(data["runs"]) == len(runs)
    assert data["runs"][6]["cost"] is None
    assert Run.from_dict(data["runs"][0]).wall_time == runs[0].wall_time


def test_failing_backend_is_a_row_while_the_others_succeed(tmp_path, monkeypatch):
    """A crashing backend and an unknown name appear as failed rows in results.csv and report.md."""
    real = ntgdsl.solve

    def flaky(mission, backend=None):
        if backend == "cvxpy":
            raise RuntimeError("cvxpy blew up")
        return real(mission, backend)

    monkeypatch.setattr(ntgdsl, "solve", flaky)
    mission = small.load("one_robot_one_target")
    runs = run_comparison([mission], ["piqp", "cvxpy", "nope"], repeats=2, time_limit=60.0, isolate=False)
    files, summary = write_report(runs, tmp_path, {"time_limit": 60.0, "repeats": 2}, [mission])
    rows = {(r["backend"], r["repeat"]): r for r in csv.DictReader(files.csv.open(encoding="utf-8"))}
    assert rows["piqp", "1"]["status"] == "converged" and rows["piqp", "2"]["success"] == "True"
    assert rows["cvxpy", "1"]["status"] == "crashed: RuntimeError: cvxpy blew up"
    assert rows["nope", "1"]["status"] == "unknown_backend" and rows["nope", "2"]["skipped"] == "True"
    md = files.markdown.read_text(encoding="utf-8")
    assert "| cvxpy | crashed: RuntimeError: cvxpy blew up | 0/2 |" in md
    assert "| nope | unknown_backend | 0/2 |" in md
    assert "| piqp | converged | 2/2 |" in md
    assert summary.backend("piqp").success_rate == 1.0 and summary.backend("cvxpy").success_rate == 0.0
    for f in files.figures:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
