"""Contradictions found at load time (ntgdsl.mission.static_checks): each reported with its numbers, none guessed."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull
from typer.testing import CliRunner

from ntg_cli.main import app
from ntgdsl.errors import MissionError
from ntgdsl.mission import Target, load_mission, mission_from_dict
from ntgdsl.mission.static_checks import offset_fits, polygon_diameter

SRC = "bad.toml"
MISSIONS = sorted((Path(__file__).resolve().parents[2] / "missions").glob("*.toml"))


def rejects(d: dict, path: str, message: str) -> MissionError:
    """``d`` is rejected with a problem ``SRC: path: message...`` (message a prefix, regex-escaped)."""
    with pytest.raises(MissionError, match=re.escape(f"{SRC}: {path}: {message}")) as info:
        mission_from_dict(d, source=SRC)
    return info.value


def both_at_t1(mission_dict, relation: str = "equals", **header) -> dict:
    """The small mission with r2's activity at t1 (where r1 also ends) and ``r1.a1 <relation> r2.a2``."""
    d = mission_dict(mission=header)
    d["robots"][1]["activities"][0]["target"] = "t1"
    d["relations"][0]["relation"] = relation
    return d


def vertices(radius: float, facets: int, centre=(0.0, 0.0)) -> np.ndarray:
    """The planner's polygon: a facet facing +x, so vertices at pi/N + 2 pi k / N on the circle."""
    ang = math.pi / facets + 2 * math.pi * np.arange(facets) / facets
    return np.asarray(centre) + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)


# --------------------------------------------------------------------------- geometry


@pytest.mark.parametrize("facets", range(3, 21))
def test_polygon_diameter_is_the_largest_vertex_distance(facets) -> None:
    """polygon_diameter equals the largest distance between two vertices: 2 r (even N), 2 r cos(pi/2N) (odd)."""
    v = vertices(3.0, facets)
    brute = max(math.dist(a, b) for a in v for b in v)
    assert polygon_diameter(3.0, facets) == pytest.approx(brute, rel=1e-12)
    assert polygon_diameter(3.0, None) == 6.0


@settings(max_examples=200, deadline=None)
@given(
    facets=st.integers(3, 12),
    ra=st.floats(0.5, 20),
    rb=st.floats(0.5, 20),
    cb=st.tuples(st.floats(-30, 30), st.floats(-30, 30)),
    delta=st.tuples(st.floats(-60, 60), st.floats(-60, 60)),
)
def test_offset_fits_matches_the_minkowski_difference(facets, ra, rb, cb, delta) -> None:
    """offset_fits(delta) is membership of delta in P_b - P_a, the hull of all vertex differences."""
    hull = ConvexHull(np.array([q - p for p in vertices(ra, facets) for q in vertices(rb, facets, cb)]))
    # facet equations n . x + c <= 0 inside; distance of delta outside the hull (0 inside)
    outside = float(np.max(hull.equations[:, :2] @ np.asarray(delta) + hull.equations[:, 2]))
    a, b = Target(name="a", position=(0.0, 0.0), radius=ra), Target(name="b", position=cb, radius=rb)
    if abs(outside) > 1e-7:
        assert offset_fits(delta, a, b, facets) == (outside < 0)
    assert offset_fits(delta, a, b, facets, tol=max(outside, 0.0) + 1e-7)


# --------------------------------------------------------------------------- t = 0


def test_starts_closer_than_the_separation(mission_dict) -> None:
    """Two starts closer than mission.separation are reported at load time, naming both robots and the distance."""
    rejects(
        mission_dict(mission={"separation": 12.0}),
        "robots[1].start",
        "robots 'r1' and 'r2' start 10 m apart ([0.0, 0.0] and [10.0, 0.0]), but mission.separation is 12 m "
        "(every robot is at its start at t = 0)",
    )


def test_starts_at_the_separation_are_allowed(mission_dict) -> None:
    """Starts exactly the separation apart (or short of it by less than feasibility_tolerance) are valid."""
    assert mission_from_dict(mission_dict(mission={"separation": 10.0}))
    assert mission_from_dict(mission_dict(mission={"separation": 10.00005}))  # tolerance 1e-4 m
    with pytest.raises(MissionError):
        mission_from_dict(mission_dict(mission={"separation": 10.0002}))


