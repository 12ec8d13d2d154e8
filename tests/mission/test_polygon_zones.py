"""Polygon keep-out zones: their geometry (convex pieces, signed distance), their checks on load, and missions with
them solved and verified, independently of the solver, by shapely on densely resampled trajectories."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import missions as small
import ntgdsl
from ntgdsl.errors import MissionError
from ntgdsl.mission import PolygonZone, loads_mission
from ntgdsl.mission.events import loads_events
from ntgdsl.mission.polygon import (
    convex_pieces,
    padded_pieces,
    piece_distance,
    pieces_distance,
    polygon_problems,
    signed_distance,
)

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
L_SHAPE = [[20.0, 20.0], [60.0, 20.0], [60.0, 40.0], [40.0, 40.0], [40.0, 70.0], [20.0, 70.0]]


@st.composite
def star_polygons(draw: st.DrawFn) -> np.ndarray:
    """A simple polygon: vertices at increasing angles round a centre, at random radii (star-shaped, so simple);
    non-convex in general, in either orientation."""
    n = draw(st.integers(3, 12))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n)))
    angles = np.cumsum(gaps) / gaps.sum() * 2 * np.pi
    radii = np.array(draw(st.lists(st.floats(2.0, 20.0), min_size=n, max_size=n)))
    ring = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    return ring[::-1] if draw(st.booleans()) else ring


@settings(max_examples=60, deadline=None)
@given(star_polygons(), st.integers(0, 2**31 - 1))
def test_convex_pieces_cover_the_polygon_exactly(ring: np.ndarray, seed: int) -> None:
    """The pieces are convex, do not overlap and cover the polygon: their areas add up to its area and their union is
    it. The least signed distance to a piece is the distance to the polygon outside it, and <= 0 inside."""
    assert polygon_problems(ring) == []
    poly = shapely.Polygon(ring)
    pieces = convex_pieces(ring)
    for p in pieces:
        piece = shapely.Polygon(p)
        assert piece.exterior.is_ccw
        assert piece.convex_hull.area == pytest.approx(piece.area, rel=1e-9)
    assert sum(shapely.Polygon(p).area for p in pieces) == pytest.approx(poly.area, rel=1e-9)
    assert shapely.union_all([shapely.Polygon(p) for p in pieces]).symmetric_difference(poly).area < 1e-9 * poly.area
    xy = np.random.default_rng(seed).uniform(-25.0, 25.0, (400, 2))
    least = np.min([piece_distance(xy, p)[0] for p in pieces], axis=0)
    exact = np.array([poly.exterior.distance(shapely.Point(x, y)) for x, y in xy])
    inside = np.array([poly.contains(shapely.Point(x, y)) for x, y in xy])
    assert np.allclose(least[~inside], exact[~inside], atol=1e-9)
    assert np.all(least[inside] <= 1e-12)
    assert np.allclose(signed_distance(xy, ring), np.where(inside, -exact, exact), atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(star_polygons(), st.integers(0, 2**31 - 1))
def test_pieces_distance_is_the_nearest_of_every_edge(ring: np.ndarray, seed: int) -> None:
    """The one-pass distance (the farthest-outside edge and its neighbours) equals the brute force over every edge
    of every piece: the least distance to any edge segment outside, the largest side value inside."""
    pieces = convex_pieces(ring)
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-30.0, 30.0, (300, 2))
    which = rng.integers(0, len(pieces), len(xy))
    sd, grad = pieces_distance(xy, padded_pieces(pieces), which)
    for i, (p, w) in enumerate(zip(xy, which, strict=True)):
        piece = pieces[w]
        a, b = piece, np.roll(piece, -1, axis=0)
        e = b - a
        normal = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.hypot(e[:, 0], e[:, 1])[:, None]
        side = ((p - a) * normal).sum(axis=1)
        s = np.clip(((p - a) * e).sum(axis=1) / (e * e).sum(axis=1), 0.0, 1.0)
        nearest = a + s[:, None] * e
        dist = np.hypot(*(p - nearest).T)
        expected = side.max() if side.max() <= 0 else dist.min()
        assert sd[i] == pytest.approx(expected, abs=1e-9)
        if side.max() > 1e-9:
            assert np.allclose(grad[i], (p - nearest[np.argmin(dist)]) / dist.min(), atol=1e-7)


def test_keep_out_values_are_the_rows_own_geometry() -> None:
    """The keep-out term's values (every sample against every item at once, :func:`grid_distance`) are the values of
    its rows' own geometry (the per-row pass that the linearization uses), discs and polygon pieces alike, at random
    points."""
    from ntgdsl.transcription.terms.keep_out import KeepOutTerm
    from ntgdsl.transcription.transcription import transcribe

    text = (MISSIONS / "yard_building.toml").read_text(encoding="utf-8")
    text += '\n[[zones]]\nname = "silo"\ncenter = [80.0, 80.0]\nradius = 5.0\n'
    tr = transcribe(loads_mission(text))
    term = next(b for b in tr.blocks if isinstance(b, KeepOutTerm))
    rng = np.random.default_rng(3)
    for _ in range(5):
        v = rng.normal(50.0, 40.0, tr.n)
        v[tr.layout.T_slice] = rng.uniform(1.0, 20.0, len(v[tr.layout.T_slice]))
        ids, values = term.values(v)
        assert len(ids) == len(term.ids)
        assert np.abs(values - term._geom(v, ids)[2]).max() < 1e-9


def test_piece_distance_gradient_against_finite_differences() -> None:
    """The gradient of the signed distance to a convex piece, outside (towards a vertex or an edge) and inside."""
    piece = convex_pieces(L_SHAPE)[0]
    rng = np.random.default_rng(3)
    xy = rng.uniform(10.0, 70.0, (50, 2))
    _, grad = piece_distance(xy, piece)
    h = 1e-6
    fd = np.stack(
        [(piece_distance(xy + h * e, piece)[0] - piece_distance(xy - h * e, piece)[0]) / (2 * h) for e in np.eye(2)],
        axis=1,
    )
    assert np.allclose(grad, fd, atol=1e-6)
    assert np.allclose(np.hypot(grad[:, 0], grad[:, 1]), 1.0)


def _mission(
    polygon: object, start: tuple[float, float] = (0.0, 0.0), target: tuple[float, float] = (80.0, 80.0)
) -> str:
    return f"""
