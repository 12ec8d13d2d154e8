"""Re-solving from mid-mission (ntgdsl.replanning.replan): history fixed, the remaining plan kept when nothing changes,
cut actions, measured states, holds, mission changes allowed and refused, and the restriction of a spline."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import ntgdsl
from ntgdsl.errors import ReplanError, TemporalInconsistency
from ntgdsl.io.mcap_ import PLAN_SCHEMA
from ntgdsl.mission import Zone
from ntgdsl.mission.change import without_robots
from ntgdsl.replanning.remaining import remaining_mission
from ntgdsl.replanning.replanned import plan_pieces, plan_references
from ntgdsl.replanning.start_state import RobotState, plan_state
from ntgdsl.sqp.backends import make_backend
from ntgdsl.transcription.bspline import spline_basis
from ntgdsl.verify import verify

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "missions" / "lian_murray_2003.toml"
POPUP = Zone(name="popup", center=(90.0, 160.0), radius=10.0)


@pytest.fixture(scope="module")
def paper() -> ntgdsl.Solution:
    sol = ntgdsl.solve(ntgdsl.load_mission(PAPER))
    assert sol.converged
    return sol


@pytest.fixture(scope="module")
def popped(paper) -> ntgdsl.ReplannedSolution:
    """The paper's plan re-solved at t = 5 s with a zone popped up on uav3's way from e to c."""
    return ntgdsl.replan(paper, 5.0, paper.mission.model_copy(update={"zones": [POPUP]}))


def grid(plan, n: int = 4001) -> np.ndarray:
    return np.linspace(0.0, plan.horizon, n)


def max_gap(a, b, t: np.ndarray) -> float:
    """Largest distance [m] between two plans' robots over times t."""
    sa, sb = a.sample(t), b.sample(t)
    return max(float(np.hypot(sa[r]["x"] - sb[r]["x"], sa[r]["y"] - sb[r]["y"]).max()) for r in sa)


def boundaries(plan) -> dict[str, list[tuple[str, float, float]]]:
    return {rp.name: [(s.name, s.start, s.end) for s in rp.segments] for rp in plan.robots()}


# --------------------------------------------------------------------------- the restriction of a spline


def test_restriction_is_the_identity_on_the_whole_segment():
    """Keeping [0, 1] of a spline keeps its coefficients."""
    b = spline_basis(6, 4, 3)
    assert np.array_equal(b.restriction(0.0, 1.0), np.eye(b.n_coefficients))


@pytest.mark.parametrize("tau0", [0.1, 0.3, 0.62, 0.9])
def test_restriction_reproduces_polynomials_and_keeps_the_ends(tau0):
    """A quintic is reproduced exactly; value and first two derivatives at both ends are kept (scaled)."""
    b = spline_basis(6, 4, 3)
    g = np.linspace(0, 1, 40)
    poly = lambda x: 3 - 2 * x + 5 * x**2 - x**3 + 0.5 * x**5  # noqa: E731
    c = np.linalg.lstsq(b.collocation_dense(g), poly(g), rcond=None)[0]
    R = b.restriction(tau0)
    s = np.linspace(0, 1, 101)
    assert np.allclose(b.collocation_dense(s) @ (R @ c), poly(tau0 + (1 - tau0) * s), atol=1e-9)
    rng = np.random.default_rng(1)
    c = rng.normal(size=b.n_coefficients)
    h = 1 - tau0
    for d in range(3):
        new = b.collocation_dense(np.array([0.0, 1.0]), d) @ (R @ c)
        old = h**d * (b.collocation_dense(np.array([tau0, 1.0]), d) @ c)
        assert np.allclose(new, old, atol=1e-9), d


@pytest.mark.parametrize("tau0", [0.5, 0.75, 0.8])
def test_restriction_is_exact_where_the_breakpoints_map_onto_the_basis(tau0):
    """Cut at a breakpoint whose remainder's breakpoints are the basis's (or none): any spline, exactly."""
    b = spline_basis(6, 4, 3)
    c = np.random.default_rng(2).normal(size=b.n_coefficients)
    s = np.linspace(0, 1, 501)
    assert np.allclose(
        b.collocation_dense(s) @ (b.restriction(tau0) @ c), b.collocation_dense(tau0 + (1 - tau0) * s) @ c, atol=1e-10
    )