def test_starts_farther_than_the_communication_range(mission_dict) -> None:
    """Two starts farther apart than communication_range break it at t = 0."""
    d = mission_dict(mission={"separation": 1.0, "communication_range": 8.0})
    d["targets"][1]["position"] = [90.0, 0.0]  # both end near t1: only the start breaks the range
    rejects(
        d,
        "robots[1].start",
        "robots 'r1' and 'r2' start 10 m apart ([0.0, 0.0] and [10.0, 0.0]), but mission.communication_range is 8 m",
    )


def test_start_inside_a_zone_inflated_by_the_safety_radius(mission_dict) -> None:
    """A start outside a zone's radius but within radius + the robot's safety_radius is inside what the
    planner keeps out of; on that inflated circle it is valid."""
    d = mission_dict(zones=[{"name": "z", "center": [0.0, -4.0], "radius": 3.0}])
    d["robots"][0]["safety_radius"] = 2.0
    rejects(
        d,
        "robots[0].start",
        "start [0.0, 0.0] is inside keep-out zone 'z' (4 m from its centre, closer "
        "than its radius 3 m + the robot's safety_radius 2 m)",
    )
    d["robots"][0]["safety_radius"] = 1.0
    assert mission_from_dict(d)


# --------------------------------------------------------------------------- places at one instant


def test_target_wholly_inside_an_inflated_zone(mission_dict) -> None:
    """A target whose every point is within a zone's radius + the visiting robot's safety radius cannot be visited."""
    d = mission_dict(zones=[{"name": "z", "center": [107.0, 0.0], "radius": 6.0}])
    d["targets"][0]["radius"] = 1.0
    d["robots"][0]["safety_radius"] = 3.0
    rejects(
        d,
        "robots[0].activities[0].target",
        "target 't1' lies wholly inside keep-out zone 'z' inflated by "
        "r1's safety_radius: its farthest point is 8 m from the zone's centre, within 6 + 3 m",
    )
    d["robots"][0]["safety_radius"] = 1.5  # 8 m < 7.5 m no longer: a sliver of t1 is outside
    assert mission_from_dict(d)


def test_equals_at_one_target_too_small_for_the_separation(mission_dict) -> None:
    """Two robots in one target at once (equals) cannot be the separation apart when it exceeds the
    diameter of the target's inscribed polygon; the message names relation, robots, target and numbers."""
    d = both_at_t1(mission_dict, separation=5.0)
    d["robots"][1]["activities"].append({"name": "away", "target": "t2"})  # r2 does not end at t1
    d["targets"][0]["radius"] = 2.0
    err = rejects(
        d,
        "relations[0]",
        "r1.a1 equals r2.a2 puts r1 and r2 in target 't1' (radius 2 m) at one "
        "instant, but mission.separation is 5 m and two points of its inscribed 16-gon "
        "(solver.region_facets) are at most 4 m apart",
    )
    assert [p.path for p in err.problems] == ["relations[0]"]


def test_odd_region_facets_shrink_the_diameter_and_say_so(mission_dict) -> None:
    """With an odd region_facets N the polygon's diameter is 2 r cos(pi/2N) < 2 r, and the message says so."""
    d = both_at_t1(mission_dict, separation=5.0)
    d["robots"][1]["activities"].append({"name": "away", "target": "t2"})
    d["targets"][0]["radius"] = 2.55  # 2 r = 5.1 m holds 5 m, the pentagon (4.85 m) does not
    d["solver"] = {"region_facets": 5}
    rejects(
        d,
        "relations[0]",
        "r1.a1 equals r2.a2 puts r1 and r2 in target 't1' (radius 2.55 m) at one instant, "
        "but mission.separation is 5 m and two points of its inscribed 5-gon (solver.region_facets) are at most "
        "4.85 m apart (an even region_facets allows 5.1 m)",
    )
    d["solver"] = {"region_facets": 6}
    assert mission_from_dict(d)


@pytest.mark.parametrize("relation", ["meets", "overlaps", "starts", "during", "finishes", "equals", "met_by"])
def test_every_relation_that_shares_an_instant_is_checked(mission_dict, relation) -> None:
    """Any relation but before/after makes the two actions share an instant (meets: the one where both are in t1)."""
    d = both_at_t1(mission_dict, relation, separation=5.0)
    d["robots"][1]["activities"].append({"name": "away", "target": "t2"})
    d["targets"][0]["radius"] = 2.0
    rejects(d, "relations[0]", f"r1.a1 {relation} r2.a2 puts r1 and r2 in target 't1' (radius 2 m) at one instant")