[mission]
name = "m"

[[targets]]
name = "t"
position = [{target[0]}, {target[1]}]
radius = 3.0

[[zones]]
name = "house"
polygon = {polygon}

[[robots]]
name = "r"
start = [{start[0]}, {start[1]}]
max_input = [5.0, 5.0]
safety_radius = 2.0
activities = [{{ name = "look", target = "t", min_duration = 1.0 }}]
"""


@pytest.mark.parametrize(
    ("polygon", "message"),
    [
        ([[0.0, 0.0], [1.0, 1.0]], r"zones\[0\]\.polygon.*zone 'house' needs at least 3 vertices \[x, y\], got 2"),
        (
            [[30.0, 30.0], [40.0, 30.0], [40.0, 30.0], [35.0, 40.0]],
            r"zones\[0\]\.polygon.*vertices 1 and 2 are the same point \[40, 30\]: an edge of zero length",
        ),
        ([[30.0, 30.0], [40.0, 30.0], [50.0, 30.0]], r"zones\[0\]\.polygon.*has no area .*on one line"),
        (
            [[30.0, 30.0], [40.0, 40.0], [40.0, 30.0], [30.0, 40.0]],
            r"zones\[0\]\.polygon.*is not simple: edge 0 \(\[30, 30\] -> \[40, 40\]\) meets edge 2 "
            r"\(\[40, 30\] -> \[30, 40\]\)",
        ),
        ("[[30.0, 30.0], [40.0, 30.0], [35.0]]", r"zones\[0\]\.polygon\[2\].*expected \[x, y\]"),
    ],
)
def test_a_bad_polygon_is_named_with_its_fault(polygon: object, message: str) -> None:
    """Too few vertices, an edge of zero length, no area, two edges that cross, a vertex that is no [x, y]: each
    names the zone's key path and what is wrong."""
    with pytest.raises(MissionError, match=message):
        loads_mission(_mission(polygon))


def test_a_zone_is_a_disc_or_a_polygon_not_both() -> None:
    """A polygon zone with a centre: the centre is an unknown key of a polygon zone."""
    text = _mission(L_SHAPE).replace('name = "house"', 'name = "house"\ncenter = [1.0, 2.0]')
    with pytest.raises(MissionError, match=r"zones\[0\]\.center.*unknown key"):
        loads_mission(text)


