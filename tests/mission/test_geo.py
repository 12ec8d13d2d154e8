"""Geographic missions: the local frame (against geodesic distances), positions in latitude and longitude, zones
read from GeoJSON files, every error with its key path; the shipped geographic mission solved and checked against
the GeoJSON file by an independent projection (UTM)."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np
import pyproj
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st

import ntgdsl
from ntgdsl.errors import MissionError
from ntgdsl.mission import PolygonZone, load_mission, loads_mission
from ntgdsl.mission.geo import GeoPoint, LocalFrame

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
ORIGIN = GeoPoint(lat=47.3977, lon=8.5456, alt=488.0)
GEOD = pyproj.Geod(ellps="WGS84")


def mission_text(
    origin: str = "origin = { lat = 47.3977, lon = 8.5456 }", target: str = "[100.0, 50.0]", zones: str = ""
) -> str:
    """A one-robot mission; ``target`` its target's position as TOML, ``zones`` extra tables."""
    return f"""
[mission]
name = "geo"
{origin}

[[targets]]
name = "t"
position = {target}
radius = 3.0
{zones}
[[robots]]
name = "r"
start = [0.0, 0.0]
max_input = [10.0, 10.0]
activities = [{{ name = "a", target = "t" }}]
"""


@settings(max_examples=40, deadline=None)
@given(st.floats(-80.0, 80.0), st.floats(-179.0, 179.0), st.integers(0, 2**31 - 1))
@example(0.0, 5.6125772071126444e-09, 0)  # PROJ takes a centre coordinate below 1e-10 rad for 0 (0.62 mm off)
@example(-1e-9, 1e-12, 1)
def test_local_distances_are_geodesic_within_a_millimetre(lat: float, lon: float, seed: int) -> None:
    """Anywhere (but the poles), in a 10 km scene: distances between points in the local frame are the WGS 84
    geodesic ones within 1 mm, distances from the origin within 0.2 mm, and the frame goes there and back."""
    frame = LocalFrame(GeoPoint(lat=lat, lon=lon))
    xy = np.random.default_rng(seed).uniform(-5000.0, 5000.0, (40, 2))
    lo, la = frame.to_geo(xy[:, 0], xy[:, 1])
    _, _, d = GEOD.inv(lo[:20], la[:20], lo[20:], la[20:])
    assert np.abs(d - np.hypot(*(xy[:20] - xy[20:]).T)).max() < 1e-3
    _, _, d0 = GEOD.inv(np.full(40, lon), np.full(40, lat), lo, la)
    assert np.abs(d0 - np.hypot(*xy.T)).max() < 2e-4
    x, y = frame.to_local(lo, la)
    assert np.allclose(np.column_stack([x, y]), xy, atol=1e-6, rtol=0)


def test_east_and_north_are_x_and_y() -> None:
    """A point due north of the origin has x = 0 and y its distance; due east, y = 0 (to the millimetre)."""
    frame = LocalFrame(ORIGIN)
    lon, lat, _ = GEOD.fwd(ORIGIN.lon, ORIGIN.lat, 0.0, 250.0)
    assert np.allclose(frame.to_local(lon, lat), (0.0, 250.0), atol=1e-3)
    lon, lat, _ = GEOD.fwd(ORIGIN.lon, ORIGIN.lat, 90.0, 250.0)
    assert np.allclose(frame.to_local(lon, lat), (250.0, 0.0), atol=1e-3)


def test_positions_in_lat_lon_are_the_same_mission_as_in_metres() -> None:
    """A target written in lat/lon loads at its local metres; the mission solves to the same plan as the one written
    in metres (mixed with metres in one file)."""
    frame = LocalFrame(GeoPoint(lat=47.3977, lon=8.5456))
    lon, lat = frame.to_geo(100.0, 50.0)
    geo = loads_mission(mission_text(target=f"{{ lat = {float(lat)!r}, lon = {float(lon)!r} }}"))
    metres = loads_mission(mission_text())
    assert np.allclose(geo.targets[0].position, (100.0, 50.0), atol=1e-6)
    assert geo.mission.origin == GeoPoint(lat=47.3977, lon=8.5456)
    a, b = ntgdsl.solve(geo), ntgdsl.solve(metres)
    assert a.converged and b.converged and math.isclose(a.cost, b.cost, rel_tol=1e-6)
    # the mission's own TOML reads back to an equal mission (positions in metres, the origin kept)
    assert loads_mission(geo.to_toml()) == geo


