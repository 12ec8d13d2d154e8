"""Derivatives of the NLP against central finite differences at seeded random points.

Cost gradient and Hessian, every nonlinear term's Jacobian (separation, communication
range, keep-out, and the target-region term class), and the linear rows ``tr.A``
against an independent evaluation of the constraints they stand for.
"""

from __future__ import annotations

from collections import defaultdict
from itertools import combinations

import numpy as np
import pytest
from finite_differences import close, dense, fd_jacobian, term_fd
from scipy.interpolate import BSpline

import missions as small
import ntgdsl
from ntgdsl.sqp.backends import make_backend
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.terms import KeepOutTerm, SeparationTerm
from ntgdsl.transcription.terms.base import StepBox
from ntgdsl.transcription.terms.formation import FormationDistanceTerm, SimultaneousDistanceTerm
from ntgdsl.transcription.transcription import Transcription, transcribe

SEEDS = [0, 1, 2]


def _tr(name: str) -> Transcription:
    """A transcription by mission name; ``name@N`` with ``region_facets = N``."""
    name, _, facets = name.partition("@")
    if name == "paper":
        from pathlib import Path

        m = ntgdsl.load_mission(Path(__file__).resolve().parents[2] / "missions" / "lian_murray_2003.toml")
    elif name == "formation_trio":
        m = ntgdsl.loads_mission(small.formation_trio("both"))
    else:
        m = small.load(name)
    if facets:
        m = m.model_copy(update={"solver": m.solver.model_copy(update={"region_facets": int(facets)})})
    return transcribe(m)


_TR: dict[str, Transcription] = {}


def tr_of(name: str) -> Transcription:
    if name not in _TR:
        _TR[name] = _tr(name)
    return _TR[name]


def random_point(tr: Transcription, seed: int, spread: float = 2.0) -> np.ndarray:
    """The initial guess with coefficients moved by N(0, spread^2) [m] and durations scaled by U(0.7, 1.3)."""
    rng = np.random.default_rng(seed)
    v = initial_guess(tr).copy()
    L = tr.layout
    nc = L.T_slice.start
    v[:nc] += rng.normal(0.0, spread, nc)
    v[L.T_slice] *= rng.uniform(0.7, 1.3, L.n_segments)
    assert np.all(v[L.T_slice] > 0)
    return v


# --------------------------------------------------------------------------- cost


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", ["two_robots_before", "one_robot_keep_out"])
def test_cost_gradient_and_hessian(name, seed):
    tr = tr_of(name)
    v = random_point(tr, seed)
    f, g, Hu = tr.cost_derivatives(v)
    assert f == pytest.approx(tr.cost(v), rel=1e-12)
    g_fd = fd_jacobian(lambda x: np.array([tr.cost(x)]), v)[0]
    close(g, g_fd)
    Hf = Hu.toarray() + np.triu(Hu.toarray(), 1).T
    assert np.allclose(np.tril(Hu.toarray(), -1), 0.0), "Hessian must be stored as its upper triangle"
    H_fd = fd_jacobian(lambda x: tr.cost_derivatives(x)[1], v)
    close(Hf, 0.5 * (H_fd + H_fd.T))
    # convex: the exact Hessian is positive semidefinite
    assert np.linalg.eigvalsh(Hf).min() >= -1e-8 * np.abs(Hf).max()


def test_hessian_pattern_is_fixed():
    tr = tr_of("two_robots_before")
    H1 = tr.cost_derivatives(random_point(tr, 0))[2]
    H2 = tr.cost_derivatives(random_point(tr, 1))[2]
    assert np.array_equal(H1.indptr, H2.indptr) and np.array_equal(H1.indices, H2.indices)


# --------------------------------------------------------------------------- nonlinear terms


def _terms(tr: Transcription, kind: str):
    out = [t for t in tr.terms if t.kind == kind]
    assert out, f"mission {tr.mission.name} has no {kind} term"
    return out[0]


TERM_CASES = [
    (name, kind, seed)
    for name, kind in [
        ("two_robots_range", "separation"),
        ("two_robots_range", "communication_range"),
        ("two_robots_equals", "separation"),
        ("one_robot_keep_out", "keep_out"),
        ("one_robot_polygon", "keep_out"),
    ]
    for seed in SEEDS
] + [("paper", "separation", 0)]  # the paper's 310 variables: one seed