def test_restriction_rejects_an_empty_part():
    """tau0 >= tau1 is a clear error."""
    with pytest.raises(ValueError, match="tau0"):
        spline_basis(6, 4, 3).restriction(1.0)


def test_elapsed_time_enters_the_time_cost_with_exact_derivatives(paper):
    """With time already spent in segments, the cost is alpha_T (elapsed + T)^2 + effort, and its gradient
    matches central finite differences."""
    m = paper.mission
    tr = ntgdsl.transcribe(
        m, paper.transcription.network, elapsed=np.linspace(0.0, 3.0, paper.transcription.timeline.n_segments)
    )
    v = paper.v.copy()
    T = v[tr.layout.T_slice]
    assert tr.cost(v) - paper.transcription.cost(v) == pytest.approx(
        m.cost.time * float(np.sum((T + tr.elapsed) ** 2 - T**2)), rel=1e-10
    )
    f, g, _ = tr.cost_derivatives(v)
    assert f == pytest.approx(tr.cost(v), rel=1e-12)
    rng = np.random.default_rng(4)
    for i in np.concatenate(
        [rng.choice(tr.layout.T_slice.start, 5, replace=False), np.arange(tr.layout.n)[tr.layout.T_slice]]
    ):
        e = np.zeros_like(v)
        e[i] = 1e-4
        assert g[i] == pytest.approx((tr.cost(v + e) - tr.cost(v - e)) / 2e-4, rel=1e-6, abs=1e-6)


# --------------------------------------------------------------------------- nothing changed


def test_replan_at_zero_gives_the_same_plan(paper):
    """At t = 0 with nothing changed the re-solve is the plan: one SQP iteration, cost within 1e-6."""
    r = ntgdsl.replan(paper, 0.0)
    assert r.converged and r.iterations == 1
    assert r.cost == pytest.approx(paper.cost, abs=1e-6)
    assert max_gap(r, paper, grid(paper)) < 1e-3


@pytest.mark.parametrize("at", [3.3, 5.5, 8.0, 12.0, 20.0, 25.5])
def test_replan_mid_mission_keeps_the_remaining_plan(paper, at):
    """Mid-transit or mid-action, with nothing changed: one SQP iteration, positions within 1e-3 m on a fine
    grid, the same cost."""
    r = ntgdsl.replan(paper, at)
    assert r.converged and r.iterations == 1, r.result.message
    assert max_gap(r, paper, grid(paper)) < 1e-3
    assert r.cost == pytest.approx(paper.cost, abs=1e-6)
    assert verify(r.future).ok, str(verify(r.future))


def test_replan_after_the_end_solves_nothing(paper):
    """Past the horizon every robot has finished: no SQP iteration, the plan as it was."""
    r = ntgdsl.replan(paper, paper.horizon + 1.0)
    assert r.converged and r.iterations == 0 and r.future is None
    assert boundaries(r) == boundaries(paper)
    assert r.cost == pytest.approx(paper.cost, rel=1e-12)


# --------------------------------------------------------------------------- history and cuts


def test_history_times_stay_fixed(paper, popped):
    """Boundaries at or before the re-solve keep their times; the segments under way keep their starts; the
    motion before it is the old plan's."""
    at = popped.at
    old, new = boundaries(paper), boundaries(popped)
    for robot in old:
        for (name, s0, e0), (name1, s1, e1) in zip(old[robot], new[robot], strict=True):
            assert name == name1
            if s0 <= at:
                assert s1 == s0
            if e0 <= at:
                assert e1 == e0
    assert max_gap(popped, paper, np.linspace(0.0, at, 500, endpoint=False)) < 1e-12
    # at `at` the re-solve takes over from the old plan's state, which its QP holds to rounding
    assert max_gap(popped, paper, np.array([at])) < 1e-9


