"""Teams under conflict: the stress scenarios, the separation's broad phase, and the SQP's stall test."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import missions as small
import ntgdsl
from ntgdsl.mission import scenarios
from ntgdsl.sqp.backends import make_backend
from ntgdsl.sqp.result import Status
from ntgdsl.sqp.trust_region import Sqp
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.terms import SeparationTerm
from ntgdsl.verify import trajectories, verify

_BIG = 10_000_000


def test_swap_and_crossings_are_what_they_say() -> None:
    """swap(n): n robots evenly on a circle of radius max(30, 2.5 n) m, each aiming at the opposite point;
    crossings(n, seed): starts on the west and south edges, two targets each, n // 2 before relations, and
    the same seed gives the same mission (another seed another one)."""
    m = scenarios.swap(12)
    R = 30.0
    for i, r in enumerate(m.robots):
        a = 2 * math.pi * i / 12
        assert np.allclose(r.start, (R * math.cos(a), R * math.sin(a)))
        assert np.allclose(m.target(r.activities[0].target).position, (-R * math.cos(a), -R * math.sin(a)))
    assert m.mission.separation == 3.0
    c = scenarios.crossings(10, seed=3)
    assert len(c.robots) == 10 and len(c.targets) == 20 and len(c.relations) == 5
    assert all(r.start[0] == 0.0 or r.start[1] == 0.0 for r in c.robots)
    assert c.text == scenarios.crossings(10, seed=3).text != scenarios.crossings(10, seed=4).text
    with pytest.raises(ValueError, match="n must be >= 1"):
        scenarios.swap(0)


@pytest.mark.parametrize("n", [1, 4, 7, 16])
def test_grid_swap_sends_every_robot_to_its_mirror_point(n: int) -> None:
    """grid_swap(n): n robots on grid points ``spacing`` apart (no two closer), each target the start mirrored
    through the starts' centre, so the targets are the starts' set again."""
    m = scenarios.grid_swap(n, spacing=8.0)
    starts = np.array([r.start for r in m.robots])
    goals = np.array([m.target(r.activities[0].target).position for r in m.robots])
    assert len(m.robots) == n
    centre = 0.5 * (starts.min(axis=0) + starts.max(axis=0))
    np.testing.assert_allclose(goals, 2 * centre - starts, atol=1e-3)
    if n > 1:
        d = np.hypot(*(starts[:, None] - starts[None]).transpose(2, 0, 1))
        assert d[~np.eye(n, dtype=bool)].min() == pytest.approx(8.0, abs=1e-3)
    with pytest.raises(ValueError, match="n must be >= 1"):
        scenarios.grid_swap(0)


@pytest.mark.parametrize("n", [2, 5, 12])
def test_formation_change_goes_from_a_line_to_a_circle(n: int) -> None:
    """formation_change(n): starts on y = 0, 2 separations apart; targets evenly on one circle ahead (all
    at y >= 40 m), no two closer than the separation."""
    m = scenarios.formation_change(n)
    sep = m.mission.separation
    starts = np.array([r.start for r in m.robots])
    goals = np.array([m.target(r.activities[0].target).position for r in m.robots])
    assert np.all(starts[:, 1] == 0.0) and np.allclose(np.diff(starts[:, 0]), 2 * sep)
    radii = np.hypot(*(goals - goals.mean(axis=0)).T)  # evenly spaced: their mean is the centre
    assert np.ptp(radii) < 2e-4  # the TOML holds 4 decimals
    assert np.all(goals[:, 1] >= 40.0 - 1e-9)
    gaps = np.hypot(*(goals[:, None] - goals[None]).transpose(2, 0, 1))[~np.eye(n, dtype=bool)]
    assert gaps.min() >= sep


@pytest.mark.parametrize("seed", [0, 3])
def test_pond_patrol_is_unicycles_round_a_pond_in_time_windows(seed: int) -> None:
    """pond_patrol(n, seed, k): n unicycles start 100 m out, k waypoints each on the 40-60 m ring around the pond
    (a keep-out circle of 25 m at the origin), every visit with an earliest start below its latest end; the same
    seed gives the same mission. Solved: converged, verified at every instant (the pond and the windows included),
    each robot's visits in order."""
    m = scenarios.pond_patrol(3, seed, 3)
    assert [z.name for z in m.zones] == ["pond"] and m.zones[0].radius == 25.0
    for r in m.robots:
        assert r.dynamics == "unicycle" and math.hypot(*r.start) == pytest.approx(100.0)
        assert len(r.activities) == 3
        for a in r.activities:
            assert 40.0 - 1e-3 <= math.hypot(*m.target(a.target).position) <= 60.0 + 1e-3
            assert a.earliest_start is not None and a.latest_end is not None and a.earliest_start < a.latest_end
    assert m.text == scenarios.pond_patrol(3, seed, 3).text != scenarios.pond_patrol(3, seed + 1, 3).text
    sol = ntgdsl.solve(m, "piqp")
    assert sol.result.status is Status.CONVERGED
    assert verify(sol).ok
    for r, plan in zip(m.robots, sol.robots(), strict=True):
        visits = {s.activity: s for s in plan.segments if s.kind == "action"}
        for a, b in zip(r.activities, r.activities[1:], strict=False):
            assert visits[a.name].end <= visits[b.name].start + 1e-9
        for a in r.activities:
            assert a.earliest_start - 1e-6 <= visits[a.name].start and visits[a.name].end <= a.latest_end + 1e-6
    with pytest.raises(ValueError, match="n and waypoints must be >= 1"):
        scenarios.pond_patrol(0)