def box(tr, coefficients: float, durations: float, timing: float, last_step=None) -> StepBox:
    """The trust box that lets coefficients move by ``coefficients`` [m] and durations by ``durations`` [s]."""
    scale = np.ones(tr.layout.n)
    scale[tr.layout.T_slice] = durations / coefficients if np.isfinite(coefficients) else 1.0
    return StepBox(coefficients, scale, timing, last_step)


"""A trust box in which the separation model is the exact first-order one (no timing allowance)."""


@pytest.mark.slow
@pytest.mark.parametrize(("name", "kind", "seed"), TERM_CASES)
def test_term_jacobian(name, kind, seed):
    """Each row's model at timing 0 is its exact first-order linearization: finite differences in every
    column (the separation's first QP row of each id; its second row is the timing allowance). Separation
    points keep the speed bounds (the model caps the other robot's motion there, which a point off the
    input bounds could exceed): projected onto the linear rows, then durations stretched by 0.1-0.3 %
    (slower, and off the kinks where two robots' segment boundaries coincide, as an equals relation makes them)."""
    tr = tr_of(name)
    term = _terms(tr, kind)
    v = random_point(tr, seed)
    if kind in ("separation", "communication_range"):
        from ntgdsl.sqp.trust_region import Sqp

        v = Sqp(tr, make_backend("piqp")).project(v)
        v[tr.layout.T_slice] *= np.random.default_rng(seed).uniform(1.001, 1.003, tr.layout.n_segments)
    every = None
    if kind in ("separation", "communication_range"):
        # every row, however far from active (values() leaves out those it knows to be below -far)
        rows = term._all_ids(v, np.inf)

        def every(x):
            return rows, term._value(term._geometry(x, rows))

    ids, vals = term.values(v) if every is None else every(v)
    assert len(ids) > 0
    assert np.all(np.diff(ids) > 0)  # the Term contract: strictly increasing row ids
    lin = term.linearize(v, ids, box(tr, 1.0, 1.0, 0.0))
    assert np.array_equal(lin.ids, ids)
    close(lin.value, vals, 1e-12)
    J = dense_first(lin, tr.layout.n)
    if name == "paper":  # 3 robots x many grid points: check a seeded subset of rows
        rng = np.random.default_rng(seed)
        sel = np.sort(rng.choice(len(ids), size=min(150, len(ids)), replace=False))
        J, ids = J[sel], ids[sel]
        lin_sub = term.linearize(v, ids, box(tr, 1.0, 1.0, 0.0))
        close(dense_first(lin_sub, tr.layout.n), J, 1e-12)  # a subset linearizes the same
    J_fd = term_fd(term, v, ids, values=every)
    close(J, J_fd)
    # the durations really enter (sample times move with the durations, and so does the margin)
    if kind in ("separation", "communication_range"):
        assert np.abs(J[:, tr.layout.T_slice]).max() > 0


def dense_first(lin, n: int) -> np.ndarray:
    """The first QP row of every id of a linearization, dense (len(ids), n)."""
    J = np.zeros((len(lin.ids), n))
    first = np.unique(lin.owner, return_index=True)[1]  # QP row -> its id's first QP row
    is_first = np.zeros(len(lin.owner), bool)
    is_first[first] = True
    keep = is_first[lin.row]
    np.add.at(J, (lin.owner[lin.row[keep]], lin.col[keep]), lin.val[keep])
    return J


