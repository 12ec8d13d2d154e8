"""`ntg export`: a log's sampled trajectories as CSV, JSON or Parquet, equal to its state messages."""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ntg_cli.main import app
from ntgdsl.errors import ExportError
from ntgdsl.io.export import COLUMNS, sample_log, write_table
from ntgdsl.io.mcap_ import EPOCH_NS, read_mcap, write_mcap
from ntgdsl.mission import load_mission
from ntgdsl.solution.solution import Solution
from ntgdsl.solve import solve

REPO = Path(__file__).resolve().parents[2]
MIXED = REPO / "tests" / "data" / "mixed4.toml"
runner = CliRunner()


@pytest.fixture(scope="module")
def logged(tmp_path_factory: pytest.TempPathFactory) -> tuple[Solution, Path]:
    """Four robots of three dynamics models (one unicycle), solved and logged at 10 Hz."""
    sol = solve(load_mission(MIXED), "piqp")
    return sol, write_mcap(sol, tmp_path_factory.mktemp("export") / "mixed4.mcap")


def _states(path: Path) -> dict[tuple[str, float], dict]:
    """(robot, t) -> its /robots/<robot>/state message, read back from the log."""
    log = read_mcap(path)
    return {(r, m["t"]): m for r in log.robots() for _, m in log.messages_by_topic[f"/robots/{r}/state"]}


def _read(path: Path, fmt: str) -> list[dict]:
    if fmt == "json":
        return json.loads(path.read_text())
    if fmt == "parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for c in ("t", "x", "y", "vx", "vy"):
            r[c] = float(r[c])
        r["heading"] = float(r["heading"]) if r["heading"] else None
    return rows


@pytest.mark.parametrize(
    "fmt",
    [
        "csv",
        "json",
        pytest.param(
            "parquet",
            marks=pytest.mark.skipif(
                __import__("importlib").util.find_spec("pyarrow") is None, reason="pyarrow not installed"
            ),
        ),
    ],
)
@pytest.mark.slow
def test_export_round_trip_equals_the_state_messages(logged, tmp_path: Path, fmt: str) -> None:
    """`ntg export LOG -o FILE` writes one row per robot and state message, with exactly the message's t, x, y,
    vx, vy and segment; kind and activity from the plan; heading only for the unicycle."""
    _, path = logged
    out = tmp_path / f"traj.{fmt}"
    r = runner.invoke(app, ["export", str(path), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert f"wrote {out}" in r.stdout
    rows = _read(out, fmt)
    states = _states(path)
    assert len(rows) == len(states)
    assert list(rows[0]) == list(COLUMNS)
    plan = read_mcap(path).plan
    kinds = {(p["name"], s["name"]): (s["kind"], s["activity"]) for p in plan["robots"] for s in p["segments"]}
    for row in rows:
        m = states[(row["robot"], row["t"])]
        assert (row["x"], row["y"], row["vx"], row["vy"], row["segment"]) == (
            m["x"],
            m["y"],
            m["vx"],
            m["vy"],
            m["segment"],
        )
        assert (row["kind"], row["activity"]) == kinds.get((row["robot"], row["segment"]), ("done", ""))
        assert (row["heading"] is not None) == (row["robot"] == "uav3")  # uav3 is the unicycle
    ts = [row["t"] for row in rows]
    assert ts == sorted(ts)  # time-major
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically: no temporary file left


@pytest.mark.slow
def test_export_at_another_rate(logged) -> None:
    """--rate 5 on a 10-Hz log hits only logged ticks, so every value is a message's; at 25 Hz the logged ticks
    still equal their messages and between them positions and velocities are the plan's (its own sampler's, to
    1e-6; interpolating between ticks was 0.14 m off next to a segment boundary, where the velocity jumps)."""
    sol, path = logged
    log = read_mcap(path)
    states = _states(path)
    five = sample_log(log, 5.0).records()
    assert five and all(states[(r["robot"], r["t"])]["x"] == r["x"] for r in five)
    fast = sample_log(log, 25.0).records()
    times = np.array(sorted({r["t"] for r in fast}))
    assert times[0] == 0.0 and times[-1] == pytest.approx(sol.horizon) and np.allclose(np.diff(times)[:-1], 0.04)
    exact = sol.sample(times)
    on_ticks = 0
    for r in fast:
        m = states.get((r["robot"], r["t"]))
        if m is not None:
            on_ticks += 1
            assert (r["x"], r["y"], r["vx"], r["vy"]) == (m["x"], m["y"], m["vx"], m["vy"])
        j = int(np.searchsorted(times, r["t"]))
        s = exact[r["robot"]]
        assert math.hypot(s["x"][j] - r["x"], s["y"][j] - r["y"]) < 1e-6
        if m is None and s["segment"][j] == r["segment"]:  # not on a boundary, where the two sides differ
            assert math.hypot(s["vx"][j] - r["vx"], s["vy"][j] - r["vy"]) < 1e-6
    assert on_ticks == 4 * len([t for t in times if abs(t * 5 - round(t * 5)) < 1e-9 or t == times[-1]])  # + horizon
    uni = [r for r in fast if r["robot"] == "uav3" and r["kind"] != "done"]
    for r in uni[::10]:  # the unicycle's heading is its velocity's direction while it moves
        assert math.cos(r["heading"] - math.atan2(r["vy"], r["vx"])) > 0.99


@pytest.mark.slow
def test_parquet_without_pyarrow_is_a_clear_error(logged, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without pyarrow, --format parquet exits 2 saying what to install, and writes nothing."""
    _, path = logged
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(ExportError, match="pip install pyarrow"):
        write_table(sample_log(read_mcap(path)), tmp_path / "x.parquet", "parquet")
    r = runner.invoke(app, ["export", str(path), "-o", str(tmp_path / "t.dat"), "--format", "parquet"])
    assert r.exit_code == 2 and "pip install pyarrow" in r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("case", ["toml", "missing", "junk", "rate", "suffix", "format"])
def test_export_bad_input_exits_2(logged, tmp_path: Path, case: str) -> None:
    """A mission instead of a log, a missing or junk log, a bad --rate, an unknown suffix or --format: exit 2."""
    _, path = logged
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\0" * 64)
    out = tmp_path / "out.csv"
    args = {
        "toml": [str(MIXED), "-o", str(out)],
        "missing": [str(tmp_path / "no.mcap"), "-o", str(out)],
        "junk": [str(junk), "-o", str(out)],
        "rate": [str(path), "-o", str(out), "--rate", "0"],
        "suffix": [str(path), "-o", str(tmp_path / "out.txt")],
        "format": [str(path), "-o", str(out), "--format", "xlsx"],
    }[case]
    r = runner.invoke(app, ["export", *args])
    assert r.exit_code == 2, r.output
    assert "error" in r.stderr
    assert not out.exists() and not (tmp_path / "out.txt").exists()


def test_state_times_are_log_times(logged) -> None:
    """The exported t of a row is its message's log time less the epoch (what a viewer shows as mission time)."""
    _, path = logged
    log = read_mcap(path)
    ns, m = log.messages_by_topic["/robots/uav1/state"][7]
    assert (ns - EPOCH_NS) / 1e9 == pytest.approx(m["t"], abs=1e-9)
