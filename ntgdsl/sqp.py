r"""Trust-region sequential convex programming (SQP with an l1 penalty).

At iterate v, with the penalty weight mu and trust radius Delta, one QP in the step and slacks
(:mod:`ntgdsl.qp_model`). Linear rows are exact and hard: the first step puts the start on them (a start
they are out of reach of is projected onto them first) and every step keeps them. Slacks make every
nonlinear row feasible.

A term's model may depend on the trust region (:class:`~ntgdsl.terms.base.StepBox`): the
separation rows carry a *timing allowance* (how far another robot may move when the two samples'
clocks drift apart; 1 = its whole speed bound, a convex inner approximation for any step; 0 = the
exact first-order model). It starts at 1, falls by 4x after every good step (to 0 below 1/64) and
rises to at least 1/16 after a step rejected for a poor model, so large early steps cannot collide
robots whose crossing times they moved, and the end game converges like SQP.

When a step would be rejected, a second-order correction re-solves the same QP with the
constraint values taken at the trial point (Nocedal & Wright, sec. 18.3), which keeps
steps on curved constraints (velocity continuity, turn rate) instead of shrinking the
trust region.

Step acceptance by the ratio of actual to predicted decrease of the merit
``phi(v) = J(v) + mu * sum max(0, c_i(v))`` (all rows, not only screened ones);
trust radius and penalty updates follow TrajOpt (Schulman et al. 2014) and
SCvx (Mao et al. 2018).
"""

from __future__ import annotations

import logging
import time
from typing import Callable

import numpy as np
import scipy.sparse as sp

from ntgdsl.backends.base import QPBackend
from ntgdsl.errors import BackendError
from ntgdsl.qp import QP, QPResult, QPStatus
from ntgdsl.qp_model import QPModel, Rows
from ntgdsl.sqp_result import Iteration, SqpResult, Status
from ntgdsl.transcription import Transcription

log = logging.getLogger(__name__)


class _LinearInfeasible(Exception):
    """The linear rows alone admit no point."""


