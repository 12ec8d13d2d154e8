"""Closed-loop simulation (ntg simulate): events files and their errors, the executed motion read back from
the MCAP log (keeps out of zones from their appearance on, keeps the separation between ticks too, a held-up
robot stands still, the final plan keeps every relation), failed re-solves, the CLI's exit codes."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import ntgdsl
from ntg_cli.main import app
from ntgdsl.errors import EventsError
from ntgdsl.io.mcap_ import read_mcap
from ntgdsl.io.mcap_.layout import log_layout
from ntgdsl.mission.events import apply_event, loads_events
from ntgdsl.temporal.network import relation_holds

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "missions" / "lian_murray_2003.toml"
POPUP = REPO / "missions" / "popup_threat.toml"
POPUP_EVENTS = REPO / "missions" / "events" / "popup_threat.events.toml"
runner = CliRunner()

EVENTS = """
[[events]]
at = 5.0
add_zone = { name = "popup", center = [90.0, 160.0], radius = 10.0 }
[[events]]
at = 8.0
delay = { robot = "uav3", seconds = 2.0 }
"""


@pytest.fixture(scope="module")
def paper_mission() -> ntgdsl.Mission:
    return ntgdsl.load_mission(PAPER)


@pytest.fixture(scope="module")
def simulated(tmp_path_factory) -> tuple[Path, list[dict], object]:
    """`ntg simulate` of the paper mission with a pop-up zone and a delay, --json, read back."""
    d = tmp_path_factory.mktemp("sim")
    events = d / "paper.events.toml"
    events.write_text(EVENTS)
    log = d / "paper.mcap"
    res = runner.invoke(app, ["simulate", str(PAPER), "--events", str(events), "-o", str(log), "--json"])
    assert res.exit_code == 0, res.output
    lines = [json.loads(x) for x in res.stdout.splitlines() if x.strip()]
    return log, lines, read_mcap(log)


def hermite(st: dict[str, np.ndarray], sub: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Positions between ticks: the cubic Hermite curve through the ticks' positions and velocities."""
    t, x, y, vx, vy = (st[k] for k in ("t", "x", "y", "vx", "vy"))
    u = np.linspace(0.0, 1.0, sub, endpoint=False)[None, :]
    h = np.diff(t)[:, None]
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2

    def curve(p, v):  # noqa: E306
        return (h00 * p[:-1, None] + h10 * h * v[:-1, None] + h01 * p[1:, None] + h11 * h * v[1:, None]).ravel()

    return np.append(curve(x, vx), x[-1]), np.append(curve(y, vy), y[-1])


# --------------------------------------------------------------------------- events files


def test_the_shipped_events_file_is_valid():
    """missions/events/popup_threat.events.toml checks against its mission (and is not itself a mission)."""
    mission = ntgdsl.load_mission(POPUP)
    events = ntgdsl.load_events(POPUP_EVENTS, mission)
    assert [e.kind for e in events] == ["add_zone", "delay", "remove_zone"]
    assert POPUP_EVENTS not in sorted((REPO / "missions").glob("*.toml"))


