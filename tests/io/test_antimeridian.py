"""GeoJSON cut at the antimeridian (RFC 7946, 3.1.9): lines and areas that cross longitude +-180 come in parts that
do not, which together are the original geometry."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from ntgdsl.io.export.antimeridian import split_line, split_ring
from ntgdsl.io.export.formats import ExportFormat, export_log
from ntgdsl.io.mcap_ import read_mcap, write_mcap
from ntgdsl.mission import loads_mission
from ntgdsl.mission.geo import GeoPoint, LocalFrame
from ntgdsl.solve import solve

MISSION = """
[mission]
name = "dateline"
origin = { lat = -16.5, lon = 179.9997 }
separation = 3.0

[[targets]]
name = "east"
position = [70.0, 5.0]
radius = 4.0

[[zones]]
name = "reef"
polygon = [[10.0, 25.0], [60.0, 25.0], [60.0, 45.0], [10.0, 45.0]]

[[robots]]
name = "boat"
start = [-40.0, 0.0]
max_input = [8.0, 8.0]
activities = [{ name = "survey", target = "east", min_duration = 2.0 }]
"""


def _no_jumps(lon: np.ndarray) -> bool:
    return bool(np.all(np.abs(lon) <= 180.0) and np.all(np.abs(np.diff(lon)) < 180.0))


def test_a_path_and_a_zone_across_the_dateline_come_in_parts(tmp_path: Path) -> None:
    """A boat crossing 180 deg: its path is a MultiLineString whose parts, their crossing points dropped, are the
    logged path, with times and speeds per part; a zone across it a MultiPolygon of the zone's area."""
    sol = solve(loads_mission(MISSION), "piqp")
    assert sol.converged
    log = write_mcap(sol, tmp_path / "dateline.mcap")
    out = tmp_path / "plan.geojson"
    export_log(log, out, ExportFormat.GEOJSON)
    doc = json.loads(out.read_text(encoding="utf-8"))
    path = next(f for f in doc["features"] if f["properties"].get("kind") == "path")
    assert path["geometry"]["type"] == "MultiLineString"
    parts = [np.array(c) for c in path["geometry"]["coordinates"]]
    assert len(parts) == 2 and all(_no_jumps(p[:, 0]) for p in parts)
    assert parts[0][-1, 0] == 180.0 and parts[1][0, 0] == -180.0 and parts[0][-1, 1] == parts[1][0, 1]
    frame = LocalFrame(GeoPoint(lat=-16.5, lon=179.9997))
    state = read_mcap(log).states()["boat"]
    lon, lat = frame.to_geo(np.asarray(state["x"]), np.asarray(state["y"]))
    assert np.abs(_joined(parts) - np.column_stack([lon, lat])).max() < 1e-7 + 1e-12
    times = path["properties"]["times"]
    assert [len(t) for t in times] == [len(p) for p in parts]
    assert np.all(np.diff(np.concatenate(times)) >= 0) and times[0][-1] == times[1][0]
    reef = next(f for f in doc["features"] if f["properties"].get("name") == "reef")
    assert reef["geometry"]["type"] == "MultiPolygon"
    area = 0.0
    for (ring,) in reef["geometry"]["coordinates"]:
        r = np.array(ring)
        assert np.array_equal(r[0], r[-1]) and shapely.LinearRing(r).is_ccw and _no_jumps(r[:, 0])
        x, y = frame.to_local(r[:, 0], r[:, 1])
        area += shapely.Polygon(np.column_stack([x, y])).area
    # the parts make up the zone: to the rounding of lon/lat to 1e-7 deg (1.1 cm) along its 140 m of outline
    assert abs(area - 50.0 * 20.0) < 140.0 * 0.011


@settings(max_examples=50, deadline=None)
@given(st.floats(170.0, 190.0), st.floats(-60.0, 60.0), st.floats(0.01, 5.0), st.integers(0, 2**31 - 1))
def test_split_line_keeps_the_line_and_its_values(lon0: float, lat0: float, span: float, seed: int) -> None:
    """Any line near the dateline, cut: parts within [-180, 180] without jumps, joined at +-180 with equal latitude
    and values, which put back together (crossing points dropped, longitudes unwrapped) are the line."""
    rng = np.random.default_rng(seed)
    lon = lon0 + np.cumsum(rng.uniform(-span, span, 30)) * 0.1
    lonlat = np.column_stack([(lon + 180.0) % 360.0 - 180.0, lat0 + rng.uniform(-1, 1, 30)])
    t = np.arange(30.0)
    parts = split_line(lonlat, [t])
    crossings = int(np.sum(np.diff(np.floor((lon + 180.0) / 360.0)) != 0))
    assert len(parts) == crossings + 1
    for (a, va), (b, vb) in zip(parts, parts[1:], strict=False):
        assert abs(a[-1, 0]) == 180.0 and a[-1, 0] == -b[0, 0] and a[-1, 1] == b[0, 1] and va[0][-1] == vb[0][0]
    assert all(_no_jumps(p[:, 0]) for p, _ in parts)
    assert np.allclose(_joined([p for p, _ in parts]), lonlat, atol=1e-9)
    assert np.array_equal(_joined([v[0] for _, v in parts]), t)
    for _, v in parts:  # a crossing's value lies between its neighbours'
        assert np.all(np.diff(v[0]) >= 0)


def _joined(parts: list[np.ndarray]) -> np.ndarray:
    """Parts put back together, each crossing point (the last of a part, the first of the next) dropped."""
    last = len(parts) - 1
    return np.concatenate([p[(1 if i else 0) : (len(p) - 1 if i < last else len(p))] for i, p in enumerate(parts)])


@settings(max_examples=50, deadline=None)
@given(st.floats(178.0, 182.0), st.floats(-60.0, 60.0), st.integers(3, 12), st.integers(0, 2**31 - 1))
def test_split_ring_parts_make_up_the_area(lon0: float, lat0: float, k: int, seed: int) -> None:
    """A star-shaped area round a point near the dateline, cut: counter-clockwise closed rings within [-180, 180]
    that, shifted back across the line, cover exactly the area."""
    rng = np.random.default_rng(seed)
    angle = np.sort(rng.uniform(0.0, 2 * np.pi, k))
    r = rng.uniform(0.2, 1.0, k)
    lon = lon0 + r * np.cos(angle)
    lonlat = np.column_stack([(lon + 180.0) % 360.0 - 180.0, lat0 + r * np.sin(angle)])
    original = shapely.Polygon(np.column_stack([lon, lonlat[:, 1]]))
    rings = split_ring(lonlat)
    if not original.is_valid or original.area == 0:
        return
    back = []
    for ring in rings:
        assert np.array_equal(ring[0], ring[-1]) and shapely.LinearRing(ring).is_ccw and _no_jumps(ring[:, 0])
        shift = 360.0 * np.round((np.mean(ring[:, 0]) - lon0) / -360.0)  # into the original's unwrapped range
        back.append(shapely.Polygon(np.column_stack([ring[:, 0] + shift, ring[:, 1]])))
    union = shapely.union_all(back)
    assert union.symmetric_difference(original).area < 1e-9 * original.area


def test_split_ring_of_an_area_that_does_not_cross_is_the_ring() -> None:
    ring = np.array([[10.0, 1.0], [11.0, 1.0], [11.0, 2.0]])
    (out,) = split_ring(ring)
    assert np.array_equal(out, np.vstack([ring, ring[:1]]))
