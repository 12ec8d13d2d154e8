"""MCAP logs: schemas, timing, independent readers, the plan re-verified from the log alone, atomic writes, CLI."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
import tomllib
from itertools import combinations, pairwise
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
import shapely
from typer.testing import CliRunner
from viewer_schema import viewer_accepts

from ntg_cli.main import app
from ntgdsl.io.mcap_ import (
    EPOCH_NS,
    ITERATION_STEP_NS,
    LogFileError,
    McapLog,
    foxglove_layout,
    inspect_mcap,
    iter_messages,
    log_layout,
    read_mcap,
    tick_times_ns,
    write_mcap,
)
from ntgdsl.mission import Mission, PolygonZone, load_mission, loads_mission
from ntgdsl.solution.solution import Solution
from ntgdsl.solve import solve
from ntgdsl.temporal.network import ALLEN_DEFINITIONS

REPO = Path(__file__).resolve().parents[2]
MISSIONS = sorted((REPO / "missions").glob("*.toml"))
PAPER = REPO / "missions" / "lian_murray_2003.toml"
runner = CliRunner()

FOXGLOVE_TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/scene/robots": "foxglove.SceneUpdate",
    "/log": "foxglove.Log",
}


def _pymcap_cli() -> str | None:
    exe = Path(sys.executable).parent / "pymcap-cli"
    return str(exe) if exe.exists() else shutil.which("pymcap-cli")


@pytest.fixture(scope="module", params=MISSIONS, ids=[p.stem for p in MISSIONS])
def logged(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> tuple[Solution, Path, McapLog]:
    """Every mission in missions/, solved with piqp and logged once per module."""
    sol = solve(load_mission(request.param), "piqp")
    path = write_mcap(sol, tmp_path_factory.mktemp("logs") / f"{request.param.stem}.mcap")
    return sol, path, read_mcap(path)


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> tuple[Solution, Path]:
    """The paper mission solved with piqp and logged."""
    sol = solve(load_mission(PAPER), "piqp")
    return sol, write_mcap(sol, tmp_path_factory.mktemp("paper") / "lian_murray_2003.mcap")


# --------------------------------------------------------------------------- file contents


@pytest.mark.slow
def test_every_message_validates_against_the_schema_stored_in_the_file(logged) -> None:
    """Every message of every channel validates against its channel's schema, read back from the file."""
    sol, path, _ = logged
    checked: dict[str, type] = {}
    counts: dict[str, int] = {}
    for topic, name, schema, _, msg in iter_messages(path):
        if name not in checked:
            cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft202012Validator)
            cls.check_schema(schema)
            assert schema["title"] == name
            checked[name] = cls
        checked[name](schema, format_checker=None).validate(msg)
        counts[topic] = counts.get(topic, 0) + 1
    assert set(checked) == {
        "ntg.Plan",
        "ntg.RobotState",
        "ntg.SqpIteration",
        "foxglove.FrameTransforms",
        "foxglove.SceneUpdate",
        "foxglove.Log",
    } | ({"foxglove.LocationFix"} if sol.mission.mission.origin is not None else set())
    assert all(counts.values())


def test_foxglove_channels_use_the_published_schema_names(logged) -> None:
    """Foxglove topics carry the exact published schema names and JSON encoding."""
    _, path, _ = logged
    info = {c.topic: c for c in inspect_mcap(path).channels}
    for topic, schema in FOXGLOVE_TOPICS.items():
        assert info[topic].schema == schema and info[topic].encoding == "json"


