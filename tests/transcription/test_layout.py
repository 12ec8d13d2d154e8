"""The Foxglove / Lichtblick layout built from the data: every robot's speed, the camera on the scene,
the transform tree's lines hidden; `ntg layout LOG|MISSION` and `ntg solve --layout`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner
from unsolved import guessed

from ntg_cli.main import app
from ntgdsl.io.mcap_ import foxglove_layout, log_layout, write_mcap
from ntgdsl.mission import load_mission
from ntgdsl.mission.scenarios import swap

REPO = Path(__file__).resolve().parents[2]
MIXED = REPO / "tests" / "data" / "mixed4.toml"
runner = CliRunner()


@pytest.fixture(scope="module")
def five(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The log of a 5-robot swap (at its initial guess: the layout needs the data, not an optimum)."""
    return write_mcap(guessed(swap(5)), tmp_path_factory.mktemp("layout") / "swap_5.mcap")


def _speeds(layout: dict) -> list[str]:
    return [p["value"] for p in layout["configById"]["Plot!ntg-speed"]["paths"]]


@pytest.mark.slow
def test_layout_of_a_five_robot_log_names_all_five_speed_series(five: Path) -> None:
    """`ntg layout LOG` plots the speed of each of the log's five robots, labelled with its name."""
    r = runner.invoke(app, ["layout", str(five)])
    assert r.exit_code == 0, r.output
    layout = json.loads(r.stdout)
    assert _speeds(layout) == [f"/robots/r{i}/state.speed" for i in range(5)]
    assert [p["label"] for p in layout["configById"]["Plot!ntg-speed"]["paths"]] == [f"r{i}" for i in range(5)]
    assert layout == log_layout(five)


def test_layout_camera_is_fitted_to_the_scene(five: Path) -> None:
    """The camera looks at the middle of the swap's circle (radius 30 m) from far enough to see all of it,
    and the grid covers it."""
    three_d = log_layout(five)["configById"]["3D!ntg-map"]
    cx, cy, _ = three_d["cameraState"]["targetOffset"]
    assert abs(cx) < 2 and abs(cy) < 2
    assert three_d["cameraState"]["distance"] >= 1.5 * 60  # the scene (60 m across) with a margin
    assert three_d["layers"]["ntg-grid"]["size"] >= 60


def test_transform_tree_lines_are_hidden() -> None:
    """Every layout hides the lines from map to each robot frame: the map frame's axes are hidden (a frame's
    line to its parent is drawn only while the parent's axes are shown) and the line width is 0."""
    for layout in (foxglove_layout(), foxglove_layout(load_mission(MIXED))):
        three_d = layout["configById"]["3D!ntg-map"]
        assert three_d["transforms"]["frame:map"]["visible"] is False
        assert three_d["scene"]["transforms"]["lineWidth"] == 0
        assert three_d["topics"]["/tf"]["visible"] is True  # the robot frames themselves stay


def test_layout_of_a_mission_lists_its_robots() -> None:
    """`ntg layout MISSION.toml` lists the mission's four robots; --mission is the same."""
    want = foxglove_layout(load_mission(MIXED))
    assert _speeds(want) == [f"/robots/uav{i}/state.speed" for i in range(1, 5)]
    for args in ([str(MIXED)], ["--mission", str(MIXED)]):
        r = runner.invoke(app, ["layout", *args])
        assert r.exit_code == 0, r.output
        assert json.loads(r.stdout) == want


@pytest.mark.slow
def test_solve_writes_the_layout_next_to_the_log(tmp_path: Path) -> None:
    """`ntg solve --layout` writes <stem>.layout.json beside the log, the same as `ntg layout LOG`."""
    r = runner.invoke(app, ["solve", str(MIXED), "--out", str(tmp_path), "--layout", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    log, layout = tmp_path / "mixed4.mcap", tmp_path / "mixed4.layout.json"
    assert d["log"] == str(log) and d["layout"] == str(layout)
    assert json.loads(layout.read_text()) == log_layout(log)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mixed4.layout.json", "mixed4.mcap"]


@pytest.mark.parametrize(
    "args",
    [
        ["solve", str(MIXED), "--no-log", "--layout"],
        ["layout", str(MIXED), "--mission", str(MIXED)],
        ["layout", "nope.mcap"],
        ["layout", "nope.toml"],
    ],
)
def test_layout_bad_usage_exits_2(args: list[str]) -> None:
    """--layout without a log, a source given twice, or a missing file: exit 2 with a message."""
    r = runner.invoke(app, args)
    assert r.exit_code == 2 and "error" in r.stderr
