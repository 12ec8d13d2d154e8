"""The comparison's files (ntgdsl.report.files): results.csv, results.json, report.md and the figures."""

from __future__ import annotations

import csv
import json
import math

import pytest
from synthetic_runs import synthetic

import missions as small
import ntgdsl
from ntgdsl.report import CSV_COLUMNS, Run, csv_text, json_text, run_comparison, write_report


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


@pytest.mark.slow
def test_failing_backend_is_a_row_while_the_others_succeed(tmp_path, monkeypatch):
    """A crashing backend and an unknown name appear as failed rows in results.csv and report.md."""
    real = ntgdsl.solve

    def flaky(mission, backend=None):
        if backend == "cvxpy":
            raise RuntimeError("cvxpy blew up")
        return real(mission, backend)

    monkeypatch.setattr("ntgdsl.report.runner.solve", flaky)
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