def test_foxglove_schemas_list_every_published_required_field() -> None:
    """The stored Foxglove schemas require the fields the published @foxglove/schemas files require."""
    from ntgdsl.io.foxglove_schemas import foxglove_schema

    req = {
        "foxglove.FrameTransform": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
        "foxglove.FrameTransforms": ["transforms"],
        "foxglove.SceneUpdate": ["deletions", "entities"],
        "foxglove.SceneEntity": [
            "timestamp",
            "frame_id",
            "id",
            "lifetime",
            "frame_locked",
            "metadata",
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
            "texts",
            "models",
        ],
        "foxglove.SceneEntityDeletion": ["timestamp", "type", "id"],
        "foxglove.LinePrimitive": [
            "type",
            "pose",
            "thickness",
            "scale_invariant",
            "points",
            "color",
            "colors",
            "indices",
        ],
        "foxglove.CylinderPrimitive": ["pose", "size", "bottom_scale", "top_scale", "color"],
        "foxglove.SpherePrimitive": ["pose", "size", "color"],
        "foxglove.CubePrimitive": ["pose", "size", "color"],
        "foxglove.ArrowPrimitive": ["pose", "shaft_length", "shaft_diameter", "head_length", "head_diameter", "color"],
        "foxglove.TextPrimitive": ["pose", "billboard", "font_size", "scale_invariant", "color", "text"],
        "foxglove.TriangleListPrimitive": ["pose", "points", "color", "colors", "indices"],
        "foxglove.ModelPrimitive": ["pose", "scale", "color", "override_color", "url", "media_type", "data"],
        "foxglove.Log": ["timestamp", "level", "message", "name", "file", "line"],
        "foxglove.Color": ["r", "g", "b", "a"],
        "foxglove.Pose": ["position", "orientation"],
        "foxglove.Vector3": ["x", "y", "z"],
        "foxglove.Point3": ["x", "y", "z"],
        "foxglove.Quaternion": ["x", "y", "z", "w"],
        "foxglove.KeyValuePair": ["key", "value"],
    }
    for name, fields in req.items():
        s = foxglove_schema(name)
        assert s["title"] == name and s["required"] == fields, name
        assert set(s["properties"]) == set(fields), name
        jsonschema.Draft202012Validator.check_schema(s)


def _sdk_fields(message: Any) -> dict[str, Any]:
    """A foxglove-sdk message decoded by protobuf's own classes and written by protobuf's JSON mapping (field names
    as declared, every field without presence present)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory

    pool = descriptor_pool.DescriptorPool()
    schema = type(message).get_schema()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return json_format.MessageToDict(
        cls.FromString(message.encode()), preserving_proto_field_name=True, always_print_fields_with_no_presence=True
    )


def test_foxglove_schemas_have_the_fields_of_the_sdk_messages() -> None:
    """Messages built with foxglove-sdk (every field set), decoded by protobuf: their fields are the stored schema's,
    required but for the ones declared optional."""
    import foxglove.messages as fm

    from ntgdsl.io.foxglove_schemas import foxglove_schema

    stamp = fm.Timestamp(sec=1, nsec=5)
    fix = fm.LocationFix(
        timestamp=stamp,
        frame_id="r1",
        latitude=47.4,
        longitude=8.5,
        position_covariance=[0.0] * 9,
        heading=0.5,
        velocity=fm.Vector3(x=1.0, y=0.0, z=0.0),
        color=fm.Color(r=1.0, g=0.0, b=0.0, a=1.0),
        metadata=[fm.KeyValuePair(key="k", value="v")],
    )
    log = fm.Log(timestamp=stamp, message="hello", name="ntg", file="x.py", line=3, level=fm.LogLevel.Info)
    for message, optional in ((fix, {"heading", "velocity", "color"}), (log, set())):
        fields = _sdk_fields(message)
        s = foxglove_schema(type(message).get_schema().name)
        assert set(s["properties"]) == set(fields), s["title"]
        assert set(s["required"]) == set(fields) - optional, s["title"]
        jsonschema.Draft202012Validator.check_schema(s)
    assert _sdk_fields(fix)["metadata"] == [{"key": "k", "value": "v"}]
    level = foxglove_schema("foxglove.Log")["properties"]["level"]["oneOf"]
    assert {c["title"]: c["const"] for c in level}["INFO"] == 2  # the enum's names and numbers, as the SDK's


def test_schemas_are_accepted_by_the_viewers_json_schema_reader(paper) -> None:
    """Every schema stored in a log passes the viewer's JSON Schema reader rules (else the topic cannot be shown)."""
    _, path = paper
    seen = set()
    for _, name, schema, _, _ in iter_messages(path):
        if name not in seen:
            viewer_accepts(schema, name)
            seen.add(name)
    assert len(seen) == 6


def _stamps(topic: str, msg: dict[str, Any]) -> list[dict[str, int]]:
    if topic == "/tf":
        return [t["timestamp"] for t in msg["transforms"]]
    if topic.startswith("/scene"):
        return [e["timestamp"] for e in msg["entities"]] + [d["timestamp"] for d in msg["deletions"]]
    return [msg["timestamp"]]


