"""The independent checker ntgdsl.verify: passes on solved missions, catches every kind of corruption."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

import missions as small
import ntgdsl
from ntgdsl.mission import ALLEN_RELATIONS
from ntgdsl.temporal.network import relation_holds
from ntgdsl.transcription.bspline import SplineBasis
from ntgdsl.verify import INPUT_CHECKERS, Report, allen_excess, clamped_knots, time_grid, trajectories, verify

GAPS_MISSION = (
    small.two_robots_before()
    .replace('second = "r2.look"', 'second = "r2.look"\nmin_gap = 2.0\nmax_gap = 6.0')
    .replace('name = "two_robots_before"', 'name = "two_robots_gaps"')
)


@pytest.fixture(scope="module")
def solved():
    """Converged piqp solutions of the small missions, by name (solved once per module)."""
    cache: dict[str, ntgdsl.Solution] = {}

    def get(name: str) -> ntgdsl.Solution:
        if name not in cache:
            m = ntgdsl.loads_mission(GAPS_MISSION) if name == "gaps" else small.load(name)
            sol = ntgdsl.solve(m, backend="piqp")
            assert sol.converged, (name, sol.result.message, sol.result.violations[:3])
            cache[name] = sol
        return cache[name]

    return get


def corrupt(sol: ntgdsl.Solution, edit) -> ntgdsl.Solution:
    """A copy of ``sol`` whose variables ``v`` were changed by ``edit(v, transcription)``."""
    v = sol.result.v.copy()
    edit(v, sol.transcription)
    return dataclasses.replace(sol, result=dataclasses.replace(sol.result, v=v))


def seg(sol: ntgdsl.Solution, robot: str, name: str) -> int:
    """Global id of a robot's segment by name."""
    return next(s.gid for s in sol.transcription.timeline.segments if s.robot == robot and s.name == name)


def failed_names(rep: Report) -> set[str]:
    return {c.name for c in rep.failed}


# --------------------------------------------------------------------------- passes


@pytest.mark.parametrize("name", [*small.FEASIBLE, "gaps"])
def test_passes_on_converged_solutions(solved, name):
    rep = verify(solved(name))
    assert rep.ok, str(rep)
    assert rep.max_violation == 0.0
    assert "OK" in str(rep)
    expected = {"durations", "start", "continuity", "input_bounds", "target_region", "min_duration"}
    assert expected <= {c.name for c in rep.checks}


def test_checks_present_when_applicable(solved):
    assert "keep_out" in verify(solved("one_robot_keep_out"))
    assert "keep_out" not in verify(solved("one_robot_one_target"))
    rep = verify(solved("two_robots_range"))
    for name in ("separation", "communication_range", "earliest_start", "latest_end"):
        assert name in rep
    assert "relations" in verify(solved("two_robots_equals"))
    assert "relation_gaps" in verify(solved("gaps"))
    with pytest.raises(KeyError, match="keep_out"):
        verify(solved("one_robot_one_target")).check("keep_out")


def test_does_not_use_the_transcription_evaluation(solved, monkeypatch):
    """verify rebuilds the curves itself: break positions(), the rows and the terms and it still passes."""
    sol = solved("two_robots_equals")
    tr = sol.transcription

    def boom(*a, **k):
        raise AssertionError("verify must not call the transcription's evaluation")

    monkeypatch.setattr(tr, "positions", boom)
    monkeypatch.setattr(tr, "cost", boom)
    monkeypatch.setattr(tr, "linear_violation", boom)
    monkeypatch.setattr(tr, "A", None)
    monkeypatch.setattr(tr, "terms", [])
    monkeypatch.setattr(tr.basis, "collocation", boom)
    assert verify(sol).ok


