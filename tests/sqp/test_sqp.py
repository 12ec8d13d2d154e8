"""The SQP's QP is built without a solver, is convex and always feasible."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import ntgdsl
from ntg_cli.main import app
from ntgdsl.mission import scenarios
from ntgdsl.sqp.backends import make_backend
from ntgdsl.sqp.iterate import Iterate, Trial
from ntgdsl.sqp.qp import QPStatus
from ntgdsl.sqp.result import Status
from ntgdsl.sqp.trust_region import Sqp
from ntgdsl.transcription.initial_guess import initial_guess

MISSIONS = sorted((Path(__file__).resolve().parents[2] / "missions").glob("*.toml"))


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_first_qp_is_convex_and_feasible(path: Path) -> None:
    """At the initial guess the QP has a PSD Hessian and the point d = 0, s = max(c, 0) satisfies it."""
    mission = ntgdsl.load_mission(path)
    tr = ntgdsl.transcribe(mission)
    sqp = Sqp(tr, make_backend("piqp"))  # no backend: building needs none
    v = sqp.project(initial_guess(tr)) if tr.linear_violation(initial_guess(tr)) <= 1e-9 else initial_guess(tr)
    qp, kinds = sqp.build_qp(v)
    assert len(kinds) == qp.m
    n = tr.layout.n
    assert qp.P_full()[n:, :].nnz == 0  # slacks enter the cost linearly
    P = qp.P_full()[:n, :n].toarray()
    assert np.allclose(P, P.T)
    assert np.linalg.eigvalsh(P).min() >= -1e-8 * max(1.0, np.abs(P).max())
    # the rows after the linear ones are c + J d (- s) <= 0, with one slack s per row id violated at v, shared
    # by that id's QP rows (a separation sample has two: the branches of its timing allowance); at d = 0,
    # s = the largest c of its rows is feasible, and every violated row has a slack
    x = np.zeros(qp.n)
    m_lin = len(sqp.model.kept_linear)
    c = -qp.u[m_lin:]
    A = qp.A.tocsc()
    covered = np.zeros(len(c), bool)
    for j in range(n, qp.n):
        rows_j = A.indices[A.indptr[j] : A.indptr[j + 1]]
        assert np.all(A.data[A.indptr[j] : A.indptr[j + 1]] == -1.0) and np.all(rows_j >= m_lin)
        x[j] = c[rows_j - m_lin].max()
        assert x[j] > 0
        covered[rows_j - m_lin] = True
    assert np.all(covered[c > 0])
    if tr.linear_violation(v) <= 1e-9:
        assert qp.primal_residual(x) <= 1e-9


@pytest.mark.parametrize(
    "path", [p for p in MISSIONS if p.stem in ("lian_murray_2003", "single_robot_threats")], ids=lambda p: p.stem
)
def test_the_qp_matrix_holds_the_kept_linear_rows_then_the_linearized_ones(path: Path) -> None:
    """The QP's constraint matrix, assembled from entries, is tr.A's kept rows then the nonlinear rows' Jacobian,
    entry for entry as scipy slices and builds them; J @ d from the entries is the matrix product."""
    tr = ntgdsl.transcribe(ntgdsl.load_mission(path))
    sqp = Sqp(tr, make_backend("piqp"))
    v = sqp.project(initial_guess(tr))
    rows = sqp.model.rows(v, sqp.merit_of.values(v), 20.0)
    qp, _, _ = sqp.model.assemble(v, 100.0, 20.0, rows)
    n, m_lin, kept = tr.layout.n, len(sqp.model.kept_linear), sqp.model.kept_linear
    assert len(rows.c) > 0 and m_lin > 0 and qp.A.has_sorted_indices
    A = qp.A.tocsr()
    assert (A[:m_lin, :n] != tr.A.tocsr()[kept]).nnz == 0 and A[:m_lin, n:].nnz == 0
    assert (A[m_lin:, :n] != rows.J).nnz == 0
    d = np.random.default_rng(0).normal(size=n)
    assert np.allclose(rows.jac_dot(d), rows.J @ d, rtol=1e-12, atol=1e-12)


def test_qp_command_describes_rows(paper_mission_path) -> None:
    """`ntg qp` builds the first QP and lists its rows by kind, without solving."""
    r = CliRunner().invoke(app, ["qp", str(paper_mission_path)])
    assert r.exit_code == 0, r.output
    assert "first QP" in r.output and "target_region" in r.output and "separation" in r.output
    # bounds: the paper's 7 actions x 15 control points x (the x slab, the y slab), and a least duration
    # for each of its 14 segments (actions: min_duration; transits: distance over the speed bound)
    found = re.search(r"and (\d+) single-variable rows as variable bounds", " ".join(r.output.split()))
    assert found and int(found.group(1)) == 7 * 15 * 2 + 14


def test_qp_command_bad_file_exits_2(tmp_path) -> None:
    """A bad mission file is a clear error with exit code 2."""
    f = tmp_path / "bad.toml"
    f.write_text("not toml [")
    r = CliRunner().invoke(app, ["qp", str(f)])
    assert r.exit_code == 2
    assert "not valid TOML" in (r.stderr if hasattr(r, "stderr") else r.output)


# --------------------------------------------------------------------------- row selection and scaling
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

import missions as small  # noqa: E402
from ntgdsl.transcription.terms.separation import SeparationTerm  # noqa: E402


@pytest.fixture(scope="module")
def paper_transcription(paper_mission_path):
    return ntgdsl.transcribe(ntgdsl.load_mission(paper_mission_path))


@settings(max_examples=60)
@given(
    levels=hnp.arrays(np.float64, st.integers(3, 12), elements=st.floats(-30, 5, allow_nan=False)),
    runs=st.lists(st.integers(1, 8), min_size=12, max_size=12),
    noise=hnp.arrays(np.float64, 96, elements=st.floats(-1e-11, 1e-11)),
)
def test_separation_thinning_ignores_rounding_noise(paper_transcription, levels, runs, noise) -> None:
    """Which separation rows enter the QP must not depend on the last bits of the positions: a distance
    profile made of plateaus (robots at rest) keeps the same rows when 1e-11 m of noise is added, and
    every kept row is a local maximum of c up to that noise, or next to one."""
    term = next(t for t in paper_transcription.terms if isinstance(t, SeparationTerm))
    values = np.repeat(levels, runs[: len(levels)])
    ids = np.arange(len(values))  # one pair, consecutive grid times
    kept = term.thin(ids, values)
    assert np.array_equal(kept, term.thin(ids, values + noise[: len(values)]))
    assert np.argmax(values) in kept
    tol = 1e-9 * (1 + np.abs(values))
    peak = (values >= np.r_[-np.inf, values[:-1]] - tol) & (values >= np.r_[values[1:], -np.inf] - tol)
    near_peak = peak | np.r_[peak[1:], False] | np.r_[False, peak[:-1]]
    assert set(kept) == set(ids[near_peak])


def test_velocity_continuity_rows_are_in_metres() -> None:
    """At T = T_ref the double integrator's velocity-continuity row is the velocity jump [m/s], measured with
    scipy on the two segments, times sqrt(T_g T_h) [s]: a position mismatch in metres like every other row."""
    from scipy.interpolate import BSpline

    from ntgdsl.transcription.terms.boundary import VelocityContinuityTerm

    tr = ntgdsl.transcribe(small.load("di_two_targets"))
    term = next(t for t in tr.terms if isinstance(t, VelocityContinuityTerm))
    rng = np.random.default_rng(0)
    v = initial_guess(tr) + rng.normal(0.0, 0.5, tr.layout.n)
    v[tr.layout.T_slice] = tr.reference_durations
    ids, c = term.values(v)
    for k, (g, h) in enumerate(term.pairs):
        cg, ch = tr.layout.cols(g), tr.layout.cols(h)
        Tg, Th = v[cg.T], v[ch.T]
        for axis, (a, b) in enumerate(((cg.x, ch.x), (cg.y, ch.y))):
            end = BSpline(tr.basis.knots, v[a], tr.basis.order - 1).derivative()(1.0) / Tg
            start = BSpline(tr.basis.knots, v[b], tr.basis.order - 1).derivative()(0.0) / Th
            jump = (end - start) * np.sqrt(Tg * Th)
            np.testing.assert_allclose(c[4 * k + 2 * axis], jump, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(c[4 * k + 2 * axis + 1], -jump, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_unicycle_initial_guess_leaves_along_its_heading_at_speed() -> None:
    """A unicycle heading away from its first target (pi from the direction to it) starts the SQP moving
    along start_heading at least at min_speed: a straight line to the target, projected onto the
    start-heading rows, would start at zero speed, where the min-speed rows cannot be linearised usefully."""
    from ntgdsl.transcription.dynamics.unicycle import Unicycle

    text = small.unicycle_zone().replace("start_heading = 0.3", "start_heading = 3.0")
    tr = ntgdsl.transcribe(ntgdsl.loads_mission(text, source="<heading away>"))
    v = Sqp(tr, make_backend("piqp")).project(initial_guess(tr))
    robot = tr.mission.robots[0]
    c = tr.layout.cols(tr.timeline.robot_segments[0][0])
    d1 = tr.basis.collocation_dense(np.array([0.0]), 1)[0]
    vel = np.array([d1 @ v[c.x], d1 @ v[c.y]]) / v[c.T]
    assert np.hypot(*vel) >= Unicycle.min_speed(robot)
    assert abs(np.arctan2(vel[1], vel[0]) - 3.0) <= 1e-9
    sol = ntgdsl.solve(tr.mission, "piqp")
    assert sol.converged, (sol.result.message, sol.result.violations[:3])


def test_single_variable_rows_become_hard_bounds(paper_transcription) -> None:
    """Rows with one nonzero (minimum durations, target slabs along x and y) leave the QP's rows for its
    variable bounds, intersected with the trust box; a bound that an inexact QP left violated at v must
    be restored by the step (beyond the box when the violation exceeds it), as the row it stands for was."""
    tr = paper_transcription
    sqp = Sqp(tr, make_backend("piqp"))
    v = sqp.project(initial_guess(tr))
    A = tr.A.tocsr()
    single = (np.diff(A.indptr) == 1) & (tr.lower < tr.upper)
    kinds = tr.labels.kinds()
    assert {"temporal", "target_region"} <= set(kinds[single])
    qp, row_kinds = sqp.build_qp(v, trust_radius=20.0)
    assert not np.isin(sqp.model.kept_linear, np.flatnonzero(single)).any()  # none of them is a QP row
    n = tr.layout.n
    assert np.all(qp.lb[:n] <= 1e-12) and np.all(qp.ub[:n] >= -1e-12)  # v is feasible: d = 0 is (to rounding)
    # an action lasting 1e-3 s less than its min_duration: the step must lengthen it by at least that
    g = next(s.gid for s in tr.timeline.segments if s.kind == "action")
    j = tr.layout.T_slice.start + g
    lo = tr.network.min_duration[g]
    w = v.copy()
    w[j] = lo - 1e-3
    qp, _ = sqp.build_qp(w, trust_radius=20.0)
    assert qp.lb[j] == pytest.approx(1e-3, abs=1e-12) and qp.ub[j] >= qp.lb[j]
    # by more than the box allows: the bound wins over the trust region
    w[j] = lo - 1.0
    qp, _ = sqp.build_qp(w, trust_radius=1e-3)
    assert qp.lb[j] == pytest.approx(1.0, abs=1e-12) and qp.ub[j] == qp.lb[j]


def test_rows_violated_at_a_trial_enter_thinned(paper_transcription) -> None:
    """A trial that violates a long stretch of separation rows makes only the stretch's worst samples
    (and their neighbours) sticky, not every row of it: dense stretches of near-copies made QPs of
    thousands of rows (the formation mission: 1 550 -> 4 600 rows after one rejected step)."""
    tr = paper_transcription
    sqp = Sqp(tr, make_backend("piqp"))
    v = sqp.project(initial_guess(tr))
    vals = sqp.merit_of.values(v)
    ti = next(i for i, t in enumerate(tr.terms) if isinstance(t, SeparationTerm))
    ids, c = vals[ti]
    pairs, counts = np.unique(ids // 10_000_000, return_counts=True)
    pair0 = ids // 10_000_000 == pairs[np.argmax(counts)]  # the pair with the most rows kept
    k = ids[pair0] % 10_000_000
    # a violated stretch of consecutive samples (the longest the term returns, at most 40: its broad phase
    # leaves out rows far below zero) with one bump in the middle, elsewhere far from active
    breaks = np.flatnonzero(np.diff(k) != 1)
    starts, ends = np.r_[0, breaks + 1], np.r_[breaks, len(k) - 1]
    longest = int(np.argmax(ends - starts))
    lo, n = int(k[starts[longest]]), min(40, int(ends[longest] - starts[longest]) + 1)
    assert n >= 9
    mid = lo + n // 2
    trial = [(i, x.copy()) for i, x in vals]
    bump = np.full(pair0.sum(), -50.0)
    stretch = (k >= lo) & (k < lo + n)
    bump[stretch] = 0.5 - 0.001 * np.abs(k[stretch] - mid)
    trial[ti][1][pair0] = bump
    rows = sqp.model.rows(v, vals, 20.0)
    assert sqp.model.grow_sticky(v, rows, trial)
    got = sorted(sqp.model.sticky[ti])
    base = int(pairs[np.argmax(counts)]) * 10_000_000
    assert got == [base + mid - 1, base + mid, base + mid + 1], got


def test_rows_a_step_keeps_do_not_call_for_the_qp_again(paper_transcription) -> None:
    """Rows violated at a trial but missing from the QP are watched from then on; they call for the same QP again
    only if its step breaks their linearization. A step that keeps them is that QP's solution too (re-solving it
    gave the same step twice: 8 crossing robots, 28 -> 25 iterations); a step that breaks one is not."""
    tr = paper_transcription
    v = Sqp(tr, make_backend("piqp")).project(initial_guess(tr))
    ti = next(i for i, t in enumerate(tr.terms) if isinstance(t, SeparationTerm))
    term = tr.terms[ti]

    def setup():
        sqp = Sqp(tr, make_backend("piqp"))
        vals = sqp.merit_of.values(v)
        rows = sqp.model.rows(v, vals, 5.0)
        ids, c = vals[ti]
        present = next(sel for t, sel in rows.parts if t is term)
        # the row furthest from active that the QP leaves out, as if the trial had violated it alone
        out = np.flatnonzero(~np.isin(ids, present))
        far = out[np.argmin(c[out])]
        trial = [
            (i, np.where(i == ids[far], 1.0, -1.0) if j == ti else np.full(len(x), -1.0))
            for j, (i, x) in enumerate(vals)
        ]
        return sqp, vals, rows, trial, int(ids[far]), float(c[far])

    sqp, vals, rows, trial, row, c0 = setup()
    assert c0 < -1.0
    qp, _, _ = sqp.model.assemble(v, sqp.penalty, 5.0, rows)
    res, _ = sqp.solve_qp(make_backend("piqp", 1e-9), qp, None)
    d = res.x[: tr.layout.n]
    assert not sqp.model.grow_sticky(v, rows, trial, d)
    assert sqp.model.sticky[ti] == {row}  # watched all the same
    # the QP with the row has the same solution: d is feasible there, and no point does better
    rows2 = sqp.model.rows(v, vals, 5.0)
    assert row in next(sel for t, sel in rows2.parts if t is term)
    qp2, _, _ = sqp.model.assemble(v, sqp.penalty, 5.0, rows2)
    assert qp2.n == qp.n and qp2.m > qp.m  # its QP rows, no slack: it holds at v
    assert qp2.primal_residual(res.x) <= 1e-7
    res2, _ = sqp.solve_qp(make_backend("piqp", 1e-9), qp2, None)
    assert qp2.objective(res2.x) == pytest.approx(qp.objective(res.x), rel=1e-7, abs=1e-7)
    # a step along the row's gradient far enough to break its linearization calls for the QP again
    sqp, vals, rows, trial, row, c0 = setup()
    lin = term.linearize(v, np.array([row]), sqp.model.box)
    g = np.zeros(tr.layout.n)
    np.add.at(g, lin.col[lin.row == 0], lin.val[lin.row == 0])
    assert sqp.model.grow_sticky(v, rows, trial, g * (1.0 - c0) / (g @ g))
    sqp, vals, rows, trial, row, c0 = setup()
    assert sqp.model.grow_sticky(v, rows, trial)  # without a step: any row that can enter


def test_starts_just_outside_the_separation_solve() -> None:
    """Two robots starting 5.5 m apart with a separation of 5 m can plan: at t = 0 the distance is exact (the
    starts are fixed), so no sampling margin may apply there; a regular 20 Hz grid demanded 5 + 0.7 m. The
    plan is verified independently (every instant, not only the samples)."""
    from ntgdsl.verify import verify

    text = """
