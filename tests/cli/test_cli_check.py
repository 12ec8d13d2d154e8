"""The `ntg check`, `ntg schema` and `ntg backends` commands."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import jsonschema
import pytest
from typer.testing import CliRunner

from ntg_cli.main import app
from ntgdsl.errors import MissionError
from ntgdsl.mission import loads_mission

runner = CliRunner()

PAPER_ACTIVITIES = ["look_a", "look_b", "strike_c", "strike_b", "hold_d", "patrol_e"]


def _schema() -> dict:
    r = runner.invoke(app, ["schema"])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_check_paper_mission(paper_mission_path: Path) -> None:
    """`ntg check` on the paper mission exits 0 and prints every activity with its earliest start."""
    r = runner.invoke(app, ["check", str(paper_mission_path)])
    assert r.exit_code == 0, r.output
    out = r.stdout
    assert "lian_murray_2003" in out and "temporally consistent" in out
    for name in PAPER_ACTIVITIES + ["uav1", "uav2", "uav3"]:
        assert re.search(rf"\b{name}\b", out), name
    # hand-computed earliest starts: uav2.strike_b at 9 s, uav1.look_a at 5 - 1/sqrt(2) s, no upper bounds
    assert re.search(r"strike_b\b.*\b9\.00\b.*\b11\.00\b", out)
    assert re.search(r"look_a\b.*\b4\.29\b.*\b6\.29\b", out)
    assert "∞" in out
    assert r.stderr == ""


def test_check_runs_from_any_cwd(paper_mission_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`ntg check` with an absolute path works whatever the working directory."""
    monkeypatch.chdir(tmp_path)
    assert runner.invoke(app, ["check", str(paper_mission_path)]).exit_code == 0


def test_schema_is_a_json_schema_that_accepts_the_paper_mission(paper_mission_path: Path) -> None:
    """`ntg schema` prints a valid JSON Schema, and the paper mission's TOML validates against it."""
    schema = _schema()
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    data = tomllib.loads(paper_mission_path.read_text(encoding="utf-8"))
    cls(schema).validate(data)


@pytest.mark.slow
def test_schema_rejects_what_the_loader_rejects(mission_dict, to_toml) -> None:
    """A misspelt key, a bad relation or a 3-vector fail the schema as they fail the loader."""
    schema = _schema()
    validator = jsonschema.validators.validator_for(schema)(schema)
    assert validator.is_valid(mission_dict())
    bad = [
        mission_dict(splin={"order": 4}),
        mission_dict(mission={"separaton": 1.0}),
        mission_dict(relations=[{"first": "r1.a1", "relation": "befor", "second": "r2.a2"}]),
        mission_dict(targets=[{"name": "t1", "position": [1.0, 2.0, 3.0], "radius": 1.0}]),
        mission_dict(targets=[{"name": "t1", "position": [1.0, 2.0]}]),
    ]
    for d in bad:
        assert not validator.is_valid(d), d
        with pytest.raises(MissionError):
            loads_mission(to_toml(d))


@pytest.mark.parametrize("key", ["source", "text"])
def test_schema_has_only_toml_keys(mission_dict, to_toml, key: str) -> None:
    """The schema's top-level keys are the TOML tables; internal fields (source, text) are not offered."""
    schema = _schema()
    assert set(schema["properties"]) == {
        "mission",
        "spline",
        "cost",
        "solver",
        "targets",
        "zones",
        "robots",
        "relations",
        "formations",
    }
    d = mission_dict(**{key: "x"})
    assert not jsonschema.validators.validator_for(schema)(schema).is_valid(d)
    with pytest.raises(MissionError, match=re.escape(f"{key}: unknown key '{key}'")):
        loads_mission(to_toml(d))


def test_check_bad_mission_exits_2(tmp_path: Path, mission_dict, to_toml) -> None:
    """`ntg check` on an invalid mission exits 2 and prints each problem, without a traceback."""
    d = mission_dict()
    d["robots"][1]["activities"][0]["target"] = "t9"
    d["targets"][0]["radius"] = -1.0
    p = tmp_path / "bad.toml"
    p.write_text(to_toml(d), encoding="utf-8")
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 2
    assert f"error: {p}: robots[1].activities[0].target: unknown target 't9' (declared: t1, t2)" in r.stderr
    assert f"error: {p}: targets[0].radius: must be > 0 [m], got -1.0" in r.stderr
    assert "Traceback" not in r.output
    assert r.stdout == ""


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"this is = not [toml\n", "not valid TOML"),
        (b"", "empty file"),
        (b"\n  \n", "empty file"),
        (b"\xff\xfe\x00binary", "not a UTF-8 text file"),
    ],
)
def test_check_unreadable_files_exit_2(tmp_path: Path, content: bytes, expected: str) -> None:
    """Non-TOML, empty and binary files exit 2 with a one-line error naming the file."""
    p = tmp_path / "m.toml"
    p.write_bytes(content)
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 2
    assert r.stderr.startswith(f"error: {p}: {expected}")
    assert len(r.stderr.strip().splitlines()) == 1
    assert "Traceback" not in r.output


def test_check_missing_file_and_directory(tmp_path: Path) -> None:
    """A missing file and a directory each exit 2 with their own message."""
    r = runner.invoke(app, ["check", str(tmp_path / "nope.toml"), str(tmp_path)])
    assert r.exit_code == 2
    assert f"error: {tmp_path / 'nope.toml'}: no such file" in r.stderr
    assert f"error: {tmp_path}: is a directory, expected a mission .toml file" in r.stderr
    assert "Traceback" not in r.output