def test_a_cut_action_keeps_its_remaining_min_duration(paper):
    """uav1 is in look_a (min 2 s) at 5.5 s: the remaining mission asks for what is left of the 2 s, and the
    re-solve, with a zone changing the plan or with a longer minimum, keeps the whole."""
    look = next(s for s in paper.robots()[0].segments if s.name == "look_a")
    at = 5.5
    assert look.start < at < look.end
    segs = {rp.name: rp for rp in paper.robots()}
    pieces = dict(zip(["uav1", "uav2", "uav3"], plan_pieces(paper), strict=True))
    rem = remaining_mission(paper.mission, segs, pieces, at, {}, paper.mission, plan_references(paper))
    act = rem.mission.robot("uav1").activities[0]
    assert act.name == "look_a" and act.min_duration == pytest.approx(2.0 - (at - look.start))
    assert rem.network.timeline.segments[rem.network.timeline.robot_segments[0][0]].kind == "action"
    m = paper.mission
    longer = m.model_copy(
        update={
            "robots": [
                m.robots[0].model_copy(
                    update={
                        "activities": [
                            m.robots[0].activities[0].model_copy(update={"min_duration": 3.0}),
                            *m.robots[0].activities[1:],
                        ]
                    }
                ),
                *m.robots[1:],
            ]
        }
    )
    for mission, least in ((m.model_copy(update={"zones": [POPUP]}), 2.0), (longer, 3.0)):
        r = ntgdsl.replan(paper, at, mission)
        assert r.converged
        cut = next(s for s in r.robots()[0].segments if s.name == "look_a")
        assert cut.start == look.start
        assert cut.end - cut.start >= least - 1e-6


def test_replan_of_a_replan_keeps_every_history(popped):
    """Re-solving a re-solve keeps both histories and the first one's change."""
    r1 = ntgdsl.replan(popped, 9.0, popped.mission)
    r2 = ntgdsl.replan(r1, 14.0, popped.mission)
    assert r1.converged and r2.converged
    assert max_gap(r2, popped, np.linspace(0.0, 9.0, 400)) < 1e-12
    assert max_gap(r2, r1, np.linspace(9.0, 14.0, 400)) < 1e-12
    b1, b2 = boundaries(r1), boundaries(r2)
    for robot in b1:
        for (_, s1, e1), (_, s2, e2) in zip(b1[robot], b2[robot], strict=True):
            assert s1 > 14.0 or s2 == s1
            assert e1 > 14.0 or e2 == e1


# --------------------------------------------------------------------------- changes of the world


def test_a_popped_up_zone_is_avoided_from_then_on(popped):
    """The re-solve with a new zone converges in a few iterations, keeps out of it after t = 5 s and verifies."""
    assert popped.converged and popped.iterations <= 5
    assert verify(popped.future).ok, str(verify(popped.future))
    t = np.linspace(popped.at, popped.horizon, 3000)
    s = popped.sample(t)
    for r in s.values():
        assert np.hypot(r["x"] - 90.0, r["y"] - 160.0).min() >= 10.0 - 1e-6
    jsonschema.validate({**popped.to_dict(), "timestamp": {"sec": 0, "nsec": 0}}, PLAN_SCHEMA)


def test_a_moved_target_and_a_changed_window(paper):
    """Targets may move and windows change: the re-solve meets them."""
    m = paper.mission
    targets = [t.model_copy(update={"position": (155.0, 245.0)}) if t.name == "c" else t for t in m.targets]
    r = ntgdsl.replan(paper, 6.0, m.model_copy(update={"targets": targets}))
    assert r.converged and verify(r.future).ok
    uav2 = m.robots[1]
    acts = [uav2.activities[0], uav2.activities[1].model_copy(update={"latest_end": 21.25})]
    m2 = m.model_copy(update={"robots": [m.robots[0], uav2.model_copy(update={"activities": acts}), m.robots[2]]})
    r = ntgdsl.replan(paper, 6.0, m2)
    assert r.converged
    assert next(s for s in r.robots()[1].segments if s.name == "hold_d").end <= 21.25 + 1e-6