[mission]
name = "close_starts"
separation = 5.0
[[targets]]
name = "a"
position = [40.0, 0.0]
radius = 2.0
[[targets]]
name = "b"
position = [40.0, 5.5]
radius = 2.0
[[robots]]
name = "r1"
start = [0.0, 0.0]
max_input = [10.0, 10.0]
activities = [{ name = "go", target = "a", min_duration = 1.0 }]
[[robots]]
name = "r2"
start = [0.0, 5.5]
max_input = [10.0, 10.0]
activities = [{ name = "go", target = "b", min_duration = 1.0 }]
"""
    sol = ntgdsl.solve(ntgdsl.loads_mission(text, source="<close starts>"))
    assert sol.converged, sol.result.violations[:3]
    report = verify(sol)
    assert report.ok, str(report)
    assert report.max_violation == 0.0


class Perturbed:
    """A backend giving PIQP's answers moved by ``perturb(qp, x, scale)``: a stand-in for inexact solvers, which
    miss in proportion to their tolerance (``scale`` is the tolerance over 1e-7, the default's)."""

    def __init__(self, perturb, tolerance: float = 1e-7):
        from ntgdsl.sqp.backends import make_backend

        self.inner = make_backend("piqp", tolerance)
        self.name = self.label = "perturbed"
        self.perturb = perturb
        self.tolerance = tolerance

    @property
    def setups(self):
        return self.inner.setups

    def like(self, tolerance=None):
        """The same solver asked for another tolerance (the SQP's projections and polish)."""
        return Perturbed(self.perturb, 1e-7 if tolerance is None else tolerance)

    def solve(self, qp, x0=None, y0=None):
        import dataclasses

        res = self.inner.solve(qp, x0, y0)
        return res if res.x is None else dataclasses.replace(res, x=self.perturb(qp, res.x, self.tolerance / 1e-7))


def test_converged_means_verified_even_with_an_inexact_backend() -> None:
    """A backend that misses every QP's rows by ~1e-6 (as OSQP and SCS do at their tolerances) still ends in a
    converged plan that the independent checker passes: the final polish lands on the rows exactly. Without
    it the minimum durations came out 1e-6 s short (the sample report's double integrator with cvxpy:OSQP)."""
    from ntgdsl.verify import verify

    # PIQP's answers moved 1e-6 against the lower bounds of the QP's variables (durations too)
    backend = Perturbed(lambda qp, x, scale: x - 1e-6 * scale * np.isfinite(qp.lb))
    mission = small.load("two_robots_before")
    tr = ntgdsl.transcribe(mission)
    result = Sqp(tr, backend).solve(initial_guess(tr))
    assert result.status.value == "converged", result.message
    sol = ntgdsl.Solution(mission, tr, result, 0.0)
    assert tr.linear_violation(result.v) <= 1e-9
    report = verify(sol)
    assert report.ok, str(report)


def test_inexact_steps_never_make_a_qp_infeasible() -> None:
    """Only the hard linear rows can make an SQP QP infeasible (nonlinear rows have slacks): a backend whose
    steps miss the linear rows by ~1e-4 (ADMM at a loose tolerance) leaves v off them, and once the trust box
    is smaller than that miss the next QP has no point. The SQP puts v back on its rows after such a step, so
    no QP is infeasible and the plan converges and verifies (OSQP reported 'primal infeasible' three times in
    a row on a mission where PIQP converged)."""
    from ntgdsl.verify import verify

    rng = np.random.default_rng(0)
    backend = Perturbed(lambda qp, x, scale: x + rng.normal(0.0, 1e-4 * scale, len(x)))
    mission = small.load("two_robots_before")
    tr = ntgdsl.transcribe(mission)
    result = Sqp(tr, backend).solve(initial_guess(tr))
    assert not [it for it in result.history if it.qp_status == "primal infeasible"]
    assert result.status.value == "converged", result.message
    assert verify(ntgdsl.Solution(mission, tr, result, 0.0)).ok


MISSION_DIR = Path(__file__).resolve().parents[2] / "missions"


def _solve_from_guess(name: str, first_radius: float | None = None):
    from ntgdsl.sqp.backends import make_backend

    tr = ntgdsl.transcribe(ntgdsl.load_mission(MISSION_DIR / f"{name}.toml"))
    sqp = Sqp(tr, make_backend("piqp"))
    sqp.first_radius = first_radius
    seen = []
    res = sqp.solve(initial_guess(tr), lambda it: seen.append((it, tr.linear_violation(sqp.iterate))))
    return tr, res, seen


@pytest.mark.slow
def test_the_first_step_puts_a_start_off_its_linear_rows_on_them() -> None:
    """The unicycle mission's initial guess misses its linear rows (heading, speed) by 32 m: the SQP starts
    there, and the first accepted step lands on them (to the QP's accuracy), at a converged, verified plan."""
    tr, res, seen = _solve_from_guess("unicycle_patrol")
    assert tr.linear_violation(initial_guess(tr)) > 1.0
    first = next(lin for it, lin in seen if it.accepted)
    assert first <= 1e-6
    assert res.status.value == "converged" and res.violation <= 1e-6


@pytest.mark.slow
def test_a_start_whose_linear_rows_the_box_cannot_reach_is_projected_first() -> None:
    """With a first trust box of 1 mm the double integrator's guess (103 m off its linear rows) makes the first
    QP infeasible: the start is projected onto them and the SQP goes on to the same optimum."""
    _, ref, _ = _solve_from_guess("lian_murray_2003_double_integrator")
    tr, res, seen = _solve_from_guess("lian_murray_2003_double_integrator", first_radius=1e-3)
    assert seen[0][0].qp_status == QPStatus.INFEASIBLE.value and not seen[0][0].accepted
    assert seen[1][0].qp_status == QPStatus.SOLVED.value and seen[1][1] <= 1e-6  # from the projected start on
    assert res.status.value == "converged"
    assert res.cost == pytest.approx(ref.cost, rel=1e-6)


def test_linear_rows_that_contradict_each_other_end_infeasible_and_say_so() -> None:
    """A row no point can meet (x + y of a start control point >= 1 km while the start pins both at the start)
    ends the solve as infeasible with the linear rows named, after one QP."""
    import scipy.sparse as sp

    from ntgdsl.sqp.backends import make_backend

    tr = ntgdsl.transcribe(ntgdsl.load_mission(MISSION_DIR / "single_robot_threats.toml"))
    c = tr.layout.cols(0)
    row = sp.csr_matrix((np.ones(2), ([0, 0], [c.x[0], c.y[0]])), shape=(1, tr.layout.n))
    tr.A = sp.vstack([tr.A, row]).tocsr()
    tr.lower, tr.upper = np.r_[tr.lower, 1000.0], np.r_[tr.upper, np.inf]
    res = Sqp(tr, make_backend("piqp")).solve(initial_guess(tr))
    assert res.status.value == "infeasible"
    # the rows that contradict each other are named: the start's, and the added (unlabelled) row
    assert "these linear constraints contradict each other:" in res.message
    assert "the start positions and velocities" in res.message
    assert f"linear row {tr.A.shape[0] - 1}" in res.message
    assert "target regions" not in res.message and "continuity" not in res.message
    assert res.iterations == 1


def test_a_negligible_qp_step_ends_the_sqp_at_its_iterate(paper_mission_path, monkeypatch) -> None:
    """A QP whose step would decrease the merit by less than ``Sqp.negligible`` of the stopping tolerance, at a
    feasible iterate, ends the SQP there, the step not taken: the paper mission's solve ends so, at a cost within
    that of the solve that takes every step; and a solve started at that optimum takes one QP and returns the very
    same point, which the checker passes."""
    from ntgdsl.verify import verify

    mission = ntgdsl.load_mission(paper_mission_path)
    sol = ntgdsl.solve(mission)
    *steps, last = sol.result.history
    assert last.stopped and not last.accepted and all(not it.stopped for it in steps)
    assert last.violation <= mission.solver_scales.feasibility_tolerance
    assert 0.0 <= last.predicted <= Sqp.negligible * mission.solver.tolerance * abs(last.merit)
    with monkeypatch.context() as m:
        m.setattr(Sqp, "negligible", 0.0)
        every = ntgdsl.solve(mission)
    assert not any(it.stopped for it in every.result.history) and every.iterations == sol.iterations
    assert abs(sol.cost - every.cost) <= Sqp.negligible * mission.solver.tolerance * abs(every.cost)
    again = ntgdsl.solve(mission, v0=sol.result.v)
    assert [it.stopped for it in again.result.history] == [True]
    assert again.converged and np.array_equal(again.result.v, sol.result.v)
    assert verify(again).ok


@pytest.mark.slow
def test_the_timing_allowance_keeps_its_floor_after_a_model_rejection() -> None:
    """Once a step is rejected for a poor model (no unseen rows), the separation's timing allowance never falls
    back to 0 (the exact first-order model) before the end game, while before that first rejection it does."""
    seen: list[tuple[bool, float, bool]] = []  # (a model rejection happened before, timing after, polishing)

    class Watched(Sqp):
        def _take(self, it: Iterate, trial: Trial, step: float) -> bool:
            before = it.timing_floor > 0
            accepted = super()._take(it, trial, step)
            seen.append((before, self.timing, it.polishing))
            return accepted

    tr = ntgdsl.transcribe(scenarios.crossings(8, 4))  # seed 1 had one until rejected steps were halved first
    res = Watched(tr, make_backend("piqp")).solve(initial_guess(tr))
    assert res.status is Status.CONVERGED
    after = [t for rejected, t, polishing in seen if rejected and not polishing]
    assert after, "the instance has a model rejection"
    assert min(after) >= Sqp.timing_floor