@pytest.mark.parametrize(
    "text, problem",
    [
        (
            "[[events]]\nat = 1.0\nadd_zone = { name = 'z', center = [0, 0], radius = 1 }\nflood = 3",
            "events[0].flood: unknown key 'flood' (valid: at, add_zone, remove_zone, move_target, delay, remove_robot)",
        ),
        ("[[events]]\nremove_zone = 'z'", "events[0].at: required key is missing"),
        ("[[events]]\nat = -1\nremove_robot = 'uav1'", "events[0].at: must be a number >= 0 [s], got -1"),
        ("[[events]]\nat = 1\nremove_robot = 'uav1'\nremove_zone = 'x'", "events[0]: needs exactly one of"),
        (
            "[[events]]\nat = 8\ndelay = { robot = 'uav9', seconds = 2 }",
            "events[0].delay.robot: unknown robot 'uav9' at t = 8 s (robots then: uav1, uav2, uav3)",
        ),
        (
            "[[events]]\nat = 8\ndelay = { robot = 'uav1', seconds = -2 }",
            "events[0].delay.seconds: must be a number > 0, got -2",
        ),
        (
            "[[events]]\nat = 8\nremove_zone = 'sam'",
            "events[0].remove_zone: unknown zone 'sam' at t = 8 s (zones then: none)",
        ),
        (
            "[[events]]\nat = 8\nmove_target = { name = 'c', position = [1, 2, 3] }",
            "events[0].move_target.position: expected [x, y] (2 finite numbers) [m], got [1, 2, 3]",
        ),
        (
            "[[events]]\nat = 1\nremove_robot = 'uav3'\n[[events]]\nat = 2\ndelay = { robot = 'uav3', seconds = 1 }",
            "events[1].delay.robot: unknown robot 'uav3' at t = 2 s (robots then: uav1, uav2)",
        ),
        (
            "[[events]]\nat = 1\nadd_zone = { name = 'a', center = [0, 0], radius = 1 }",
            "events[0].add_zone.name: 'a' is taken at t = 1 s",
        ),
        ("events = 3", "events: expected an array of tables [[events]], got 3"),
        ("at = 3", "at: unknown key 'at' (valid: events, an array of tables [[events]])"),
    ],
)
def test_bad_events_are_reported_with_key_path_and_choices(paper_mission, text, problem):
    """Every problem of an events file names the file, the key path, the value and the valid choices."""
    with pytest.raises(EventsError) as e:
        loads_events(text, paper_mission, source="x.events.toml")
    assert f"x.events.toml: {problem}" in str(e.value)


def test_a_unicycle_cannot_be_delayed():
    """A unicycle cannot stand still: delaying one is refused."""
    m = ntgdsl.load_mission(REPO / "missions" / "unicycle_patrol.toml")
    name = m.robots[0].name
    with pytest.raises(EventsError, match="cannot stand still"):
        loads_events(f"[[events]]\nat = 1\ndelay = {{ robot = '{name}', seconds = 1 }}", m)


def test_events_change_the_world(paper_mission):
    """add_zone, remove_zone, move_target and remove_robot give the mission after them; delay leaves it."""
    evs = loads_events(
        EVENTS + "[[events]]\nat = 9\nmove_target = { name = 'c', position = [151, 249] }\n"
        "[[events]]\nat = 10\nremove_zone = 'popup'\n[[events]]\nat = 11\nremove_robot = 'uav2'\n",
        paper_mission,
    )
    m = paper_mission
    m, _ = apply_event(m, evs[0])
    assert [z.name for z in m.zones] == ["popup"]
    assert apply_event(m, evs[1])[0] is m
    m, _ = apply_event(m, evs[2])
    assert m.target("c").position == (151.0, 249.0)
    m, _ = apply_event(m, evs[3])
    assert m.zones == []
    m, dropped = apply_event(m, evs[4])
    assert [r.name for r in m.robots] == ["uav1", "uav3"] and len(dropped) == 1 and len(m.relations) == 1


def test_a_stopped_robot_postpones_its_plan():
    """postponed(): the robot stands still over [t, t + d] and then flies the rest of its plan d later; the others
    and its history are unchanged."""
    from ntgdsl.replanning.replanned import postponed

    plan = ntgdsl.solve(ntgdsl.load_mission(PAPER))
    late = postponed(plan, "uav3", 8.0, 2.0)
    s = late.sample(np.linspace(8.0, 10.0, 41))["uav3"]
    assert np.ptp(s["x"]) < 1e-12 and np.ptp(s["y"]) < 1e-12
    t = np.linspace(10.0, plan.horizon, 500)
    a, b = late.sample(t), plan.sample(t - 2.0)
    assert np.hypot(a["uav3"]["x"] - b["uav3"]["x"], a["uav3"]["y"] - b["uav3"]["y"]).max() < 1e-6
    t = np.linspace(0.0, plan.horizon, 500)
    a, b = late.sample(t), plan.sample(t)
    for r in ("uav1", "uav2"):
        assert np.array_equal(a[r]["x"], b[r]["x"])
    assert late.robots()[2].segments[-1].end == pytest.approx(plan.robots()[2].segments[-1].end + 2.0)


# --------------------------------------------------------------------------- end to end, read back