@pytest.mark.parametrize(
    ("origin", "target", "match"),
    [
        (
            "",
            "{ lat = 47.4, lon = 8.5 }",
            r"targets\[0\]\.position: a \{ lat, lon \} position needs the mission's origin",
        ),
        (
            None,
            "{ lat = 95.0, lon = 8.5 }",
            r"targets\[0\]\.position: lat must be a number in \[-90, 90\] \[deg\], got 95",
        ),
        (None, "{ lat = 47.4, lon = 181 }", r"targets\[0\]\.position: lon must be a number in \[-180, 180\]"),
        (None, "{ lat = 47.4 }", r"targets\[0\]\.position: a geographic position needs 'lon'"),
        (None, "{ lat = 47.4, lon = 8.5, height = 3 }", r"unknown key 'height' in a geographic position \(valid: lat"),
        (None, "{ lat = 47.4, lon = 8.5, alt = 1e999 }", r"targets\[0\]\.position: alt must be a finite number"),
        (
            "origin = { lat = 91.0, lon = 8.5 }",
            "[1.0, 2.0]",
            r"mission\.origin\.lat: input should be less than or equal",
        ),
        ("origin = { lat = 47.0, lon = 8.5, north = 1 }", "[1.0, 2.0]", r"mission\.origin\.north: unknown key 'north'"),
    ],
)
def test_bad_geographic_positions_name_their_key(origin: str | None, target: str, match: str) -> None:
    kwargs = {"target": target} if origin is None else {"origin": origin, "target": target}
    with pytest.raises(MissionError, match=match):
        loads_mission(mission_text(**kwargs))


def test_an_altitude_off_the_plan_is_named_in_a_warning(caplog: pytest.LogCaptureFixture) -> None:
    """Plans are flat: a position's alt is accepted (the same plan as without it), and one that is not the origin's
    is named in a warning; the origin's own alt is silent."""
    with caplog.at_level(logging.WARNING):
        m = loads_mission(mission_text(target="{ lat = 47.3981, lon = 8.5469, alt = 30.0 }"))
    assert (
        "1 position(s) with an alt other than the plan's 0 m (mission.origin.alt), the first targets[0].position"
        in (caplog.text)
    )
    assert m == loads_mission(mission_text(target="{ lat = 47.3981, lon = 8.5469 }"))
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        loads_mission(mission_text(target="{ lat = 47.3981, lon = 8.5469, alt = 0.2 }"))
    assert caplog.text == ""


# --------------------------------------------------------------------------- GeoJSON zones


def feature(name: str | None, geometry: dict) -> dict:
    return {"type": "Feature", "properties": {} if name is None else {"name": name}, "geometry": geometry}


def square(frame: LocalFrame, x0: float, y0: float, w: float, holes: int = 0) -> dict:
    """A GeoJSON Polygon: the square [x0, x0 + w] x [y0, y0 + w] [m] (closed ring), with ``holes`` inner rings."""
    xy = np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + w], [x0, y0 + w], [x0, y0]])
    lon, lat = frame.to_geo(xy[:, 0], xy[:, 1])
    ring = np.column_stack([lon, lat]).tolist()
    inner = np.column_stack(frame.to_geo(xy[:, 0] * 0.2 + x0 + 0.4 * w, xy[:, 1] * 0.2 + y0 + 0.4 * w)).tolist()
    return {"type": "Polygon", "coordinates": [ring] + [inner] * holes}


def geo_mission(tmp_path: Path, features: list[dict], name: str = "zones.geojson") -> Path:
    (tmp_path / name).write_text(json.dumps({"type": "FeatureCollection", "features": features}), encoding="utf-8")
    path = tmp_path / "m.toml"
    path.write_text(mission_text(zones=f'\n[[zones]]\ngeojson = "{name}"\n'), encoding="utf-8")
    return path