def test_knots_and_grid(solved):
    for k, l, m in [(6, 4, 3), (4, 1, 1), (5, 3, 4), (2, 5, 1)]:
        np.testing.assert_allclose(clamped_knots(k, l, m), SplineBasis(k, l, m).knots, rtol=0, atol=1e-15)
    sol = solved("two_robots_before")
    trajs = trajectories(sol)
    grid = time_grid(trajs, 50.0)
    horizon = sol.horizon
    assert grid[0] == 0.0 and grid[-1] == pytest.approx(horizon)
    assert len(grid) >= 50.0 * horizon
    assert np.max(np.diff(grid)) <= 1 / 50.0 + 1e-12
    for rp in sol.robots():
        for s in rp.segments:
            assert np.min(np.abs(grid - s.end)) == 0.0
    # the rebuilt curves agree with the solution's own sampling
    t = np.linspace(0, horizon + 1.0, 301)
    samp = sol.sample(t)
    for traj in trajs:
        p, vel = traj.position(t), traj.velocity(t)
        np.testing.assert_allclose(p[:, 0], samp[traj.robot]["x"], atol=1e-9)
        np.testing.assert_allclose(p[:, 1], samp[traj.robot]["y"], atol=1e-9)
        np.testing.assert_allclose(vel[:, 0], samp[traj.robot]["vx"], atol=1e-9)
        np.testing.assert_allclose(vel[:, 1], samp[traj.robot]["vy"], atol=1e-9)


# --------------------------------------------------------------------------- catches


def test_start_moved(solved):
    sol = solved("one_robot_one_target")
    g = seg(sol, "r1", "to_look")
    bad = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.cols(g).x[0], v[tr.layout.cols(g).x[0]] + 1.0))
    rep = verify(bad)
    assert not rep.ok
    c = rep["start"]
    assert not c.ok and c.worst == pytest.approx(1.0, abs=1e-9) and c.robots == ("r1",)
    assert rep["continuity"].ok and rep["target_region"].ok
    assert rep.max_violation >= 1.0 - 1e-9
    assert "FAIL" in str(rep) and "start" in str(rep)


def test_continuity_broken(solved):
    sol = solved("one_robot_keep_out")
    g = seg(sol, "r1", "to_look1")
    bad = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.cols(g).y[-1], v[tr.layout.cols(g).y[-1]] - 0.5))
    rep = verify(bad)
    c = rep["continuity"]
    assert not c.ok and c.worst == pytest.approx(0.5, abs=1e-9)
    assert c.where == "to_look1->look1" and c.robots == ("r1",)
    assert rep["start"].ok


def test_input_bound_exceeded(solved):
    sol = solved("one_robot_one_target")
    g = seg(sol, "r1", "to_look")
    bad = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), 0.5 * v[tr.layout.T(g)]))
    rep = verify(bad)
    c = rep["input_bounds"]
    assert not c.ok and c.unit == "m/s" and c.where == "to_look"
    # the solution rides the 3 m/s bound; halving the duration doubles the speed
    assert c.worst == pytest.approx(3.0, rel=1e-3)
    assert rep["start"].ok and rep["continuity"].ok


def test_input_bound_relative_tolerance(solved):
    sol = solved("one_robot_one_target")
    g = seg(sol, "r1", "to_look")
    tiny = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] * (1 - 1e-8)))
    assert verify(tiny)["input_bounds"].ok
    more = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] * (1 - 1e-4)))
    assert not verify(more)["input_bounds"].ok