def test_eight_robot_swap_converges_in_few_iterations() -> None:
    """Eight robots crossing the centre at once: converged, verified at every instant, in at most 25 SQP
    iterations (78 for 16 robots and 127 for 32 before the separation's timing model)."""
    sol = ntgdsl.solve(scenarios.swap(8))
    assert sol.converged, sol.result.message
    assert sol.iterations <= 25, sol.iterations
    report = verify(sol)
    assert report.ok and report.max_violation == 0.0, str(report)


def _robots_per_separation_row(tr, qp, kinds) -> np.ndarray:
    """How many robots' coefficients each separation row of a QP touches."""
    A = qp.A.tocsr()[np.flatnonzero(np.array(kinds) == "separation")]
    p = 2 * tr.basis.n_coefficients
    robot_of_col = np.full(qp.n, -1)
    for g, seg in enumerate(tr.timeline.segments):
        robot_of_col[g * p : (g + 1) * p] = seg.robot_index
    counts = []
    for r in range(A.shape[0]):
        robots = robot_of_col[A.indices[A.indptr[r] : A.indptr[r + 1]]]
        counts.append(len(np.unique(robots[robots >= 0])))
    return np.array(counts)


@pytest.mark.slow
def test_a_dense_qp_splits_its_far_rows_robot_by_robot() -> None:
    """24 robots crossing the centre: the first QP's separation rows couple more than 6 pairs per robot, so rows
    far from active touch one robot each and rows near active (the jam at the centre) both robots; the plan
    of 16 such robots (dense from its fourth QP) converges in few iterations and the independent checker finds
    no violation at any instant. Eight robots (28 pairs) stay below the density: every separation row couples
    its two robots."""
    for n, dense in ((8, False), (24, True)):
        tr = ntgdsl.transcribe(scenarios.swap(n))
        qp, kinds = Sqp(tr, make_backend("piqp")).build_qp(initial_guess(tr))
        robots = _robots_per_separation_row(tr, qp, kinds)
        assert np.all(robots >= 1)
        assert np.any(robots == 1) == dense and np.any(robots == 2), (n, np.bincount(robots))
    sol = ntgdsl.solve(scenarios.swap(16))
    assert sol.converged, sol.result.message
    assert sol.iterations <= 25, sol.iterations
    report = verify(sol)
    assert report.ok and report.max_violation == 0.0, str(report)


