"""Run classification (ntgdsl.report.runner): converged, timed out, unknown backend, crashed; the isolated worker."""

from __future__ import annotations

import missions as small
from ntgdsl.batch.process_pool import ProcessPool
from ntgdsl.report import run_comparison, run_once


def test_run_once_converges_and_verifies():
    """A small mission with piqp: converged, verified, timed, with a history and a zero violation."""
    run = run_once(small.load("one_robot_one_target"), "piqp", 60.0)
    assert run.status == "converged" and run.success and run.verified
    assert run.sqp_iterations == len(run.history) > 0
    assert 0 < run.qp_time < run.sqp_time <= run.wall_time
    assert run.max_violation == 0.0


def test_run_once_records_a_time_out():
    """A time limit reached stops the SQP with its own status, time_limit; the run is no success."""
    run = run_once(small.load("two_robots_equals"), "piqp", 1e-9)
    assert run.status == "time_limit"
    assert not run.success and not run.converged


def test_run_once_unknown_backend_and_crash(monkeypatch):
    """An unknown backend and an exception in the solve are results with those statuses, not exceptions."""
    mission = small.load("one_robot_one_target")
    assert run_once(mission, "no_such_solver").status == "unknown_backend"

    def boom(mission, backend=None):
        raise RuntimeError("solver exploded\nsecond line")

    monkeypatch.setattr("ntgdsl.report.runner.solve", boom)
    run = run_once(mission, "piqp")
    assert run.status == "crashed: RuntimeError: solver exploded"
    assert "second line" in run.message and not run.success


def test_time_out_skips_the_remaining_repeats():
    """After a time-out the cell's other repeats are recorded as skipped time-outs, not run."""
    runs = run_comparison([small.load("one_robot_one_target")], ["piqp"], repeats=3, time_limit=1e-9, isolate=False)
    assert [(r.status, r.skipped) for r in runs] == [("time_limit", False), ("time_limit", True), ("time_limit", True)]


def test_worker_is_killed_past_the_hard_limit_and_restarts(monkeypatch):
    """An isolated run past the hard limit is a time_limit run (its worker killed); the next run gets a new worker."""
    import ntgdsl.report.runner as runner

    monkeypatch.setattr(runner, "HARD_LIMIT_GRACE", 0.0)
    monkeypatch.setattr(runner, "HARD_LIMIT_FACTOR", 1e-4)  # 60 s limit -> killed after 6 ms
    slow, fast = small.load("two_robots_equals"), small.load("one_robot_one_target")
    with ProcessPool(1) as pool:
        late = run_comparison([slow], ["piqp"], repeats=2, time_limit=60.0, executor=pool)
        assert pool.pids() == []  # killed, not yet replaced
        assert [(r.status, r.skipped) for r in late] == [("time_limit", False), ("time_limit", True)]
        assert "killed" in late[0].message
        monkeypatch.setattr(runner, "HARD_LIMIT_FACTOR", 1.5)
        runs = run_comparison([fast], ["piqp"], repeats=1, time_limit=60.0, executor=pool)
        assert runs[0].status == "converged" and runs[0].success
        assert len(pool.pids()) == 1