def test_target_region_left(solved):
    sol = solved("one_robot_one_target")
    g = seg(sol, "r1", "look")

    def edit(v, tr):
        c = tr.layout.cols(g).x
        v[c[len(c) // 2]] += 20.0

    rep = verify(corrupt(sol, edit))
    c = rep["target_region"]
    assert not c.ok and c.where == "look" and c.worst > 0.5
    assert rep["start"].ok and rep["continuity"].ok


def test_keep_out_entered(solved):
    sol = solved("one_robot_keep_out")
    g = seg(sol, "r1", "to_look2")
    zone = sol.mission.zones[0]

    def edit(v, tr):
        c = tr.layout.cols(g)
        mid = slice(3, len(c.x) - 3)
        v[c.x[mid]] = zone.center[0]
        v[c.y[mid]] = zone.center[1]

    rep = verify(corrupt(sol, edit))
    c = rep["keep_out"]
    assert not c.ok and c.where == "to_look2" and c.robots == ("r1",)
    assert c.worst == pytest.approx(zone.radius, abs=0.05)  # (nearly) at the centre
    assert "z1" in c.detail


def test_separation_violated(solved):
    sol = solved("two_robots_equals")
    g1, g2 = seg(sol, "r1", "strike"), seg(sol, "r2", "strike")

    def edit(v, tr):
        a, b = tr.layout.cols(g1), tr.layout.cols(g2)
        v[b.x], v[b.y] = v[a.x], v[a.y]  # r2 on top of r1 during the strike

    rep = verify(corrupt(sol, edit))
    c = rep["separation"]
    assert not c.ok and set(c.robots) == {"r1", "r2"}
    assert c.worst == pytest.approx(sol.mission.mission.separation, abs=1e-6)  # distance 0
    assert "strike" in c.where and c.time is not None


def test_communication_range_exceeded(solved):
    sol = solved("two_robots_range")
    g = seg(sol, "r2", "look")

    def edit(v, tr):
        c = tr.layout.cols(g)
        v[c.x[-1]] -= 10.0  # r2 ends (and parks) 10 m further away

    rep = verify(corrupt(sol, edit))
    c = rep["communication_range"]
    assert not c.ok and set(c.robots) == {"r1", "r2"}
    assert "parked" in c.detail
    assert not rep["target_region"].ok


def test_equals_broken(solved):
    sol = solved("two_robots_equals")
    g = seg(sol, "r1", "strike")
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] + 0.5)))
    c = rep["relations"]
    assert not c.ok and c.worst == pytest.approx(0.5, abs=1e-6)
    assert "equals" in c.detail and "X.end = Y.end" in c.detail
    # equality tolerance is 1e-6 s
    ok = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] + 1e-8))
    assert verify(ok)["relations"].ok
    assert not verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] + 1e-5)))[
        "relations"
    ].ok


def test_before_broken(solved):
    sol = solved("two_robots_before")
    g = seg(sol, "r1", "to_strike")
    sched = {
        f"{rp.name}.{s.activity}": (s.start, s.end) for rp in sol.robots() for s in rp.segments if s.kind == "action"
    }
    late = sched["r2.look"][0] - sched["r1.strike"][1] + 1.0  # r1 ends 1 s - margin after r2 starts
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] + late)))
    c = rep["relations"]
    assert not c.ok and "before" in c.detail
    assert c.worst == pytest.approx(1.0 + sol.mission.mission.temporal_margin, abs=1e-6)


def test_min_duration_broken(solved):
    sol = solved("one_robot_one_target")
    g = seg(sol, "r1", "look")
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), 0.4)))
    c = rep["min_duration"]
    assert not c.ok and c.worst == pytest.approx(0.6, abs=1e-9) and c.where == "look"


def test_negative_duration(solved):
    sol = solved("one_robot_one_target")
    g = seg(sol, "r1", "look")
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), -0.1)))
    assert not rep["durations"].ok and rep["durations"].worst == pytest.approx(0.1)


def test_earliest_start_and_latest_end(solved):
    sol = solved("two_robots_range")
    gt, ga = seg(sol, "r2", "to_look"), seg(sol, "r2", "look")
    early = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(gt), v[tr.layout.T(gt)] - 1.0))
    c = verify(early)["earliest_start"]
    assert not c.ok and c.worst == pytest.approx(1.0, abs=1e-6)
    late = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(ga), 40.0))
    c = verify(late)["latest_end"]
    assert not c.ok and c.worst == pytest.approx(sol.robots()[1].segments[1].start + 40.0 - 30.0, abs=1e-6)


def test_relation_gaps(solved):
    sol = solved("gaps")
    g = seg(sol, "r2", "to_look")
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] + 10.0)))
    c = rep["relation_gaps"]
    assert not c.ok and "max_gap" in c.detail
    g1 = seg(sol, "r1", "strike")
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g1), v[tr.layout.T(g1)] + 1.0)))
    assert not rep["relation_gaps"].ok and "min_gap" in rep["relation_gaps"].detail
    assert not rep["relations"].ok  # min_gap replaces the margin of 'before'