def test_check_without_files_is_a_usage_error() -> None:
    """`ntg check` with no file is a usage error (exit 2)."""
    r = runner.invoke(app, ["check"])
    assert r.exit_code == 2
    assert "Traceback" not in r.output


@pytest.mark.slow
def test_check_as_a_process(paper_mission_path: Path, tmp_path: Path) -> None:
    """Run as a real process, a bad file exits 2 with the error on stderr and no traceback; a good one exits 0."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[mission]\nname = 'x'\n", encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "ntg_cli.main", "check", str(bad)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 2
    assert f"{bad}: robots: a mission needs at least one [[robots]] entry" in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    good = subprocess.run(
        [sys.executable, "-m", "ntg_cli.main", "check", str(paper_mission_path)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert good.returncode == 0, good.stderr
    assert "strike_b" in good.stdout


def test_backends_lists_osqp() -> None:
    """`ntg backends` exits 0 and lists osqp (a declared dependency)."""
    r = runner.invoke(app, ["backends"])
    assert r.exit_code == 0, r.output
    assert re.search(r"\bosqp\b", r.stdout)


def test_schema_accepts_relation_lists_and_rejects_bad_ones(mission_dict) -> None:
    """`ntg schema`: a relation is a name or a non-empty list of distinct names."""
    schema = _schema()
    validator = jsonschema.validators.validator_for(schema)(schema)
    rel = {"first": "r1.a1", "second": "r2.a2"}
    assert validator.is_valid(mission_dict(relations=[{**rel, "relation": ["before", "after"]}]))
    assert validator.is_valid(mission_dict(relations=[{**rel, "relation": ["meets"], "min_gap": 1.0}]))
    for bad in ([], ["before", "before"], ["before", "befor"], 3):
        assert not validator.is_valid(mission_dict(relations=[{**rel, "relation": bad}])), bad


def test_check_prints_the_tightened_relations() -> None:
    """`ntg check` on the shipped shared-tower mission: the windows leave only 'before' of uav2 {before, after}
    uav3 (in bold), the other statements keep both, and a consistent choice is shown."""
    path = Path(__file__).resolve().parents[2] / "missions" / "shared_tower.toml"
    r = CliRunner().invoke(app, ["check", str(path)])
    assert r.exit_code == 0, r.output
    out = r.stdout
    assert "relations after path consistency" in out and "a consistent choice:" in out
    rows = {m.group(1): m.group(2) for m in re.finditer(r"(relations\[\d\]) │ .*? │ (\S.*?) +│", out)}
    assert rows["relations[1]"] == "before"
    assert rows["relations[0]"] == rows["relations[2]"] == "{before, after}"
    assert "disjunctive relations left out of these bounds" in out


def test_check_explains_an_empty_relation(mission_toml) -> None:
    """A {before, meets} B, B before C, C {before, meets} A: `ntg check` exits 2 naming exactly those statements."""
    text = """
[mission]
name = "chain"

[[targets]]
name = "t"
position = [10.0, 0.0]
radius = 2.0

[[robots]]
name = "a"
start = [0.0, 0.0]
max_input = [5.0, 5.0]
activities = [{ name = "x", target = "t" }]

[[robots]]
name = "b"
start = [0.0, 5.0]
max_input = [5.0, 5.0]
activities = [{ name = "x", target = "t" }]

[[robots]]
name = "c"
start = [0.0, -5.0]
max_input = [5.0, 5.0]
activities = [{ name = "x", target = "t" }]

[[relations]]
first = "a.x"
relation = ["before", "meets"]
second = "b.x"

[[relations]]
first = "b.x"
relation = "before"
second = "c.x"

[[relations]]
first = "c.x"
relation = ["before", "meets"]
second = "a.x"
"""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "chain.toml"
        f.write_text(text)
        r = CliRunner().invoke(app, ["check", str(f)])
    assert r.exit_code == 2, r.output
    assert r.stderr.strip() == (
        f"error: {f}: inconsistent timing, these statements cannot all hold: "
        "a.x {before, meets} b.x (relations[0]); b.x before c.x (relations[1]); c.x {before, meets} a.x (relations[2])"
    )


def test_help_texts_keep_their_units_and_read_as_sentences() -> None:
    """Units in brackets are text, not markup (rich took ``[s]`` for strike-through and dropped it); paragraphs are
    reflowed to the terminal, so no line ends mid-sentence where the docstring did."""
    commands = [c.name or c.callback.__name__ for c in app.registered_commands if c.callback is not None]
    assert {"solve", "simulate", "plot", "verify", "examples"} <= set(commands)
    texts = {c: runner.invoke(app, [c, "--help"], env={"COLUMNS": "100"}).output for c in commands}
    assert "mission times [s] at which" in " ".join(texts["plot"].split())
    assert "Re-solve period [s]" in texts["simulate"] and "standard deviation [m]" in texts["simulate"]
    assert all("\\[" not in t for t in texts.values())
    solve_help = " ".join(texts["solve"].split())
    assert "Open them in Foxglove or Lichtblick with the layout of `ntg layout`." in solve_help
    assert "logs/<mission file stem>.mcap" in solve_help
