r"""An independent NLP solve with SciPy's SLSQP on the same parameterization reaches the SQP's cost.

Variables are ntgdsl's ``v`` (coefficients, then durations). The objective is written
here from its definition,

.. math:: \alpha_T \sum_g T_g^2 + \alpha_u \sum_g \frac{1}{T_g} \int_0^1 |z_g'(\tau)|^2 d\tau,

with the integral by Gauss-Legendre on the derivative of a :class:`scipy.interpolate.BSpline`
(not ``tr.cost``). Constraints: the transcription's linear rows (``tr.A``, ``tr.lower``,
``tr.upper``: start, continuity, input bounds, target-region polygons, temporal network),
keep-out through ``term.values`` (a fixed row count), and separation / communication range
evaluated here with scipy splines at the sample times that ``tests/separation_reference.py`` defines
(the primary robot's fixed-tau samples, then its parked rows: SLSQP needs a fixed row count, so the
parked rows up to a fixed horizon are all present and those past the other robot's end are inactive).
"""

from __future__ import annotations

import dataclasses
from itertools import combinations

import numpy as np
import pytest
import separation_reference as sepref
from scipy.interpolate import BSpline
from scipy.optimize import minimize

import missions as small
import ntgdsl
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.transcription import Transcription
from ntgdsl.verify import clamped_knots, verify

HORIZON = 60.0
"""Fixed horizon of the separation grid [s], longer than any of the small missions takes."""