def test_unknown_dynamics_is_skipped(solved, monkeypatch):
    monkeypatch.delitem(INPUT_CHECKERS, "single_integrator")
    rep = verify(solved("two_robots_before"))
    skipped = [c for c in rep.checks if c.skipped]
    assert {c.robots for c in skipped} == {("r1",), ("r2",)}
    assert all(c.ok and c.name == "input_bounds" for c in skipped)
    assert rep.ok and "skip" in str(rep)


# --------------------------------------------------------------------------- Allen definitions


def test_allen_relations_are_jointly_exhaustive_and_pairwise_disjoint():
    """On integer intervals with margin 1/2, exactly one of the thirteen relations holds (and agrees with
    the library's own reading)."""
    pts = range(5)
    for xs, xe, ys, ye in itertools.product(pts, repeat=4):
        if xe <= xs or ye <= ys:
            continue
        x, y = (float(xs), float(xe)), (float(ys), float(ye))
        holds = [r for r in ALLEN_RELATIONS if allen_excess(r, x, y, 0.5)[0] <= 1e-6]
        assert len(holds) == 1, (x, y, holds)
        assert relation_holds(holds[0], x, y, 0.5)


@pytest.mark.parametrize(
    ("relation", "x", "y"),
    [
        ("before", (0, 1), (2, 3)),
        ("after", (2, 3), (0, 1)),
        ("meets", (0, 1), (1, 2)),
        ("met_by", (1, 2), (0, 1)),
        ("overlaps", (0, 2), (1, 3)),
        ("overlapped_by", (1, 3), (0, 2)),
        ("starts", (0, 1), (0, 2)),
        ("started_by", (0, 2), (0, 1)),
        ("during", (1, 2), (0, 3)),
        ("contains", (0, 3), (1, 2)),
        ("finishes", (1, 2), (0, 2)),
        ("finished_by", (0, 2), (1, 2)),
        ("equals", (0, 2), (0, 2)),
    ],
)
def test_allen_textbook_examples(relation, x, y):
    assert allen_excess(relation, x, y, 0.5)[0] <= 0
    # a margin larger than every gap breaks each strict relation; equalities need |a - b| <= 1e-6
    if relation not in ("meets", "met_by", "equals"):
        assert allen_excess(relation, x, y, 1.5)[0] == pytest.approx(0.5)
    else:
        assert allen_excess(relation, x, (y[0] + 1e-3, y[1] + 1e-3), 0.5)[0] == pytest.approx(1e-3)


def test_min_gap_replaces_margin():
    assert allen_excess("before", (0, 1), (1.5, 2), 0.1, min_gap=1.0)[0] == pytest.approx(0.5)
    assert allen_excess("after", (3, 4), (0, 1), 0.1, min_gap=1.0)[0] == pytest.approx(-1.0)
    assert math.isfinite(allen_excess("equals", (0, 1), (0, 1), 0.1, min_gap=5.0)[0])


def test_actions_found_by_kind_not_by_name():
    """Target regions bind action segments only: moving a transit's interior is no target violation,
    moving an action's is (and a name that would make segment names ambiguous is refused at load time)."""
    clash = small.one_robot_keep_out().replace('name = "look2"', 'name = "to_look1"')
    with pytest.raises(ntgdsl.MissionError, match="is the name of the transit to 'look1'"):
        ntgdsl.loads_mission(clash)
    sol = ntgdsl.solve(ntgdsl.loads_mission(small.one_robot_keep_out()), backend="piqp")
    assert sol.converged
    names = [s.name for s in sol.robots()[0].segments]
    assert len(names) == len(set(names))
    assert verify(sol).ok
    g_transit = next(
        s.gid for s in sol.transcription.timeline.segments if s.kind == "transit" and s.activity == "look1"
    )
    g_action = next(s.gid for s in sol.transcription.timeline.segments if s.kind == "action" and s.activity == "look1")
    far = corrupt(
        sol, lambda v, tr: v.__setitem__(tr.layout.cols(g_transit).x[5], v[tr.layout.cols(g_transit).x[5]] - 5)
    )
    assert verify(far)["target_region"].ok
    off = corrupt(
        sol, lambda v, tr: v.__setitem__(tr.layout.cols(g_action).x[7], v[tr.layout.cols(g_action).x[7]] + 20)
    )
    assert not verify(off)["target_region"].ok