def test_a_start_or_target_inside_a_polygon_is_named() -> None:
    """A start inside the (non-convex) polygon, or within the safety radius of it, and a target centre inside it: each
    gets a message naming the zone; a start in the L's notch is fine."""
    inside = r"robots\[0\]\.start.*inside keep-out zone 'house' \(a polygon: 10 m inside it\)"
    with pytest.raises(MissionError, match=inside):
        loads_mission(_mission(L_SHAPE, start=(30.0, 45.0)))
    with pytest.raises(
        MissionError, match=r"robots\[0\]\.start.*inside keep-out zone 'house' inflated by .*1 m from it"
    ):
        loads_mission(_mission(L_SHAPE, start=(61.0, 30.0)))
    with pytest.raises(MissionError, match=r"targets\[0\]\.position.*inside keep-out zone 'house'"):
        loads_mission(_mission(L_SHAPE, target=(50.0, 30.0)))
    m = loads_mission(_mission(L_SHAPE, start=(50.0, 55.0)))  # in the notch, 10 m from both walls
    assert isinstance(m.zones[0], PolygonZone)


def _dense_clearance(sol: ntgdsl.Solution, zone: PolygonZone, rate: float = 1000.0) -> dict[str, float]:
    """Least distance [m] of each robot's trajectory, resampled at ``rate`` [Hz], from the zone's polygon (negative:
    inside), by shapely alone."""
    poly = shapely.Polygon(zone.polygon)
    t = np.linspace(0.0, sol.horizon, int(sol.horizon * rate) + 1)
    out = {}
    for name, s in sol.sample(t).items():
        pts = shapely.points(np.stack([s["x"], s["y"]], axis=1))
        d = shapely.distance(poly, pts)
        out[name] = float(np.where(shapely.contains(poly, pts), -1.0, d).min())
    return out


def test_the_yard_building_mission_keeps_out_of_the_building_at_all_times() -> None:
    """The shipped mission with an L-shaped building between every robot and its target converges, verifies, and at
    1 kHz every robot stays its safety radius from the polygon (shapely's distance, not the solver's)."""
    sol = ntgdsl.solve(MISSIONS / "yard_building.toml")
    assert sol.converged
    assert ntgdsl.verify(sol).ok
    zone = sol.mission.zones[0]
    assert isinstance(zone, PolygonZone)
    starts = {r.name: r.start for r in sol.mission.robots}
    targets = {t.name: t.position for t in sol.mission.targets}
    poly = shapely.Polygon(zone.polygon)
    # every robot's straight line to its first target cuts through the building: the plan had to go round it
    for r in sol.mission.robots:
        assert shapely.LineString([starts[r.name], targets[r.activities[0].target]]).intersects(poly)
    for name, gap in _dense_clearance(sol, zone).items():
        r_s = next(r.safety_radius for r in sol.mission.robots if r.name == name)
        assert gap >= r_s - 1e-6, name


def test_orientation_does_not_matter() -> None:
    """The same polygon listed clockwise or counter-clockwise: the same plan, which verifies and keeps out of it."""
    a = ntgdsl.solve(loads_mission(small.one_robot_polygon()))
    b = ntgdsl.solve(loads_mission(small.one_robot_polygon(clockwise=True)))
    assert a.converged and b.converged and ntgdsl.verify(a).ok
    assert a.cost == pytest.approx(b.cost, rel=1e-9)
    zone = a.mission.zones[0]
    assert isinstance(zone, PolygonZone)
    assert min(_dense_clearance(a, zone).values()) >= 1.0 - 1e-6


def test_a_polygon_that_pops_up_in_a_simulation_is_kept_out_of() -> None:
    """An events file's ``add_zone`` may be a polygon (checked like a mission's): the closed loop re-plans round it,
    and the executed motion stays out of it from its appearance on (shapely on the executed states)."""
    mission = ntgdsl.load_mission(MISSIONS / "popup_threat.toml")
    wall = [[90.0, 140.0], [110.0, 140.0], [110.0, 150.0], [90.0, 150.0]]
    events = loads_events(f"[[events]]\nat = 3.0\nadd_zone = {{ name = 'wall', polygon = {wall} }}\n", mission)
    assert events[0].describe() == "zone 'wall' appears (a polygon of 4 vertices)"
    sim = ntgdsl.simulate(mission, events)
    assert sim.status == "completed" and not sim.violations
    poly = shapely.Polygon(wall)
    for r in mission.robots:
        st = sim.states[r.name]
        after = st["t"] >= 3.0
        pts = shapely.points(np.stack([st["x"][after], st["y"][after]], axis=1))
        assert shapely.distance(poly, pts).min() >= r.safety_radius - 1e-6, r.name
    bowtie = [[90.0, 140.0], [110.0, 150.0], [110.0, 140.0], [90.0, 150.0]]
    with pytest.raises(ntgdsl.EventsError, match=r"events\[0\]\.add_zone\.polygon: is not simple: edge 0"):
        loads_events(f"[[events]]\nat = 3.0\nadd_zone = {{ name = 'wall', polygon = {bowtie} }}\n", mission)