@pytest.mark.slow
def test_json_lines_are_one_per_replan_then_a_summary(simulated):
    """--json: a replan line per planning call (the first solve too), then the summary."""
    log, lines, _ = simulated
    replans, summary = lines[:-1], lines[-1]
    assert all(d["kind"] == "replan" for d in replans)
    assert set(replans[0]) == {"kind", "t", "trigger", "status", "iterations", "solve_time", "cost", "warm"}
    assert replans[0]["trigger"] == "initial" and not replans[0]["warm"]
    triggers = [d["trigger"] for d in replans]
    assert "add_zone" in triggers and "delay" in triggers and "period" in triggers
    assert summary == {
        "kind": "summary",
        "mission": "lian_murray_2003",
        "status": "completed",
        "replans": len(replans) - 1,
        "min_separation": summary["min_separation"],
        "min_zone_clearance": summary["min_zone_clearance"],
        "violations": [],
        "log": str(log),
    }
    assert summary["min_separation"] >= 5.0 - 1e-3
    assert summary["min_zone_clearance"] >= -1e-2  # the 1 cm the verdict allows for straight chords
    period = [d for d in replans if d["trigger"] == "period"]
    assert all(d["status"] == "converged" and d["warm"] for d in period)


def test_the_executed_motion_keeps_out_of_the_zone_from_its_appearance_on(simulated):
    """No robot is in the pop-up zone from t = 5 s on, at the ticks nor between them."""
    _, _, lg = simulated
    for r, st in lg.states().items():
        sel = st["t"] >= 5.0
        assert np.hypot(st["x"][sel] - 90.0, st["y"][sel] - 160.0).min() >= 10.0 - 1e-6, r
        x, y = hermite({k: v[sel] for k, v in st.items() if k != "segment"})
        assert np.hypot(x - 90.0, y - 160.0).min() >= 10.0 - 1e-2, r


def test_the_executed_motion_keeps_the_separation_also_between_ticks(simulated):
    """Every two robots stay 5 m apart at the ticks and on the Hermite curves between them."""
    _, _, lg = simulated
    st = lg.states()
    names = list(st)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.array_equal(st[a]["t"], st[b]["t"])
            d = np.hypot(st[a]["x"] - st[b]["x"], st[a]["y"] - st[b]["y"])
            assert d.min() >= 5.0 - 1e-6, (a, b)
            xa, ya = hermite(st[a])
            xb, yb = hermite(st[b])
            assert np.hypot(xa - xb, ya - yb).min() >= 5.0 - 1e-2, (a, b)


def test_a_held_up_robot_stands_still(simulated):
    """uav3, held up at 8 s for 2 s, does not move in between (and moves before and after)."""
    _, _, lg = simulated
    st = lg.states()["uav3"]
    held = (st["t"] >= 8.0) & (st["t"] <= 10.0)
    assert held.sum() >= 20
    assert np.all(st["x"][held & (st["t"] < 10.0)] == st["x"][held][0])  # the simulator holds it: exactly
    assert np.all(st["y"][held & (st["t"] < 10.0)] == st["y"][held][0])
    # at 10 s it goes on along the re-solved plan, whose start is the held position to a QP's rounding
    assert np.ptp(st["x"][held]) <= 1e-9 and np.ptp(st["y"][held]) <= 1e-9
    assert np.all(st["speed"][(st["t"] > 8.0) & (st["t"] < 10.0)] == 0.0)
    assert st["speed"][st["t"] > 10.5].max() > 1.0


def test_the_final_plan_keeps_every_relation(simulated, paper_mission):
    """The last /plan (history and last re-solve) meets both relations and every min_duration."""
    _, _, lg = simulated
    plan = lg.messages_by_topic["/plan"][-1][1]
    sched = {
        f"{r['name']}.{s['activity']}": (s["start"], s["end"])
        for r in plan["robots"]
        for s in r["segments"]
        if s["kind"] == "action"
    }
    for rel in paper_mission.relations:
        x, y = sched[rel.first], sched[rel.second]
        if rel.relation == "equals":
            assert x == pytest.approx(y, abs=1e-6)
        else:
            assert relation_holds(rel.relation, x, y, paper_mission.mission.temporal_margin - 1e-6)
    for robot in paper_mission.robots:
        for act in robot.activities:
            s, e = sched[f"{robot.name}.{act.name}"]
            assert e - s >= act.min_duration - 1e-6