# --------------------------------------------------------------------------- other dynamics, zones, formations

DYNAMICS_OK = ["di_two_targets", "di_moving_start", "formation_trio", "formation_offsets"]
"""Missions of the new models that the library solves to a verified plan (the unicycles are in
test_dynamics.py: the library imposes their turn rate at samples only, and it overshoots between them)."""


@pytest.mark.parametrize("name", DYNAMICS_OK)
def test_passes_on_other_dynamics_and_formations(solved, name):
    rep = verify(solved(name))
    assert rep.ok, str(rep)


@pytest.mark.parametrize("name", ["di_two_targets", "unicycle_zone", "formation_trio", "formation_offsets"])
def test_new_checks_do_not_use_the_transcription(solved, monkeypatch, name):
    sol = solved(name)
    before = str(verify(sol))
    tr = sol.transcription

    def boom(*a, **k):
        raise AssertionError("verify must not call the transcription's evaluation")

    monkeypatch.setattr(tr, "positions", boom)
    monkeypatch.setattr(tr, "A", None)
    monkeypatch.setattr(tr, "terms", [])
    monkeypatch.setattr(tr.basis, "collocation", boom)
    monkeypatch.setattr(tr.basis, "derivative_control_map", boom)
    assert str(verify(sol)) == before


def test_speed_and_acceleration_exceeded(solved):
    sol = solved("di_two_targets")
    g = seg(sol, "r1", "to_look1")
    f = 0.999
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), f * v[tr.layout.T(g)])))
    ok = verify(sol)
    # |v| scales with 1/T, |a| with 1/T^2; to_look1 holds the worst of both
    c = rep["acceleration"]
    assert not c.ok and c.unit == "m/s^2" and c.where == "to_look1"
    assert c.worst == pytest.approx((ok["acceleration"].worst + 2.0) / f**2 - 2.0, rel=1e-6)
    s = rep["speed"]
    assert s.where == "to_look1" and s.worst == pytest.approx((ok["speed"].worst + 4.0) / f - 4.0, rel=1e-6)
    assert not rep["velocity_continuity"].ok  # the end velocity of to_look1 changed too
    assert rep["start"].ok and rep["continuity"].ok and rep["start_velocity"].ok


def test_velocity_jump_between_segments(solved):
    sol = solved("di_two_targets")
    g = seg(sol, "r1", "to_look1")
    delta = 0.01

    def edit(v, tr):
        v[tr.layout.cols(g).x[-2]] -= delta  # the end point stays, z'(1) changes

    rep = verify(corrupt(sol, edit))
    c = rep["velocity_continuity"]
    T = sol.durations[g]
    # z'(1) = (k - 1) (c_{p-1} - c_{p-2}) / (1 - t_{p-1}) = 5 / 0.25 (...) for k = 6, l = 4, m = 3
    assert not c.ok and c.where == "to_look1->look1"
    assert c.worst == pytest.approx(20 * delta / T, rel=1e-6)
    assert rep["continuity"].ok
    # the tolerance is 1e-3 m/s
    small_edit = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.cols(g).x[-2], v[tr.layout.cols(g).x[-2]] - 1e-5))
    assert verify(small_edit)["velocity_continuity"].ok
    assert verify(small_edit)["velocity_continuity"].worst == pytest.approx(20e-5 / T, rel=1e-3)


def test_start_velocity_and_end_at_rest_broken(solved):
    sol = solved("di_moving_start")
    g = seg(sol, "r1", "to_look")
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), 1.1 * v[tr.layout.T(g)])))
    c = rep["start_velocity"]
    assert not c.ok and c.robots == ("r1",) and c.time == 0.0
    assert c.worst == pytest.approx(math.hypot(2.0, 1.0) * (1 - 1 / 1.1), rel=1e-6)
    sol2 = solved("di_two_targets")
    g2 = seg(sol2, "r1", "look2")
    rep = verify(
        corrupt(sol2, lambda v, tr: v.__setitem__(tr.layout.cols(g2).y[-2], v[tr.layout.cols(g2).y[-2]] - 0.01))
    )
    c = rep["end_at_rest"]
    assert not c.ok and c.where == "look2" and c.worst == pytest.approx(20 * 0.01 / sol2.durations[g2], rel=1e-6)
    assert rep["velocity_continuity"].ok and rep["start_velocity"].ok


