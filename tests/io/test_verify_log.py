"""``ntg verify LOG``: the independent check of a logged plan, from the log alone (its stored mission, /plan and the
plan's B-spline pieces), with exit codes 0 (holds), 1 (a constraint does not), 2 (not an ntg plan log)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner
from unsolved import guessed

import ntgdsl
from ntg_cli.main import app
from ntgdsl.errors import LogFileError
from ntgdsl.io.logged_plan import plan_from_log
from ntgdsl.io.mcap_ import write_mcap
from ntgdsl.mission import load_mission
from ntgdsl.mission.scenarios import swap

REPO = Path(__file__).resolve().parents[2]
MISSIONS = sorted((REPO / "missions").glob("*.toml"))
runner = CliRunner()


@pytest.mark.slow
@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_the_log_alone_verifies_as_the_plan_does(path: Path, tmp_path: Path) -> None:
    """For every shipped mission: the report from the log equals the report from the solution, check by check."""
    sol = ntgdsl.solve(path)
    log = write_mcap(sol, tmp_path / "plan.mcap")
    from_log, direct = ntgdsl.verify(plan_from_log(log)), ntgdsl.verify(sol)
    assert [(c.name, c.ok, c.worst) for c in from_log.checks] == [
        (c.name, c.ok, c.worst) for c in direct.checks if not c.name.startswith("user:")
    ]
    assert from_log.ok


def test_a_good_log_exits_0_with_the_report(tmp_path: Path) -> None:
    log = write_mcap(ntgdsl.solve(REPO / "missions" / "lian_murray_2003.toml"), tmp_path / "paper.mcap")
    r = runner.invoke(app, ["verify", str(log)])
    assert r.exit_code == 0, r.output
    assert "plan status converged" in r.output and "verify lian_murray_2003: OK" in r.output
    j = runner.invoke(app, ["verify", str(log), "--json"])
    body = json.loads(j.output)
    assert j.exit_code == 0 and body["ok"] and {c["name"] for c in body["checks"]} >= {"separation", "relations"}


def test_a_plan_that_breaks_its_mission_exits_1_naming_what_breaks(tmp_path: Path) -> None:
    """The initial guess of an antipodal swap sends every robot through the centre at once."""
    log = write_mcap(guessed(swap(6)), tmp_path / "guess.mcap")
    r = runner.invoke(app, ["verify", str(log)])
    assert r.exit_code == 1, r.output
    assert "FAILED" in r.output and "[FAIL] separation" in r.output


def test_the_stored_pieces_are_what_is_checked(tmp_path: Path) -> None:
    """Moving one control point of the logged plan into a keep-out zone makes the log's check fail there."""
    sol = ntgdsl.solve(REPO / "missions" / "single_robot_threats.toml")
    plan = plan_from_log(write_mcap(sol, tmp_path / "t.mcap"))
    assert ntgdsl.verify(plan).ok
    zone = plan.mission.zones[0]
    name, start, duration, cx, cy = plan._pieces[0][0]
    cx, cy = cx.copy(), cy.copy()
    cx[len(cx) // 2], cy[len(cy) // 2] = zone.center
    plan._pieces[0][0] = (name, start, duration, cx, cy)
    report = ntgdsl.verify(plan)
    assert not report.ok and not report["keep_out"].ok


def test_a_file_that_is_not_a_plan_log_exits_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_text("not an mcap file", encoding="utf-8")
    r = runner.invoke(app, ["verify", str(bad)])
    assert r.exit_code == 2 and "not a readable MCAP file" in r.output
    r = runner.invoke(app, ["verify", str(tmp_path / "missing.mcap")])
    assert r.exit_code == 2 and "no such file" in r.output
    assert "Traceback" not in r.output


def test_a_simulation_log_has_no_plan_to_check(tmp_path: Path) -> None:
    mission = load_mission(REPO / "missions" / "lian_murray_2003.toml")
    sim = ntgdsl.simulate(mission, [], period=100.0)
    from ntgdsl.io.mcap_.simulation import write_simulation

    log = write_simulation(sim, tmp_path / "sim.mcap")
    with pytest.raises(LogFileError, match=r"no plan_pieces\.json attachment: not the log of a plan by `ntg solve`"):
        plan_from_log(log)
    assert runner.invoke(app, ["verify", str(log)]).exit_code == 2


def test_another_mission_file_is_checked_instead_of_the_stored_one(tmp_path: Path) -> None:
    sol = ntgdsl.solve(REPO / "missions" / "lian_murray_2003.toml")
    log = write_mcap(sol, tmp_path / "paper.mcap")
    text = (REPO / "missions" / "lian_murray_2003.toml").read_text(encoding="utf-8")
    # the same mission with slower robots than the plan flies (10 m/s per axis)
    tighter = tmp_path / "tighter.toml"
    tighter.write_text(text.replace("max_input = [10.0, 10.0]", "max_input = [8.0, 8.0]"), encoding="utf-8")
    assert "max_input = [8.0, 8.0]" in tighter.read_text(encoding="utf-8")
    r = runner.invoke(app, ["verify", str(log), str(tighter)])
    assert r.exit_code == 1 and "[FAIL] input_bounds" in r.output
    other = tmp_path / "other.toml"
    other.write_text((REPO / "missions" / "unicycle_patrol.toml").read_text(encoding="utf-8"), encoding="utf-8")
    r = runner.invoke(app, ["verify", str(log), str(other)])
    assert r.exit_code == 2 and "not the robots and activities of the logged plan" in r.output
    assert np.isfinite(sol.cost)