class Sqp:
    """The trust-region SQP for one transcribed mission and one backend."""

    mu_max = 1e5
    """Largest penalty weight, as a multiple of the initial one."""
    eta_accept = 0.1
    eta_good = 0.75
    polish_above = 1e-3
    """A converged plan whose largest violation exceeds this fraction of the feasibility tolerance (1e-7 m
    at the default) gets one exact :meth:`polish` step."""
    stall_steps = 3
    """Accepted steps over which the stall test measures progress."""
    negligible = 1e-3
    """A QP at a feasible iterate whose step would decrease the merit by less than this fraction of the stopping
    test's (``[solver] tolerance``, relative) ends the SQP there, the step not taken and its merit not evaluated.
    The stopping test's own steps are kept: they can still move a plan by 0.1 m in a flat valley (the shared
    tower's last step)."""

    def __init__(self, tr: Transcription, backend: QPBackend | None = None) -> None:
        self.tr = tr
        self.backend = backend
        s = tr.mission.solver
        self.settings = s
        self.model = QPModel(tr)
        self.timing = 1.0
        # settings that are lengths follow the mission's length scale unless the mission gives them
        scales = tr.mission.solver_scales
        self.trust_radius = scales.trust_radius
        """The trust radius [m] the SQP starts from, and the scale of its cap (4 x) and floor."""
        self.first_radius: float | None = None
        """Trust radius [m] of the first QP when it should differ from :attr:`trust_radius` (a warm start known
        to be close to the solution: :func:`ntgdsl.replan.replan` with nothing changed); None: the same."""
        self.first_radius_feasible: float | None = None
        """Trust radius [m] of the first QP when the start holds every row to :attr:`feasibility_tolerance` (a
        warm start that is the old optimum re-parameterized exactly: the step left is rounding); None:
        :attr:`first_radius`."""
        self.stall_tolerance = s.stall_tolerance
        """The stall test (``[solver] stall_tolerance``): a feasible plan whose merit fell by less than this
        (relative) over the last :attr:`stall_steps` accepted steps, all feasible, has converged. Separation
        contacts make the end game linear (each QP re-linearizes curved contacts a little further; the cost's
        decrease shrinks by ~8 % per step on 32 crossing robots): 3e-4 stops 0.02-0.08 % above where 1e-4 does
        (random crossings of 16-32 robots, three seeds), in 20-45 % fewer iterations."""
        self.penalty = scales.penalty
        """Initial l1 penalty weight [cost/m]."""
        self.feasibility_tolerance = scales.feasibility_tolerance
        """Largest violation accepted as feasible [m]."""
        self.iterate: np.ndarray | None = None
        """The NLP variables after the last iteration of :meth:`solve` (None before its first one)."""

    @property
    def bound_rows(self) -> np.ndarray:
        """Mask of the linear rows (``tr.A``) with a single nonzero that the QP holds as variable bounds."""
        return self.model.bound_rows

    def build_qp(self, v: np.ndarray, penalty: float | None = None, trust_radius: float | None = None) -> tuple[QP, list[str]]:
        """The QP of one iteration at v, and the kind of each of its rows (no solver involved)."""
        mu = self.penalty if penalty is None else penalty
        radius = self.trust_radius if trust_radius is None else trust_radius
        rows = self.model.rows(v, self.violation_terms(v), radius, self.timing)
        qp, _, _ = self.model.assemble(v, mu, radius, rows)
        return qp, self.model.kinds(rows)

    # --------------------------------------------------------------- evaluation
    def violation_terms(self, v: np.ndarray, radius: float | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
        """(ids, values) of every nonlinear row of every term; with ``radius`` [m], a term may leave out rows too
        far from active for the screen of a QP at up to twice that radius (the next QP's at most)."""
        if radius is None:
            return [t.values(v) for t in self.tr.terms]
        return [t.values_within(v, 1.1 * t.screen_distance(2.0 * radius)) for t in self.tr.terms]

    def merit(self, v: np.ndarray, mu: float, radius: float | None = None) -> tuple[float, float, float, list]:
        """(merit, cost, l1 violation, per-term values) at v (``radius``: :meth:`violation_terms`)."""
        J = self.tr.cost(v)
        vals = self.violation_terms(v, radius)
        V = sum(float(np.maximum(c, 0) @ t.weights(v, ids)) for t, (ids, c) in zip(self.tr.terms, vals))
        V += self.tr.linear_violation(v)
        return J + mu * V, J, V, vals

    def max_violation(self, vals: list) -> float:
        """Largest single-row violation [m]."""
        return max([float(np.max(c, initial=0.0)) for _, c in vals] + [0.0])

    # --------------------------------------------------------------- projection
    def project(self, v0: np.ndarray, backend: QPBackend | None = None) -> np.ndarray:
        """Closest point to v0 satisfying the linear rows (one QP), if v0 does not already.

        ``backend`` solves it (default: a fresh solver of the SQP's kind: this QP's pattern differs).
        """
        tr = self.tr
        if tr.linear_violation(v0) <= 1e-9:
            return v0
        from ntgdsl.backends import make_backend

        n = tr.layout.n
        b = backend or make_backend(self.backend.label if self.backend is not None else "piqp", self.settings.qp_tolerance)
        Av = tr.A @ v0
        # nearest in the trust box's metric (a duration's second weighs as much as its speed's metres)
        qp = QP(sp.diags(1.0 / self.model.scale**2, format="csc"), np.zeros(n), tr.A.tocsc(), tr.lower - Av, tr.upper - Av,
                np.full(n, -np.inf), np.full(n, np.inf))
        res, _ = self._solve_qp(b, qp, None)
        if res.status is QPStatus.INFEASIBLE:
            raise _LinearInfeasible(
                "the linear constraints cannot all hold together (start positions and velocities, continuity, "
                "input/speed bounds, target regions, formation offsets and distances, timing)")
        if res.x is None:
            raise BackendError(f"projection of the initial guess onto the linear constraints failed: {res.status.value}")
        log.info("initial guess projected onto the linear constraints (moved %.3g)", np.abs(res.x).max())
        return v0 + res.x

    # --------------------------------------------------------------- main loop
    def solve(self, v0: np.ndarray, on_iteration: Callable[[Iteration], None] | None = None) -> SqpResult:
        """Run the SQP from v0; ``on_iteration`` (if given) receives each :class:`Iteration` as it ends."""
        s = self.settings
        t_start = time.perf_counter()
        history: list[Iteration] = []

        def record(it: Iteration) -> None:
            history.append(it)
            self.iterate = v  # the NLP variables after this iteration (a live view draws their paths)
            if on_iteration is not None:
                on_iteration(it)

        mu, radius = self.penalty, self.first_radius or self.trust_radius
        mu_max = self.mu_max * self.penalty
        self.timing = 1.0
        # no projection of the start onto the linear rows first: the first QP's hard rows put it there, at the
        # best point of its box instead of the nearest one (unicycle_patrol: 27 -> 13 iterations, same optimum;
        # one QP less for a warm start mended around a new zone); only a start whose rows the box cannot reach
        # is projected, as the QP then says (and there a mission whose linear rows contradict each other is told)
        def onto_rows(at: np.ndarray) -> tuple[np.ndarray, tuple[Status, str] | None]:
            """``at`` projected onto the linear rows, or ``at`` and why that failed."""
            try:
                return self.project(at), None
            except _LinearInfeasible as e:
                return at, (Status.INFEASIBLE, str(e))
            except BackendError as e:
                return at, (Status.BACKEND_ERROR, str(e))

        v = np.asarray(v0, dtype=float)
        projected = False
        if self.model.bounds_contradict:  # the QP's bounds would hide it: let the projection tell
            v, failed = onto_rows(v)
            if failed:
                return self._finish(failed[0], v, mu, history, t_start, failed[1])
            projected = True
        phi, J, V, vals = self.merit(v, mu, radius)
        feasible = self.max_violation(vals) <= self.feasibility_tolerance
        if (self.first_radius_feasible is not None and feasible
                and self.tr.linear_violation(v) <= self.feasibility_tolerance):
            radius = self.first_radius_feasible
        x_prev = None
        last_d = None  # the last accepted step
        build_t = qp_t = 0.0
        qp_iters = 0
        fails = 0
        progress: list[tuple[float, bool]] = [(phi, feasible)]
        polish = False
        status = Status.ITERATION_LIMIT
        message = ""
        for k in range(s.max_iterations):
            if s.time_limit is not None and time.perf_counter() - t_start > s.time_limit:
                status, message = Status.TIME_LIMIT, f"time limit {s.time_limit:g} s reached"
                break
            tb = time.perf_counter()
            rows = self.model.rows(v, vals, radius, self.timing, last_d)
            qp, J0, g = self.model.assemble(v, mu, radius, rows)
            tb = time.perf_counter() - tb
            try:
                res, x_scaled = self._solve_qp(self.backend, qp, x_prev)
            except BackendError as e:
                return self._finish(Status.BACKEND_ERROR, v, mu, history, t_start, str(e), build_t, qp_t, qp_iters)
            build_t += tb + res.setup_time
            qp_t += res.solve_time
            qp_iters += res.iterations
            n = self.tr.layout.n
            if res.x is None or not res.status.usable:
                fails += 1
                record(Iteration(k, J, self.max_violation(vals), phi, mu, radius, 0.0, 0.0, 0.0, 0.0, False,
                                 res.status.value, res.iterations, res.solve_time, tb + res.setup_time, qp.m))
                if fails >= 3:
                    return self._finish(Status.BACKEND_ERROR, v, mu, history, t_start,
                                        f"QP backend returned '{res.status.value}' three times in a row", build_t, qp_t, qp_iters)
                off_rows = self.tr.linear_violation(v) > 0.0
                if off_rows and (res.status is QPStatus.INFEASIBLE or not projected):
                    # with slacks only the hard linear rows can contradict the box: v misses them (the start, or an
                    # inexact earlier QP) by more than a step in the box can mend; put v on them instead (a start
                    # whatever the backend said: not every backend tells an infeasible QP as such)
                    if not projected:
                        v, failed = onto_rows(v)
                        if failed:
                            return self._finish(failed[0], v, mu, history, t_start, failed[1], build_t, qp_t, qp_iters)
                        projected = True
                    else:
                        v = self._restore(v)
                    phi, J, V, vals = self.merit(v, mu, radius)
                else:
                    radius *= 0.5
                continue
            fails = 0
            d, slack = res.x[:n], np.maximum(res.x[n:], 0.0)
            # model merit at the step
            Pd = qp.P[:n, :n]
            dHd = 2.0 * d @ (Pd @ d) - float(Pd.diagonal() @ d**2)  # d' P d from the upper triangle
            lin = rows.c + rows.jac_dot(d) if len(rows.c) else np.zeros(0)
            # rows the QP leaves out (thinned or screened, violated or not) keep their violation in the model:
            # at d = 0 the model is the merit (else a thinned-out violated stretch promises a decrease no
            # step gives: the 64-robot swap then shrank its radius to nothing at a predicted 1 100)
            kept = float(self.model.row_penalty @ rows.violation(rows.c)) if len(rows.c) else 0.0
            rest = mu * (V - self.tr.linear_violation(v)) - kept  # the QP's linear rows are hard: mended by d
            model = J + g @ d + 0.5 * dHd + float(self.model.row_penalty @ rows.violation(lin)) + max(rest, 0.0)
            predicted = phi - model
            step = float(np.max(np.abs(d) / self.model.scale)) if n else 0.0
            if (predicted <= self.negligible * s.tolerance * max(1.0, abs(phi))
                    and max(self.max_violation(vals), self.tr.linear_violation(v)) <= self.feasibility_tolerance):
                # the QP finds nothing worth a step at a feasible iterate: v is the solution (the trial's merit
                # would only say so again; a warm re-solve with nothing changed saves one of its two evaluations)
                record(Iteration(k, J, self.max_violation(vals), phi, mu, radius, step, predicted, 0.0, 0.0, False,
                                 res.status.value, res.iterations, res.solve_time, tb + res.setup_time, qp.m, stopped=True))
                status = Status.CONVERGED
                break
            v_try = v + d
            phi_t, J_t, V_t, vals_t = self.merit(v_try, mu, radius)
            actual = phi - phi_t
            ratio = actual / predicted if predicted > 0 else (1.0 if actual >= 0 else -1.0)
            # rows violated at the trial but not in this QP: watch them from now on; they call for the QP again only
            # if d breaks their model (else that QP has the same solution: 8 crossing robots, 28 -> 25 iterations)
            new_rows = self.model.grow_sticky(v, rows, vals_t, d)
            if ratio <= self.eta_accept and not new_rows and len(rows.c) and predicted > 0:
                # second-order correction (Nocedal & Wright 18.3): the same QP with the constraint values
                # at the trial point, which pulls the step back onto curved constraints; only for a step
                # that would be rejected (on an acceptable one it cost a QP and saved no iteration)
                soc = self._second_order_correction(qp, rows, v, d, x_prev)
                if soc is not None:
                    d2, res2, x2_scaled = soc
                    qp_t += res2.solve_time
                    build_t += res2.setup_time
                    qp_iters += res2.iterations
                    v2 = v + d2
                    phi2, J2, V2, vals2 = self.merit(v2, mu, radius)
                    ratio2 = (phi - phi2) / predicted
                    if ratio2 > ratio and not self.model.grow_sticky(v, rows, vals2):
                        d, res, v_try, phi_t, J_t, V_t, vals_t = d2, res2, v2, phi2, J2, V2, vals2
                        x_scaled = x2_scaled
                        actual, ratio = phi - phi2, ratio2
            accepted = ratio > self.eta_accept and actual >= 0
            # the timing allowance (see module docstring): a rejection with no unseen rows blames the model
            if polish:
                pass  # the end game keeps the whole allowance: every step lands feasible
            elif accepted and ratio > self.eta_good:
                self.timing = self.timing / 4.0 if self.timing > 1.0 / 64.0 else 0.0
            elif not accepted and not new_rows:
                self.timing = min(1.0, max(4.0 * self.timing, 1.0 / 16.0))
            if accepted:
                v, phi, J, V, vals = v_try, phi_t, J_t, V_t, vals_t
                x_prev, last_d = x_scaled, d
                if self.tr.linear_violation(v) > self.polish_above * self.feasibility_tolerance:
                    # an inexact QP (ADMM) left v off its hard rows: on them again before the next QP, whose
                    # box may be too small to mend it (OSQP then called QPs with slacks infeasible)
                    v = self._restore(v)
                    phi, J, V, vals = self.merit(v, mu, radius)
                if ratio > self.eta_good and step > 0.9 * radius:
                    radius = min(2.0 * radius, 4.0 * self.trust_radius)
                elif step < 0.25 * radius:
                    radius = max(4.0 * step, 1e-3 * self.trust_radius)  # track the steps actually taken
            elif not new_rows:
                radius = (0.25 if ratio < 0 else 0.5) * min(step, radius)
            record(Iteration(k, J, self.max_violation(vals), phi, mu, radius, step, predicted, actual, ratio,
                             accepted, res.status.value, res.iterations, res.solve_time, tb + res.setup_time, qp.m))
            log.debug("it %2d J=%.6g viol=%.2e mu=%.0e Δ=%.3g step=%.3g pred=%.3e act=%.3e ρ=%.2f %s",
                      k, J, self.max_violation(vals), mu, radius, step, predicted, actual, ratio,
                      "acc" if accepted else "rej")
            feasible = self.max_violation(vals) <= self.feasibility_tolerance
            small = predicted <= s.tolerance * max(1.0, abs(phi)) or step <= s.tolerance * 1e-2 * self.trust_radius / 20.0
            if accepted:
                progress.append((phi, feasible))
                recent = progress[-(self.stall_steps + 1):]
                stalled = (len(recent) > self.stall_steps and not new_rows
                           and recent[0][0] - recent[-1][0] <= self.stall_tolerance * max(1.0, abs(phi)))
                if stalled and all(f for _, f in recent[1:]):
                    status, message = Status.CONVERGED, self._stalled_message
                    break
                if stalled and not polish:
                    # first-order contact models leave each step a little infeasible (mm): one exact projection
                    # onto the rows' linearizations mends that to second order (the cost moves by the same
                    # mm; 24-robot swap: 23 -> 21 iterations, same cost); where it does not, polish with the
                    # conservative model, whose steps keep every modelled row
                    v_p = self.polish(v, vals)
                    if v_p is not v:
                        phi_p, J_p, V_p, vals_p = self.merit(v_p, mu, radius)
                        if (max(self.max_violation(vals_p), self.tr.linear_violation(v_p)) <= self.feasibility_tolerance
                                and phi_p <= phi + self.stall_tolerance * max(1.0, abs(phi))):
                            v, phi, J, V, vals = v_p, phi_p, J_p, V_p, vals_p
                            status, message = Status.CONVERGED, self._stalled_message
                            break
                    polish, self.timing = True, 1.0
                    progress = [(phi, feasible)]
            if small and not new_rows:
                if feasible:
                    status = Status.CONVERGED
                    break
                if float(slack.sum()) > self.feasibility_tolerance and mu < mu_max:
                    mu = min(mu * 10.0, mu_max)
                    phi, J, V, vals = self.merit(v, mu, radius)
                    progress = [(phi, feasible)]  # merits under another penalty do not compare
                    continue
                if mu >= mu_max or float(slack.sum()) > self.feasibility_tolerance:
                    status = Status.INFEASIBLE
                    break
            if radius < 1e-11 * self.trust_radius:
                status = Status.CONVERGED if feasible else Status.INFEASIBLE
                break
        return self._finish(status, v, mu, history, t_start, message, build_t, qp_t, qp_iters)

    @property
    def _stalled_message(self) -> str:
        """The status message of a plan the stall test called converged."""
        return (f"converged: the cost fell by less than {self.stall_tolerance:g} (relative) over the last "
                f"{self.stall_steps} steps")

    def _second_order_correction(self, qp: QP, rows: Rows, v: np.ndarray, d: np.ndarray, x0):
        c_new = []
        for term, ids in rows.parts:
            all_ids, all_c = term.values_within(v + d, 0.0)  # the trial's merit evaluated them; the rest directly
            pos = np.searchsorted(all_ids, ids)
            found = (pos < len(all_ids)) & (all_ids[np.minimum(pos, len(all_ids) - 1)] == ids)
            c = np.empty(len(ids))
            c[found] = all_c[pos[found]]
            if not found.all():  # rows past the trial's horizon: evaluate them directly
                c[~found] = term.linearize(v + d, ids[~found]).value
            c_new.append(c)
        c_new = np.concatenate(c_new)
        m_lin = len(self.model.kept_linear)
        u = qp.u.copy()
        u[m_lin:] = -(c_new[rows.owner] - rows.jac_dot(d))
        qp2 = QP(qp.P, qp.q, qp.A, qp.l, u, qp.lb, qp.ub)
        try:
            res, x_scaled = self._solve_qp(self.backend, qp2, x0)
        except BackendError:
            return None
        if res.x is None or not res.status.usable:
            return None
        return res.x[: self.tr.layout.n], res, x_scaled

    def _restore(self, v: np.ndarray) -> np.ndarray:
        """v projected onto the linear rows by PIQP (accurate whatever the SQP's backend); v if that fails."""
        from ntgdsl.backends import make_backend

        try:
            return self.project(v, make_backend("piqp", 1e-9))
        except (BackendError, _LinearInfeasible):
            return v

    def _solve_qp(self, backend: QPBackend, qp: QP, x0: np.ndarray | None) -> tuple[QPResult, np.ndarray | None]:
        """Solve ``qp`` in scaled variables (steps in trust-box units times the mission's length scale, slacks
        in that length, rows equilibrated): the backend sees the same QP whatever unit the mission is drawn
        in. Returns the result in the original variables and its scaled x (the next warm start)."""
        col = self.model.columns(qp.n)
        scaled, row = qp.scaled(col)
        res = backend.solve(scaled, x0 if x0 is not None and len(x0) == qp.n else None, None)
        return res.unscaled(col, row), res.x

    def polish(self, v: np.ndarray, vals: list) -> np.ndarray:
        """The point nearest v (in trust-box units) on every linear row and every near-active nonlinear row's
        linearization, by one accurate QP (PIQP at 1e-10), if it is more feasible than v; else v.

        A converged iterate may miss rows by the QP backend's accuracy (OSQP, SCS: 1e-6 s on a minimum
        duration, 1e-6 rad/s on a turn rate), which the independent checker, stricter, refuses; from there
        one exact step lands on them to second order (|d|^2, about 1e-12).
        """
        from ntgdsl.backends import make_backend

        tr, n = self.tr, self.tr.layout.n
        rows, cols, data, cs = [], [], [], []
        off = 0
        for term, (ids, c) in zip(tr.terms, vals):
            sel = ids[c > -1e-3]
            if not len(sel):
                continue
            lin = term.linearize(v, sel, None)
            rows.append(lin.row + off); cols.append(lin.col); data.append(lin.val); cs.append(lin.value[lin.owner])
            off += len(lin.owner)
        Jn = (sp.csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(off, n))
              if off else sp.csr_matrix((0, n)))
        c = np.concatenate(cs) if off else np.zeros(0)
        Av = tr.A @ v
        w = 1.0 / self.model.scale**2
        qp = QP(sp.diags(w, format="csc"), np.zeros(n), sp.vstack([tr.A, Jn]).tocsc(),
                np.concatenate([tr.lower - Av, np.full(off, -np.inf)]), np.concatenate([tr.upper - Av, -c]),
                np.full(n, -np.inf), np.full(n, np.inf))
        try:
            res, _ = self._solve_qp(make_backend("piqp", 1e-10), qp, None)
        except BackendError:
            return v
        if res.x is None or not res.status.usable:
            return v
        v2 = v + res.x
        before = max(self.max_violation(vals), tr.linear_violation(v))
        after = max(self.max_violation(self.violation_terms(v2, 0.0)), tr.linear_violation(v2))
        if after < before:
            log.info("converged plan polished onto its rows (largest violation %.2g -> %.2g)", before, after)
            return v2
        return v

    def _finish(self, status: Status, v: np.ndarray, mu: float, history: list[Iteration], t_start: float,
                message: str = "", build_t: float = 0.0, qp_t: float = 0.0, qp_iters: int = 0) -> SqpResult:
        vals = self.violation_terms(v, 0.0)  # the rows near active: the polish's and the report's (usually cached)
        if status is Status.CONVERGED and max(self.max_violation(vals), self.tr.linear_violation(v)) > self.polish_above * self.feasibility_tolerance:
            v = self.polish(v, vals)
            vals = self.violation_terms(v, 0.0)
        tol = self.feasibility_tolerance
        worst: list[tuple[float, str]] = []
        for term, (ids, c) in zip(self.tr.terms, vals):
            bad = np.flatnonzero(c > tol)
            # one line per contiguous run of violated rows: report its worst row
            if len(bad):
                runs = np.split(bad, np.flatnonzero(np.diff(ids[bad]) > 1) + 1)
                for run in runs:
                    i = run[np.argmax(c[run])]
                    worst.append((float(c[i]), term.describe(v, int(ids[i]), float(c[i]))))
        worst.sort(key=lambda w: -w[0])
        viol = max([w[0] for w in worst] + [0.0, self.tr.linear_violation(v)])
        if status is Status.CONVERGED and viol > tol:
            status = Status.INFEASIBLE
        return SqpResult(status, v, self.tr.cost(v), viol, history, [w[1] for w in worst], getattr(self.backend, "label", self.backend.name),
                         time.perf_counter() - t_start, build_t, qp_t, qp_iters, self.backend.setups,
                         message or status.message)