def test_turn_rate_and_start_heading_broken(solved):
    sol = solved("unicycle_zone")
    g = seg(sol, "r1", "to_look")
    base = verify(sol)
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), 0.5 * v[tr.layout.T(g)])))
    c = rep["turn_rate"]
    assert not c.ok and c.unit == "rad/s" and c.where == "to_look"
    assert c.worst == pytest.approx(2 * (base["turn_rate"].worst + 0.3) - 0.3, rel=1e-6)  # omega ~ 1/T
    assert not rep["speed"].ok and rep["start_heading"].ok  # halving T does not turn anything

    def turn(v, tr):
        c = tr.layout.cols(g)
        v[c.y[1]] += 0.1  # z'(0) turns left

    rep = verify(corrupt(sol, turn))
    c = rep["start_heading"]
    assert not c.ok and c.unit == "rad" and "from its velocity" in c.detail
    # z'(0) = 20 (C_1 - C_0): the heading of C_1 - C_0
    cx, cy = sol.transcription.layout.cols(g).x, sol.transcription.layout.cols(g).y
    v = sol.v
    d = np.array([v[cx[1]] - v[cx[0]], v[cy[1]] + 0.1 - v[cy[0]]])
    assert c.worst == pytest.approx(abs(math.atan2(d[1], d[0]) - 0.3), rel=1e-6)


def test_safety_radius_counts(solved):
    """The same plan fails keep-out when the robot's safety radius grows by 0.5 m."""
    sol = solved("di_two_targets")
    ok = verify(sol)["keep_out"]
    robot = sol.mission.robots[0]
    bigger = sol.mission.model_copy(update={"robots": [robot.model_copy(update={"safety_radius": 1.5})]})
    c = verify(dataclasses.replace(sol, mission=bigger))["keep_out"]
    assert ok.ok and not c.ok
    assert c.worst == pytest.approx(ok.worst + 0.5, abs=1e-9) and "safety radius 1.5 m" in c.detail
    none = sol.mission.model_copy(update={"robots": [robot.model_copy(update={"safety_radius": 0.0})]})
    assert verify(dataclasses.replace(sol, mission=none))["keep_out"].worst == pytest.approx(ok.worst - 1.0, abs=1e-9)


def test_formation_timing_broken(solved):
    sol = solved("formation_trio")
    g = seg(sol, "r2", "to_go")
    rep = verify(corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] + 0.01)))
    c = rep["formation_timing"]
    assert not c.ok and c.unit == "s" and set(c.robots) == {"r1", "r2"}
    assert c.worst == pytest.approx(0.01, abs=1e-9) and "wedge" in c.detail
    tiny = corrupt(sol, lambda v, tr: v.__setitem__(tr.layout.T(g), v[tr.layout.T(g)] + 1e-8))
    assert verify(tiny)["formation_timing"].ok


def test_formation_distances_broken(solved):
    sol = solved("formation_trio")
    g1, g2, g3 = (seg(sol, r, "go") for r in ("r1", "r2", "r3"))

    def together(v, tr):
        a, b = tr.layout.cols(g1), tr.layout.cols(g2)
        v[b.x], v[b.y] = v[a.x], v[a.y]  # r2 on top of r1 during the action

    c = verify(corrupt(sol, together))["formation_distance"]
    assert not c.ok and set(c.robots) == {"r1", "r2"} and "min_distance 1.5 m" in c.detail
    assert c.worst == pytest.approx(1.5, abs=1e-6)

    def apart(v, tr):
        c3 = tr.layout.cols(g3)
        v[c3.x[5:10]] += 10.0

    c = verify(corrupt(sol, apart))["formation_distance"]
    assert not c.ok and "r3" in c.robots and "max_distance 6 m" in c.detail and c.worst > 1.0