def test_an_action_under_way_finishes_where_it_started_when_its_target_moves(paper):
    """Target b moves 15 m while uav2 strikes it (9.0-11.1 s): uav2 finishes its strike in b's old disc (before,
    the re-solve was infeasible: the action's rows wanted the new disc, which it is outside), and uav1's later
    look at b goes to the new one, also in the re-solve after it; each verifies against its remaining mission."""
    m = paper.mission
    old = next(t for t in m.targets if t.name == "b")
    new = old.model_copy(update={"position": (old.position[0], old.position[1] + 15.0)})
    moved = m.model_copy(update={"targets": [new if t.name == "b" else t for t in m.targets]})
    r = ntgdsl.replan(paper, 10.0, moved)
    assert r.converged and verify(r.future).ok, str(verify(r.future))
    assert any("uav2 finishes strike_b where it started it" in n for n in r.notes)
    segs = {rp.name: {s.name: s for s in rp.segments} for rp in r.robots()}

    def inside(robot: str, seg, target) -> bool:
        t = np.linspace(max(seg.start, 10.0), seg.end, 200)
        p = r.sample(t)[robot]
        return bool(np.all(np.hypot(p["x"] - target.position[0], p["y"] - target.position[1]) <= target.radius + 1e-6))

    assert inside("uav2", segs["uav2"]["strike_b"], old)
    assert inside("uav1", segs["uav1"]["look_b"], new)
    assert not inside("uav1", segs["uav1"]["look_b"], old)
    # measured a noise step outside the old disc (0.2 m), uav2 is moved back into it and finishes there too
    p = paper.sample(np.array([10.0]))["uav2"]
    d = np.array([p["x"][0] - old.position[0], p["y"][0] - old.position[1]])
    q = np.asarray(old.position) + d / np.hypot(*d) * (old.radius + 0.2)
    r_off = ntgdsl.replan(paper, 10.0, moved, states={"uav2": RobotState((float(q[0]), float(q[1])))})
    assert r_off.converged and verify(r_off.future).ok, str(verify(r_off.future))
    assert any("inside target 'b' as it was" in n for n in r_off.notes)
    strike = next(s for s in r_off.robots()[1].segments if s.name == "strike_b")
    po = r_off.sample(np.linspace(10.0 + 1e-6, strike.end, 100))["uav2"]
    assert np.all(np.hypot(po["x"] - old.position[0], po["y"] - old.position[1]) <= old.radius + 1e-6)
    # the next re-solve, still in the strike, keeps it at the old place (its plan's mission has b moved already)
    r2 = ntgdsl.replan(r, 10.6)
    assert r2.converged and verify(r2.future).ok, str(verify(r2.future))
    strike = next(s for s in r2.robots()[1].segments if s.name == "strike_b")
    t = np.linspace(10.6, strike.end, 100)
    p = r2.sample(t)["uav2"]
    assert np.all(np.hypot(p["x"] - old.position[0], p["y"] - old.position[1]) <= old.radius + 1e-6)


def test_a_removed_robot_drops_its_relations(paper, caplog):
    """Without uav2, its relation is dropped with a warning and the others are re-planned."""
    m, dropped = without_robots(paper.mission, {"uav2"})
    assert dropped == ["relation 'uav2.strike_b before uav1.look_b' dropped: robot uav2 removed"]
    with caplog.at_level(logging.WARNING):
        r = ntgdsl.replan(paper, 5.0, m)
    assert r.converged and [rp.name for rp in r.robots()] == ["uav1", "uav3"]
    assert any("uav2.strike_b before uav1.look_b" in rec.message for rec in caplog.records)
    assert any("dropped" in n for n in r.notes)


@pytest.mark.parametrize(
    "change, words",
    [
        (
            lambda m: m.model_copy(update={"robots": [*m.robots, m.robots[0].model_copy(update={"name": "uav9"})]}),
            "robots[3]: new robot 'uav9'",
        ),
        (
            lambda m: m.model_copy(
                update={"robots": [m.robots[0].model_copy(update={"max_input": (12.0, 10.0)}), *m.robots[1:]]}
            ),
            "robots[0].max_input: changed from (10.0, 10.0) to (12.0, 10.0)",
        ),
        (
            lambda m: m.model_copy(
                update={
                    "robots": [
                        m.robots[0].model_copy(
                            update={
                                "activities": [
                                    m.robots[0].activities[0].model_copy(update={"name": "peek_a"}),
                                    *m.robots[0].activities[1:],
                                ]
                            }
                        ),
                        *m.robots[1:],
                    ]
                }
            ),
            "robots[0].activities: uav1's activities changed",
        ),
        (
            lambda m: m.model_copy(update={"relations": m.relations[:1]}),
            "relations: changed (left out: uav1.strike_c equals",
        ),
        (
            lambda m: m.model_copy(update={"mission": m.mission.model_copy(update={"separation": 6.0})}),
            "mission.separation: changed from 5.0 to 6.0",
        ),
    ],
)
def test_other_changes_are_refused_naming_what_changed(paper, change, words):
    """A new robot, another model key, a renamed activity, other relations, another [mission]: ReplanError."""
    with pytest.raises(ReplanError) as e:
        ntgdsl.replan(paper, 5.0, change(paper.mission))
    assert words in str(e.value)
    assert isinstance(e.value, ntgdsl.NtgError)