class Reference:
    """The NLP of a transcribed mission, stated for SLSQP independently of the SQP's cost and terms."""

    def __init__(self, tr: Transcription) -> None:
        self.tr = tr
        m = tr.mission
        sp = m.spline
        self.knots = clamped_knots(sp.order, sp.intervals, sp.smoothness)
        self.deg = sp.order - 1
        self.p = len(self.knots) - sp.order
        self.G = tr.layout.n_segments
        self.nT = tr.layout.T_slice.start
        # Gauss-Legendre nodes per knot interval, exact for the degree 2 (k - 2) integrand
        xg, wg = np.polynomial.legendre.leggauss(sp.order)
        br = np.linspace(0.0, 1.0, sp.intervals + 1)
        a, b = br[:-1, None], br[1:, None]
        self.tq = (0.5 * (b - a) * xg + 0.5 * (a + b)).ravel()
        self.wq = (0.5 * (b - a) * wg).ravel()
        # derivative basis at the nodes, from unit coefficient vectors (for the gradient)
        eye = np.eye(self.p)
        self.B1 = np.stack([BSpline(self.knots, eye[i], self.deg).derivative()(self.tq) for i in range(self.p)], axis=1)
        self.gram = (self.B1.T * self.wq) @ self.B1
        self.aT, self.au = m.cost.time, m.cost.effort
        # separation rows: per pair (primary, other, the primary's fixed samples), and the parked rows
        self.dt = 1.0 / m.solver.separation_rate
        self.pairs = list(combinations(range(len(m.robots)), 2))
        self.rows = []
        for i, j in self.pairs:
            pr, qr = sepref.primary_of(tr, i, j)
            self.rows.append((pr, qr, sepref.primary_samples(tr, pr)))
        # parked rows for a gap between two robots' ends up to twice the longest reference schedule (SLSQP is
        # dense in its rows: covering all of HORIZON made it several times slower)
        longest = max(tr.reference_durations[list(g)].sum() for g in tr.timeline.robot_segments)
        self.n_parked = sepref.parked_rows(min(2.0 * longest, HORIZON), self.dt)

    def split(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return v[: self.nT].reshape(self.G, 2, self.p), v[self.nT :]

    # ---------------------------------------------------------------- objective
    def cost(self, v: np.ndarray) -> float:
        C, T = self.split(v)
        effort = 0.0
        for g in range(self.G):
            for ax in (0, 1):
                dz = BSpline(self.knots, C[g, ax], self.deg).derivative()(self.tq)
                effort += float(self.wq @ dz**2) / T[g]
        return float(self.aT * np.sum(T**2) + self.au * effort)

    def grad(self, v: np.ndarray) -> np.ndarray:
        C, T = self.split(v)
        GC = np.einsum("pq,gaq->gap", self.gram, C)
        quad = np.einsum("gap,gap->g", C, GC)
        return np.concatenate([(2 * self.au * GC / T[:, None, None]).ravel(), 2 * self.aT * T - self.au * quad / T**2])

    # ---------------------------------------------------------------- positions at given times
    def at_times(self, v: np.ndarray, r: int, t: np.ndarray, dt_dv: np.ndarray, jac: bool = False):
        """(K, 2) positions of robot r at the times ``t`` [m] (which depend on v with gradient ``dt_dv``,
        (K, n)); with ``jac`` also d(position)/dv as (K, 2, n), the times' dependence included."""
        C, T = self.split(v)
        gids = list(self.tr.timeline.robot_segments[r])
        b = np.concatenate([[0.0], np.cumsum(T[gids])])
        k = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(gids) - 1)
        parked = t >= b[-1]  # finished robots stay at their last position
        tau = np.clip((t - b[k]) / T[gids][k], 0.0, 1.0)
        tau[parked] = 1.0
        pos = np.empty((len(t), 2))
        J = np.zeros((len(t), 2, len(v))) if jac else None
        for i, g in enumerate(gids):
            sel = np.flatnonzero(k == i)
            if not len(sel):
                continue
            for ax in (0, 1):
                spl = BSpline(self.knots, C[g, ax], self.deg)
                pos[sel, ax] = spl(tau[sel])
                if not jac:
                    continue
                col0 = (g * 2 + ax) * self.p
                J[sel, ax, col0 : col0 + self.p] = BSpline.design_matrix(tau[sel], self.knots, self.deg).toarray()
                # tau = (t - sum_{l<i} T_l) / T_i: d tau/d T_l = -1/T_i (l < i), -tau/T_i (l = i), d tau/dt = 1/T_i
                moving = sel[~parked[sel]]
                dz = spl.derivative()(tau[moving])
                for l, gl in enumerate(gids[: i + 1]):
                    dtau = -tau[moving] / T[g] if l == i else -np.ones(len(moving)) / T[g]
                    J[moving, ax, self.nT + gl] += dz * dtau
                J[moving, ax, :] += (dz / T[g])[:, None] * dt_dv[moving]
        return (pos, J) if jac else pos

    def _rows_of_pair(self, v: np.ndarray, k: int, jac: bool):
        """Distance and margin of every row of pair k (fixed rows, then parked rows; inactive ones masked)."""
        assert self.tr.layout.n == len(v)
        pr, qr, samples = self.rows[k]
        C, T = self.split(v)
        n = len(v)
        gids_p = list(self.tr.timeline.robot_segments[pr])
        Hp = float(T[gids_p].sum())
        Hq = float(T[list(self.tr.timeline.robot_segments[qr])].sum())
        t_fix = sepref.sample_times(self.tr, samples, T, pr)
        local = np.array([smp.local for smp in samples])
        dt_fix = np.zeros((len(samples), n))
        for l, gl in enumerate(gids_p):  # t = sum of the earlier durations + tau T of the sample's own
            dt_fix[local > l, self.nT + gl] = 1.0
            own = local == l
            dt_fix[own, self.nT + gl] = [smp.tau for smp, o in zip(samples, own, strict=True) if o]
        m_idx = np.arange(1, self.n_parked + 1)
        assert sepref.parked_rows(Hq - Hp, self.dt) <= self.n_parked, (
            "the parked rows do not reach the other robot's end"
        )
        offsets = np.array([sepref.parked_offset(m_, self.dt) for m_ in range(self.n_parked + 2)])
        t_park = Hp + offsets[m_idx]
        dt_park = np.zeros((len(m_idx), n))
        dt_park[:, self.nT + np.array(gids_p)] = 1.0
        active = np.concatenate([np.ones(len(samples), bool), m_idx <= sepref.parked_rows(Hq - Hp, self.dt)])
        t_all, dt_all = np.concatenate([t_fix, t_park]), np.concatenate([dt_fix, dt_park])
        # the primary: B(tau) C of its sample (its end once parked): on its coefficients only
        pp = np.empty((len(t_all), 2))
        Jp = np.zeros((len(t_all), 2, n)) if jac else None
        cell_g = np.array([smp.gid for smp in samples] + [gids_p[-1]] * len(m_idx))
        cell_tau = np.array([smp.tau for smp in samples] + [1.0] * len(m_idx))
        for g in np.unique(cell_g):
            rows_g = np.flatnonzero(cell_g == g)
            B = BSpline.design_matrix(cell_tau[rows_g], self.knots, self.deg).toarray() if jac else None
            for ax in (0, 1):
                pp[rows_g, ax] = BSpline(self.knots, C[g, ax], self.deg)(cell_tau[rows_g])
                if jac:
                    col0 = (g * 2 + ax) * self.p
                    Jp[rows_g, ax, col0 : col0 + self.p] = B
        pq = self.at_times(v, qr, t_all, dt_all, jac)
        pq, Jq = pq if jac else (pq, None)
        d = pp - pq
        dist = np.hypot(*d.T)
        vpq = self.tr.speed[pr] + self.tr.speed[qr]
        margin_fix = sepref.margins(self.tr, samples, T, vpq)
        margin = np.concatenate([margin_fix, self.tr.speed[qr] / 2 * (offsets[m_idx + 1] - offsets[m_idx])])
        if not jac:
            return dist, margin, active, None, None
        nrm = d / np.maximum(dist, 1e-12)[:, None]
        ddist = np.einsum("ka,kan->kn", nrm, Jp - Jq)
        dmargin = np.zeros((len(t_all), n))  # the margins are linear in T: central differences are exact
        for g in range(self.G):
            e = np.zeros(self.G)
            e[g] = 1e-4
            dmargin[: len(samples), self.nT + g] = (
                sepref.margins(self.tr, samples, T + e, vpq) - sepref.margins(self.tr, samples, T - e, vpq)
            ) / 2e-4
        return dist, margin, active, ddist, dmargin

    def _spacing(self, v: np.ndarray, jac: bool):
        hdr = self.tr.mission.mission
        out, jout = [], []
        for k in range(len(self.pairs)):
            dist, margin, active, ddist, dmargin = self._rows_of_pair(v, k, jac)
            for sign, bound in ((1.0, hdr.separation if hdr.separation > 0 else None), (-1.0, hdr.communication_range)):
                if bound is None:
                    continue
                # >= 0 rows: dist - (d + margin), or (R - margin) - dist; an inactive parked row is 1
                out.append(np.where(active, sign * (dist - bound) - margin, 1.0))
                if jac:
                    jout.append(np.where(active[:, None], sign * ddist - dmargin, 0.0))
        if jac:
            return np.concatenate(jout) if jout else np.zeros((0, len(v)))
        return np.concatenate(out) if out else np.zeros(0)

    def spacing(self, v: np.ndarray) -> np.ndarray:
        """>= 0 rows: |p_p - p_q| - (d + margin) for separation, (R - margin) - |p_p - p_q| for range."""
        return self._spacing(v, False)

    def spacing_jac(self, v: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`spacing` (dense)."""
        return self._spacing(v, True)

    # ---------------------------------------------------------------- constraints
    def constraints(self) -> list[dict]:
        tr = self.tr
        A = tr.A.toarray()
        lo, hi = tr.lower, tr.upper
        eq = lo == hi
        up = ~eq & np.isfinite(hi)
        dn = ~eq & np.isfinite(lo)
        cons = [
            {"type": "eq", "fun": lambda v: A[eq] @ v - lo[eq], "jac": lambda v: A[eq]},
            {"type": "ineq", "fun": lambda v: hi[up] - A[up] @ v, "jac": lambda v: -A[up]},
            {"type": "ineq", "fun": lambda v: A[dn] @ v - lo[dn], "jac": lambda v: A[dn]},
        ]
        for term in tr.terms:
            if term.kind == "keep_out":
                cons.append({"type": "ineq", "fun": lambda v, t=term: -t.values(v)[1]})
        if self.pairs and (tr.mission.mission.separation > 0 or tr.mission.mission.communication_range is not None):
            cons.append({"type": "ineq", "fun": self.spacing, "jac": self.spacing_jac})
        return cons

    def violation(self, v: np.ndarray) -> float:
        """Largest violation of every constraint above [m or s]."""
        worst = self.tr.linear_violation(v)
        for c in self.constraints():
            val = c["fun"](v)
            if len(val):
                worst = max(worst, float(np.max(np.abs(val))) if c["type"] == "eq" else float(np.max(-val, initial=0)))
        return worst

    def solve(self, v0: np.ndarray):
        return minimize(
            self.cost,
            v0,
            jac=self.grad,
            method="SLSQP",
            constraints=self.constraints(),
            options={"maxiter": 400, "ftol": 1e-10},
        )


@pytest.fixture(scope="module")
def solved():
    cache: dict[str, ntgdsl.Solution] = {}

    def get(name: str) -> ntgdsl.Solution:
        if name not in cache:
            sol = ntgdsl.solve(small.load(name), backend="piqp")
            assert sol.converged, sol.result.message
            cache[name] = sol
        return cache[name]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("name", ["one_robot_one_target", "one_robot_keep_out", "two_robots_range"])
def test_reference_objective_is_the_cost(solved, name):
    """The hand-written objective equals the transcription's at the solution and at a random point."""
    sol = solved(name)
    ref = Reference(sol.transcription)
    v = sol.v
    rng = np.random.default_rng(7)
    # off the grid: durations scaled so no boundary sits on a grid time t_k = k dt
    w = np.concatenate([v[: ref.nT] + rng.normal(0, 1, ref.nT), v[ref.nT :] * rng.uniform(1.01, 1.02, ref.G)])
    for x in (v, w):
        assert ref.cost(x) == pytest.approx(sol.transcription.cost(x), rel=1e-10)
        assert ref.cost(x) == pytest.approx(
            ref.aT * np.sum(ref.split(x)[1] ** 2)
            + ref.au * np.sum(np.einsum("gap,pq,gaq->g", ref.split(x)[0], ref.gram, ref.split(x)[0]) / ref.split(x)[1]),
            rel=1e-10,
        )
    assert sol.horizon < HORIZON
    # the hand-written gradient and spacing Jacobian against central differences
    h = 1e-6
    for f, df in ((lambda x: np.array([ref.cost(x)]), lambda x: ref.grad(x)[None, :]), (ref.spacing, ref.spacing_jac)):
        fd = np.stack([(f(w + h * e) - f(w - h * e)) / (2 * h) for e in np.eye(len(w))], axis=1)
        np.testing.assert_allclose(df(w), fd, rtol=1e-5, atol=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(small.FEASIBLE))
def test_slsqp_from_perturbed_solution_matches_sqp(solved, name):
    sol = solved(name)
    ref = Reference(sol.transcription)
    rng = np.random.default_rng(1)
    v0 = sol.v.copy()
    v0[: ref.nT] += rng.normal(0.0, 1e-2, ref.nT)
    v0[ref.nT :] *= 1.0 + rng.uniform(0.0, 1e-3, ref.G)
    assert ref.violation(sol.v) <= 1e-6  # the SQP's optimum is feasible for the reference NLP too
    res = ref.solve(v0)
    assert res.success, res.message
    assert ref.violation(res.x) <= 1e-6
    assert sol.cost == pytest.approx(res.fun, rel=1e-3), (sol.cost, res.fun)
    # and SLSQP cannot do noticeably better than the SQP
    assert sol.cost <= res.fun * (1 + 1e-3)


@pytest.mark.parametrize(
    "name", ["one_robot_one_target", "one_robot_keep_out", "two_robots_before", "two_robots_range"]
)
@pytest.mark.slow
def test_slsqp_from_initial_guess_matches_sqp(solved, name):
    """From ntgdsl's own starting point SLSQP lands on the SQP's cost (missions where both find one optimum)."""
    sol = solved(name)
    tr = sol.transcription
    ref = Reference(tr)
    res = ref.solve(initial_guess(tr))
    assert res.success, res.message
    assert ref.violation(res.x) <= 1e-6
    assert sol.cost == pytest.approx(res.fun, rel=1e-3), (sol.cost, res.fun)
    # SLSQP's plan passes the independent checker (up to SLSQP's own feasibility tolerance)
    plan = dataclasses.replace(sol, result=dataclasses.replace(sol.result, v=res.x))
    rep = verify(plan)
    assert rep.max_violation <= 1e-4, str(rep)