def test_formation_phase_selects_segments():
    """phase = "transit": the members may come close during the action, not on the way."""
    sol = ntgdsl.solve(ntgdsl.loads_mission(small.formation_trio("transit")), backend="piqp")
    assert sol.converged
    assert verify(sol).ok, str(verify(sol))
    g1, g2 = seg(sol, "r1", "go"), seg(sol, "r2", "go")

    def together(v, tr):
        a, b = tr.layout.cols(g1), tr.layout.cols(g2)
        v[b.x[1:-1]], v[b.y[1:-1]] = v[a.x[1:-1]], v[a.y[1:-1]]  # r2 near r1 inside the action only

    rep = verify(corrupt(sol, together))
    assert rep["formation_distance"].ok and rep["formation_timing"].ok
    assert not rep["separation"].ok  # the mission-wide separation still applies
    gt = seg(sol, "r2", "to_go")

    def transit_together(v, tr):
        a, b = tr.layout.cols(seg(sol, "r1", "to_go")), tr.layout.cols(gt)
        v[b.x[3:-3]], v[b.y[3:-3]] = v[a.x[3:-3]], v[a.y[3:-3]]

    assert not verify(corrupt(sol, transit_together))["formation_distance"].ok


def test_formation_offsets_broken(solved):
    sol = solved("formation_offsets")
    g = seg(sol, "r2", "to_look")
    rep = verify(sol)
    assert "formation_distance" not in rep and rep["formation_offsets"].worst < 1e-9

    def nudge(d):
        return lambda v, tr: v.__setitem__(tr.layout.cols(g).x[7], v[tr.layout.cols(g).x[7]] + d)

    c = verify(corrupt(sol, nudge(0.01)))["formation_offsets"]
    assert not c.ok and set(c.robots) == {"r1", "r2"} and "pair" in c.detail
    assert 1e-3 < c.worst <= 0.01 + 1e-12  # one coefficient moves the curve by at most that much
    assert verify(corrupt(sol, nudge(1e-7)))["formation_offsets"].ok


# --------------------------------------------------------------------------- hand-made trajectories


class _Fake:
    """Just what verify reads of a Solution: the mission, spline_pieces() and robots()."""

    def __init__(self, mission, pieces):
        from ntgdsl.solution.solution import RobotPlan, SegmentPlan

        self.mission = mission
        self._pieces, plans = [], []
        for robot, segs in zip(mission.robots, pieces, strict=True):
            t, rows, plan = 0.0, [], []
            for name, kind, activity, T, cx, cy in segs:
                rows.append((name, t, T, np.asarray(cx, float), np.asarray(cy, float)))
                plan.append(SegmentPlan(name, kind, activity, "", t, t + T))
                t += T
            self._pieces.append(rows)
            plans.append(RobotPlan(robot.name, tuple(plan)))
        self._plans = plans

    def spline_pieces(self, ri):
        return self._pieces[ri]

    def robots(self):
        return self._plans


def _mission(dynamics: str, spline=(6, 4, 3), activities=("look1",)) -> ntgdsl.Mission:
    keys = {
        "double_integrator": "max_speed = 20.0\nmax_accel = 100.0",
        "unicycle": "max_speed = 20.0\nmax_turn_rate = 0.5\nstart_heading = 0.0",
    }[dynamics]
    acts = ", ".join(f'{{ name = "{a}", target = "t1" }}' for a in activities)
    m = ntgdsl.loads_mission(f"""
[mission]
name = "fake_{dynamics}"

[[targets]]
name = "t1"
position = [4.0, 4.0]
radius = 20.0

[[robots]]
name = "r1"
dynamics = "{dynamics}"
start = [0.0, 0.0]
{keys}
activities = [{acts}]
""")
    # the library refuses splines too rough for the model; the verifier must still see through them
    from ntgdsl.mission import SplineSettings

    return m.model_copy(update={"spline": SplineSettings(order=spline[0], intervals=spline[1], smoothness=spline[2])})


