"""Formations: solve (piqp), verify independently, timing of the members' segments, bad input."""

from __future__ import annotations

import re

import numpy as np
import pytest

import missions as small
import ntgdsl
from ntgdsl.errors import MissionError
from ntgdsl.verify import trajectories, verify

SOLVE_SECONDS = 10.0


@pytest.fixture(scope="module")
def solved():
    cache: dict[str, ntgdsl.Solution] = {}

    def get(name: str, phase: str = "both") -> ntgdsl.Solution:
        key = f"{name}/{phase}"
        if key not in cache:
            text = small.formation_trio(phase) if name == "formation_trio" else small.FORMATIONS[name]()
            sol = ntgdsl.solve(ntgdsl.loads_mission(text, source=f"<{name}>"), backend="piqp")
            assert sol.converged, (name, sol.result.message, sol.result.violations[:3])
            assert sol.solve_time < SOLVE_SECONDS, (name, sol.solve_time)
            cache[key] = sol
        return cache[key]

    return get


def formation_segments(sol: ntgdsl.Solution, formation) -> dict[str, list]:
    """Each member's planned segments of the formation's activity in its phase."""
    out = {}
    for rp in sol.robots():
        if rp.name in formation.robots:
            out[rp.name] = [
                s for s in rp.segments if s.activity == formation.activity and formation.phase in ("both", s.kind)
            ]
    return out


@pytest.mark.parametrize(
    ("name", "phase"),
    [
        ("formation_trio", "both"),
        ("formation_trio", "transit"),
        ("formation_trio", "action"),
        ("formation_offsets", "both"),
    ],
)
def test_formation_solves_and_verifies(solved, name, phase):
    sol = solved(name, phase)
    rep = verify(sol)
    assert rep.ok, str(rep)
    assert "formation_timing" in rep
    assert ("formation_offsets" if name == "formation_offsets" else "formation_distance") in rep
    f = sol.mission.formations[0]
    segs = formation_segments(sol, f)
    ref = segs[f.robots[0]]
    assert len(ref) == (2 if phase == "both" else 1)
    for rn in f.robots[1:]:
        assert [s.name for s in segs[rn]] == [s.name for s in ref]
        for a, b in zip(ref, segs[rn], strict=True):
            assert b.start == pytest.approx(a.start, abs=1e-6) and b.end == pytest.approx(a.end, abs=1e-6)


