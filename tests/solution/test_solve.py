"""End-to-end solves: the paper's mission on three backends, every mission file, an infeasible mission, the CLI."""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import missions as small
import ntgdsl
from ntg_cli.main import app
from ntgdsl.sqp.result import Status
from ntgdsl.verify import trajectories, verify

REPO = Path(__file__).resolve().parents[2]
MISSION_FILES = sorted((REPO / "missions").glob("*.toml"))
PAPER = REPO / "missions" / "lian_murray_2003.toml"
BACKENDS = ["osqp", "piqp", "cvxpy"]

runner = CliRunner()
_CACHE: dict[tuple[str, str], ntgdsl.Solution] = {}


def solve_file(path: Path, backend: str) -> ntgdsl.Solution:
    """Solve a mission file once per test session and backend."""
    key = (str(path), backend)
    if key not in _CACHE:
        _CACHE[key] = ntgdsl.solve(ntgdsl.load_mission(path), backend=backend)
    return _CACHE[key]


def schedule(sol: ntgdsl.Solution) -> dict[str, tuple[float, float]]:
    """'robot.activity' -> (start, end) [s]."""
    return {
        f"{rp.name}.{s.activity}": (s.start, s.end) for rp in sol.robots() for s in rp.segments if s.kind == "action"
    }


def assert_merit_monotone(sol: ntgdsl.Solution) -> None:
    """The merit never increases between consecutive accepted iterations with the same penalty weight."""
    acc = [it for it in sol.result.history if it.accepted]
    assert acc, "no accepted iteration"
    for a, b in pairwise(acc):
        if a.penalty == b.penalty:
            assert b.merit <= a.merit + 1e-12 * max(1.0, abs(a.merit)), (a, b)
    for it in sol.result.history:
        if it.accepted:
            assert it.actual >= 0 and it.ratio > 0


# --------------------------------------------------------------------------- the paper's mission


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
def test_paper_mission(backend):
    sol = solve_file(PAPER, backend)
    assert sol.status is Status.CONVERGED, (sol.result.message, sol.result.violations[:3])
    rep = verify(sol)
    assert rep.ok, str(rep)
    assert sol.result.backend == backend
    assert 1 <= sol.iterations <= sol.mission.solver.max_iterations
    assert sol.iterations == len(sol.result.history)
    assert_merit_monotone(sol)
    # the schedule meets both relations
    sch = schedule(sol)
    margin = sol.mission.mission.temporal_margin
    assert sch["uav2.strike_b"][1] + margin <= sch["uav1.look_b"][0] + 1e-6
    assert sch["uav1.strike_c"][0] == pytest.approx(sch["uav3.strike_c"][0], abs=1e-6)
    assert sch["uav1.strike_c"][1] == pytest.approx(sch["uav3.strike_c"][1], abs=1e-6)
    # every action at least its min_duration
    for robot in sol.mission.robots:
        for act in robot.activities:
            s, e = sch[f"{robot.name}.{act.name}"]
            assert e - s >= act.min_duration - 1e-6


def test_paper_costs_agree_across_backends():
    costs = {b: solve_file(PAPER, b).cost for b in BACKENDS}
    ref = costs["piqp"]
    for _b, c in costs.items():
        assert c == pytest.approx(ref, rel=1e-4), costs


@pytest.mark.parametrize("backend", BACKENDS)
def test_paper_separation_holds_between_samples(backend):
    """A 1 kHz scan finds no violation hiding between the solver's 20 Hz separation samples."""
    sol = solve_file(PAPER, backend)
    d = sol.mission.mission.separation
    trajs = trajectories(sol)
    t20 = np.arange(0.0, sol.horizon + 1.0, 1.0 / sol.mission.solver.separation_rate)
    t1k = np.arange(0.0, sol.horizon + 1.0, 1e-3)
    for i in range(len(trajs)):
        for j in range(i + 1, len(trajs)):
            d20 = np.hypot(*(trajs[i].position(t20) - trajs[j].position(t20)).T)
            # dense scan, around the closest approach on the coarse grid and everywhere
            tc = t20[np.argmin(d20)]
            near = t1k[np.abs(t1k - tc) <= 1.0]
            dn = np.hypot(*(trajs[i].position(near) - trajs[j].position(near)).T)
            assert dn.min() >= d - 1e-6, (trajs[i].robot, trajs[j].robot, near[np.argmin(dn)], dn.min())
            d1k = np.hypot(*(trajs[i].position(t1k) - trajs[j].position(t1k)).T)
            assert d1k.min() >= d - 1e-6, (trajs[i].robot, trajs[j].robot, t1k[np.argmin(d1k)], d1k.min())