@pytest.mark.slow
def test_the_log_holds_replans_scene_updates_and_events(simulated):
    """/replan one per planning call, /plan as many, /scene updated when the zone appears, /log the events."""
    log, lines, lg = simulated
    by = lg.messages_by_topic
    assert len(by["/replan"]) == len(by["/plan"]) == len(lines) - 1
    assert by["/replan"][0][1]["trigger"] == "initial"
    zones = [(ns, [e["id"] for e in m["entities"] if e["id"].startswith("zone/")]) for ns, m in by["/scene"]]
    assert zones[0][1] == [] and any("zone/popup" in ids for _, ids in zones)
    text = [m for _, m in lg.log_lines()]
    assert any("zone 'popup' appears" in t for t in text) and any("held up" in t for t in text)
    assert any(t == "uav2 starts strike_b" for t in text)
    assert lg.metadata["result"]["status"] == "completed"
    assert any(c.topic == "/replan" and c.schema == "ntg.Replan" for c in lg.channels)
    doctor = shutil.which("pymcap-cli") or str(Path(sys.executable).parent / "pymcap-cli")
    if Path(doctor).exists():
        assert subprocess.run([doctor, "doctor", str(log)], capture_output=True).returncode == 0


def _validate_every_message(path: Path) -> set[str]:
    """Every message against its channel's schema, read back from the file; the schema names seen."""
    import jsonschema

    from ntgdsl.io.mcap_ import iter_messages

    seen = set()
    for _, name, schema, _, msg in iter_messages(path):
        jsonschema.validators.validator_for(schema, default=jsonschema.Draft202012Validator)(schema).validate(msg)
        seen.add(name)
    return seen


@pytest.mark.slow
def test_every_message_validates_against_its_schema(simulated):
    """The simulation log's messages, /replan included, validate against the schemas stored in the file."""
    log, _, _ = simulated
    assert "ntg.Replan" in _validate_every_message(log)


@pytest.mark.slow
def test_plot_and_layout_of_a_simulation_log(simulated, tmp_path):
    """`ntg plot` draws a simulation log (executed over first plan, zones with times); its layout plots the
    re-solves' iterations and their solve times [s] in panels of their own (quantities of different units never share
    an axis), both panels in the layout's tree."""
    log, _, _ = simulated
    res = runner.invoke(app, ["plot", str(log), "-o", str(tmp_path / "sim.png")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "sim.png").stat().st_size > 10_000
    layout = log_layout(log)
    cfg = layout["configById"]
    assert [p["value"] for p in cfg["Plot!ntg-cost"]["paths"]] == ["/replan.iterations"]
    assert [p["value"] for p in cfg["Plot!ntg-replan-time"]["paths"]] == ["/replan.solve_time"]
    assert "[s]" in cfg["Plot!ntg-replan-time"]["title"]

    def panels(node):
        return {node} if isinstance(node, str) else panels(node["first"]) | panels(node["second"])

    assert panels(layout["layout"]) == set(cfg)


@pytest.mark.slow
def test_the_popup_threat_example_completes(tmp_path):
    """The shipped example: a zone pops up, a robot is held up, a zone vanishes; it completes."""
    res = runner.invoke(app, ["simulate", str(POPUP), "--events", str(POPUP_EVENTS), "-o", str(tmp_path / "p.mcap")])
    assert res.exit_code == 0, res.output
    assert "simulation completed" in res.stdout


@pytest.mark.slow
def test_a_mission_with_either_order_statements_simulates_to_the_end(tmp_path):
    """shared_tower (each tower visit before or after the others'): every re-solve keeps the order chosen at
    the start, and the last /plan meets one allowed relation of every statement, the same one throughout."""
    mission = ntgdsl.load_mission(REPO / "missions" / "shared_tower.toml")
    log = tmp_path / "tower.mcap"
    res = runner.invoke(app, ["simulate", str(mission.source), "-o", str(log), "--json", "--period", "5"])
    assert res.exit_code == 0, res.output
    lines = [json.loads(x) for x in res.stdout.splitlines() if x.strip()]
    assert lines[-1]["status"] == "completed" and all(x["status"] == "converged" for x in lines[:-1])
    margin = mission.mission.temporal_margin - 1e-6
    orders = []
    for _, plan in read_mcap(log).messages_by_topic["/plan"]:
        sched = {
            f"{r['name']}.{s['activity']}": (s["start"], s["end"])
            for r in plan["robots"]
            for s in r["segments"]
            if s["kind"] == "action"
        }
        orders.append(
            [
                next(
                    (r for r in rel.alternatives if relation_holds(r, sched[rel.first], sched[rel.second], margin)),
                    None,
                )
                for rel in mission.relations
            ]
        )
    assert None not in orders[-1] and all(o == orders[0] for o in orders)
    assert all("choices" in plan for _, plan in read_mcap(log).messages_by_topic["/plan"])
    _validate_every_message(log)


# --------------------------------------------------------------------------- failing re-solves and bad input


@pytest.mark.slow
def test_a_zone_on_the_only_way_fails_without_a_traceback(tmp_path):
    """A zone dropped over target c: no feasible re-solve; the robots keep the last plan as far as it is safe,
    never enter the zone, and the run fails (exit 1) saying so."""
    events = tmp_path / "block.events.toml"
    events.write_text("[[events]]\nat = 5.0\nadd_zone = { name = 'wall', center = [150.0, 250.0], radius = 30.0 }\n")
    log = tmp_path / "block.mcap"
    res = runner.invoke(app, ["simulate", str(PAPER), "--events", str(events), "-o", str(log), "--json"])
    assert res.exit_code == 1, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit)
    summary = json.loads(res.stdout.splitlines()[-1])
    assert summary["status"] == "failed" and any("did not finish" in v for v in summary["violations"])
    lg = read_mcap(log)
    assert any("no feasible plan" in m for _, m in lg.log_lines())
    assert any("stops at" in m for _, m in lg.log_lines())
    _validate_every_message(log)
    for st in lg.states().values():
        sel = st["t"] >= 5.0
        assert np.hypot(st["x"][sel] - 150.0, st["y"][sel] - 250.0).min() >= 30.0 - 1e-2