@pytest.mark.parametrize("at", [-1.0, math.nan, math.inf, "5"])
def test_a_bad_time_is_refused(paper, at):
    """The re-solve time must be a finite number >= 0."""
    with pytest.raises(ReplanError, match="re-solve time"):
        ntgdsl.replan(paper, at)  # type: ignore[arg-type]


def test_a_state_of_an_unknown_robot_is_refused(paper):
    """States name robots of the mission."""
    with pytest.raises(ReplanError, match="unknown robot 'uav9'"):
        ntgdsl.replan(paper, 5.0, states={"uav9": RobotState((0.0, 0.0))})


def test_a_window_gone_by_is_a_temporal_inconsistency(paper):
    """A latest end moved before what is still possible: the timing left cannot hold, naming the re-solve."""
    uav2 = paper.mission.robots[1]
    acts = [uav2.activities[0], uav2.activities[1].model_copy(update={"latest_end": 13.0})]
    m = paper.mission.model_copy(
        update={
            "robots": [paper.mission.robots[0], uav2.model_copy(update={"activities": acts}), paper.mission.robots[2]]
        }
    )
    with pytest.raises(TemporalInconsistency, match=r"re-solve at t = 12\.00 s"):
        ntgdsl.replan(paper, 12.0, m)


# --------------------------------------------------------------------------- measured states


def test_a_measured_state_starts_the_resolve_there(paper):
    """A robot measured off its plan starts the re-solve where it is."""
    at = 7.0
    p = paper.sample(np.array([at]))["uav3"]
    where = (float(p["x"][0]) + 0.5, float(p["y"][0]) - 0.3)
    r = ntgdsl.replan(paper, at, states={"uav3": RobotState(where)})
    assert r.converged
    s = r.sample(np.array([at, at + 1e-9]))["uav3"]
    assert (s["x"][1], s["y"][1]) == pytest.approx(where, abs=1e-6)


