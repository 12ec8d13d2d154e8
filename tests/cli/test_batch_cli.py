"""``--jobs`` / ``--scheduler`` on the command line: ``ntg solve`` (results in input order, the bad file
reported, the worst exit code, logs written), ``ntg compare`` (the same report, saying how many ran at
once) and ``ntg sweep`` (seeded copies: the same seeds give the same copies, --only re-runs one)."""

from __future__ import annotations

import csv
import json

import pytest
from typer.testing import CliRunner

import missions as small
from ntg_cli.main import app
from ntgdsl.mission import loads_mission
from ntgdsl.mission.variants import rotated, rotation_of, shifted, variant

runner = CliRunner()

BAD = '[mission]\nname = "x"\nbogus = 1\n'


@pytest.fixture
def batch(tmp_path):
    """Two small missions and a bad file between them."""
    files = []
    for name, text in (("one", small.one_robot_one_target()), ("bad", BAD), ("keep_out", small.one_robot_keep_out())):
        path = tmp_path / f"{name}.toml"
        path.write_text(text, encoding="utf-8")
        files.append(str(path))
    return files


def _lines(res) -> list[dict]:
    rows = [json.loads(line) for line in res.stdout.splitlines() if line.strip()]
    for d in rows:
        d.pop("solve_time", None)
        d.pop("log", None)
    return rows


def test_solve_jobs_2_matches_jobs_1_with_a_bad_file(tmp_path, batch):
    """--jobs 2: one JSON line per file in input order (the bad one `invalid`), as --jobs 1; exit 2; logs written."""
    serial = runner.invoke(app, ["solve", *batch, "--json", "-o", str(tmp_path / "logs1")])
    parallel = runner.invoke(app, ["solve", *batch, "--json", "-o", str(tmp_path / "logs2"), "--jobs", "2"])
    assert serial.exit_code == parallel.exit_code == 2, parallel.output
    rows = _lines(parallel)
    assert [r["status"] for r in rows] == ["converged", "invalid", "converged"]
    assert [r["file"] for r in rows] == batch
    assert rows == _lines(serial)
    assert "unknown key 'bogus'" in parallel.stderr
    assert sorted(p.name for p in (tmp_path / "logs2").iterdir()) == ["keep_out.mcap", "one.mcap"]
    line = json.loads(parallel.stdout.splitlines()[0])
    assert line["log"] == str(tmp_path / "logs2" / "one.mcap")


@pytest.mark.slow
def test_solve_on_a_dask_cluster_matches_serial(tmp_path, batch, dask_cluster):
    """--scheduler tcp://…: the same lines as in this process, and the same exit code."""
    serial = runner.invoke(app, ["solve", *batch, "--json", "--no-log"])
    res = runner.invoke(app, ["solve", *batch, "--json", "--no-log", "--scheduler", dask_cluster.scheduler_address])
    assert res.exit_code == serial.exit_code == 2, res.output
    assert _lines(res) == _lines(serial)


def test_solve_tables_keep_input_order(tmp_path, batch):
    """Without --json, the plan tables come in input order too."""
    res = runner.invoke(app, ["solve", batch[2], batch[0], "--no-log", "-j", "2"])
    assert res.exit_code == 0, res.output
    assert res.stdout.index("one_robot_keep_out") < res.stdout.index("one_robot_one_target")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--scheduler", "tcp://127.0.0.1:9"], "cannot reach the Dask scheduler"),
        (["--scheduler", "tcp://127.0.0.1:9", "--jobs", "2"], "cannot be set for the scheduler"),
        (["--jobs", "0"], "--jobs"),
    ],
)
@pytest.mark.slow
def test_solve_bad_batch_options_exit_2(batch, args, message, monkeypatch):
    """An unreachable scheduler, --jobs with a remote scheduler, or --jobs 0 are usage errors."""
    if "--scheduler" in args and "cannot reach" in message:
        pytest.importorskip("distributed", reason="dask[distributed] not installed (pip install 'ntg[cluster]')")
    monkeypatch.setattr("ntgdsl.batch.dask_.CONNECT_TIMEOUT", 1.0)
    res = runner.invoke(app, ["solve", batch[0], "--no-log", *args])
    assert res.exit_code == 2 and message in res.output


