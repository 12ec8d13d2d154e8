"""The initial guess past keep-out polygons: shortest routes in the visibility graph that keep off every zone, and
missions whose straight guess cut through two neighbouring buildings (locally infeasible before) now solving."""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from ntgdsl.mission import PolygonZone, loads_mission
from ntgdsl.solve import solve
from ntgdsl.temporal.network import check_temporal
from ntgdsl.transcription.guess_routes import KEEP_OFF, visible_route
from ntgdsl.transcription.initial_guess import zone_paths
from ntgdsl.transcription.transcription import transcribe
from ntgdsl.verify import verify

# two buildings (an L and a U) between the start and the target; the guess round their holding discs ran 45 m
# inside the U and the SQP ended locally infeasible (found by a random yard generator)
TWO_BUILDINGS = """
[mission]
name = "two_buildings"
separation = 3.81

[[targets]]
name = "t2"
position = [-41.4, -7.06]
radius = 3.4

[[zones]]
name = "bld0_L"
polygon = [[2.47, 23.523], [-29.547, -14.829], [-20.971, -21.989], [-7.205, -5.499], [7.668, -17.916], [25.92, 3.947]]

[[zones]]
name = "bld1_U"
polygon = [[31.966, -81.565], [13.328, -86.551], [2.584, -46.39], [-16.507, -51.497], [-5.763, -91.658],
           [-24.402, -96.645], [-39.514, -40.155], [16.854, -25.075]]

[[robots]]
name = "r1"
start = [63.7, -17.68]
max_input = [10.0, 10.0]
safety_radius = 1.85
activities = [{ name = "a0", target = "t2", min_duration = 2.31 }]
"""


def test_a_square_in_the_way_is_passed_round_its_grown_corners() -> None:
    """A unit square between a and b: the route goes over two corners of the square grown by the clearance, its
    length the shortest such path, and no leg comes nearer the square than KEEP_OFF of the clearance."""
    square = shapely.box(-1.0, -1.0, 1.0, 1.0)
    a, b, c = np.array([-5.0, 0.0]), np.array([5.0, 0.0]), 0.5
    route = visible_route(a, b, [square], c)
    assert route is not None and len(route) == 4
    corner = 1.0 + c  # mitred corners of the grown square
    expected = 2 * math.hypot(5.0 - corner, corner) + 2 * corner
    assert abs(shapely.LineString(route).length - expected) < 1e-9
    assert shapely.LineString(route).distance(square) >= KEEP_OFF * c - 1e-9


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_routes_keep_off_random_buildings(seed: int) -> None:
    """Random non-convex buildings and end points outside them: any route found keeps KEEP_OFF of the clearance off
    every building, and it is no longer than going round the union's convex hull's boundary either way."""
    rng = np.random.default_rng(seed)
    zones = []
    for _ in range(rng.integers(1, 4)):
        k = int(rng.integers(5, 10))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        r = rng.uniform(3.0, 12.0, k)
        c = rng.uniform(-20.0, 20.0, 2)
        z = shapely.Polygon(np.column_stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)]))
        if z.is_valid and not any(z.distance(o) < 1.0 for o in zones):
            zones.append(z)
    a, b = np.array([-60.0, rng.uniform(-30, 30)]), np.array([60.0, rng.uniform(-30, 30)])
    route = visible_route(a, b, zones, 1.0)
    assert route is not None  # open space all round
    line = shapely.LineString(route)
    assert all(line.distance(z) >= KEEP_OFF - 1e-9 for z in zones)
    assert np.allclose(route[0], a) and np.allclose(route[-1], b)
    hull = shapely.union_all([z.buffer(1.0, join_style="mitre", mitre_limit=2.0) for z in zones]).convex_hull
    assert line.length <= shapely.LineString([a, b]).length + hull.length + 1e-6


def test_two_buildings_in_the_way_are_passed_and_the_mission_solves() -> None:
    """The guess keeps the robot out of both buildings, and the mission converges and verifies (it ended locally
    infeasible, 12 m inside the U, with the guess round the buildings' discs)."""
    m = loads_mission(TWO_BUILDINGS)
    tr = transcribe(m, check_temporal(m))
    polygons = [shapely.Polygon(z.vertices) for z in m.zones if isinstance(z, PolygonZone)]
    for path in zone_paths(tr).values():
        line = shapely.LineString(np.array(path))
        assert all(line.distance(p) > m.robots[0].safety_radius for p in polygons)
    sol = solve(m, "piqp")
    assert sol.converged and verify(sol).ok
    assert sol.result.iterations <= 15