def test_timestamps_equal_log_times_which_never_decrease_per_channel(logged) -> None:
    """Every timestamp in a message equals its log time; log times are >= the epoch and monotonic per channel."""
    _, path, log = logged
    last: dict[str, int] = {}
    for topic, _, _, ns, msg in iter_messages(path):
        for st in _stamps(topic, msg):
            assert st["sec"] * 1_000_000_000 + st["nsec"] == ns, topic
        assert ns >= EPOCH_NS > 0
        assert ns >= last.get(topic, ns), topic
        last[topic] = ns
    assert log.messages_by_topic["/plan"][0][0] == EPOCH_NS
    assert log.messages_by_topic["/scene"][0][0] == EPOCH_NS
    its = [ns for ns, _ in log.messages_by_topic["/solver/iterations"]]
    assert its == [EPOCH_NS + i * ITERATION_STEP_NS for i in range(len(its))]


def test_quaternions_are_unit_and_static_scene_is_identity(logged) -> None:
    """Every rotation and orientation is a unit quaternion; static scene entities use the identity (w = 1)."""
    _, _, log = logged

    def quats(obj: Any):
        if isinstance(obj, dict):
            if set(obj) == {"x", "y", "z", "w"}:
                yield obj
            for v in obj.values():
                yield from quats(v)
        elif isinstance(obj, list):
            for v in obj:
                yield from quats(v)

    for topic in ("/tf", "/scene", "/scene/robots"):
        for _, msg in log.messages_by_topic[topic]:
            for q in quats(msg):
                assert math.isclose(math.hypot(q["x"], q["y"], q["z"], q["w"]), 1.0, abs_tol=1e-12), topic
    for q in quats(log.messages_by_topic["/scene"][0][1]):
        assert q == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def test_plan_message_is_exactly_the_solution_dict(logged) -> None:
    """/plan holds Solution.to_dict() (plus timestamp), unchanged through JSON."""
    sol, _, log = logged
    plan = dict(log.plan)
    assert plan.pop("timestamp") == {"sec": EPOCH_NS // 10**9, "nsec": 0}
    assert plan == json.loads(json.dumps(sol.to_dict()))
    assert log.messages_by_topic["/plan"][0][1] == log.plan


def test_channels_counts_and_tick_grid(logged) -> None:
    """One state, transform and marker message (and location, on the map) per tick from 0 to the horizon inclusive;
    one per SQP iteration;
    on /log a summary, two lines per action and one per branch and bound node (disjunctive relations)."""
    sol, path, log = logged
    s = inspect_mcap(path)
    counts = {c.topic: c.messages for c in s.channels}
    ticks = tick_times_ns(sol.horizon, 10.0)
    assert ticks[0] == EPOCH_NS and ticks[-1] == EPOCH_NS + round(sol.horizon * 1e9)
    assert np.all(np.diff(ticks) > 0) and np.all(np.diff(ticks) <= 100_000_000)
    expected = {
        "/plan": 1,
        "/scene": 1,
        "/tf": len(ticks),
        "/scene/robots": len(ticks),
        "/solver/iterations": len(sol.result.history),
    }
    expected |= {f"/robots/{r.name}/state": len(ticks) for r in sol.mission.robots}
    if sol.mission.mission.origin is not None:  # a geographic mission: every robot on the map too
        expected |= {f"/robots/{r.name}/location": len(ticks) for r in sol.mission.robots}
    n_actions = sum(s_.kind == "action" for rp in sol.robots() for s_ in rp.segments)
    expected["/log"] = 1 + 2 * n_actions + (len(sol.search.nodes) if sol.search is not None else 0)
    assert counts == expected
    assert s.messages == sum(expected.values())
    assert s.start_ns == EPOCH_NS and s.end_ns == ticks[-1]
    assert math.isclose(s.end, sol.horizon, abs_tol=1e-9)
    assert s.chunks >= 1 and s.compression == "zstd"
    for r in sol.mission.robots:
        t = [m["t"] for _, m in log.messages_by_topic[f"/robots/{r.name}/state"]]
        assert t == [(int(ns) - EPOCH_NS) / 1e9 for ns in ticks]


def test_states_are_exact_samples_of_the_solution(logged) -> None:
    """The logged states equal Solution.sample at the logged times."""
    sol, _, log = logged
    states = log.states()
    for r, st in states.items():
        ref = sol.sample(st["t"])[r]
        for k in ("x", "y", "vx", "vy"):
            np.testing.assert_array_equal(st[k], ref[k])
        np.testing.assert_allclose(st["speed"], np.hypot(ref["vx"], ref["vy"]), rtol=0, atol=1e-12)
        assert list(st["segment"]) == list(ref["segment"])


def test_activity_log_lines(logged) -> None:
    """/log has 'robot starts activity' at each action start and 'robot ends activity' at its end."""
    sol, _, log = logged
    lines = log.log_lines()
    assert lines[0][0] == 0.0 and sol.mission.name in lines[0][1]
    for rp in sol.robots():
        for s in rp.segments:
            if s.kind == "action":
                starts = [t for t, m in lines if m == f"{rp.name} starts {s.activity}"]
                ends = [t for t, m in lines if m == f"{rp.name} ends {s.activity}"]
                assert len(starts) == 1 and abs(starts[0] - s.start) < 1e-9
                assert len(ends) == 1 and abs(ends[0] - s.end) < 1e-9
    levels = {m["level"] for _, m in log.messages_by_topic["/log"][1:]}
    assert levels == {2}


def test_metadata_and_attachment(logged) -> None:
    """Metadata records mission, solver, result hold strings; the mission file is attached as TOML, the plan's
    B-spline pieces as JSON."""
    sol, path, log = logged
    md = log.metadata
    assert set(md) == {"mission", "solver", "result"}
    assert all(isinstance(v, str) for rec in md.values() for v in rec.values())
    source = Path(sol.mission.source).read_text(encoding="utf-8")
    if any("geojson" in z for z in tomllib.loads(source).get("zones", [])):
        # zones read from files: the log holds the mission as loaded, which reads back without them
        assert md["mission"]["toml"] == sol.mission.to_toml() and "geojson" not in md["mission"]["toml"]
        assert loads_mission(md["mission"]["toml"]) == sol.mission
    else:
        assert md["mission"]["toml"] == source
    assert md["mission"]["name"] == sol.mission.name
    for pkg in ("numpy", "scipy", "osqp", "piqp", "mcap", "ntg", "backend", "settings"):
        assert md["solver"][pkg], pkg
    assert json.loads(md["solver"]["settings"])["max_iterations"] == sol.mission.solver.max_iterations
    assert md["result"]["status"] == sol.status.value
    assert float(md["result"]["cost"]) == sol.cost and int(md["result"]["iterations"]) == sol.iterations
    toml, pieces = log.attachments
    assert toml == (Path(sol.mission.source).name, "application/toml", len(sol.mission.text.encode()))
    assert pieces[:2] == ("plan_pieces.json", "application/json")
    # the plan itself: every robot's segments with their coefficients, exactly the solution's
    stored = json.loads(log.json_attachments["plan_pieces.json"])
    for ri, robot in enumerate(sol.mission.robots):
        for p, (name, start, duration, cx, cy) in zip(stored["robots"][robot.name], sol.spline_pieces(ri), strict=True):
            assert (p["segment"], p["start"], p["duration"]) == (name, start, duration)
            assert p["cx"] == cx.tolist() and p["cy"] == cy.tolist()
    assert log.mission().model_dump() == sol.mission.model_dump()


@pytest.mark.slow
@pytest.mark.skipif(_pymcap_cli() is None, reason="pymcap-cli not installed (pip install pymcap-cli)")
def test_pymcap_cli_doctor_accepts_the_file(logged) -> None:
    """An independent reader (`pymcap-cli doctor`) finds no error in the file."""
    _, path, _ = logged
    r = subprocess.run([_pymcap_cli(), "doctor", str(path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


# --------------------------------------------------------------------------- the plan, re-verified from the log


def test_constraints_hold_on_the_logged_trajectory(logged) -> None:
    """From /plan, the state channels and the stored mission TOML alone: starts, contiguous segments,
    separation at every tick, speed bounds (logged and by finite differences), target regions during
    actions, keep-out zones, activity windows and every Allen relation."""
    _, path, _ = logged
    log = read_mcap(path)  # fresh: nothing from the solver objects
    plan = log.plan
    if plan["status"] != "converged":
        pytest.skip(f"{path.stem}: {plan['status']}; constraints are only promised for converged plans")
    m: Mission = log.mission()
    states = log.states()
    feas = m.solver_scales.feasibility_tolerance
    ttol = 1e-6

    # schedule shape
    for r in plan["robots"]:
        segs = r["segments"]
        assert segs[0]["start"] == 0.0
        for a, b in pairwise(segs):
            assert a["end"] == b["start"]
        assert all(s["end"] >= s["start"] for s in segs)
        assert max(s["end"] for s in segs) <= plan["horizon"] + ttol

    # starts
    for rb in m.robots:
        st = states[rb.name]
        assert st["t"][0] == 0.0
        assert math.dist((st["x"][0], st["y"][0]), rb.start) <= 1e-6

    # separation at common ticks (exact samples: only the solver's feasibility tolerance applies)
    sep = m.mission.separation
    if sep > 0:
        for a, b in combinations(states, 2):
            np.testing.assert_array_equal(states[a]["t"], states[b]["t"])
            d = np.hypot(states[a]["x"] - states[b]["x"], states[a]["y"] - states[b]["y"])
            assert d.min() >= sep - feas, (
                f"{a}-{b}: {d.min():.6f} m < {sep} m at t = {states[a]['t'][d.argmin()]:.2f} s"
            )
    if m.mission.communication_range is not None:
        for a, b in combinations(states, 2):
            d = np.hypot(states[a]["x"] - states[b]["x"], states[a]["y"] - states[b]["y"])
            assert d.max() <= m.mission.communication_range + feas

    # speed: logged velocity and finite differences (the mean of |u| over a tick cannot exceed its bound)
    for rb in m.robots:
        if rb.dynamics != "single_integrator" or rb.max_input is None:
            continue
        st = states[rb.name]
        dt = np.diff(st["t"])
        for _axis, key, umax in ((0, "x", rb.max_input[0]), (1, "y", rb.max_input[1])):
            v = st["v" + key]
            assert np.abs(v).max() <= umax * (1 + 1e-6) + 1e-9, (rb.name, key)
            fd = np.diff(st[key]) / dt
            assert np.abs(fd).max() <= umax * (1 + 1e-6) + 1e-6, (rb.name, key, np.abs(fd).max())

    # target regions during actions
    targets = {t.name: t for t in m.targets}
    for r in plan["robots"]:
        st = states[r["name"]]
        for s in r["segments"]:
            if s["kind"] != "action":
                continue
            sel = (st["t"] >= s["start"]) & (st["t"] <= s["end"])
            tg = targets[s["target"]]
            d = np.hypot(st["x"][sel] - tg.position[0], st["y"][sel] - tg.position[1])
            assert d.size and d.max() <= tg.radius + feas, (r["name"], s["name"], d.max())

    # keep-out zones: enforced at samples_per_segment points per segment only, so a small margin
    for z in m.zones:
        for name, st in states.items():
            if isinstance(z, PolygonZone):  # shapely's distance from the polygon, none of the solver's geometry
                pts = shapely.points(np.stack([st["x"], st["y"]], axis=1))
                poly = shapely.Polygon(z.polygon)
                assert not shapely.contains(poly, pts).any(), (name, z.name)
                r_s = next(r.safety_radius for r in m.robots if r.name == name)
                assert shapely.distance(poly, pts).min() >= r_s * 0.95 - feas, (name, z.name)
                continue
            d = np.hypot(st["x"] - z.center[0], st["y"] - z.center[1])
            assert d.min() >= z.radius * 0.95 - feas, (name, z.name, d.min())

    # activity windows and relations from the /plan times
    times = {
        f"{r['name']}.{s['activity']}": (s["start"], s["end"])
        for r in plan["robots"]
        for s in r["segments"]
        if s["kind"] == "action"
    }
    for rb in m.robots:
        for act in rb.activities:
            a, b = times[f"{rb.name}.{act.name}"]
            assert b - a >= act.min_duration - ttol
            if act.max_duration is not None:
                assert b - a <= act.max_duration + ttol
            if act.earliest_start is not None:
                assert a >= act.earliest_start - ttol
            if act.latest_end is not None:
                assert b <= act.latest_end + ttol
    margin = m.mission.temporal_margin
    chosen = {c["index"]: c["relation"] for c in plan.get("choices", [])}  # a disjunctive statement: its choice
    assert set(chosen) == {k for k, rel in enumerate(m.relations) if rel.disjunctive}
    for k, rel in enumerate(m.relations):
        if rel.disjunctive:
            assert chosen[k] in rel.alternatives
            rel = rel.resolved(chosen[k])
        x, y = times[rel.first], times[rel.second]
        pts = {"X-": x[0], "X+": x[1], "Y-": y[0], "Y+": y[1]}
        gap = rel.min_gap if rel.min_gap is not None and rel.relation in ("before", "after") else margin
        for a, op, b in ALLEN_DEFINITIONS[rel.relation]:
            if op == "=":
                assert abs(pts[a] - pts[b]) <= ttol, (rel, a, b)
            else:
                assert pts[a] + gap <= pts[b] + ttol, (rel, a, b)
                if rel.max_gap is not None and rel.relation in ("before", "after"):
                    assert pts[b] - pts[a] <= rel.max_gap + ttol


def test_paper_mission_relations_are_visible_in_the_log(paper) -> None:
    """Paper mission: uav2.strike_b ends before uav1.look_b starts; uav1 and uav3 strike c together."""
    _, path = paper
    lines = read_mcap(path).log_lines()
    at = {msg: t for t, msg in lines}
    assert at["uav2 ends strike_b"] < at["uav1 starts look_b"]
    assert at["uav1 starts strike_c"] == pytest.approx(at["uav3 starts strike_c"], abs=1e-6)
    assert at["uav1 ends strike_c"] == pytest.approx(at["uav3 ends strike_c"], abs=1e-6)


# --------------------------------------------------------------------------- writing: atomicity, options


@pytest.mark.parametrize("exc", [KeyboardInterrupt, RuntimeError])
def test_failed_write_leaves_no_file_and_no_temp_file(
    paper, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, exc: type[BaseException]
) -> None:
    """An exception (Ctrl-C included) in the middle of writing leaves neither the log nor a temporary file."""
    import mcap.writer

    sol, _ = paper
    original = mcap.writer.Writer.add_message
    calls = {"n": 0}

    def failing(self, *args, **kwargs):  # noqa: ANN001, ANN202
        calls["n"] += 1
        if calls["n"] == 300:
            raise exc("injected")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(mcap.writer.Writer, "add_message", failing)
    target = tmp_path / "out" / "m.mcap"
    with pytest.raises(exc):
        write_mcap(sol, target)
    assert calls["n"] == 300
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


@pytest.mark.slow
def test_failed_write_keeps_the_previous_log(paper, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A failed rewrite leaves an existing log under the final name untouched."""
    import ntgdsl.io.mcap_.writer as mcap_mod

    sol, _ = paper
    target = write_mcap(sol, tmp_path / "m.mcap")
    before = target.read_bytes()

    def boom(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(mcap_mod, "_metadata", boom)
    with pytest.raises(OSError):
        write_mcap(sol, target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.mcap"]


def test_written_file_has_ordinary_permissions(paper) -> None:
    """The log is readable by others like any new file (not a private temporary file)."""
    _, path = paper
    assert path.stat().st_mode & 0o044


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_rate_is_rejected_before_writing(paper, tmp_path: Path, rate: float) -> None:
    """rate must be a positive finite number [Hz]; nothing is written otherwise."""
    sol, _ = paper
    with pytest.raises(ValueError, match="rate"):
        write_mcap(sol, tmp_path / "m.mcap", rate=rate)
    assert list(tmp_path.iterdir()) == []


def test_rate_sets_the_tick_spacing(paper, tmp_path: Path) -> None:
    """At 2 Hz the states are 0.5 s apart, the last one at the horizon."""
    sol, _ = paper
    log = read_mcap(write_mcap(sol, tmp_path / "m.mcap", rate=2.0))
    t = log.states()["uav1"]["t"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(sol.horizon, abs=1e-9)
    np.testing.assert_allclose(np.diff(t)[:-1], 0.5, atol=1e-9)
    assert len(t) == math.floor(sol.horizon * 2) + 1 + (sol.horizon * 2 % 1 > 1e-9)


@pytest.mark.slow
def test_non_converged_plan_is_logged_with_its_status(tmp_path: Path) -> None:
    """A plan stopped at the iteration limit is still logged; /plan and the result record say so."""
    text = PAPER.read_text(encoding="utf-8").replace("[spline]", "[solver]\nmax_iterations = 2\n\n[spline]", 1)
    sol = solve(loads_mission(text, source=str(tmp_path / "short.toml")), "piqp")
    assert not sol.converged
    path = write_mcap(sol, tmp_path / "short.mcap")
    log = read_mcap(path)
    assert log.plan["status"] == sol.status.value != "converged"
    assert log.metadata["result"]["status"] == sol.status.value
    assert log.messages_by_topic["/log"][0][1]["level"] == 3
    for _topic, _, schema, _, msg in iter_messages(path):
        jsonschema.Draft202012Validator(schema).validate(msg)
    assert log.attachments[0][:2] == ("short.toml", "application/toml")


# --------------------------------------------------------------------------- reading errors


@pytest.mark.slow
def test_non_finite_floats_are_left_out_and_the_message_still_validates(
    paper, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A non-finite cost (JSON has no inf) is omitted from /plan and the log still validates."""
    from ntgdsl.solution.solution import Solution as Sol

    sol, _ = paper
    original = Sol.to_dict
    monkeypatch.setattr(Sol, "to_dict", lambda self: {**original(self), "cost": float("inf")})
    path = write_mcap(sol, tmp_path / "inf.mcap")
    log = read_mcap(path)
    assert "cost" not in log.plan and log.metadata["result"]["status"] == "converged"
    for _, _, schema, _, msg in iter_messages(path):
        jsonschema.Draft202012Validator(schema).validate(msg)


def test_reading_a_missing_junk_or_truncated_file_raises_log_file_error(paper, tmp_path: Path) -> None:
    """Missing, non-MCAP and truncated files raise LogFileError naming the file."""
    _, path = paper
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    for p in (tmp_path / "missing.mcap", junk, cut, tmp_path):
        with pytest.raises(LogFileError, match=re.escape(str(p))):
            read_mcap(p)


# --------------------------------------------------------------------------- layout


def test_layout_panels_refer_to_logged_topics(paper) -> None:
    """The shipped layout has a 3D panel on map (top-down), SQP and speed plots and a log panel, all on topics the log
    has."""
    _, path = paper
    layout = foxglove_layout()
    cfg = layout["configById"]
    kinds = {k.split("!")[0] for k in cfg}
    assert kinds == {"3D", "Plot", "RosOut"}
    three_d = next(v for k, v in cfg.items() if k.startswith("3D!"))
    assert three_d["followTf"] == "map" and three_d["cameraState"]["perspective"] is False
    topics = {c.topic for c in inspect_mcap(path).channels}
    fields = {"/solver/iterations": {"cost", "merit", "violation", "k"}, "/robots/uav1/state": {"speed"}}
    paths = [p["value"] for k, v in cfg.items() if k.startswith("Plot!") for p in v["paths"]]
    paths += [v["xAxisPath"]["value"] for k, v in cfg.items() if k.startswith("Plot!") and "xAxisPath" in v]
    for p in paths:
        topic, _, field = p.partition(".")
        assert topic in topics, p
        assert field in fields.get(topic, {"speed"}), p
    assert set(three_d["topics"]) <= topics
    assert next(v for k, v in cfg.items() if k.startswith("RosOut!"))["topicToRender"] == "/log"

    def panels(node: Any) -> set[str]:
        return {node} if isinstance(node, str) else panels(node["first"]) | panels(node["second"])

    assert panels(layout["layout"]) == set(cfg)


def test_layout_fitted_to_a_mission_lists_its_robots(tmp_path: Path, mission_toml) -> None:
    """With a mission, the speed plot has one series per robot and the camera is centred on the mission."""
    m = loads_mission(mission_toml())
    cfg = foxglove_layout(m)["configById"]
    assert [p["value"] for p in cfg["Plot!ntg-speed"]["paths"]] == ["/robots/r1/state.speed", "/robots/r2/state.speed"]
    cx, cy, _ = cfg["3D!ntg-map"]["cameraState"]["targetOffset"]
    assert 0 < cx < 100 and 0 < cy < 100


# --------------------------------------------------------------------------- CLI


@pytest.mark.slow
def test_cli_solve_writes_the_log_to_a_directory(tmp_path: Path) -> None:
    """`ntg solve --out DIR` writes DIR/<stem>.mcap and prints its path; --json adds a "log" key."""
    r = runner.invoke(app, ["solve", str(PAPER), "-b", "piqp", "--out", str(tmp_path / "d")])
    assert r.exit_code == 0, r.output
    target = tmp_path / "d" / "lian_murray_2003.mcap"
    assert target.is_file() and f"log: {target}" in r.stdout
    assert inspect_mcap(target).plan["mission"] == "lian_murray_2003"
    r = runner.invoke(app, ["solve", str(PAPER), "-b", "piqp", "--json", "--out", str(tmp_path / "x.mcap")])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["log"] == str(tmp_path / "x.mcap") and (tmp_path / "x.mcap").is_file()
    assert "log:" not in r.stdout


@pytest.mark.slow
def test_cli_solve_default_directory_and_no_log(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without --out the log goes to logs/<stem>.mcap; --no-log writes nothing."""
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["solve", str(PAPER), "-b", "piqp", "--no-log"])
    assert r.exit_code == 0, r.output
    assert not (tmp_path / "logs").exists() and "log:" not in r.stdout
    r = runner.invoke(app, ["solve", str(PAPER), "-b", "piqp", "--rate", "5"])
    assert r.exit_code == 0, r.output
    path = tmp_path / "logs" / "lian_murray_2003.mcap"
    assert path.is_file()
    assert sorted(p.name for p in path.parent.iterdir()) == ["lian_murray_2003.mcap"]
    n = {c.topic: c.messages for c in inspect_mcap(path).channels}["/robots/uav1/state"]
    assert n == len(tick_times_ns(inspect_mcap(path).plan["horizon"], 5.0))


@pytest.mark.parametrize(
    "args, message",
    [
        (["--out", "one.mcap", str(PAPER), str(PAPER)], "names one file"),
        (["--rate", "0", str(PAPER)], "--rate"),
        (["--rate", "-3", str(PAPER)], "--rate"),
    ],
)
def test_cli_solve_bad_log_options_exit_2_before_solving(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], message: str
) -> None:
    """A .mcap --out with several missions, or a non-positive --rate, is a usage error (exit 2), nothing solved."""
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["solve", *args])
    assert r.exit_code == 2 and message in r.stderr
    assert r.stdout == "" and list(tmp_path.iterdir()) == []


def test_cli_inspect_prints_channels_counts_and_plan(paper) -> None:
    """`ntg inspect` lists every channel with its message count, the time range, metadata and the plan table."""
    sol, path = paper
    r = runner.invoke(app, ["inspect", str(path)])
    assert r.exit_code == 0, r.output
    out = r.stdout
    for c in inspect_mcap(path).channels:
        assert re.search(rf"{re.escape(c.topic)}\s.*{re.escape(c.schema)}\s.*json\s.*\b{c.messages}\b", out), c.topic
    assert "2026-01-01T00:00:00.000Z" in out and "lian_murray_2003.toml (application/toml" in out
    for rp in sol.robots():
        for s in rp.segments:
            assert re.search(rf"\b{s.name}\b.*\b{s.start:.2f}\b.*\b{s.end:.2f}\b", out), s.name
    assert "status converged" in out and "start [s]" in out


def test_cli_inspect_bad_file_exits_2(tmp_path: Path) -> None:
    """`ntg inspect` on a missing or non-MCAP file exits 2 with a message naming it."""
    junk = tmp_path / "junk.mcap"
    junk.write_text("hello")
    for p in (tmp_path / "missing.mcap", junk):
        r = runner.invoke(app, ["inspect", str(p)])
        assert r.exit_code == 2 and str(p) in r.stderr


def _speeds(layout: dict) -> list[str]:
    return [p["value"] for p in layout["configById"]["Plot!ntg-speed"]["paths"]]


def test_cli_layout_writes_valid_json(tmp_path: Path, paper) -> None:
    """`ntg layout -o FILE` writes the layout as JSON; without -o it prints it; --mission fits it."""
    _, path = paper
    r = runner.invoke(app, ["layout", "-o", str(tmp_path / "l" / "layout.json")])
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "l" / "layout.json").read_text()) == foxglove_layout()
    r = runner.invoke(app, ["layout"])
    assert r.exit_code == 0 and json.loads(r.stdout) == foxglove_layout()
    r = runner.invoke(app, ["layout", "--mission", str(path)])  # a log: built from its data
    assert r.exit_code == 0 and json.loads(r.stdout) == log_layout(path)
    assert _speeds(log_layout(path)) == _speeds(foxglove_layout(load_mission(PAPER)))
    r = runner.invoke(app, ["layout", "--mission", str(tmp_path / "nope.toml")])
    assert r.exit_code == 2
