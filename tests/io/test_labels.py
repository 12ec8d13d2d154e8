"""The map's labels in a viewer: one style for every robot, and none over another at the layout's zoom; plot legends
beside their plots in the map's colours."""

from __future__ import annotations

import colorsys
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ntgdsl
from ntgdsl.io.mcap_ import iter_messages, write_mcap
from ntgdsl.io.mcap_.labels import (
    View,
    fixed_box,
    half_size,
    label_distance,
    marker_box,
    overlaps,
    robot_label_places,
)
from ntgdsl.io.mcap_.layout import foxglove_layout, log_layout
from ntgdsl.io.mcap_.messages import log_messages, scene_view
from ntgdsl.io.mcap_.simulation import write_simulation
from ntgdsl.io.palette import ROBOT_COLORS, label_color, robot_colors, viewer_luminance
from ntgdsl.mission import load_mission
from ntgdsl.mission.events import load_events
from ntgdsl.solve import solve

MISSIONS = sorted((Path(__file__).resolve().parents[2] / "missions").glob("*.toml"))


@pytest.mark.parametrize("color", [*ROBOT_COLORS, *robot_colors([f"r{i}" for i in range(40)]).values()])
def test_every_robot_label_gets_the_dark_box_in_its_robots_hue(color: str) -> None:
    """Foxglove and Lichtblick draw a text whose luminance is below 0.5 on a white box, any other on a black one:
    every robot's label colour is above it (the same black box for all), and of its robot's hue."""
    lab = label_color(color)
    assert viewer_luminance(lab) >= 0.5
    if viewer_luminance(color) >= 0.6:
        assert lab == color  # light enough already: unchanged
    rgb = [int(c[i : i + 2], 16) / 255 for c in (color, lab) for i in (1, 3, 5)]
    h0, s0, _ = colorsys.rgb_to_hsv(*rgb[:3])
    h1, _, _ = colorsys.rgb_to_hsv(*rgb[3:])
    if s0 > 0.1:
        assert abs((h1 - h0 + 0.5) % 1.0 - 0.5) < 0.02


def test_robots_at_one_point_get_labels_that_do_not_cover_each_other() -> None:
    """Four robots on top of one another beside a fixed label: four boxes, none over another or over the fixed
    one, each no farther from its robot than its farthest place."""
    view = View(0.0, 0.0, 200.0)
    fixed = [fixed_box(view, 0.0, 12.0, "depot (keep out)")]
    names = ["uav1", "uav2", "uav3", "a_long_robot_name"]
    where = robot_label_places(fixed, view, names, np.zeros((4, 2)), 6.0, {})
    boxes = np.array([fixed_box(view, *where[r], r) for r in names])
    everything = np.vstack([fixed, boxes])
    for i in range(len(everything)):
        others = np.delete(everything, i, axis=0)
        assert overlaps(everything[i : i + 1], others)[0] == pytest.approx(0.0, abs=1e-12)
    for r in names:
        assert np.hypot(*where[r]) <= label_distance(view, r, 6.0) + 1e-9


def test_a_free_label_keeps_its_place_from_tick_to_tick() -> None:
    """A label moves only when something comes in its way: the place of the last tick is kept while it is free."""
    view = View(0.0, 0.0, 200.0)
    places: dict[str, int] = {}
    robot_label_places([], view, ["a"], np.array([[0.0, 0.0]]), 6.0, places)
    first = places["a"]
    hw, hh = half_size(view, "a")
    blocker = [fixed_box(view, 0.0, 6.0 + 2 * hh, "blocker")]  # over the place above
    robot_label_places(blocker, view, ["a"], np.array([[0.0, 0.0]]), 6.0, places)
    moved = places["a"]
    assert moved != first
    robot_label_places([], view, ["a"], np.array([[1.0, 0.0]]), 6.0, places)
    assert places["a"] == moved


def _text_boxes(view: View, entities: list[dict[str, Any]]) -> np.ndarray:
    return np.array(
        [
            fixed_box(view, t["pose"]["position"]["x"], t["pose"]["position"]["y"], t["text"])
            for e in entities
            for t in e["texts"]
        ]
    ).reshape(-1, 4)