@pytest.mark.slow
def test_a_removed_robot_stops_being_planned(tmp_path):
    """remove_robot: the others complete; its relation is dropped with a warning in the log."""
    events = tmp_path / "lost.events.toml"
    events.write_text("[[events]]\nat = 4.0\nremove_robot = 'uav2'\n")
    log = tmp_path / "lost.mcap"
    res = runner.invoke(app, ["simulate", str(PAPER), "--events", str(events), "-o", str(log)])
    assert res.exit_code == 0, res.output
    lg = read_mcap(log)
    assert lg.states()["uav2"]["t"].max() <= 4.0
    assert [r["name"] for r in lg.messages_by_topic["/plan"][-1][1]["robots"]] == ["uav1", "uav3"]
    assert any("relation 'uav2.strike_b before uav1.look_b' dropped" in m for _, m in lg.log_lines())


@pytest.mark.parametrize(
    "args, words",
    [
        (["--period", "0"], "--period must be a number > 0 [s], got 0"),
        (["--noise", "-1"], "--noise must be a number >= 0 [m], got -1"),
        (["-o", "x.txt"], "expected a file ending in .mcap"),
        (["--events", "missing.toml"], "missing.toml: no such file"),
    ],
)
def test_bad_input_exits_2(args, words, tmp_path):
    """Bad options and files exit 2 with the reason, no traceback."""
    res = runner.invoke(app, ["simulate", str(PAPER), *args])
    assert res.exit_code == 2
    assert words in res.output


@pytest.mark.slow
def test_noise_moves_the_robots_and_the_plans_follow(tmp_path):
    """With position noise the robots' states scatter; every re-solve still starts from them and converges."""
    res = runner.invoke(
        app, ["simulate", str(POPUP), "--noise", "0.05", "--seed", "3", "-o", str(tmp_path / "n.mcap"), "--json"]
    )
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert res.exit_code in (0, 1), res.output
    assert all(d["status"] == "converged" for d in lines[:-1] if d["kind"] == "replan")


@pytest.mark.slow
def test_ctrl_c_ends_a_simulation_with_130_and_no_file(tmp_path):
    """Ctrl+C while the closed loop runs (no live view): exit 130, one 'interrupted' line and no traceback, and
    neither the log nor a temporary file is left (the log is written only once the run is complete)."""
    import signal
    import time

    out = tmp_path / "stdout.txt"
    with out.open("w") as o:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ntg_cli.main",
                "simulate",
                str(REPO / "missions" / "unicycle_patrol.toml"),
                "--period",
                "0.1",
                "-o",
                str(tmp_path / "run.mcap"),
            ],
            cwd=REPO,
            stdout=o,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
    try:
        end = time.monotonic() + 60
        while out.read_text().count("period") < 2 and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.05)  # under way: two periodic re-solves done (of about 300)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted: simulation stopped" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stdout.txt"]


