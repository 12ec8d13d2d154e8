"""``ntg compare`` end to end: the report files, failing backends as rows, bad input as exit code 2."""

from __future__ import annotations

import csv
import json
import re

import pytest
from typer.testing import CliRunner

import missions as small
import ntgdsl
from ntg_cli.main import app

runner = CliRunner()


@pytest.fixture
def mission_file(tmp_path):
    """A small mission (one robot, a keep-out zone) written to a file."""
    path = tmp_path / "keep_out.toml"
    path.write_text(small.one_robot_keep_out(), encoding="utf-8")
    return path


@pytest.mark.slow
def test_compare_writes_report_csv_json_and_figures(tmp_path, mission_file):
    """piqp and cvxpy, 2 repeats, isolated worker: report.md with its tables and PNGs, a CSV/JSON row per run."""
    out = tmp_path / "report"
    res = runner.invoke(
        app,
        [
            "compare",
            str(mission_file),
            "--backends",
            "piqp,cvxpy",
            "--repeats",
            "2",
            "--time-limit",
            "30",
            "-o",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    md = (out / "report.md").read_text(encoding="utf-8")
    for text in (
        "# ntg solver comparison",
        "| CPU |",
        "| Python |",
        "piqp 0.",
        "## Summary per backend",
        "| piqp | converged | 2/2 |",
        "| cvxpy | converged | 2/2 |",
        "shift s = 10 ms",
    ):
        assert text in md
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert "runtime.png" in images and "convergence-one_robot_keep_out.png" in images
    for name in images:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader((out / "results.csv").open(encoding="utf-8")))
    assert [(r["backend"], r["repeat"], r["status"]) for r in rows] == [
        ("piqp", "1", "converged"),
        ("piqp", "2", "converged"),
        ("cvxpy", "1", "converged"),
        ("cvxpy", "2", "converged"),
    ]
    assert all(float(r["wall_time"]) > 0 and r["verified"] == "True" for r in rows)
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert len(data["runs"]) == 4 and data["meta"]["settings"]["repeats"] == 2
    assert all(len(r["history"]) == r["sqp_iterations"] > 0 for r in data["runs"])
    assert "piqp" in res.stdout and "report:" in res.stdout


@pytest.mark.slow
def test_compare_failing_and_unknown_backends_are_rows(tmp_path, mission_file, monkeypatch):
    """In-process: a backend raising and an unknown name are failed rows; piqp still succeeds; exit 0."""
    real = ntgdsl.solve

    def flaky(mission, backend=None):
        if backend == "cvxpy":
            raise ValueError("broken on purpose")
        return real(mission, backend)

    monkeypatch.setattr("ntgdsl.report.runner.solve", flaky)
    out = tmp_path / "r"
    res = runner.invoke(
        app,
        ["compare", str(mission_file), "-b", "piqp,cvxpy,qpsolvers:nosuch", "-n", "1", "--in-process", "-o", str(out)],
    )
    assert res.exit_code == 0, res.output
    rows = {r["backend"]: r for r in csv.DictReader((out / "results.csv").open(encoding="utf-8"))}
    assert rows["piqp"]["success"] == "True"
    assert rows["cvxpy"]["status"] == "crashed: ValueError: broken on purpose"
    assert rows["qpsolvers:nosuch"]["status"] == "unknown_backend"
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "| cvxpy | crashed: ValueError: broken on purpose | 0/1 |" in md
    assert "| qpsolvers:nosuch | unknown_backend | 0/1 |" in md
    assert "## Failures" in md
    assert "unknown or not installed backend 'qpsolvers:nosuch'" in res.stderr


def test_compare_bad_mission_exits_2_before_solving(tmp_path, mission_file):
    """An invalid mission file is reported with its name and nothing is solved or written."""
    broken = tmp_path / "broken.toml"
    broken.write_text('[mission]\nname = "x"\nbogus = 1\n', encoding="utf-8")
    out = tmp_path / "r"
    res = runner.invoke(app, ["compare", str(mission_file), str(broken), "-b", "piqp", "-o", str(out)])
    assert res.exit_code == 2
    assert "broken.toml" in res.stderr
    assert not out.exists()


@pytest.mark.slow
def test_compare_modes_side_by_side(tmp_path):
    """--modes centralized,distributed: each backend in each mode is a column; the distributed rows carry their
    rounds and messages, and both plans pass the checker (a mission whose modules share no coupling: the costs
    agree)."""
    path = tmp_path / "pair.toml"
    path.write_text(small.two_robots_before(), encoding="utf-8")
    out = tmp_path / "report"
    res = runner.invoke(
        app,
        [
            "compare",
            str(path),
            "-b",
            "piqp",
            "--modes",
            "centralized,distributed",
            "-n",
            "1",
            "--in-process",
            "-o",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    with (out / "results.csv").open(encoding="utf-8") as f:
        rows = {r["backend"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"piqp", "piqp (distributed)"}
    c, d = rows["piqp"], rows["piqp (distributed)"]
    assert (c["mode"], d["mode"]) == ("centralized", "distributed")
    assert c["verified"] == d["verified"] == "True"
    assert int(c["rounds"]) == 0 and int(d["rounds"]) >= 1 and int(d["messages"]) == 2 + 4 * int(d["rounds"])
    assert abs(float(d["cost"]) / float(c["cost"]) - 1) <= 0.01
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "| piqp (distributed) | converged | 1/1 |" in md and f"piqp (distributed): {d['rounds']} rounds" in md
    assert "--modes centralized,distributed" in md


def test_compare_unknown_mode_exits_2(tmp_path, mission_file):
    res = runner.invoke(app, ["compare", str(mission_file), "--modes", "central", "-o", str(tmp_path / "r")])
    assert res.exit_code == 2
    assert "--modes: unknown mode 'central' (modes: centralized, distributed)" in res.stderr


@pytest.mark.parametrize("args", [["--time-limit", "0"], ["--repeats", "0"], ["--backends", " , "]])
def test_compare_bad_options_exit_2(tmp_path, mission_file, args):
    """A non-positive time limit, zero repeats or an empty backend list are usage errors."""
    res = runner.invoke(app, ["compare", str(mission_file), "-o", str(tmp_path / "r"), *args])
    assert res.exit_code == 2, res.output