def test_geojson_polygons_become_zones_named_by_their_feature(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """Polygon and MultiPolygon features become polygon zones at their local metres, named by ``name`` (else
    file#index; a MultiPolygon's parts #k); a Point feature is skipped with a warning naming it."""
    frame = LocalFrame(GeoPoint(lat=47.3977, lon=8.5456))
    multi = {
        "type": "MultiPolygon",
        "coordinates": [square(frame, 60, 60, 10)["coordinates"], square(frame, 60, -30, 10)["coordinates"]],
    }
    point = {"type": "Point", "coordinates": [8.5456, 47.3977]}
    path = geo_mission(
        tmp_path, [feature("shed", square(frame, 40, 10, 10)), feature(None, multi), feature("mast", point)]
    )
    with caplog.at_level(logging.WARNING):
        m = load_mission(path)
    assert [z.name for z in m.zones] == ["shed", "zones.geojson#1#0", "zones.geojson#1#1"]
    assert all(isinstance(z, PolygonZone) for z in m.zones)
    assert np.allclose(
        sorted(map(tuple, np.round(m.zones[0].vertices, 4))),
        sorted([(40, 10), (50, 10), (50, 20), (40, 20)]),
        atol=1e-4,
    )
    assert "skipped 1 feature(s) that are not polygons: #2 'mast' (Point)" in caplog.text
    # with a name of its own, the entry names the features that have none
    text = path.read_text(encoding="utf-8").replace(
        'geojson = "zones.geojson"', 'geojson = "zones.geojson"\nname = "z"'
    )
    path.write_text(text, encoding="utf-8")
    assert [z.name for z in load_mission(path).zones] == ["shed", "z#1#0", "z#1#1"]
    # the mission as loaded is whole without its file: what a log stores
    assert "geojson =" not in m.text and loads_mission(m.text) == m


@pytest.mark.parametrize(
    ("features", "match"),
    [
        (
            "holes",
            r"zones\[0\]\.geojson: zones\.geojson: feature #0 \('lake'\): has 1 hole\(s\); holes are not supported",
        ),
        ("bowtie", r"zones\[0\]\.geojson: zones\.geojson: feature #0 \('x'\): invalid ring: Self-intersection"),
        ("latlon", r"feature #0 \('swapped'\): position 0 \[35\.0, 139\.0\] is not \[lon, lat\].*longitude first"),
        ("two", r"feature #0 \('thin'\): a ring needs at least 3 distinct positions, got 2"),
    ],
)
def test_bad_geojson_polygons_name_the_feature(tmp_path: Path, features: str, match: str) -> None:
    frame = LocalFrame(GeoPoint(lat=47.3977, lon=8.5456))
    bow = np.column_stack(frame.to_geo(np.array([0, 10, 0, 10, 0.0]), np.array([0, 10, 10, 0, 0.0]))).tolist()
    made = {
        "holes": [feature("lake", square(frame, 40, 10, 10, holes=1))],
        "bowtie": [feature("x", {"type": "Polygon", "coordinates": [bow]})],
        "latlon": [
            feature("swapped", {"type": "Polygon", "coordinates": [[[35.0, 139.0], [35.1, 139.0], [35.1, 139.1]]]})
        ],
        "two": [feature("thin", {"type": "Polygon", "coordinates": [[[8.5, 47.3], [8.6, 47.3], [8.5, 47.3]]]})],
    }[features]
    with pytest.raises(MissionError, match=match):
        load_mission(geo_mission(tmp_path, made))


def test_geojson_files_that_cannot_be_read(tmp_path: Path) -> None:
    """A missing file, a file that is not JSON, a GeoJSON zone without an origin, a key beside geojson."""
    path = tmp_path / "m.toml"
    path.write_text(mission_text(zones='\n[[zones]]\ngeojson = "none.geojson"\n'), encoding="utf-8")
    with pytest.raises(MissionError, match=r"zones\[0\]\.geojson: none\.geojson: no such file \(looked at .*none"):
        load_mission(path)
    (tmp_path / "bad.geojson").write_text("{not json", encoding="utf-8")
    path.write_text(mission_text(zones='\n[[zones]]\ngeojson = "bad.geojson"\n'), encoding="utf-8")
    with pytest.raises(MissionError, match=r"zones\[0\]\.geojson: bad\.geojson: not a GeoJSON \(JSON\) file"):
        load_mission(path)
    path.write_text(mission_text(origin="", zones='\n[[zones]]\ngeojson = "bad.geojson"\n'), encoding="utf-8")
    with pytest.raises(MissionError, match=r"zones\[0\]\.geojson: GeoJSON is in lon/lat: the mission needs"):
        load_mission(path)
    path.write_text(mission_text(zones='\n[[zones]]\ngeojson = "bad.geojson"\nsize = 2\n'), encoding="utf-8")
    with pytest.raises(
        MissionError, match=r"zones\[0\]\.size: unknown key 'size' beside geojson \(valid: geojson, name"
    ):
        load_mission(path)


def test_a_bad_geographic_mission_exits_2(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from ntg_cli.main import app

    path = tmp_path / "m.toml"
    path.write_text(mission_text(origin="", target="{ lat = 47.4, lon = 8.5 }"), encoding="utf-8")
    result = CliRunner().invoke(app, ["solve", str(path), "-o", str(tmp_path / "out.mcap")])
    assert result.exit_code == 2 and "needs the mission's origin" in result.output
    assert not (tmp_path / "out.mcap").exists()


@pytest.mark.slow
def test_the_airfield_keeps_out_of_the_geojson_polygons_in_utm() -> None:
    """geo_airfield converges; its paths, taken to lon/lat by the mission's frame and projected again by another
    projection (UTM zone 32N, as a user's GIS would), stay out of the GeoJSON file's polygons by the safety radius at
    1 kHz."""
    mission = load_mission(MISSIONS / "geo_airfield.toml")
    sol = ntgdsl.solve(mission)
    assert sol.converged
    frame = LocalFrame(mission.mission.origin)  # type: ignore[arg-type]
    utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32632", always_xy=True)
    doc = json.loads((MISSIONS / "geo_airfield_nofly.geojson").read_text(encoding="utf-8"))
    polygons = [
        shapely.Polygon(np.column_stack(utm.transform(*np.array(f["geometry"]["coordinates"][0]).T)))
        for f in doc["features"]
        if f["geometry"]["type"] == "Polygon"
    ]
    assert len(polygons) == 2 and len(mission.zones) == 2
    t = np.arange(0.0, sol.horizon, 1e-3)
    samples = sol.sample(t)
    for robot in mission.robots:
        s = samples[robot.name]
        lon, lat = frame.to_geo(s["x"], s["y"])
        pts = shapely.points(np.column_stack(utm.transform(lon, lat)))
        for poly in polygons:
            gap = shapely.distance(pts, poly)
            assert gap.min() >= robot.safety_radius - 1e-3, (robot.name, gap.min())


def test_events_of_a_geographic_mission_take_lat_lon() -> None:
    """A pop-up zone and a moved target given in lat/lon land at their local metres; without an origin the event's
    key is named."""
    from ntgdsl.mission.events import loads_events

    frame = LocalFrame(GeoPoint(lat=47.3977, lon=8.5456))
    lon, lat = (c.tolist() for c in frame.to_geo(np.array([60.0, 80.0]), np.array([30.0, 40.0])))
    text = f"""
[[events]]
at = 2.0
add_zone = {{ name = "popup", center = {{ lat = {lat[0]!r}, lon = {lon[0]!r} }}, radius = 5.0 }}
[[events]]
at = 3.0
move_target = {{ name = "t", position = {{ lat = {lat[1]!r}, lon = {lon[1]!r} }} }}
"""
    events = loads_events(text, loads_mission(mission_text()))
    assert np.allclose(events[0].value["center"], (60.0, 30.0), atol=1e-6)
    assert np.allclose(events[1].value["position"], (80.0, 40.0), atol=1e-6)
    with pytest.raises(MissionError, match=r"events\[0\]\.add_zone\.center: a \{ lat, lon \} position needs the"):
        loads_events(text, loads_mission(mission_text(origin="")))