@pytest.mark.slow
@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_no_label_of_a_shipped_missions_log_covers_another(path: Path) -> None:
    """At the zoom of the layout the log's camera is fitted to, at every tick of every shipped mission's log: no
    label box (targets, zones, bases, robots) overlaps another, and every text is on the dark box."""
    sol = solve(load_mission(path))
    _, msgs = log_messages(sol, 10.0)
    scene = next(
        m["entities"] for _, _, m in msgs if "entities" in m and any(e["id"].startswith("path/") for e in m["entities"])
    )
    view = scene_view(sol.mission, scene)
    assert view is not None
    static = _text_boxes(view, scene)
    ticks = [
        m["entities"]
        for _, _, m in msgs
        if "entities" in m and any(e["id"].startswith("robot/") for e in m["entities"])
    ]
    assert ticks
    for ents in [scene, *ticks]:
        for e in ents:
            for t in e["texts"]:
                c = t["color"]
                assert math.hypot(0.5468 * c["r"], 0.7662 * c["g"], 0.3376 * c["b"]) >= 0.5, t["text"]
    for ents in ticks:
        boxes = np.vstack([static, _text_boxes(view, ents)])
        for i in range(len(boxes)):
            assert overlaps(boxes[i : i + 1], np.delete(boxes, i, axis=0))[0] == pytest.approx(0.0, abs=1e-9)
        # no robot's label over a robot's marker (its own or another's)
        spheres = [e["spheres"][0]["pose"]["position"] for e in ents if e["id"].startswith("robot/")]
        markers = np.array([marker_box(view, p["x"], p["y"]) for p in spheres]).reshape(-1, 4)
        robot_texts = _text_boxes(view, [e for e in ents if e["id"].startswith("robot/")])
        assert np.all(overlaps(robot_texts, markers) == pytest.approx(0.0, abs=1e-9))


@pytest.mark.slow
def test_plot_legends_sit_beside_their_plots_in_the_maps_colours(tmp_path: Path) -> None:
    """Every plot of a log's layout has its legend in a column beside it (or none for a single series, whose title
    names it), never floating over the data, with names and no values; the speed series have the robots' colours on
    the map, and their legend names the robots even when there is one (no title names a lone robot)."""
    for name in ("formation.toml", "single_robot_threats.toml"):
        mission = load_mission(MISSIONS[0].parent / name)
        log = write_mcap(solve(mission), tmp_path / f"{name}.mcap")
        for layout in (log_layout(log), foxglove_layout(mission), foxglove_layout()):
            plots = {k: v for k, v in layout["configById"].items() if k.startswith("Plot!")}
            assert plots
            for key, plot in plots.items():
                shown = len(plot["paths"]) > 1 or key == "Plot!ntg-speed"
                assert plot["legendDisplay"] == ("left" if shown else "none")
                assert plot["showLegend"] is shown
                assert plot["showPlotValuesInLegend"] is False
        speed = log_layout(log)["configById"]["Plot!ntg-speed"]["paths"]
        colors = robot_colors([r.name for r in mission.robots])
        assert [(p["label"], p["color"]) for p in speed] == [(r.name, colors[r.name]) for r in mission.robots]


@pytest.mark.slow
def test_no_label_of_a_simulation_log_covers_another(tmp_path: Path) -> None:
    """A simulation's log (the pop-up threat with its events: a zone appears, one vanishes, re-solves move the paths)
    places every scene's and every tick's labels at one view, the one its layout's camera is fitted to: at that view
    no label box covers another, at any tick, against the static labels of the scene in force then."""
    mission = load_mission(MISSIONS[0].parent / "popup_threat.toml")
    sim = ntgdsl.simulate(mission, load_events(MISSIONS[0].parent / "events" / "popup_threat.events.toml", mission))
    log = write_simulation(sim, tmp_path / "sim.mcap")
    camera = log_layout(log)["configById"]["3D!ntg-map"]["cameraState"]
    view = View(camera["targetOffset"][0], camera["targetOffset"][1], camera["distance"] / 1.5)
    scene: list[dict[str, Any]] = []
    ticks = 0
    for topic, _, _, _, msg in iter_messages(log):
        if topic == "/scene":
            scene = msg["entities"]
        elif topic == "/scene/robots" and scene:
            ticks += 1
            boxes = np.vstack([_text_boxes(view, scene), _text_boxes(view, msg["entities"])])
            for i in range(len(boxes)):
                assert overlaps(boxes[i : i + 1], np.delete(boxes, i, axis=0))[0] == pytest.approx(0.0, abs=1e-9)
    assert ticks > 100