def _feasible_pair(tr: Transcription, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two points that satisfy every linear row (so every robot keeps its speed bound): the projected
    initial guess and a projection of it moved by N(0, 3^2) m and durations scaled by U(0.8, 1.25)."""
    from ntgdsl.sqp.trust_region import Sqp

    sqp = Sqp(tr, make_backend("piqp"))
    v = sqp.project(initial_guess(tr))
    rng = np.random.default_rng(seed)
    w = v.copy()
    nc = tr.layout.T_slice.start
    w[:nc] += rng.normal(0.0, 3.0, nc)
    w[tr.layout.T_slice] *= rng.uniform(0.8, 1.25, tr.layout.n_segments)
    w = sqp.project(w)
    assert tr.linear_violation(v) <= 1e-7 and tr.linear_violation(w) <= 1e-7
    return v, w


@pytest.mark.parametrize("name", ["two_robots_range", "two_robots_equals", "paper"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_separation_model_bounds_every_row_over_any_feasible_step(name, seed):
    """With the full timing allowance (the speed bound), the QP model of a minimum-distance row is an upper
    bound of the row at the end of *any* step that keeps the linear rows: the half-plane is an inner
    approximation of |r| >= d, and the other robot cannot get further than v_q |dt| from its sample in the
    time dt by which the two samples' clocks moved apart. Checked with large steps (metres, tens of %)."""
    tr = tr_of(name)
    term = _terms(tr, "separation")
    v, w = _feasible_pair(tr, seed)
    d = w - v
    # every row at both points, however far from active (values() leaves out those below -far)
    common = np.intersect1d(term._all_ids(v, np.inf), term._all_ids(w, np.inf))
    lin = term.linearize(v, common, box(tr, np.inf, np.inf, 1.0))
    J = np.zeros((len(lin.owner), tr.layout.n))
    np.add.at(J, (lin.row, lin.col), lin.val)
    model = np.full(len(common), -np.inf)
    np.maximum.at(model, lin.owner, lin.row_values + J @ d)
    true = term._value(term._geometry(w, common))
    assert np.all(model >= true - 1e-9), float(np.max(true - model))
    # and the bound is not vacuous: somewhere the step brings two robots within a few metres of the model
    assert np.min(model - true) < 5.0


@pytest.mark.parametrize("seed", [0, 1])
def test_a_row_on_a_robot_long_at_rest_does_not_hold_the_clocks(seed):
    """A row at time t of a pair whose robot q ended its schedule at H_q < t: q stays at its end as long as a step
    moves H_q' - t_a' by less than g = t - H_q. In a box whose durations cannot move the clocks that far, the row
    has one QP row with nothing on q's durations; without a box, its second branch starts g v_q below the row's value
    and rises at v_q per second by which the step brings H_q' past t_a'. (That branch stood at the row's value
    before: every such row held both clocks to v_q metres per second of drift, a linear tail on 32 crossing robots.)"""
    tr = tr_of("paper")
    term = _terms(tr, "separation")
    v, _ = _feasible_pair(tr, seed)
    ids = term._all_ids(v, np.inf)  # every row, however far from active
    geo = term._geometry(v, ids)
    T = v[tr.layout.T_slice]
    H = term._horizons(T)
    idle = np.where(geo["parked_q"], geo["t"] - H[geo["q"]], 0.0)
    long_idle = ids[idle > 1.0]
    assert len(long_idle) > 10  # the paper's three schedules end apart: rows after the shortest one's end
    n, nc = tr.layout.n, tr.layout.T_slice.start
    q = geo["q"][idle > 1.0]
    q_durations = [nc + np.asarray(tr.timeline.robot_segments[r]) for r in q]
    small_box = box(tr, 1.0, 0.02, 1.0)  # durations move by 0.02 s each: the clocks drift by far less than 1 s
    lin = term.linearize(v, long_idle, small_box)
    assert len(lin.owner) == len(long_idle)  # one QP row each
    J = _qp_rows(lin, n)
    for i, cols in enumerate(q_durations):
        assert not np.any(J[i, cols]), i
    # no box: two branches; the second one's value at v is g v_q below the row's, its slope on q's end v_q
    free = term.linearize(v, long_idle, None)
    Jf = _qp_rows(free, n)
    g = idle[idle > 1.0]
    for i, cols in enumerate(q_durations):
        mine = np.flatnonzero(free.owner == i)
        assert len(mine) == 2
        vq = tr.speed[q[i]]
        np.testing.assert_allclose(free.row_values[mine], [free.value[i], free.value[i] - vq * g[i]], rtol=1e-12)
        # lengthening q's last segment by x moves H_q' by x: the branch rises by v_q x
        np.testing.assert_allclose(Jf[mine[1], cols[-1]], vq, rtol=1e-12)
        assert Jf[mine[0], cols[-1]] == 0.0


def _qp_rows(lin, n: int) -> np.ndarray:
    """Every QP row of a linearization, dense (QP rows, n)."""
    J = np.zeros((len(lin.owner), n))
    np.add.at(J, (lin.row, lin.col), lin.val)
    return J


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_split_rows_are_a_share_of_the_coupled_row_each(seed):
    """In a QP split robot by robot (forced here: three robots never make a dense QP), the rows nearer active
    than ``couple_within`` keep their coupled rows, and each farther id has one row on p's coefficients and one
    per timing branch on q's, such that theta times p's row plus (1 - theta) times q's is the coupled row
    (q's rows take nothing of a step of p's coefficients, p's nothing of q's, and the two shares of an id add
    up to 1). theta is p's part of the pair's approach in the last step, clipped to [0.1, 0.9]: a last step
    that moved only robot 0 gives robot 0 0.9 of the clearance wherever it is in a split pair. So the largest
    of an id's rows bounds its coupled model from above over any step, with the same value at the iterate."""
    from ntgdsl.sqp.trust_region import Sqp

    tr = tr_of("paper")
    term = _terms(tr, "separation")
    n, nc = tr.layout.n, tr.layout.T_slice.start
    v = Sqp(tr, make_backend("piqp")).project(random_point(tr, seed))
    ids, c = term.values(v)
    ids, c = ids[c > -30.0], c[c > -30.0]
    p_cols = 2 * tr.basis.n_coefficients
    robot_cols = []
    for segs in tr.timeline.robot_segments:
        cols = np.zeros(n, bool)
        for g in segs:
            cols[g * p_cols : (g + 1) * p_cols] = True
        robot_cols.append(cols)
    rng = np.random.default_rng(seed)
    last = np.where(robot_cols[0], rng.normal(0.0, 1.0, n), 0.0)  # only robot 0 moved
    step_box = box(tr, 5.0, 1.0, 0.25, last)
    assert not term._split_rows(ids, c, step_box).any()  # three robots: not a dense QP
    coupled = term.linearize(v, ids, step_box)
    cut = float(np.median(c))
    term.dense_pairs, term.couple_within = 0.0, -cut * 100.0 / tr.length_scale  # split the ids below the median
    try:
        mixed = term.linearize(v, ids, step_box)
    finally:
        del term.dense_pairs, term.couple_within  # (of this shared transcription)
    split = c < cut
    assert split.any() and (~split).any()
    Jc, Jm = _qp_rows(coupled, n), _qp_rows(mixed, n)
    geo = term._geometry(v, ids)
    for i in range(len(ids)):
        mine_c, mine_m = np.flatnonzero(coupled.owner == i), np.flatnonzero(mixed.owner == i)
        if not split[i]:
            np.testing.assert_array_equal(Jm[mine_m], Jc[mine_c])
            continue
        pr, qr = int(geo["p"][i]), int(geo["q"][i])
        pc, qc = robot_cols[pr], robot_cols[qr]
        p_row, q_rows = Jm[mine_m[0]], Jm[mine_m[1:]]
        assert len(q_rows) == len(mine_c)  # one q row per timing branch of the coupled id
        assert not np.any(p_row[qc]) and not np.any(q_rows[:, pc])
        assert not np.any(p_row[:nc][~pc[:nc]]) and not np.any(q_rows[:, :nc][:, ~qc[:nc]])
        a = Jc[mine_c[0]]
        theta = (a[pc] @ a[pc]) / (p_row[pc] @ a[pc])
        expect = 0.9 if pr == 0 else 0.1 if qr == 0 else 0.5
        assert theta == pytest.approx(expect, rel=1e-9), (pr, qr)
        # theta p + (1 - theta) q is the coupled row, durations too
        for q_row, a_branch in zip(q_rows, Jc[mine_c], strict=True):
            np.testing.assert_allclose(theta * p_row + (1.0 - theta) * q_row, a_branch, rtol=0, atol=1e-9)
    for _ in range(20):
        d = rng.normal(0.0, 3.0, n)
        d[nc:] = rng.normal(0.0, 0.3, n - nc)
        mc = np.full(len(ids), -np.inf)
        mm = np.full(len(ids), -np.inf)
        np.maximum.at(mc, coupled.owner, coupled.row_values + Jc @ d)
        np.maximum.at(mm, mixed.owner, mixed.row_values + Jm @ d)
        assert np.all(mm >= mc - 1e-9), float(np.max(mc - mm))
    np.testing.assert_array_equal(mixed.value, coupled.value)


def test_separation_values_by_hand():
    """Row values are d + margin - |p_p(t) - p_q(t)| at the sample times t of the pair's primary p, with q
    wherever it is at t, then at H_p + offsets while q still moves (tests/separation_reference.py states the
    samples and margins): from scipy splines of the plan (verify.trajectories), not from the term; at points
    that keep the linear rows (continuous paths: at a segment boundary both segments give one position)."""
    import dataclasses

    import separation_reference as ref

    from ntgdsl.sqp.trust_region import Sqp
    from ntgdsl.verify import trajectories

    for name, seed in (("two_robots_range", 5), ("paper", 0)):
        tr = tr_of(name)
        v = Sqp(tr, make_backend("piqp")).project(random_point(tr, seed))
        ids, vals = _terms(tr, "separation").values(v)
        m = tr.mission
        sol = ntgdsl.Solution(m, tr, dataclasses.replace(_dummy_result(), v=v), 0.0)
        trajs = trajectories(sol)
        dt = 1.0 / m.solver.separation_rate
        T = v[tr.layout.T_slice]
        expect_ids, expect = [], []
        for k, (i, j) in enumerate(combinations(range(len(m.robots)), 2)):
            pr, qr = ref.primary_of(tr, i, j)
            samples = ref.primary_samples(tr, pr)
            t = ref.sample_times(tr, samples, T, pr)
            margin = ref.margins(tr, samples, T, tr.speed[pr] + tr.speed[qr])
            Hp, Hq = (sum(T[g] for g in tr.timeline.robot_segments[r]) for r in (pr, qr))
            extra = range(1, ref.parked_rows(Hq - Hp, dt) + 1)
            t = np.concatenate([t, [Hp + ref.parked_offset(e, dt) for e in extra]])
            margin = np.concatenate(
                [margin, [tr.speed[qr] / 2 * (ref.parked_offset(e + 1, dt) - ref.parked_offset(e, dt)) for e in extra]]
            )
            dist = np.hypot(*(trajs[pr].position(t) - trajs[qr].position(t)).T)
            expect_ids.append(k * 10_000_000 + np.arange(len(t)))
            expect.append(m.mission.separation + margin - dist)
        all_ids, all_vals = np.concatenate(expect_ids), np.concatenate(expect)
        # the term leaves out rows it knows to be far below zero (its broad phase): only those
        pos = np.searchsorted(all_ids, ids)
        assert np.array_equal(all_ids[pos], ids)
        close(vals, all_vals[pos], 1e-9)
        left_out = np.setdiff1d(np.arange(len(all_ids)), pos)
        assert np.all(all_vals[left_out] < -_terms(tr, "separation").far)


def _dummy_result():
    from ntgdsl.sqp.result import SqpResult, Status

    return SqpResult(Status.CONVERGED, np.zeros(0), 0.0, 0.0, [], [], "none", 0.0)


def test_terms_present():
    assert {t.kind for t in tr_of("two_robots_range").terms} == {"separation", "communication_range"}
    assert [type(t) for t in tr_of("one_robot_keep_out").terms] == [KeepOutTerm]
    # an equals relation needs no rows of its own: the separation's samples sit at fixed tau of one robot, and
    # the two strikes' clocks coincide in every schedule, so its rows already compare them at one instant
    assert [type(t) for t in tr_of("two_robots_equals").terms] == [SeparationTerm]
    trio = tr_of("formation_trio")
    assert {type(t) for t in trio.terms} == {SeparationTerm, FormationDistanceTerm}


def simultaneous_pairs(tr: Transcription) -> list[tuple[int, int, int, int]]:
    """(robot i, robot j, segment of i, segment of j), i < j, of every two segments whose starts and ends
    coincide in every schedule of the network (both directions of the distance graph are 0): brute force."""
    D, segs = tr.network.distance, tr.timeline.segments
    return [
        (a.robot_index, b.robot_index, a.gid, b.gid)
        for a in segs
        for b in segs
        if a.robot_index < b.robot_index
        and all(
            abs(D[x, y]) <= 1e-9 and abs(D[y, x]) <= 1e-9
            for x, y in ((a.start_node, b.start_node), (a.end_node, b.end_node))
        )
    ]


@pytest.mark.parametrize("name", ["two_robots_equals", "paper"])
@pytest.mark.parametrize(("seed", "stretch"), [(4, 1.0), (5, 1.0), (4, 3.0)])
def test_simultaneous_rows_by_hand(name, seed, stretch):
    """The rows at common tau compare the two robots at one instant: values from scipy splines of the
    two segments at the same tau, plus the margin max(delta, (v_i + v_j) T h / 2) that covers the relative
    motion over half a sample step h and is never below the absolute-time grid's delta."""
    tr = tr_of(name)
    term = SimultaneousDistanceTerm(tr, simultaneous_pairs(tr), tr.mission.mission.separation)
    v = random_point(tr, seed)
    v[tr.layout.T_slice] *= stretch  # 3: durations past 2 T_ref, where the margin beta T takes over from delta
    T = v[tr.layout.T_slice]
    assert term.items
    ids, vals = term.values(v)
    C = v[: tr.layout.T_slice.start].reshape(tr.layout.n_segments, 2, -1)
    sep, rate = tr.mission.mission.separation, tr.mission.solver.separation_rate
    grows = []
    # one item per given pair of simultaneous segments, in order
    assert [tuple(it[:4]) for it in term.items] == simultaneous_pairs(tr)
    for q, (ri, rj, gi, gj, tau, _, beta, delta) in enumerate(term.items):
        a, b = tr.timeline.segments[gi], tr.timeline.segments[gj]
        assert a.robot_index == ri and b.robot_index == rj and ri != rj
        vij = tr.speed[ri] + tr.speed[rj]
        assert beta == pytest.approx(vij * (tau[1] - tau[0]) / 2, rel=1e-12)
        assert delta == pytest.approx(vij / rate / 2, rel=1e-12)
        assert len(tau) - 1 >= 2 * tr.reference_durations[gi] * rate  # beta T <= delta up to T = 2 T_ref
        pi = np.stack([_spline(tr, C[gi, ax])(tau) for ax in (0, 1)], axis=1)
        pj = np.stack([_spline(tr, C[gj, ax])(tau) for ax in (0, 1)], axis=1)
        mine = vals[ids // 10_000_000 == q]
        close(mine, sep + max(delta, beta * T[gi]) - np.hypot(*(pi - pj).T), 1e-9)
        grows.append(beta * T[gi] > delta)
    assert all(grows) if stretch == 3.0 else not any(grows)
    # its Jacobian: finite differences in every column; durations enter only through a growing margin
    lin = term.linearize(v, ids)
    J = dense(lin, tr.layout.n)
    close(J, term_fd(term, v, ids))
    Tcols = J[:, tr.layout.T_slice]
    for q, (_, _, gi, _, _, _, beta, _) in enumerate(term.items):
        rows = ids // 10_000_000 == q
        np.testing.assert_array_equal(Tcols[rows][:, gi], beta if grows[q] else 0.0)
        assert np.count_nonzero(Tcols[rows]) == (rows.sum() if grows[q] else 0)


def test_simultaneous_range_rows_by_hand():
    """With sign -1 (communication range R) the rows are |p_i - p_j| + margin - R: the same samples, the
    Jacobian's signs flipped (finite differences in every column)."""
    tr = tr_of("two_robots_equals")
    pairs = simultaneous_pairs(tr)
    R = 30.0
    term = SimultaneousDistanceTerm(tr, pairs, R, -1.0)
    assert term.kind == "communication_range"
    v = random_point(tr, 6)
    ids, vals = term.values(v)
    C = v[: tr.layout.T_slice.start].reshape(tr.layout.n_segments, 2, -1)
    for q, (_, _, gi, gj, tau, _, beta, delta) in enumerate(term.items):
        pi = np.stack([_spline(tr, C[gi, ax])(tau) for ax in (0, 1)], axis=1)
        pj = np.stack([_spline(tr, C[gj, ax])(tau) for ax in (0, 1)], axis=1)
        margin = max(delta, beta * v[tr.layout.T_slice][gi])
        close(vals[ids // 10_000_000 == q], np.hypot(*(pi - pj).T) + margin - R, 1e-9)
    close(dense(term.linearize(v, ids), tr.layout.n), term_fd(term, v, ids))
    assert "communication range" in term.describe(v, int(ids[np.argmax(vals)]), float(vals.max()))


# --------------------------------------------------------------------------- linear rows


def _spline(tr: Transcription, c: np.ndarray) -> BSpline:
    s = tr.mission.spline
    from ntgdsl.verify import clamped_knots

    return BSpline(clamped_knots(s.order, s.intervals, s.smoothness), c, s.order - 1)


def represented_rows(tr: Transcription, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Independent values of the linear rows that ``tr.A`` represents, their lower/upper bounds.

    Rows are found by their labels; start, continuity, input bounds and target regions are
    evaluated from scipy B-splines of the coefficients, temporal rows from the schedule.
    """
    L, labels = tr.layout, tr.labels
    m = tr.mission
    nrow = len(labels)
    val = np.full(nrow, np.nan)
    lo = np.full(nrow, np.nan)
    hi = np.full(nrow, np.nan)
    C = v[: L.T_slice.start].reshape(L.n_segments, 2, -1)
    T = v[L.T_slice]
    segs = {(s.robot, s.name): s for s in tr.timeline.segments}
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, lab in enumerate(labels):
        groups[(lab.kind, lab.robots, lab.segment)].append(i)
    nf = m.solver.region_facets
    # the regular nf-gon with a facet facing +x; an even one as nf/2 slabs between opposite facets
    nrow_pt = nf // 2 if nf % 2 == 0 else nf
    ang = 2 * np.pi * np.arange(nrow_pt) / nf
    normals = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    normals[np.abs(normals) < 1e-12] = 0.0
    targets = {t.name: t for t in m.targets}
    for (kind, robots, segname), rows in groups.items():
        rows = np.array(rows)
        if kind == "start":
            robot = m.robot(robots[0])
            s = segs[(robot.name, segname)]
            assert s.index == 0 and len(rows) == 2
            val[rows] = [_spline(tr, C[s.gid, a])(0.0) for a in (0, 1)]
            lo[rows] = hi[rows] = robot.start
        elif kind == "continuity":
            a_name, b_name = segname.split("->")
            a, b = segs[(robots[0], a_name)], segs[(robots[0], b_name)]
            assert b.index == a.index + 1 and len(rows) == 2
            val[rows] = [_spline(tr, C[a.gid, ax])(1.0) - _spline(tr, C[b.gid, ax])(0.0) for ax in (0, 1)]
            lo[rows] = hi[rows] = 0.0
        elif kind.startswith("input_"):
            _, axis, side = kind.split("_")
            ax = "xy".index(axis)
            robot = m.robot(robots[0])
            s = segs[(robot.name, segname)]
            p = C.shape[2]
            d = _spline(tr, C[s.gid, ax]).derivative().c[: p - 1]  # control points of z'(tau)
            assert len(rows) == p - 1
            umax = robot.max_input[ax]
            if side == "max":  # z'_i - umax T <= 0
                val[rows], lo[rows], hi[rows] = d - umax * T[s.gid], -np.inf, 0.0
            else:  # z'_i + umax T >= 0
                val[rows], lo[rows], hi[rows] = d + umax * T[s.gid], 0.0, np.inf
        elif kind == "target_region":
            s = segs[(robots[0], segname)]
            tgt = targets[s.target]
            p = C.shape[2]
            assert len(rows) == p * nrow_pt
            i_idx, f_idx = np.divmod(np.arange(p * nrow_pt), nrow_pt)  # control point major, facet minor
            pts = C[s.gid].T[i_idx]  # (p * nrow_pt, 2)
            val[rows] = np.einsum("ka,ka->k", normals[f_idx], pts)
            apothem = tgt.radius * np.cos(np.pi / nf)
            mid = normals[f_idx] @ np.asarray(tgt.position)
            lo[rows] = mid - apothem if nf % 2 == 0 else -np.inf
            hi[rows] = mid + apothem
        elif kind == "formation_max_distance":
            # robot a's segment against each later member b in turn: relative control points C_a - C_b
            f = next(f for f in m.formations if robots[0] in f.robots)
            a = f.robots.index(robots[0])
            ga = segs[(robots[0], segname)]
            p = C.shape[2]
            partners = f.robots[a + 1 :]
            assert len(rows) == len(partners) * p * nrow_pt
            apothem = f.max_distance * np.cos(np.pi / nf)
            for k, rb in enumerate(partners):
                gb = next(
                    s for s in tr.timeline.segments if s.robot == rb and s.activity == ga.activity and s.kind == ga.kind
                )
                r = rows[k * p * nrow_pt : (k + 1) * p * nrow_pt]
                i_idx, f_idx = np.divmod(np.arange(p * nrow_pt), nrow_pt)
                rel = (C[ga.gid] - C[gb.gid]).T[i_idx]
                val[r] = np.einsum("ka,ka->k", normals[f_idx], rel)
                lo[r] = -apothem if nf % 2 == 0 else -np.inf
                hi[r] = apothem
    return val, lo, hi


def node_indicators(tr: Transcription) -> list[np.ndarray]:
    """Every time point as a 0/1 vector over durations: origin, then each robot's segment ends."""
    G = tr.layout.n_segments
    out = [np.zeros(G)]
    for gids in tr.timeline.robot_segments:
        acc = np.zeros(G)
        for g in gids:
            acc = acc.copy()
            acc[g] = 1.0
            out.append(acc)
    return out


@pytest.mark.parametrize(
    "name",
    [
        "two_robots_range",
        "one_robot_keep_out",
        "two_robots_equals",
        "paper",
        "paper@6",
        "paper@7",
        "formation_trio",
        "formation_trio@10",
    ],
)
@pytest.mark.slow
def test_linear_rows_match_what_they_represent(name):
    tr = tr_of(name)
    A = tr.A.toarray()
    v = random_point(tr, 3)
    val, lo, hi = represented_rows(tr, v)
    kinds = np.array([lab.kind for lab in tr.labels])
    known = ~np.isnan(val)
    # every row except the temporal ones is accounted for
    assert set(kinds[~known]) <= {"temporal"}, set(kinds[~known])
    for kind in ("start", "continuity", "input_x_max", "input_x_min", "input_y_max", "input_y_min"):
        assert (kinds == kind).any(), kind
    # value, bounds and Jacobian (FD of the independent evaluation: exact for linear rows)
    Av = A @ v
    scale = np.maximum(1.0, np.abs(val[known]))
    assert np.max(np.abs(Av[known] - val[known]) / scale) <= 1e-9
    np.testing.assert_array_equal(tr.lower[known], lo[known])
    np.testing.assert_allclose(tr.upper[known], hi[known], rtol=1e-12, atol=1e-12)
    # (a seeded subset of columns for the paper's 310 variables, all of them for the small missions)
    cols = np.arange(tr.layout.n)
    if tr.layout.n > 200:
        cols = np.sort(np.random.default_rng(0).choice(cols, 60, replace=False))
        cols = np.union1d(cols, np.arange(tr.layout.T_slice.start, tr.layout.n))
    J_fd = fd_jacobian(lambda x: represented_rows(tr, x)[0][known], v, h=1e-3, columns=cols)
    close(A[known][:, cols], J_fd, 1e-6)
    # temporal rows: each is t_b - t_a for two of the mission's time points, on durations only
    nodes = node_indicators(tr)
    T_cols = np.arange(tr.layout.T_slice.start, tr.layout.n)
    for r in np.flatnonzero(kinds == "temporal"):
        row = A[r]
        assert np.all(row[: tr.layout.T_slice.start] == 0.0)
        coef = row[T_cols]
        assert any(np.array_equal(coef, nb - na) for na in nodes for nb in nodes), tr.labels[r]
        assert tr.lower[r] <= tr.upper[r]
    if name == "two_robots_equals":
        # the equals relation gives equality rows on durations: both strikes start and end together
        eq = (kinds == "temporal") & (tr.lower == tr.upper)
        assert eq.sum() >= 1


def test_row_labels_are_built_on_access() -> None:
    """RowLabels answers like the list of RowLabel it stands for: length, indexing (negative, slices),
    iteration, bounds errors and the kind of every row; a block over several segments repeats its taus
    segment by segment."""
    from ntgdsl.transcription.row_labels import RowLabel, RowLabels

    labels = RowLabels()
    labels.add("start", ("r1",), "to_a", 0.0)
    labels.add("input_x_max", ("r1",), "to_a", [0.1, 0.5, 0.9])
    labels.add("input_x_max", ("r1",), "to_a", [])  # empty blocks take no rows
    labels.add("input_y_min", ("r1",), ["to_a", "a", "to_b"], [0.2, 0.8])
    labels.add("input_y_min", ("r1",), [], [0.2, 0.8])
    labels.add("temporal", (), "", details=["r1.a before r2.b", "r2.b lasts >= 1 s"])
    expected = (
        [RowLabel("start", ("r1",), "to_a", 0.0)]
        + [RowLabel("input_x_max", ("r1",), "to_a", t) for t in (0.1, 0.5, 0.9)]
        + [RowLabel("input_y_min", ("r1",), s, t) for s in ("to_a", "a", "to_b") for t in (0.2, 0.8)]
        + [RowLabel("temporal", (), "", None, None, d) for d in ("r1.a before r2.b", "r2.b lasts >= 1 s")]
    )
    assert len(labels) == len(expected) and list(labels) == expected
    assert labels[-1] == expected[-1] and labels[1:4] == expected[1:4]
    assert list(labels.kinds()) == [e.kind for e in expected]
    with pytest.raises(IndexError):
        labels[len(expected)]
