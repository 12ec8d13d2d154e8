r"""An independent NLP solve with SciPy's SLSQP on the same parameterization reaches the SQP's cost.

Variables are ntgdsl's ``v`` (coefficients, then durations). The objective is written
here from its definition,

.. math:: \alpha_T \sum_g T_g^2 + \alpha_u \sum_g \frac{1}{T_g} \int_0^1 |z_g'(\tau)|^2 d\tau,

with the integral by Gauss-Legendre on the derivative of a :class:`scipy.interpolate.BSpline`
(not ``tr.cost``). Constraints: the transcription's linear rows (``tr.A``, ``tr.lower``,
``tr.upper``: start, continuity, input bounds, target-region polygons, temporal network),
keep-out through ``term.values`` (a fixed row count), and separation / communication range
evaluated here on a fixed grid ``t_k = k dt`` up to a fixed horizon, with the sampling margin
``delta = (v_i + v_j) dt / 2`` of :mod:`ntgdsl.terms.separation`.
"""

from __future__ import annotations

import dataclasses
from itertools import combinations

import numpy as np
import pytest
from scipy.interpolate import BSpline
from scipy.optimize import minimize

import missions as small
import ntgdsl
from ntgdsl.initial_guess import initial_guess
from ntgdsl.transcription import Transcription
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
        # separation grid and pairs
        self.dt = 1.0 / m.solver.separation_rate
        self.t = np.arange(0.0, HORIZON + 0.5 * self.dt, self.dt)
        self.pairs = list(combinations(range(len(m.robots)), 2))
        speed = tr.speed
        self.delta = np.array([(speed[i] + speed[j]) * self.dt / 2 for i, j in self.pairs])

    def split(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return v[: self.nT].reshape(self.G, 2, self.p), v[self.nT:]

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

    # ---------------------------------------------------------------- positions on the fixed grid
    def positions(self, v: np.ndarray, r: int, jac: bool = False):
        """(K, 2) positions of robot r on the grid [m]; with ``jac`` also d(position)/dv as (K, 2, n)."""
        C, T = self.split(v)
        gids = list(self.tr.timeline.robot_segments[r])
        b = np.concatenate([[0.0], np.cumsum(T[gids])])
        k = np.clip(np.searchsorted(b, self.t, side="right") - 1, 0, len(gids) - 1)
        parked = self.t >= b[-1]  # finished robots stay at their last position
        tau = np.clip((self.t - b[k]) / T[gids][k], 0.0, 1.0)
        tau[parked] = 1.0
        pos = np.empty((len(self.t), 2))
        J = np.zeros((len(self.t), 2, len(v))) if jac else None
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
                J[sel, ax, col0:col0 + self.p] = BSpline.design_matrix(tau[sel], self.knots, self.deg).toarray()
                # tau = (t - sum_{l<i} T_l) / T_i: dtau/dT_l = -1/T_i (l < i), -tau/T_i (l = i)
                moving = sel[~parked[sel]]
                dz = spl.derivative()(tau[moving])
                for l, gl in enumerate(gids[: i + 1]):
                    dtau = -tau[moving] / T[g] if l == i else -np.ones(len(moving)) / T[g]
                    J[moving, ax, self.nT + gl] = dz * dtau
        return (pos, J) if jac else pos

    def _spacing(self, v: np.ndarray, jac: bool):
        hdr = self.tr.mission.mission
        n_r = len(self.tr.mission.robots)
        pj = [self.positions(v, r, jac) for r in range(n_r)]
        pos = [x[0] for x in pj] if jac else pj
        out, jout = [], []
        for k, (i, j) in enumerate(self.pairs):
            d = pos[i] - pos[j]
            dist = np.hypot(*d.T)
            if jac:
                nrm = d / np.maximum(dist, 1e-12)[:, None]
                ddist = np.einsum("ka,kan->kn", nrm, pj[i][1] - pj[j][1])
            if hdr.separation > 0:
                out.append(dist - (hdr.separation + self.delta[k]))
                if jac:
                    jout.append(ddist)
            if hdr.communication_range is not None:
                out.append((hdr.communication_range - self.delta[k]) - dist)
                if jac:
                    jout.append(-ddist)
        if jac:
            return np.concatenate(jout) if jout else np.zeros((0, len(v)))
        return np.concatenate(out) if out else np.zeros(0)

    def spacing(self, v: np.ndarray) -> np.ndarray:
        """>= 0 rows: |p_i - p_j| - (d + delta) for separation, (R - delta) - |p_i - p_j| for range."""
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
        return minimize(self.cost, v0, jac=self.grad, method="SLSQP", constraints=self.constraints(),
                        options={"maxiter": 400, "ftol": 1e-10})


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


@pytest.mark.parametrize("name", ["one_robot_one_target", "one_robot_keep_out", "two_robots_range"])
def test_reference_objective_is_the_cost(solved, name):
    """The hand-written objective equals the transcription's at the solution and at a random point."""
    sol = solved(name)
    ref = Reference(sol.transcription)
    v = sol.v
    rng = np.random.default_rng(7)
    # off the grid: durations scaled so no boundary sits on a grid time t_k = k dt
    w = np.concatenate([v[: ref.nT] + rng.normal(0, 1, ref.nT), v[ref.nT:] * rng.uniform(1.01, 1.02, ref.G)])
    for x in (v, w):
        assert ref.cost(x) == pytest.approx(sol.transcription.cost(x), rel=1e-10)
        assert ref.cost(x) == pytest.approx(ref.aT * np.sum(ref.split(x)[1] ** 2)
                                            + ref.au * np.sum(np.einsum("gap,pq,gaq->g", ref.split(x)[0], ref.gram,
                                                                        ref.split(x)[0]) / ref.split(x)[1]), rel=1e-10)
    assert sol.horizon < HORIZON
    # the hand-written gradient and spacing Jacobian against central differences
    h = 1e-6
    for f, df in ((lambda x: np.array([ref.cost(x)]), lambda x: ref.grad(x)[None, :]),
                  (ref.spacing, ref.spacing_jac)):
        fd = np.stack([(f(w + h * e) - f(w - h * e)) / (2 * h) for e in np.eye(len(w))], axis=1)
        np.testing.assert_allclose(df(w), fd, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("name", list(small.FEASIBLE))
def test_slsqp_from_perturbed_solution_matches_sqp(solved, name):
    sol = solved(name)
    ref = Reference(sol.transcription)
    rng = np.random.default_rng(1)
    v0 = sol.v.copy()
    v0[: ref.nT] += rng.normal(0.0, 1e-2, ref.nT)
    v0[ref.nT:] *= 1.0 + rng.uniform(0.0, 1e-3, ref.G)
    assert ref.violation(sol.v) <= 1e-6  # the SQP's optimum is feasible for the reference NLP too
    res = ref.solve(v0)
    assert res.success, res.message
    assert ref.violation(res.x) <= 1e-6
    assert sol.cost == pytest.approx(res.fun, rel=1e-3), (sol.cost, res.fun)
    # and SLSQP cannot do noticeably better than the SQP
    assert sol.cost <= res.fun * (1 + 1e-3)


@pytest.mark.parametrize("name", ["one_robot_one_target", "one_robot_keep_out", "two_robots_before", "two_robots_range"])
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