@st.composite
def scenes(draw):
    """3 to 6 single integrators in a 60 m square with one or two random targets each (separation 3 m)."""
    n = draw(st.integers(3, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    pts: list[np.ndarray] = []
    while len(pts) < 3 * n:  # starts and targets at least 9 m apart: the load-time checks accept it
        p = rng.uniform(0.0, 60.0, 2)
        if all(np.hypot(*(p - q)) >= 9.0 for q in pts):
            pts.append(p)
    lines = ['[mission]\nname = "scene"\nseparation = 3.0\n[solver]\nseparation_rate = 10.0\n']
    for k in range(2 * n):
        lines.append(
            f'[[targets]]\nname = "t{k}"\nposition = [{pts[n + k][0]:.3f}, {pts[n + k][1]:.3f}]\nradius = 2.0\n'
        )
    for i in range(n):
        acts = [f'{{ name = "a", target = "t{2 * i}", min_duration = 1.0 }}']
        if draw(st.booleans()):
            acts.append(f'{{ name = "b", target = "t{2 * i + 1}", min_duration = 1.0 }}')
        lines.append(
            f'[[robots]]\nname = "r{i}"\nstart = [{pts[i][0]:.3f}, {pts[i][1]:.3f}]\nmax_input = [10.0, 10.0]\n'
            f"activities = [{', '.join(acts)}]\n"
        )
    return ntgdsl.loads_mission("\n".join(lines), source="<scene>"), int(rng.integers(0, 2**31))


def _without_broad_phase(term: SeparationTerm, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every row of the term at v and its value, computed with its broad phase switched off."""
    near = term._near
    term._cache = None
    try:
        term._near = lambda *a: (None, 0.0)
        return term.values(v)
    finally:
        term._near = near
        term._cache = None


@pytest.mark.slow
@settings(max_examples=25)
@given(scene=scenes())
def test_broad_phase_never_drops_a_pair_that_comes_close(scene) -> None:
    """The separation's broad phase leaves out only rows below -far: at random speed-feasible plans of random
    scenes, every row the term computes without the broad phase and finds above -far is kept, and wherever
    a brute-force scan of the plan (1 kHz, scipy splines) finds two robots closer than the separation, the
    kept rows of that pair include one within a sample gap of that time."""
    mission, seed = scene
    tr = ntgdsl.transcribe(mission)
    term = next(t for t in tr.terms if isinstance(t, SeparationTerm))
    sqp = Sqp(tr, make_backend("piqp"))
    rng = np.random.default_rng(seed)
    v = initial_guess(tr)
    v[: tr.layout.T_slice.start] += rng.normal(0.0, 4.0, tr.layout.T_slice.start)
    v = sqp.project(v)
    ids, c = term.values(v)
    all_ids, all_c = _without_broad_phase(term, v)
    assert set(ids) <= set(all_ids)
    assert set(all_ids[all_c > -term.far]) <= set(ids)
    # an SQP's merit asks only for rows near active: every row above -within is there, with its value
    for within in (0.5, 3.0):
        term._cache = None
        near_ids, near_c = term.values_within(v, within)
        assert set(all_ids[all_c > -within]) <= set(near_ids) <= set(all_ids)
        np.testing.assert_allclose(near_c, all_c[np.searchsorted(all_ids, near_ids)], rtol=0, atol=1e-12)
    term._cache = None
    # brute force: at every close encounter both samples of the pair around it are kept
    sol = ntgdsl.Solution(mission, tr, dataclasses.replace(_empty_result(), v=v), 0.0)
    trajs = trajectories(sol)
    horizon = max(t.end for t in trajs)
    t = np.arange(0.0, horizon + 1e-3, 1e-3)
    geo = term._geometry(v, all_ids)
    kept = set(ids)
    for k, (i, j) in enumerate(term.pairs):
        dist = np.hypot(*(trajs[i].position(t) - trajs[j].position(t)).T)
        close = t[dist < mission.mission.separation]
        if not len(close):
            continue
        mine = all_ids // _BIG == k
        times, pair_ids = geo["t"][mine], all_ids[mine]
        after = np.searchsorted(times, close).clip(1, len(times) - 1)
        for bracket in (after - 1, after):
            assert set(pair_ids[bracket]) <= kept, (i, j)


def test_broad_phase_keeps_rows_where_the_iterate_breaks_the_speed_bounds() -> None:
    """The SQP's start need not keep the speed bounds (the first QP puts it on its linear rows): with the
    initial guess's durations cut to 1/10 (robots 10x too fast), every row above -far, and so every
    violated row, is still computed, at the full screen and at the merit's narrowest."""
    tr = ntgdsl.transcribe(scenarios.swap(8))
    term = next(t for t in tr.terms if isinstance(t, SeparationTerm))
    v = initial_guess(tr)
    v[tr.layout.T_slice] *= 0.1
    all_ids, all_c = _without_broad_phase(term, v)
    assert np.any(all_c > 0)
    for within in (term.far, 0.0):
        ids, _ = term.values_within(v, within)
        term._cache = None
        assert set(all_ids[all_c > -within]) <= set(ids)


def _empty_result():
    from ntgdsl.sqp.result import SqpResult

    return SqpResult(Status.CONVERGED, np.zeros(0), 0.0, 0.0, [], [], "none", 0.0)


@pytest.mark.slow
def test_stall_test_never_stops_at_an_infeasible_iterate() -> None:
    """A mission the solver cannot make feasible (two robots forced into one small target at once) stalls:
    its merit stops falling, but the stall test must not call it converged; on feasible scenarios a
    stall-converged plan passes the independent checker."""
    sol = ntgdsl.solve(small.load("infeasible_separation"))
    assert sol.status is not Status.CONVERGED
    assert "cost fell by less than" not in sol.result.message
    for mission in (scenarios.crossings(8, seed=1), scenarios.swap(12)):
        sol = ntgdsl.solve(mission)
        assert sol.converged, sol.result.message
        assert verify(sol).ok
        if "cost fell by less than" in sol.result.message:
            assert sol.result.violation <= mission.solver_scales.feasibility_tolerance


@pytest.mark.slow
def test_a_tighter_stall_tolerance_goes_further_down_the_tail() -> None:
    """``[solver] stall_tolerance`` ends the linear tail of many contacts: 8 crossing robots stop by it at the
    default, and a tighter one takes more steps to a plan no dearer; both pass the independent checker."""
    mission = scenarios.crossings(8, seed=1)
    loose = ntgdsl.solve(mission)
    tight = ntgdsl.solve(
        mission.model_copy(update={"solver": mission.solver.model_copy(update={"stall_tolerance": 1e-6})})
    )
    assert "cost fell by less than 0.0003" in loose.result.message
    assert tight.iterations > loose.iterations
    assert tight.cost <= loose.cost * (1 + 1e-9)
    assert loose.cost <= tight.cost * (1 + 3e-4)  # the tail it left: within the tolerance
    assert verify(loose).ok and verify(tight).ok


# --------------------------------------------------------------------------- keeping right in the guess


def _crowd(tr, paths) -> tuple[int, float]:
    """Most robots within one separation of a robot at one instant of the guess, and the least distance [m]."""
    from ntgdsl.transcription.initial_guess import guess_positions

    times = np.linspace(0.0, 60.0, 1201)
    pos = guess_positions(tr, paths, times)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    d[np.arange(len(pos)), np.arange(len(pos))] = np.inf
    return int((d < tr.mission.mission.separation).sum(axis=1).max()), float(d.min())


def _transcribed(mission):
    from ntgdsl.temporal.network import check_temporal
    from ntgdsl.transcription.transcription import transcribe

    return transcribe(mission, check_temporal(mission), None)


def test_keeping_right_unjams_a_swap() -> None:
    """16 robots whose straight guesses all meet at the centre: after keep_right at most half as many robots
    crowd within a separation of one robot, and the closest two are further apart."""
    from ntgdsl.transcription.initial_guess import keep_right, zone_paths

    tr = _transcribed(scenarios.swap(16))
    straight = zone_paths(tr)
    (c0, d0), (c1, d1) = _crowd(tr, straight), _crowd(tr, keep_right(tr, straight))
    assert c0 >= 8 and c1 <= c0 // 2, (c0, c1)
    assert d1 > 2 * d0, (d0, d1)


@pytest.mark.parametrize("mission", ["lian_murray_2003", "shared_tower", "formation"])
def test_keeping_right_leaves_unjammed_and_formation_transits_alone(mission: str) -> None:
    """No jam in the shipped missions' guesses: their polylines come back as they were (the paper mission's
    6-iteration solve starts where it did); formation members are never moved apart."""
    from ntgdsl.transcription.initial_guess import keep_right, zone_paths

    tr = _transcribed(ntgdsl.load_mission(Path(__file__).parents[2] / "missions" / f"{mission}.toml"))
    straight = zone_paths(tr)
    kept = keep_right(tr, straight)
    assert kept.keys() == straight.keys()
    for g in straight:
        assert np.array_equal(np.array(kept[g]), np.array(straight[g])), tr.timeline.segments[g].name


@pytest.mark.slow
def test_sixteen_robot_swap_converges_in_few_iterations() -> None:
    """The 16-robot swap (34 SQP iterations from straight-line guesses): at most 25, verified at every instant."""
    sol = ntgdsl.solve(scenarios.swap(16))
    assert sol.converged, sol.result.message
    assert sol.iterations <= 25, sol.iterations
    report = verify(sol)
    assert report.ok and report.max_violation == 0.0, str(report)