@pytest.mark.slow
def test_compare_jobs_2_reports_the_parallel_runs(tmp_path, batch):
    """ntg compare --jobs 2: every run as with one job, and the report says two ran at a time."""
    out = tmp_path / "report"
    res = runner.invoke(app, ["compare", batch[0], batch[2], "-b", "piqp", "-n", "2", "--jobs", "2", "-o", str(out)])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader((out / "results.csv").open(encoding="utf-8")))
    assert [(r["mission"], r["repeat"], r["status"]) for r in rows] == [
        ("one_robot_one_target", "1", "converged"),
        ("one_robot_one_target", "2", "converged"),
        ("one_robot_keep_out", "1", "converged"),
        ("one_robot_keep_out", "2", "converged"),
    ]
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "| in parallel | up to 2 solves at a time, one per worker process" in md
    assert "--jobs 2" in md
    assert json.loads((out / "results.json").read_text(encoding="utf-8"))["meta"]["settings"]["parallel"] == 2
    bad = runner.invoke(app, ["compare", batch[0], "--in-process", "--jobs", "2", "-o", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "--in-process" in bad.output


# --------------------------------------------------------------------------- sweep


def test_variant_depends_on_its_seed_alone():
    """The same seed gives the same copy and angle; shifts stay within the bound; another seed differs."""
    base = small.load("two_robots_before")
    a, angle_a = variant(base, 11, 3.0, rotate=True)
    b, angle_b = variant(base, 11, 3.0, rotate=True)
    assert a.model_dump() == b.model_dump() and angle_a == angle_b == rotation_of(11)
    assert variant(base, 12, 3.0, rotate=True)[0].model_dump() != a.model_dump()
    moved = shifted(base, 4, target_shift=2.0, start_shift=5.0)
    for t0, t1 in zip(base.targets, moved.targets, strict=True):
        assert max(abs(x - y) for x, y in zip(t0.position, t1.position, strict=True)) <= 2.0
    for r0, r1 in zip(base.robots, moved.robots, strict=True):
        assert max(abs(x - y) for x, y in zip(r0.start, r1.start, strict=True)) <= 5.0
    turned = rotated(base, 90.0)
    assert turned.source.endswith("(rotated 90°)") and a.source == f"{base.source}#seed=11"
    with pytest.raises(ValueError, match="nothing varies"):
        variant(base, 1)


def _rows(directory) -> dict[str, dict]:
    rows = {}
    for r in csv.DictReader((directory / "results.csv").open(encoding="utf-8")):
        r.pop("solve_time")
        rows[r["seed"]] = r
    return rows


@pytest.mark.slow
def test_sweep_seeds_are_reproducible(tmp_path, dask_cluster):
    """ntg sweep in this process and on a LocalCluster: the same copies and results per seed; --only SEED
    solves that copy alone, the same again; the report, CSV, JSON and three figures are written."""
    mission = tmp_path / "before.toml"
    mission.write_text(small.two_robots_before(), encoding="utf-8")
    common = ["sweep", str(mission), "--variants", "4", "--seed", "7", "--shift", "3", "--rotate"]
    first = runner.invoke(app, [*common, "-o", str(tmp_path / "a")])
    again = runner.invoke(app, [*common, "-o", str(tmp_path / "b"), "--scheduler", dask_cluster.scheduler_address])
    assert first.exit_code == again.exit_code == 0, first.output + again.output
    a, b = _rows(tmp_path / "a"), _rows(tmp_path / "b")
    assert list(a) == ["7", "8", "9", "10"] and a == b
    assert all(r["status"] == "converged" and r["verified"] == "True" for r in a.values())
    one = runner.invoke(
        app, ["sweep", str(mission), "--shift", "3", "--rotate", "--only", "9", "-o", str(tmp_path / "c")]
    )
    assert one.exit_code == 0, one.output
    assert _rows(tmp_path / "c") == {"9": a["9"]}
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == ["cost.png", "iterations.png", "report.md", "results.csv", "results.json", "slowest.png"]
    meta = json.loads((tmp_path / "a" / "results.json").read_text(encoding="utf-8"))
    assert [v["seed"] for v in meta["variants"]] == [7, 8, 9, 10]
    assert "2 worker processes" in (tmp_path / "b" / "report.md").read_text(encoding="utf-8")


@pytest.mark.slow
def test_sweep_failures_are_listed_with_their_seeds(tmp_path):
    """Copies stopped by a tiny iteration limit: exit 1, each listed with its seed and the --only command."""
    mission = tmp_path / "tight.toml"
    mission.write_text(
        small.two_robots_before().replace("[solver]\n", "[solver]\nmax_iterations = 1\n"), encoding="utf-8"
    )
    loads_mission(mission.read_text(encoding="utf-8"))
    res = runner.invoke(app, ["sweep", str(mission), "-n", "2", "--shift", "2", "-j", "2", "-o", str(tmp_path / "r")])
    assert res.exit_code == 1, res.output
    md = (tmp_path / "r" / "report.md").read_text(encoding="utf-8")
    assert "## Failures" in md and "| 0 |" in md and "| 1 |" in md
    assert f"ntg sweep {mission} --shift 2 -o {tmp_path / 'r' / 'rerun'} --only 1" in md
    assert "failed: seed 0: iteration_limit" in res.stdout


def test_sweep_needs_something_to_vary(tmp_path):
    """Neither --shift nor --rotate: exit 2 before anything is solved."""
    mission = tmp_path / "m.toml"
    mission.write_text(small.one_robot_one_target(), encoding="utf-8")
    res = runner.invoke(app, ["sweep", str(mission), "-o", str(tmp_path / "r")])
    assert res.exit_code == 2 and "nothing varies" in res.output
    assert not (tmp_path / "r").exists()
