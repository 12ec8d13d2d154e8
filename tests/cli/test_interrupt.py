"""Interrupting a solve keeps what it did: Ctrl-C or SIGTERM during the SQP ends it at its last accepted iterate,
which is logged (status ``interrupted``) before the command exits 130; the files after it are not run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ntg_cli.main import app
from ntgdsl.io.mcap_ import read_mcap
from ntgdsl.mission import scenarios
from ntgdsl.sqp.result import Status
from ntgdsl.sqp.trust_region import Sqp

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "missions" / "lian_murray_2003.toml"
runner = CliRunner()


def interrupt_at(monkeypatch: pytest.MonkeyPatch, k_stop: int) -> None:
    """Ctrl-C as SQP iteration ``k_stop`` (0-based) starts, in every solve of the test."""
    original = Sqp._iteration

    def interrupted(self: Sqp, it, k):  # noqa: ANN001, ANN202
        if k == k_stop:
            raise KeyboardInterrupt
        return original(self, it, k)

    monkeypatch.setattr(Sqp, "_iteration", interrupted)


def test_ctrl_c_in_the_sqp_logs_the_last_iterate_and_exits_130(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C as the fourth SQP iteration starts: the log holds the plan after three, the very iterate that a solve
    limited to three iterations ends at; the second file is not run."""
    import ntgdsl

    paper = ntgdsl.load_mission(PAPER)
    three = ntgdsl.solve(paper.model_copy(update={"solver": paper.solver.model_copy(update={"max_iterations": 3})}))
    assert three.result.iterations == 3
    interrupt_at(monkeypatch, 3)
    second = tmp_path / "second.toml"
    second.write_text(PAPER.read_text(encoding="utf-8"), encoding="utf-8")
    r = runner.invoke(app, ["solve", str(PAPER), str(second), "-o", str(tmp_path), "--json"])
    assert r.exit_code == 130, r.output
    assert "interrupted: solve stopped; the last iterate is logged in" in r.stderr
    records = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    assert [d["status"] for d in records] == ["interrupted"]  # the second file never ran
    log = read_mcap(tmp_path / "lian_murray_2003.mcap")
    assert log.plan["status"] == Status.INTERRUPTED.value and log.plan["iterations"] == 3
    assert float(log.metadata["result"]["cost"]) == pytest.approx(three.cost, rel=1e-12)
    assert not (tmp_path / "second.mcap").exists()


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="SIGTERM")
def test_sigterm_during_a_32_robot_crossing_leaves_a_valid_log(tmp_path: Path) -> None:
    """The issue's case, as a user's process manager would stop it: SIGTERM once the SQP runs (its debug lines name
    the iterations); the log is complete for two independent readers (ours and the mcap library's), its status
    ``interrupted`` with the iterations done."""
    from mcap.reader import make_reader

    mission = tmp_path / "crossings32.toml"
    mission.write_text(scenarios.crossings(32, 4).to_toml(), encoding="utf-8")
    log = tmp_path / "c.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "ntg_cli.main", "-vv", "solve", str(mission), "-o", str(log)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "COLUMNS": "200"},
    )
    assert proc.stderr is not None
    t0 = time.monotonic()
    for line in proc.stderr:  # wait for the SQP's second iteration
        if "it  1 " in line or time.monotonic() - t0 > 120:
            break
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-2000:]
    assert f"the last iterate is logged in {log}" in err
    summary = read_mcap(log)
    assert summary.plan["status"] == "interrupted" and summary.plan["iterations"] >= 2
    with log.open("rb") as f:
        reader = make_reader(f)
        topics = {c.topic for c in reader.get_summary().channels.values()}
        plans = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/plan"])]
    assert "/plan" in topics and plans[0]["status"] == "interrupted"
    assert len(plans[0]["robots"]) == 32


def test_in_python_the_interrupt_carries_the_plan_of_the_last_iterate(monkeypatch: pytest.MonkeyPatch) -> None:
    import ntgdsl

    interrupt_at(monkeypatch, 2)
    with pytest.raises(ntgdsl.Interrupted) as e:
        ntgdsl.solve(PAPER)
    plan = e.value.partial
    assert isinstance(plan, ntgdsl.Solution) and isinstance(e.value, KeyboardInterrupt)
    assert plan.status is Status.INTERRUPTED and plan.result.iterations == 2
    assert plan.result.message == "interrupted after 2 SQP iterations"