def test_before_at_one_small_target_is_allowed(mission_dict) -> None:
    """'before' keeps the two actions apart in time: a target too small for both is fine."""
    d = both_at_t1(mission_dict, "before", separation=5.0)
    d["robots"][1]["activities"].append({"name": "away", "target": "t2"})
    d["targets"][0]["radius"] = 2.0
    assert mission_from_dict(d)


def test_a_target_of_exactly_twice_the_separation_is_allowed(mission_dict) -> None:
    """Two points at opposite vertices of an even polygon are 2 r apart: separation = 2 r is not rejected."""
    d = both_at_t1(mission_dict, separation=4.0)
    d["targets"][0]["radius"] = 2.0
    assert mission_from_dict(d)


def test_relation_between_targets_beyond_the_communication_range(mission_dict) -> None:
    """Two actions at one instant at targets whose nearest points are farther apart than the range."""
    d = mission_dict(mission={"separation": 1.0, "communication_range": 100.0})
    d["relations"][0]["relation"] = "overlaps"
    d["robots"][1]["activities"].append({"name": "back", "target": "t1"})  # both end at t1
    rejects(
        d,
        "relations[0]",
        "r1.a1 overlaps r2.a2 puts r1 and r2 in targets 't1' and 't2' (radii 5 and 5 m, "
        "centres 141.4 m apart) at one instant, but mission.communication_range is 100 m and their points "
        "are at least 131.4 m apart",
    )


def test_robots_that_end_in_one_target_too_small_for_them(mission_dict) -> None:
    """Robots stay where they end: two whose last target cannot hold them the separation apart are reported."""
    d = both_at_t1(mission_dict, "before", separation=5.0)
    d["targets"][0]["radius"] = 2.0
    rejects(
        d,
        "robots[1].activities[0].target",
        "robots 'r1' and 'r2' end in target 't1' (radius 2 m), where a "
        "robot that has finished stays until the last one finishes, but mission.separation is 5 m and two "
        "points of its inscribed 16-gon (solver.region_facets) are at most 4 m apart",
    )


def test_robots_that_end_beyond_the_communication_range(mission_dict) -> None:
    """Two robots that end in targets farther apart than the range break it once both have finished."""
    d = mission_dict(mission={"separation": 1.0, "communication_range": 100.0})
    d["robots"][1]["start"] = [0.0, 10.0]
    rejects(
        d,
        "robots[1].activities[0].target",
        "robots 'r1' and 'r2' end in targets 't1' and 't2' (radii 5 and "
        "5 m, centres 141.4 m apart), where a robot that has finished stays until the last one finishes, but "
        "mission.communication_range is 100 m and their points are at least 131.4 m apart",
    )


# --------------------------------------------------------------------------- formations


def pair(mission_dict, target: str = "t1", **formation) -> dict:
    """r1 and r2 in formation 'f' on activity 'a1' (both have it, r2's at ``target``), no relations."""
    d = mission_dict()
    d["robots"][1]["activities"][0].update(name="a1", target=target)
    d["robots"][1]["activities"].append({"name": "away", "target": "t2"})
    d["relations"] = []
    d["formations"] = [{"name": "f", "robots": ["r1", "r2"], "activity": "a1", "phase": "action", **formation}]
    return d


def test_formation_offsets_closer_than_the_separation(mission_dict) -> None:
    """Members held at offsets closer than mission.separation are reported with both offsets."""
    d = pair(mission_dict, offsets=[[0.0, 0.0], [2.0, 0.0]])
    d["mission"]["separation"] = 3.0
    rejects(
        d,
        "formations[0].offsets[1]",
        "formation 'f' holds 'r1' and 'r2' 2 m apart (offsets [0.0, 0.0] and "
        "[2.0, 0.0]), but mission.separation is 3 m",
    )


def test_formation_offsets_farther_than_the_communication_range(mission_dict) -> None:
    """Members held at offsets farther apart than the communication range are reported."""
    d = pair(mission_dict, offsets=[[0.0, 0.0], [0.0, 9.0]])
    d["mission"].update(separation=1.0, communication_range=200.0)
    assert mission_from_dict(d)
    d["formations"][0]["offsets"][1] = [0.0, 201.0]
    rejects(
        d,
        "formations[0].offsets[1]",
        "formation 'f' holds 'r1' and 'r2' 201 m apart (offsets [0.0, 0.0] and "
        "[0.0, 201.0]), but mission.communication_range is 200 m",
    )