def test_trio_distances_bind(solved):
    """During the formation every pair is within [1.5, 6] m, and the 1.5 m bound is what holds them
    apart (the mission's separation is only 1 m)."""
    sol = solved("formation_trio")
    trajs = {t.robot: t for t in trajectories(sol)}
    end = max(t.end for t in trajs.values())
    t = np.linspace(0.0, end, 2001)
    pos = {k: tr.position(t) for k, tr in trajs.items()}
    d = [np.hypot(*(pos[a] - pos[b]).T) for a, b in (("r1", "r2"), ("r1", "r3"), ("r2", "r3"))]
    assert min(x.min() for x in d) >= 1.5 - 1e-5
    assert max(x.max() for x in d) <= 6.0 + 1e-5
    # the min distance is sampled at common tau with a margin that covers the motion between samples
    # (at least the separation grid's delta = (v_i + v_j) / (2 rate), 0.42 m here): the formation's rows
    # bind, and the closest approach is 1.5 m plus the margin of the row that binds, not the 1 m separation
    from ntgdsl.transcription.terms import FormationDistanceTerm

    term = next(t for t in sol.transcription.terms if isinstance(t, FormationDistanceTerm))
    ids, c = term.values(sol.result.v)
    assert c.max() >= -1e-3  # an active row
    margin = term.margin(sol.result.v, int(ids[np.argmax(c)]) // 10_000_000)[0]
    delta = 2 * np.hypot(3.0, 3.0) / sol.mission.solver.separation_rate / 2
    assert margin >= delta - 1e-12
    assert min(x.min() for x in d) <= 1.5 + margin + 1e-3


def test_offsets_are_held_exactly(solved):
    sol = solved("formation_offsets")
    r1, r2 = trajectories(sol)
    t = np.linspace(0.0, r1.end, 1001)
    np.testing.assert_allclose(r2.position(t) - r1.position(t), np.tile([0.0, 2.0], (len(t), 1)), atol=1e-6)
    assert verify(sol)["formation_offsets"].worst <= 1e-6


# --------------------------------------------------------------------------- bad input


def _problem(text: str, path: str, message: str) -> None:
    with pytest.raises(MissionError, match=re.escape(f"<t>: {path}: {message}")):
        ntgdsl.loads_mission(text, source="<t>")


def test_activity_not_on_every_member():
    text = small.formation_trio().replace(
        'name = "r3"\nstart = [0.0, 4.0]\nmax_input = [3.0, 3.0]\nactivities = [{ name = "go"',
        'name = "r3"\nstart = [0.0, 4.0]\nmax_input = [3.0, 3.0]\nactivities = [{ name = "look"',
    )
    assert 'name = "look"' in text
    _problem(text, "formations[0].activity", "activity 'go' is not an activity of member robot 'r3' (r3 has: look)")


def test_unknown_robot_in_formation():
    text = small.formation_trio().replace('robots = ["r1", "r2", "r3"]', 'robots = ["r1", "r2", "r9"]')
    _problem(text, "formations[0].robots[2]", "unknown robot 'r9' (robots: r1, r2, r3)")


def test_formation_needs_two_robots():
    text = small.formation_trio().replace('robots = ["r1", "r2", "r3"]', 'robots = ["r1"]')
    _problem(text, "formations[0].robots", "a formation needs at least two robots, got ['r1']")


def test_robot_listed_twice():
    text = small.formation_trio().replace('robots = ["r1", "r2", "r3"]', 'robots = ["r1", "r2", "r2"]')
    _problem(text, "formations[0].robots[2]", "robot 'r2' listed twice")


def test_offsets_count_mismatch():
    text = small.formation_offsets().replace("offsets = [[0.0, 0.0], [0.0, 2.0]]", "offsets = [[0.0, 0.0]]")
    _problem(text, "formations[0].offsets", "expected one [x, y] per robot (2), got 1")


@pytest.mark.parametrize("key", ["min_distance = 1.0", "max_distance = 5.0"])
def test_offsets_with_distances(key):
    text = small.formation_offsets().replace('phase = "both"', f'phase = "both"\n{key}')
    _problem(text, "formations[0].offsets", "give either offsets or min/max_distance, not both")


def test_first_offset_must_be_zero():
    text = small.formation_offsets().replace("offsets = [[0.0, 0.0], [0.0, 2.0]]", "offsets = [[1.0, 0.0], [0.0, 2.0]]")
    _problem(text, "formations[0].offsets[0]", "the first robot is the reference: expected [0, 0], got [1.0, 0.0]")


def test_max_distance_must_exceed_min_distance():
    text = small.formation_trio().replace("max_distance = 6.0", "max_distance = 1.0")
    _problem(text, "formations[0].max_distance", "must exceed min_distance, got 1.0")


def test_unknown_phase_lists_the_phases():
    """An unknown formation phase lists the three phases."""
    text = small.formation_trio().replace('phase = "both"', 'phase = "cruise"')
    with pytest.raises(MissionError, match=r"formations\[0\]\.phase: .*'cruise'.*transit, action, both"):
        ntgdsl.loads_mission(text, source="<t>")


def test_offsets_contradicting_the_starts_are_a_mission_error():
    """Offsets that must hold from t = 0 but contradict the start positions are refused at load time."""
    text = small.formation_offsets().replace("start = [0.0, 2.0]", "start = [0.0, 3.0]")
    with pytest.raises(MissionError, match="offsets"):
        ntgdsl.loads_mission(text, source="<t>")


def test_rigid_formation_members_get_no_distance_rows():
    """Members of a formation with offsets are translates of each other, at the constant distance |o_i - o_j|:
    no separation rows at common tau between them (a plateau of identical rows); the trio's min distance
    has rows of its own, which the weaker separation does not duplicate."""
    from ntgdsl.transcription.terms import FormationDistanceTerm
    from ntgdsl.transcription.terms.formation import SimultaneousDistanceTerm

    rigid = ntgdsl.transcribe(ntgdsl.loads_mission(small.FORMATIONS["formation_offsets"]()))
    assert not [t for t in rigid.terms if isinstance(t, SimultaneousDistanceTerm)]
    trio = ntgdsl.transcribe(ntgdsl.loads_mission(small.formation_trio("both")))
    (form,) = [t for t in trio.terms if isinstance(t, FormationDistanceTerm)]
    assert len(form.items) == 3 * 2  # three pairs, transit and action
    # its min distance 1.5 m exceeds the 1 m separation: the separation adds no rows of its own there
    assert not [t for t in trio.terms if type(t) is SimultaneousDistanceTerm]


def _pair_around_zone() -> str:
    """Two robots in formation from (0, -3) and (0, 3) to a target at (100, 0), a zone of radius 10 at (50, 0):
    each robot's own straight line passes the zone's centre on a different side."""
    robots = "".join(
        f"""
[[robots]]
name = "{name}"
start = [0.0, {y!r}]
max_input = [10.0, 10.0]
activities = [{{ name = "go", target = "t", min_duration = 1.0 }}]
"""
        for name, y in (("r1", -3.0), ("r2", 3.0))
    )
    return (
        small._header("pair_around_zone", "a formation meets a zone head on", separation=1.0)
        + """
[[targets]]
name = "t"
position = [100.0, 0.0]
radius = 5.0

[[zones]]
name = "z"
center = [50.0, 0.0]
radius = 10.0
"""
        + robots
        + """
[[formations]]
name = "pair"
robots = ["r1", "r2"]
activity = "go"
phase = "transit"
min_distance = 2.0
max_distance = 8.0
"""
    )


def test_formation_members_detour_on_one_side():
    """The initial guess flies a formation around a zone on one side (its members' polylines are one
    polyline shifted by their start offsets): on their own the two members would split around the zone,
    which no max_distance allows. The mission then solves and verifies."""
    from ntgdsl.transcription.initial_guess import _paths, detour

    m = ntgdsl.loads_mission(_pair_around_zone(), source="<pair_around_zone>")
    tr = ntgdsl.transcribe(m)
    # alone, each member passes on its own side of the line y = 0
    alone = [detour(np.array([0.0, y]), np.array([100.0, 0.0]), [(np.array([50.0, 0.0]), 13.0)]) for y in (-3.0, 3.0)]
    assert np.sign(alone[0][1][1]) != np.sign(alone[1][1][1])
    paths = _paths(tr)
    transits = [g for g in paths if tr.timeline.segments[g].kind == "transit"]
    vias = [np.array(paths[g][1:-1]) for g in transits]
    assert all(len(vp) for vp in vias)
    sides = {int(np.sign(vp[:, 1].mean())) for vp in vias}
    assert len(sides) == 1 and 0 not in sides
    for vp, g in zip(vias, transits, strict=True):  # same shape, shifted by the start offset (+-3 m in y)
        shift = np.asarray(paths[g][0]) - np.asarray(paths[transits[0]][0])
        np.testing.assert_allclose(vp - vias[0], np.broadcast_to(shift, vp.shape), atol=1e-12)
    sol = ntgdsl.solve(m, backend="piqp")
    assert sol.converged, sol.result.violations[:3]
    assert verify(sol).ok