def test_a_held_robot_stands_still_and_the_others_wait(paper):
    """uav3 held up for 3 s at 8 s stands still that long; the strike on c stays simultaneous."""
    r = ntgdsl.replan(
        paper,
        8.0,
        states={
            "uav3": RobotState(tuple(float(paper.sample(np.array([8.0]))["uav3"][k][0]) for k in ("x", "y")), hold=3.0)
        },
    )
    assert r.converged
    s = r.sample(np.linspace(8.0, 11.0, 61))["uav3"]
    assert np.ptp(s["x"]) < 1e-9 and np.ptp(s["y"]) < 1e-9
    sched = {
        f"{rp.name}.{g.activity}": (g.start, g.end) for rp in r.robots() for g in rp.segments if g.kind == "action"
    }
    assert sched["uav1.strike_c"] == pytest.approx(sched["uav3.strike_c"], abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("name, at", [("lian_murray_2003_double_integrator", 9.5), ("unicycle_patrol", 22.0)])
def test_models_with_a_state_start_as_the_plan_has_them(name, at):
    """A double integrator re-starts with its planned velocity, a unicycle with its planned heading."""
    sol = ntgdsl.solve(ntgdsl.load_mission(REPO / "missions" / f"{name}.toml"))
    r = ntgdsl.replan(sol, at)
    assert r.converged and r.iterations <= 5
    before, after = sol.sample(np.array([at])), r.sample(np.array([at]))
    for robot in before:
        v0 = np.array([before[robot]["vx"][0], before[robot]["vy"][0]])
        v1 = np.array([after[robot]["vx"][0], after[robot]["vy"][0]])
        if "heading" in before[robot]:
            assert after[robot]["heading"][0] == pytest.approx(before[robot]["heading"][0], abs=1e-6)
        else:
            assert v1 == pytest.approx(v0, abs=1e-6)


def test_a_resolve_with_nothing_changed_starts_from_a_small_trust_box(paper):
    """Same world, robots on their plan: the first trust radius is NEAR of the mission's, grown by 4x a
    measured offset; a changed world, a held robot or a moved double integrator's velocity keep the mission's."""
    from ntgdsl.replanning.replan import NEAR, NEAR_FEASIBLE, near_radius

    m = paper.mission
    pieces = dict(zip([r.name for r in m.robots], plan_pieces(paper), strict=True))
    default = m.solver_scales.trust_radius
    p = paper.sample(np.array([8.0]))["uav3"]
    here = (float(p["x"][0]), float(p["y"][0]))
    assert near_radius(m, m.model_copy(), {}, pieces, 8.0) == pytest.approx((NEAR * default, NEAR_FEASIBLE * default))
    assert near_radius(m, m, {"uav3": RobotState(here)}, pieces, 8.0) == pytest.approx(
        (NEAR * default, NEAR_FEASIBLE * default), abs=1e-6
    )
    off = RobotState((here[0] + 0.3, here[1] - 0.4))
    assert near_radius(m, m, {"uav3": off}, pieces, 8.0) == pytest.approx(
        (NEAR * default + 2.0, NEAR_FEASIBLE * default + 2.0), abs=1e-6
    )
    assert near_radius(m, m, {"uav3": RobotState((here[0] + default, here[1]))}, pieces, 8.0) is None
    assert near_radius(m, m.model_copy(update={"zones": [POPUP]}), {}, pieces, 8.0) is None
    assert near_radius(m, m, {"uav3": RobotState(here, hold=1.0)}, pieces, 8.0) is None
    # the re-solve from the offset state (small box) still lands where the robot is and verifies
    r = ntgdsl.replan(paper, 8.0, states={"uav3": off})
    assert r.converged and verify(r.future).ok, str(verify(r.future))
    s = r.sample(np.array([8.0 + 1e-9]))["uav3"]
    assert (s["x"][0], s["y"][0]) == pytest.approx(off.position, abs=1e-6)


def test_a_start_that_holds_every_row_gets_the_smaller_first_box(paper):
    """Sqp.first_radius_feasible is the first QP's radius when the start holds every row (the paper's optimum:
    its box of 0.2 m leaves out more rows than the 1 m of first_radius), first_radius when it does not."""
    from ntgdsl.sqp.trust_region import Sqp

    tr, v = paper.transcription, paper.result.v
    small, near = 0.2, 1.0
    rows = {r: Sqp(tr, make_backend("piqp")).build_qp(v, trust_radius=r)[0].m for r in (small, near)}
    assert rows[small] < rows[near]
    sq = Sqp(tr, make_backend("piqp"))
    sq.first_radius, sq.first_radius_feasible = near, small
    res = sq.solve(v)
    assert res.history[0].rows == rows[small] and res.iterations == 1 and res.status.value == "converged"
    off = v.copy()
    off[tr.layout.cols(1).x[5]] += 5.0  # a control point of uav1's first action, out of its target disc
    assert tr.linear_violation(off) > sq.feasibility_tolerance
    sq = Sqp(tr, make_backend("piqp"))
    sq.first_radius, sq.first_radius_feasible = near, small
    assert sq.solve(off).history[0].rows == Sqp(tr, make_backend("piqp")).build_qp(off, trust_radius=near)[0].m


@pytest.mark.slow
def test_a_double_integrator_off_its_planned_velocity_keeps_the_missions_trust_radius():
    from ntgdsl.replanning.replan import near_radius

    sol = ntgdsl.solve(ntgdsl.load_mission(REPO / "missions" / "lian_murray_2003_double_integrator.toml"))
    m = sol.mission
    pieces = dict(zip([r.name for r in m.robots], plan_pieces(sol), strict=True))
    s = sol.sample(np.array([9.5]))["uav1"]
    pos, vel = (float(s["x"][0]), float(s["y"][0])), (float(s["vx"][0]), float(s["vy"][0]))
    assert near_radius(m, m, {"uav1": RobotState(pos, vel)}, pieces, 9.5) is not None
    assert near_radius(m, m, {"uav1": RobotState(pos, (vel[0] + 0.5, vel[1]))}, pieces, 9.5) is None


# --------------------------------------------------------------------------- disjunctive relations


@pytest.fixture(scope="module")
def tower() -> ntgdsl.Solution:
    """shared_tower: three robots take turns at one tower in an order the branch and bound chooses."""
    sol = ntgdsl.solve(ntgdsl.load_mission(REPO / "missions" / "shared_tower.toml"))
    assert sol.converged and sol.choices
    return sol


def schedule(plan) -> dict[str, tuple[float, float]]:
    return {
        f"{rp.name}.{s.activity}": (s.start, s.end) for rp in plan.robots() for s in rp.segments if s.kind == "action"
    }


@pytest.mark.parametrize("at", [0.0, 12.5, 30.0])
def test_a_disjunctive_statement_keeps_the_order_the_plan_chose(tower, at):
    """A re-solve of a plan whose statements allow either order keeps each one's chosen relation: the same
    choices, the same plan (1 SQP iteration, within 1e-3 m), and the stitched schedule meets every chosen
    relation (before, this raised a KeyError on the listed relations)."""
    from ntgdsl.verify.allen import allen_excess

    r = ntgdsl.replan(tower, at)
    assert r.converged and r.iterations == 1, r.result.message
    assert r.choices == tower.choices
    assert [rel.relation for rel in r.relations] == [c.relation for c in tower.choices]
    assert max_gap(r, tower, grid(tower)) < 1e-3
    sched, margin = schedule(r), tower.mission.mission.temporal_margin
    for rel in r.relations:
        assert allen_excess(rel.relation, sched[rel.first], sched[rel.second], margin, rel.min_gap)[0] <= 1e-6, rel
    far = Zone(name="z", center=(0.0, -500.0), radius=1.0)  # a changed world, far from every path
    again = ntgdsl.replan(r, at + 5.0, r.mission.model_copy(update={"zones": [far]}))
    assert again.converged and again.choices == tower.choices


def test_carried_choices_follow_statements_not_positions(tower):
    """Choices are matched by activities and allowed relations (a dropped statement shifts the others'
    positions); a statement the plan never decided gets the relation its schedule breaks least."""
    from ntgdsl.temporal.choices import carried_choices

    m = tower.mission
    sched, margin = schedule(tower), m.mission.temporal_margin
    fewer = m.model_copy(update={"relations": m.relations[1:]})
    carried = carried_choices(tower.choices, fewer, sched, margin)
    assert [(c.index, c.first, c.second, c.relation) for c in carried] == [
        (c.index - 1, c.first, c.second, c.relation) for c in tower.choices[1:]
    ]
    undecided = carried_choices((), m, sched, margin)
    assert [c.relation for c in undecided] == [c.relation for c in tower.choices]
    flipped = dict(sched)
    a, b = m.relations[0].first, m.relations[0].second
    flipped[a], flipped[b] = sched[b], sched[a]
    first = {"before": "after", "after": "before"}[tower.choices[0].relation]
    assert carried_choices((), m, flipped, margin)[0].relation == first


def test_a_re_solve_starts_exactly_where_the_plans_samples_are(popped):
    """plan_state (where a re-solve starts a robot that follows its plan) is the plan's sampled position bit for
    bit, at any time and at every piece boundary, and its velocity to rounding; so history and re-solve meet
    exactly at ``at``."""
    for ri, robot in enumerate(popped.mission.robots):
        pieces = popped.pieces[ri]
        times = np.concatenate(
            [np.linspace(0.0, popped.horizon + 1.0, 97), [p.start for p in pieces], [p.until for p in pieces]]
        )
        sampled = popped.sample(times)[robot.name]
        for i, t in enumerate(times):
            state = plan_state(popped.mission, pieces, float(t))
            assert state.position == (sampled["x"][i], sampled["y"][i]), (robot.name, t)
            assert np.hypot(state.velocity[0] - sampled["vx"][i], state.velocity[1] - sampled["vy"][i]) < 1e-9