def test_formation_offset_that_one_target_cannot_hold_depends_on_direction(mission_dict) -> None:
    """At one target (radius 5, 16-gon) members 9.9 m apart fit along a vertex diagonal (up to 2 r = 10 m)
    but not across two facets (2 r cos(pi/16) = 9.81 m): the polygon the solver uses decides."""
    s, c = math.sin(math.pi / 16), math.cos(math.pi / 16)
    d = pair(mission_dict, offsets=[[0.0, 0.0], [9.9 * c, 9.9 * s]])
    d["targets"][0]["radius"] = 5.0
    assert mission_from_dict(d)
    d["formations"][0]["offsets"][1] = [0.0, 9.9]
    rejects(
        d,
        "formations[0].offsets[1]",
        "formation 'f' starts the 'a1' actions of 'r1' and 'r2' at one instant, "
        "'r2' at [0, 9.9] m from 'r1', but no two points of target 't1' (radius 5 m; its inscribed 16-gon of "
        "solver.region_facets) are that far apart in that direction",
    )


def test_formation_offset_between_two_targets(mission_dict) -> None:
    """Members at different targets need the offset between the targets' polygons."""
    d = pair(mission_dict, target="t2", offsets=[[0.0, 0.0], [10.0, 0.0]])
    rejects(
        d,
        "formations[0].offsets[1]",
        "formation 'f' starts the 'a1' actions of 'r1' and 'r2' at one instant, "
        "'r2' at [10, 0] m from 'r1', but no point of target 't1' has one of target 't2' there (each its "
        "inscribed 16-gon of solver.region_facets)",
    )
    d["formations"][0]["offsets"][1] = [-100.0, 100.0]  # t2 - t1
    assert mission_from_dict(d)


def test_formation_min_distance_larger_than_its_target(mission_dict) -> None:
    """Members starting their actions together in one target cannot keep a min_distance beyond its diameter."""
    d = pair(mission_dict, min_distance=11.0, max_distance=20.0)
    rejects(
        d,
        "formations[0]",
        "formation 'f' starts the 'a1' actions of 'r1' and 'r2' at one instant, in target "
        "'t1' (radius 5 m), but its min_distance is 11 m and two points of its inscribed 16-gon "
        "(solver.region_facets) are at most 10 m apart",
    )
    d["formations"][0]["min_distance"] = 10.0
    assert mission_from_dict(d)


def test_formation_max_distance_below_the_separation(mission_dict) -> None:
    """A max_distance above the formation's own min_distance but below the separation cannot hold."""
    d = pair(mission_dict, min_distance=1.0, max_distance=2.0)
    d["mission"]["separation"] = 3.0
    rejects(
        d,
        "formations[0].max_distance",
        "max_distance 2 m is less than mission.separation 3 m, which holds between the members too",
    )


def test_formation_from_t0_with_starts_beyond_its_max_distance(mission_dict) -> None:
    """A formation on every member's first transit holds at t = 0: starts farther apart than max_distance break it."""
    d = pair(mission_dict, min_distance=4.0, max_distance=8.0)
    d["formations"][0]["phase"] = "transit"
    rejects(
        d,
        "formations[0].robots[1]",
        "formation 'f' holds from t = 0 (phase 'transit' of every member's first "
        "activity), but 'r1' and 'r2' start 10 m apart and its max_distance is 8 m",
    )
    d["formations"][0]["phase"] = "action"  # it starts later: the members can close up on the way
    assert mission_from_dict(d)


# --------------------------------------------------------------------------- shipped missions and the CLI


@pytest.mark.parametrize("path", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_every_shipped_mission_passes_the_checks(path) -> None:
    """No mission in missions/ is rejected by the load-time checks."""
    assert load_mission(path).name


def test_cli_reports_close_starts_with_exit_2(tmp_path, mission_toml) -> None:
    """`ntg check` and `ntg solve` exit 2 on starts closer than the separation, naming file, key, robots and numbers."""
    path = tmp_path / "close.toml"
    path.write_text(mission_toml(mission={"separation": 12.0}), encoding="utf-8")
    for cmd in (["check", str(path)], ["solve", "--no-log", str(path)]):
        r = CliRunner().invoke(app, cmd)
        assert r.exit_code == 2, r.output
        assert f"{path}: robots[1].start: robots 'r1' and 'r2' start 10 m apart" in r.stderr
        assert "mission.separation is 12 m" in r.stderr and "Traceback" not in r.output
