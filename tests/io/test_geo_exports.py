"""Exports to other tools, read back by their own readers: GeoJSON (paths on the logged paths, polygons closed and
counter-clockwise), rosbag2 (rosbags' AnyReader: the types, one Path per robot whose poses are the plan's, times
increasing), QGroundControl plans (waypoints on the path, the polyline within the tolerance, speeds that keep the
plan's times, the fence), and Foxglove LocationFix messages in a geographic mission's log; bad input exits 2."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from typer.testing import CliRunner

from ntg_cli.main import app
from ntgdsl.errors import ExportError
from ntgdsl.io.export.formats import ExportFormat, export_log
from ntgdsl.io.export.qgc import DO_CHANGE_SPEED, NAV_TAKEOFF, NAV_WAYPOINT
from ntgdsl.io.mcap_ import EPOCH_NS, read_mcap, write_mcap
from ntgdsl.mission import PolygonZone, load_mission
from ntgdsl.mission.geo import LocalFrame
from ntgdsl.solution.solution import Solution
from ntgdsl.solve import solve

REPO = Path(__file__).resolve().parents[2]
runner = CliRunner()


@pytest.fixture(scope="module")
def geo_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Solution, Path]:
    """The shipped geographic mission, solved and logged at 10 Hz."""
    sol = solve(load_mission(REPO / "missions" / "geo_airfield.toml"), "piqp")
    assert sol.converged
    return sol, write_mcap(sol, tmp_path_factory.mktemp("geo") / "geo_airfield.mcap")


def frame_of(sol: Solution) -> LocalFrame:
    assert sol.mission.mission.origin is not None
    return LocalFrame(sol.mission.mission.origin)


def logged_paths(path: Path) -> dict[str, np.ndarray]:
    """Each robot's logged positions (k, 2) [m], from its state messages."""
    return {r: np.column_stack([s["x"], s["y"]]) for r, s in read_mcap(path).states().items()}


def test_geojson_paths_lie_on_the_logged_paths(geo_log: tuple[Solution, Path], tmp_path: Path) -> None:
    sol, log = geo_log
    out = tmp_path / "plan.geojson"
    result = runner.invoke(app, ["export", str(log), "-o", str(out)])
    assert result.exit_code == 0, result.output
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["type"] == "FeatureCollection"
    frame, logged = frame_of(sol), logged_paths(log)
    lines = [f for f in doc["features"] if f["geometry"]["type"] == "LineString"]
    assert sorted(f["properties"]["robot"] for f in lines) == sorted(logged)
    for f in lines:
        lon, lat = np.array(f["geometry"]["coordinates"]).T
        x, y = frame.to_local(lon, lat)
        # 1e-7 deg of rounding is at most 1.1 cm
        assert np.abs(np.column_stack([x, y]) - logged[f["properties"]["robot"]]).max() < 0.012
        assert np.all(np.diff(f["properties"]["times"]) > 0) and len(f["properties"]["times"]) == len(lon)
    polygons = {f["properties"]["name"]: f for f in doc["features"] if f["geometry"]["type"] == "Polygon"}
    assert set(polygons) == {t.name for t in sol.mission.targets} | {z.name for z in sol.mission.zones}
    for z in sol.mission.zones:
        ring = np.array(polygons[z.name]["geometry"]["coordinates"][0])
        assert np.array_equal(ring[0], ring[-1]) and shapely.LinearRing(ring).is_ccw  # RFC 7946's right-hand rule
        assert isinstance(z, PolygonZone)
        x, y = frame.to_local(ring[:-1, 0], ring[:-1, 1])
        assert np.abs(np.column_stack([x, y]) - z.vertices).max() < 0.012