# --------------------------------------------------------------------------- all mission files


@pytest.mark.slow
@pytest.mark.parametrize("path", MISSION_FILES, ids=[p.stem for p in MISSION_FILES])
def test_mission_file_solves_and_verifies(path):
    sol = solve_file(path, "piqp")
    assert sol.converged, (sol.result.message, sol.result.violations[:3])
    rep = verify(sol)
    assert rep.ok, str(rep)
    assert sol.iterations <= sol.mission.solver.max_iterations
    assert_merit_monotone(sol)


def test_there_are_mission_files():
    assert PAPER in MISSION_FILES


# --------------------------------------------------------------------------- small missions


@pytest.mark.parametrize("name", list(small.FEASIBLE))
def test_small_missions(name):
    sol = ntgdsl.solve(small.load(name), backend="piqp")
    assert sol.converged, (sol.result.message, sol.result.violations[:3])
    assert verify(sol).ok, str(verify(sol))
    assert sol.iterations <= sol.mission.solver.max_iterations
    assert_merit_monotone(sol)
    assert sol.result.violations == []
    assert sol.result.violation <= sol.mission.solver_scales.feasibility_tolerance


def test_iteration_limit_is_respected():
    text = small.two_robots_equals().replace('backend = "piqp"', 'backend = "piqp"\nmax_iterations = 2')
    sol = ntgdsl.solve(ntgdsl.loads_mission(text))
    assert sol.iterations <= 2
    assert sol.status is Status.ITERATION_LIMIT
    assert "iteration limit" in sol.status.message and "time" not in sol.status.message


def test_time_limit_has_its_own_status():
    """A solve stopped by ``time_limit`` says time_limit (not iteration_limit), with the limit in its message,
    and the CLI exits 1 (no solution) with that status in --json."""
    text = small.two_robots_equals().replace('backend = "piqp"', 'backend = "piqp"\ntime_limit = 1e-9')
    sol = ntgdsl.solve(ntgdsl.loads_mission(text))
    assert sol.status is Status.TIME_LIMIT and sol.status.value == "time_limit"
    assert sol.result.message == "time limit 1e-09 s reached"


def test_cli_time_limit_exits_1_with_its_status(tmp_path):
    """``ntg solve --json`` of a solve stopped by its time limit: exit 1 and the status time_limit."""
    f = tmp_path / "quick.toml"
    f.write_text(small.two_robots_equals().replace('backend = "piqp"', 'backend = "piqp"\ntime_limit = 1e-9'))
    r = runner.invoke(app, ["solve", "--no-log", "--json", str(f)])
    assert r.exit_code == 1, r.output
    assert json.loads(r.stdout.splitlines()[0])["status"] == "time_limit"


# --------------------------------------------------------------------------- infeasible


@pytest.fixture(scope="module")
def infeasible_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("missions") / "infeasible_separation.toml"
    path.write_text(small.infeasible_separation())
    return path


def test_infeasible_mission_is_reported():
    m = small.load("infeasible_separation")
    ntgdsl.check_temporal(m)  # the timing alone is fine
    sol = ntgdsl.solve(m, backend="piqp")
    assert sol.status is Status.INFEASIBLE
    assert not sol.converged
    assert sol.result.violations
    first = sol.result.violations[0]
    assert "separation" in first and "r1" in first and "r2" in first
    assert sol.result.violation > sol.mission.solver_scales.feasibility_tolerance
    rep = verify(sol)
    assert not rep["separation"].ok and set(rep["separation"].robots) == {"r1", "r2"}
    d = sol.to_dict()
    assert d["status"] == "infeasible" and d["violations"] == sol.result.violations
    assert sol.iterations <= sol.mission.solver.max_iterations


def test_cli_infeasible_exits_1_without_traceback(infeasible_file):
    r = runner.invoke(app, ["solve", "--no-log", str(infeasible_file)])
    assert r.exit_code == 1, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)
    assert "Traceback" not in r.output
    assert "separation" in r.output and "infeasible" in r.output