@pytest.mark.slow
def test_a_margin_of_three_noise_sigmas_keeps_a_noisy_run_out_of_the_zones(tmp_path):
    """``single_robot_threats`` flies along the edges of its threat zones. With position noise of 0.2 m per tick the
    executed path enters a zone (the run fails, and says how deep); with ``[solver] margin = 0.6`` (3 sigma, the
    advice of the docs) every plan keeps 0.6 m more from the zones and the same run completes, its closest approach
    to a zone reported and outside it."""
    text = (REPO / "missions" / "single_robot_threats.toml").read_text()
    assert "[solver]" not in text
    runs = {}
    for margin in (0.0, 0.6):
        f = tmp_path / f"m{margin}.toml"
        f.write_text(text + f"\n[solver]\nmargin = {margin}\n")
        res = runner.invoke(
            app, ["simulate", str(f), "--noise", "0.2", "--seed", "2", "-o", str(tmp_path / f"{margin}.mcap"), "--json"]
        )
        runs[margin] = (res.exit_code, json.loads(res.stdout.splitlines()[-1]))
    code, summary = runs[0.0]
    assert code == 1 and summary["status"] == "failed"
    assert any("in zone" in v for v in summary["violations"]) and summary["min_zone_clearance"] < -1e-2
    code, summary = runs[0.6]
    assert code == 0 and summary["status"] == "completed" and summary["violations"] == []
    assert summary["min_zone_clearance"] >= -1e-2


def test_a_margin_tightens_the_zones_and_the_separation_of_the_plan() -> None:
    """``with_margin``: each robot's safety radius grows by the margin, the separation by twice it, the communication
    range shrinks by twice it; the margin itself is then 0 (applying it twice changes nothing more). A plan made
    with a margin keeps it from every zone, and verifies against the mission as written."""
    from ntgdsl.mission.margin import with_margin

    m = ntgdsl.load_mission(POPUP)
    mm = m.model_copy(update={"solver": m.solver.model_copy(update={"margin": 1.5})})
    t = with_margin(mm)
    assert t.mission.separation == m.mission.separation + 3.0
    assert [r.safety_radius for r in t.robots] == [r.safety_radius + 1.5 for r in m.robots]
    assert t.solver.margin == 0.0 and with_margin(t) == t
    assert [x.radius for x in t.targets] == [x.radius for x in m.targets]
    plan = ntgdsl.solve(mm)
    assert plan.converged and ntgdsl.verify(plan).ok
    assert plan.mission.robots[0].safety_radius == m.robots[0].safety_radius  # the plan is of the mission as written
    times = np.linspace(0.0, plan.horizon, 4001)
    s = plan.sample(times)
    for r in m.robots:
        for z in m.zones:
            d = np.hypot(s[r.name]["x"] - z.center[0], s[r.name]["y"] - z.center[1]) - z.radius - r.safety_radius
            assert d.min() >= 1.5 - 1e-3, (r.name, z.name, d.min())


@pytest.mark.slow
def test_the_advised_margin_for_noise_of_five_centimetres_completes(tmp_path):
    """The docs' advice for ``--noise 0.05``, ``margin = 0.15``: ``popup_threat`` (a zone on its path) completes, every
    re-solve converged, no robot closer to a zone than the verdict's 1 cm tolerance allows."""
    text = POPUP.read_text()
    assert "[solver]" not in text
    f = tmp_path / "popup.toml"
    f.write_text(text + "\n[solver]\nmargin = 0.15\n")
    res = runner.invoke(
        app, ["simulate", str(f), "--noise", "0.05", "--seed", "3", "-o", str(tmp_path / "p.mcap"), "--json"]
    )
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert res.exit_code == 0, res.output
    assert lines[-1]["status"] == "completed" and lines[-1]["violations"] == []
    assert lines[-1]["min_zone_clearance"] >= -1e-2
    assert all(d["status"] == "converged" for d in lines[:-1])