def _rest_to_rest(a, b, knots, order):
    """Coefficients of a straight move a -> b [m] at rest at both ends (C_1 = C_0, C_{p-2} = C_{p-1})."""
    p = len(knots) - order
    g = np.array([knots[i + 1 : i + order].mean() for i in range(p)])
    s = 3 * g**2 - 2 * g**3
    s[1], s[-2] = 0.0, 1.0
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s


def _still(p, pt):
    return np.full(p, float(pt[0])), np.full(p, float(pt[1]))


@pytest.mark.parametrize("dynamics", ["double_integrator", "unicycle"])
def test_jump_inside_a_segment(dynamics):
    """Smoothness 1 leaves z' free to jump at interior breakpoints: east at 6/T m/s, then north
    (the library now refuses such splines for these models; the verifier checks them all the same)."""
    m = _mission(dynamics, spline=(4, 2, 1))
    T = 2.0
    kink = ("to_look1", "transit", "look1", T, [0, 1, 2, 3, 3, 3, 3], [0, 0, 0, 0, 1, 2, 3])
    rep = verify(_Fake(m, [[kink, ("look1", "action", "look1", 1.0, *_still(7, (3, 3)))]]))
    if dynamics == "double_integrator":
        c = rep["velocity_continuity"]
        assert not c.ok and c.where == "to_look1 at tau = 0.5"
        assert c.worst == pytest.approx(math.hypot(6, 6) / T, rel=1e-12)
        # left of the kink |a| = 0 (a straight line at constant speed): the jump is not an acceleration here
        assert rep["acceleration"].ok
    else:
        c = rep["heading_continuity"]
        assert not c.ok and c.where == "to_look1 at tau = 0.5"
        assert c.worst == pytest.approx(math.pi / 2, rel=1e-12)
    assert rep["continuity"].ok and rep["start"].ok


@pytest.mark.parametrize(("pause", "ok"), [(4.0, True), (1.0, False)])
def test_unicycle_turns_in_place_at_max_turn_rate(pause, ok):
    """East, stop, wait ``pause`` s, north: the 90 degree turn in place needs pi/2 / 0.5 = 3.14 s."""
    m = _mission("unicycle", activities=("look1", "look2"))
    sp = m.spline
    knots = clamped_knots(sp.order, sp.intervals, sp.smoothness)
    p = sp.coefficients
    pieces = [
        ("to_look1", "transit", "look1", 2.0, *_rest_to_rest((0, 0), (4, 0), knots, sp.order)),
        ("look1", "action", "look1", pause, *_still(p, (4, 0))),
        ("to_look2", "transit", "look2", 2.0, *_rest_to_rest((4, 0), (4, 4), knots, sp.order)),
        ("look2", "action", "look2", 1.0, *_still(p, (4, 4))),
    ]
    rep = verify(_Fake(m, [pieces]))
    c = rep["heading_at_rest"]
    assert c.ok is ok and c.unit == "rad"
    assert rep["heading_continuity"].ok  # no boundary where both sides move
    assert rep["turn_rate"].ok and rep["start_heading"].ok
    assert "from its derivative 2" in rep["start_heading"].detail  # sets off from rest
    if not ok:
        assert c.where == "to_look2" and "look1" not in c.where
        assert c.worst == pytest.approx(math.pi / 2 - 0.5 * pause, abs=0.05)  # plus the moments near the stops


@pytest.mark.slow
def test_start_heading_from_rest():
    """At rest at t = 0 the heading is the direction it sets off in (here east), not start_heading = 0 vacuously."""
    m = _mission("unicycle")
    sp = m.spline
    knots = clamped_knots(sp.order, sp.intervals, sp.smoothness)
    north = [
        ("to_look1", "transit", "look1", 2.0, *_rest_to_rest((0, 0), (0, 4), knots, sp.order)),
        ("look1", "action", "look1", 1.0, *_still(sp.coefficients, (0, 4))),
    ]
    rep = verify(_Fake(m, [north]))
    c = rep["start_heading"]
    assert not c.ok and c.worst == pytest.approx(math.pi / 2, rel=1e-9) and "derivative 2" in c.detail
    assert not rep["heading_at_rest"].ok  # the same turn seen from t = 0