def test_the_rosbag_opens_with_anyreader(geo_log: tuple[Solution, Path], tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    sol, log = geo_log
    out = tmp_path / "bag"
    result = runner.invoke(app, ["export", str(log), "--format", "ros2", "-o", str(out)])
    assert result.exit_code == 0, result.output
    robots = [r.name for r in sol.mission.robots]
    with AnyReader([out]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {
            "/tf": "tf2_msgs/msg/TFMessage",
            **{f"/{r}/path": "nav_msgs/msg/Path" for r in robots},
            **{f"/{r}/pose": "geometry_msgs/msg/PoseStamped" for r in robots},
        }
        paths, poses, stamps = {}, {r: [] for r in robots}, []
        for conn, stamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            stamps.append(stamp)
            if conn.msgtype == "nav_msgs/msg/Path":
                assert conn.topic.split("/")[1] not in paths  # one Path per robot
                paths[conn.topic.split("/")[1]] = msg
            elif conn.msgtype == "geometry_msgs/msg/PoseStamped":
                poses[conn.topic.split("/")[1]].append((stamp, msg))
    assert np.all(np.diff(stamps) >= 0)
    for r in robots:
        t = np.array([(p.header.stamp.sec * 10**9 + p.header.stamp.nanosec - EPOCH_NS) / 1e9 for p in paths[r].poses])
        assert np.all(np.diff(t) > 0) and paths[r].header.frame_id == "map"
        planned = sol.sample(t)[r]
        xy = np.array([(p.pose.position.x, p.pose.position.y) for p in paths[r].poses])
        assert np.abs(xy - np.column_stack([planned["x"], planned["y"]])).max() < 1e-6
        assert [s for s, _ in poses[r]] == [p.header.stamp.sec * 10**9 + p.header.stamp.nanosec for p in paths[r].poses]


def _waypoints(plan: dict) -> list[dict]:
    return [i for i in plan["mission"]["items"] if i["command"] == NAV_WAYPOINT]


@pytest.mark.parametrize("tolerance", [1.0, 0.2])
def test_qgc_plans_follow_the_path_and_keep_its_times(
    geo_log: tuple[Solution, Path], tmp_path: Path, tolerance: float
) -> None:
    """Every .plan: at least 3 waypoints, the first at the start; every waypoint within 2 m of the logged path and
    every logged position within the tolerance of the waypoints' polyline; legs flown at the set speeds (plus
    holds) take the plan's time to the last waypoint; the zones in the fence."""
    sol, log = geo_log
    out = tmp_path / "qgc"
    result = runner.invoke(app, ["export", str(log), "-f", "qgc-plan", "-o", str(out), "--tolerance", str(tolerance)])
    assert result.exit_code == 0, result.output
    frame, logged = frame_of(sol), logged_paths(log)
    states = read_mcap(log).states()
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{r}.plan" for r in logged)
    for robot, path in logged.items():
        plan = json.loads((out / f"{robot}.plan").read_text(encoding="utf-8"))
        assert plan["fileType"] == "Plan" and plan["mission"]["items"][0]["command"] == NAV_TAKEOFF
        wps = _waypoints(plan)
        assert len(wps) >= 3
        x, y = frame.to_local([w["params"][5] for w in wps], [w["params"][4] for w in wps])
        xy = np.column_stack([x, y])
        assert np.hypot(*(xy[0] - path[0])) < 0.01
        track = shapely.LineString(path)
        assert max(track.distance(shapely.Point(p)) for p in xy) < 2.0
        assert shapely.LineString(xy).hausdorff_distance(track) <= tolerance + 0.01
        # flying each straight leg at its set ground speed, and holding where told, reaches the last waypoint when
        # the plan does
        speeds = [i["params"][1] for i in plan["mission"]["items"] if i["command"] == DO_CHANGE_SPEED]
        legs = np.hypot(*np.diff(xy, axis=0).T)
        flown = float(np.sum(legs / np.maximum(speeds, 1e-9)) + sum(w["params"][0] for w in wps[:-1]))
        k_last = int(np.argmin(np.hypot(*(path - xy[-1]).T)))
        assert math.isclose(flown, states[robot]["t"][k_last], rel_tol=0.02, abs_tol=0.2)
        fence = plan["geoFence"]["polygons"]
        assert len(fence) == len(sol.mission.zones) and all(not f["inclusion"] for f in fence)
        for f, z in zip(fence, sol.mission.zones, strict=True):
            lat, lon = np.array(f["polygon"]).T
            assert isinstance(z, PolygonZone)
            assert np.abs(np.column_stack(frame.to_local(lon, lat)) - np.array(z.polygon)).max() < 1e-6


def test_geographic_formats_refuse_a_mission_without_origin(tmp_path: Path) -> None:
    sol = solve(load_mission(REPO / "missions" / "lian_murray_2003.toml"), "piqp")
    log = write_mcap(sol, tmp_path / "paper.mcap")
    for fmt in ("geojson", "qgc-plan"):
        result = runner.invoke(app, ["export", str(log), "-f", fmt, "-o", str(tmp_path / "out")])
        assert result.exit_code == 2
        assert f"--format {fmt} needs a geographic mission: mission 'lian_murray_2003' has no [mission] origin" in (
            result.output
        )
        assert not (tmp_path / "out").exists()
    with pytest.raises(ExportError, match=r"--format geojson needs a geographic mission"):
        export_log(log, tmp_path / "x.geojson", ExportFormat.GEOJSON)
    # a rosbag needs no map: the local frame is ROS's map frame
    assert runner.invoke(app, ["export", str(log), "-f", "ros2", "-o", str(tmp_path / "bag")]).exit_code == 0


def test_bad_export_options_exit_2(geo_log: tuple[Solution, Path], tmp_path: Path) -> None:
    _, log = geo_log
    result = runner.invoke(app, ["export", str(log), "-f", "qgc-plan", "-o", str(tmp_path / "q"), "--tolerance", "0"])
    assert result.exit_code == 2 and "--tolerance must be a positive number [m], got 0" in result.output
    result = runner.invoke(app, ["export", str(log), "-f", "kml", "-o", str(tmp_path / "q")])
    assert result.exit_code == 2 and "unknown format 'kml' (choices: csv, json, parquet, geojson, ros2, qgc-plan)" in (
        result.output
    )
    result = runner.invoke(app, ["export", str(log), "-o", str(tmp_path / "bag")])
    assert result.exit_code == 2 and "ros2 and qgc-plan write a folder" in result.output


def test_ros2_without_rosbags_names_the_extra(
    geo_log: tuple[Solution, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _, log = geo_log
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)  # import fails as if not installed
    result = runner.invoke(app, ["export", str(log), "-f", "ros2", "-o", str(tmp_path / "bag")])
    assert (
        result.exit_code == 2
        and "--format ros2 needs rosbags, which is not installed here: pip install 'ntg[ros]'" in (result.output)
    )
    assert not (tmp_path / "bag").exists() and not list(tmp_path.iterdir())


def test_a_geographic_log_puts_every_robot_on_the_map(geo_log: tuple[Solution, Path]) -> None:
    """One foxglove.LocationFix per robot and tick, at the state's position taken to lon/lat by the mission's
    frame, in the robot's colour; the schema is the one the log declares."""
    from ntgdsl.io.palette import robot_colors

    sol, log = geo_log
    read = read_mcap(log)
    frame = frame_of(sol)
    colors = robot_colors([r.name for r in sol.mission.robots])
    for r, s in read.states().items():
        fixes = [m for _, m in read.messages_by_topic[f"/robots/{r}/location"]]
        assert len(fixes) == len(s["x"])
        lon, lat = frame.to_geo(s["x"], s["y"])
        assert np.allclose([f["longitude"] for f in fixes], lon, atol=1e-12, rtol=0)
        assert np.allclose([f["latitude"] for f in fixes], lat, atol=1e-12, rtol=0)
        assert all(f["altitude"] == sol.mission.mission.origin.alt for f in fixes)  # type: ignore[union-attr]
        rgb = "#" + "".join(f"{round(fixes[0]['color'][c] * 255):02x}" for c in "rgb")
        assert rgb == colors[r] and all(f["color"] == fixes[0]["color"] for f in fixes)


def test_a_geographic_layout_has_the_map_panel(geo_log: tuple[Solution, Path], tmp_path: Path) -> None:
    """`ntg layout` of a geographic log: Foxglove's Map panel beside the log, each robot's location topic in its
    colour, centred in the scene and zoomed so the whole scene fits the panel; a local mission's layout has none."""
    from ntgdsl.io.mcap_ import log_layout
    from ntgdsl.io.mcap_.layout import MAP_PANEL, MAP_PIXELS
    from ntgdsl.io.palette import robot_colors

    sol, log = geo_log
    layout = log_layout(log)
    panel = layout["configById"][MAP_PANEL]
    names = [r.name for r in sol.mission.robots]
    assert panel["topicColors"] == {f"/robots/{r}/location": c for r, c in robot_colors(names).items()}
    assert MAP_PANEL in json.dumps(layout["layout"])
    x, y = frame_of(sol).to_local(panel["center"]["lon"], panel["center"]["lat"])
    starts = np.array([r.start for r in sol.mission.robots] + [t.position for t in sol.mission.targets])
    lo, hi = starts.min(axis=0), starts.max(axis=0)
    assert lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]
    metres_per_pixel = 156543.03 * math.cos(math.radians(panel["center"]["lat"])) / 2 ** panel["zoomLevel"]
    assert MAP_PIXELS * metres_per_pixel >= float(np.max(hi - lo))  # the scene fits
    assert MAP_PIXELS * metres_per_pixel <= 4 * float(np.max(hi - lo)) + 200  # and is not a speck
    paper = write_mcap(solve(load_mission(REPO / "missions" / "lian_murray_2003.toml"), "piqp"), tmp_path / "p.mcap")
    assert MAP_PANEL not in log_layout(paper)["configById"]