def test_cli_json_lines(tmp_path, infeasible_file):
    files = []
    for name in ("one_robot_one_target", "two_robots_before"):
        p = tmp_path / f"{name}.toml"
        p.write_text(small.FEASIBLE[name]())
        files.append(p)
    r = runner.invoke(app, ["solve", "--no-log", "--json", *map(str, files)])
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.stdout.splitlines() if ln.strip()]
    assert len(lines) == 2
    for line, path in zip(lines, files, strict=True):
        d = json.loads(line)
        for key in ("mission", "status", "cost", "iterations", "solve_time", "backend", "robots"):
            assert key in d, key
        assert d["mission"] == path.stem and d["status"] == "converged" and d["backend"] == "piqp"
        assert isinstance(d["cost"], float) and d["cost"] > 0 and d["iterations"] >= 1 and d["solve_time"] > 0
        for robot in d["robots"]:
            assert robot["name"] and robot["segments"]
            for s in robot["segments"]:
                assert set(s) >= {"name", "kind", "activity", "target", "start", "end"}
                assert s["kind"] in ("transit", "action") and s["end"] > s["start"]
    # a failing mission among them: exit 1, its line says infeasible and lists violations
    r = runner.invoke(app, ["solve", "--no-log", "--json", str(files[0]), str(infeasible_file)])
    assert r.exit_code == 1
    assert "Traceback" not in r.output
    objs = [json.loads(ln) for ln in r.stdout.splitlines() if ln.strip()]
    assert [o["status"] for o in objs] == ["converged", "infeasible"]
    assert any("separation" in v for v in objs[1]["violations"])


@pytest.mark.slow
def test_cli_json_lines_name_every_file_in_order(tmp_path, infeasible_file):
    """With --json every file gets one line, in input order: a bad file 'invalid' with its problems (key path
    and message), a timing contradiction 'invalid' with its statements; the exit code is the worst (2)."""
    good = tmp_path / "good.toml"
    good.write_text(small.one_robot_one_target())
    bad = tmp_path / "bad.toml"
    bad.write_text(small.one_robot_one_target().replace("radius = 2.0", "radius = -2.0\ncolour = 1"))
    late = tmp_path / "late.toml"
    late.write_text(small.one_robot_one_target().replace("min_duration = 1.0", "min_duration = 1.0, latest_end = 2.0"))
    r = runner.invoke(app, ["solve", "--no-log", "--json", str(good), str(bad), str(late), str(infeasible_file)])
    assert r.exit_code == 2, r.output
    objs = [json.loads(ln) for ln in r.stdout.splitlines() if ln.strip()]
    assert [o["file"] for o in objs] == [str(good), str(bad), str(late), str(infeasible_file)]
    assert [o["status"] for o in objs] == ["converged", "invalid", "invalid", "infeasible"]
    assert objs[1]["mission"] == str(bad)
    assert objs[1]["problems"] == [
        {"path": "targets[0].colour", "message": "unknown key 'colour' (valid: name, position, radius)"},
        {"path": "targets[0].radius", "message": "must be > 0 [m], got -2.0"},
    ]
    assert objs[2]["problems"][0]["message"].startswith("inconsistent timing, these statements cannot all hold: ")
    assert "r1.look latest_end 2 s" in objs[2]["cycle"]
    # every statement of the contradiction at its key path: the whole first (at the first one's), then one by one
    assert len(objs[2]["paths"]) == len(objs[2]["cycle"]) and all(objs[2]["paths"])
    assert objs[2]["problems"][0]["path"] == objs[2]["paths"][0]
    statements = zip(objs[2]["cycle"], objs[2]["paths"], strict=True)
    assert objs[2]["problems"][1:] == [{"path": p, "message": c} for c, p in statements]
    assert {"path": "robots[0].activities[0].latest_end", "message": "r1.look latest_end 2 s"} in objs[2]["problems"]
    assert f"{bad}: targets[0].radius: must be > 0 [m]" in r.stderr  # still told on stderr too
    # the worst over files: an invalid file after a failed plan is still 2, a failed plan alone 1
    r = runner.invoke(app, ["solve", "--no-log", "--json", str(infeasible_file), str(bad)])
    assert r.exit_code == 2 and [json.loads(ln)["status"] for ln in r.stdout.splitlines()] == ["infeasible", "invalid"]


def test_cli_unknown_backend_is_a_usage_error(tmp_path):
    """-b with a backend that is not installed exits 2 before planning anything, naming the installed ones."""
    good = tmp_path / "good.toml"
    good.write_text(small.one_robot_one_target())
    r = runner.invoke(app, ["solve", "--no-log", "--json", "-b", "nosuch", str(good), str(good)])
    assert r.exit_code == 2 and r.stdout == ""
    assert "error: --backend: unknown or not installed backend 'nosuch' (installed: " in r.stderr


def test_progress_callback_sees_every_iteration():
    """solve(on_iteration=...) hands over each SQP iteration as it ends: the same records, in order,
    as the history the result keeps (the CLI's progress line is drawn from them)."""
    seen = []
    sol = ntgdsl.solve(small.load("two_robots_before"), "piqp", on_iteration=seen.append)
    assert sol.converged
    assert seen == sol.result.history
    assert [it.k for it in seen] == list(range(len(seen)))
