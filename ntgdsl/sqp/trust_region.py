r"""Trust-region sequential convex programming (SQP with an l1 penalty) on a :class:`~ntgdsl.sqp.problem.Problem`.

At iterate v, with the penalty weight mu and trust radius Delta, one QP in the step and slacks
(:mod:`ntgdsl.sqp.qp_model`). Linear rows are exact and hard: the first step puts the start on them (a start
they are out of reach of is projected onto them first) and every step keeps them. Slacks make every
nonlinear row feasible.

A block's model may depend on the trust region (:class:`~ntgdsl.sqp.problem.StepBox`): the
separation rows carry a *timing allowance* (how far another robot may move when the two samples'
clocks drift apart; 1 = its whole speed bound, a convex inner approximation for any step; 0 = the
exact first-order model). It starts at 1, falls by 4x after every good step (to 0 below 1/64; no lower
than 1/64 once a step was rejected for a poor model) and rises to at least 1/16 after such a step, so large
early steps cannot collide robots whose crossing times they moved, and the end game converges like SQP.

When a step would be rejected, a second-order correction re-solves the same QP with the constraint values taken
at the trial point (Nocedal & Wright, sec. 18.3), which keeps steps on curved constraints (velocity continuity,
turn rate) instead of shrinking the trust region; a step still rejected is tried at half its length (one merit
evaluation, as a line search would), then corrected again from the last correction, before the radius shrinks.
Ctrl-C raises :class:`~ntgdsl.errors.Interrupted` (last iterate).

Step acceptance by the ratio of actual to predicted decrease of the merit ``phi(v) = J(v) + mu * sum max(0,
c_i(v))`` (all rows, not only screened ones); trust radius and penalty updates follow TrajOpt (Schulman et al.
2014) and SCvx (Mao et al. 2018). The loop's state is an :class:`~ntgdsl.sqp.iterate.Iterate`; the merit is
:mod:`ntgdsl.sqp.merit`; the projections, the final polish and the second-order correction are
:mod:`ntgdsl.sqp.projection`. Every QP, those included, is solved by the backend the SQP was given (or a fresh
one of its kind at a tighter tolerance).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import numpy as np

from ntgdsl.errors import BackendError, Interrupted
from ntgdsl.sqp.backends.base import QPBackend
from ntgdsl.sqp.iterate import Iterate, Trial
from ntgdsl.sqp.merit import Merit, Values
from ntgdsl.sqp.problem import Problem, SqpSettings
from ntgdsl.sqp.projection import NO_BACKEND, LinearInfeasible, Projection
from ntgdsl.sqp.qp import QP, QPResult, QPStatus
from ntgdsl.sqp.qp_model import QPModel, Rows
from ntgdsl.sqp.result import Iteration, SqpResult, Status

log = logging.getLogger(__name__)


class Sqp:
    """The trust-region SQP for one problem and one QP backend.

    Parameters
    ----------
    problem
        The NLP (:class:`~ntgdsl.sqp.problem.Problem`), e.g. a mission's transcription.
    backend
        The QP backend of every QP of the solve (None: the SQP can build QPs, not solve them).
    settings
        Tolerances, limits and lengths (default: the problem's :attr:`~ntgdsl.sqp.problem.Problem.sqp_settings`).
    """

    mu_max = 1e5
    """Largest penalty weight, as a multiple of the initial one."""
    eta_accept, eta_good = 0.1, 0.75
    """Ratios of actual to predicted decrease above which a step is accepted, and counts as good."""
    polish_above = 1e-3
    """A converged plan whose largest violation exceeds this fraction of the feasibility tolerance (1e-7 m
    at the default) gets one exact polish step (:meth:`ntgdsl.sqp.projection.Projection.polish`)."""
    radius_cap = 64.0
    """Largest trust radius, as a multiple of the initial one: it binds only where good steps keep using their whole
    box, far from the optimum (the paper mission drawn 100 times larger, same weights: 22 SQP iterations at 4, 11 at
    64; no scale-benchmark instance reached either)."""
    soc_passes = 5
    """Second-order corrections tried on a step that would be rejected, each from the last (:meth:`_corrected`), the
    half step (:attr:`backtrack`) after the first: one leaves the error of a bilinear row (a unicycle's turn rate) at
    the step it corrected, not at its own; repeated, they converge onto the curved rows (pond patrols of three
    unicycles: 68, 54, 55 -> 14 SQP iterations, the same optima)."""
    backtrack = 0.5
    """The fraction of a step that would be rejected tried before the radius shrinks (:meth:`_backtrack`)."""
    stall_steps = 3
    """Accepted steps over which the stall test measures progress."""
    timing_floor = 1.0 / 64.0
    """The least timing allowance once a step was rejected for a poor model: at 0 the radius doubled into the
    same rejection every third step (32 crossing robots: worst 80 -> 56 iterations)."""
    negligible = 1e-3
    """A QP at a feasible iterate whose step would decrease the merit by less than this fraction of the stopping
    test's (``tolerance``, relative) ends the SQP there, the step not taken and its merit not evaluated.
    The stopping test's own steps are kept: they can still move a plan by 0.1 m in a flat valley (the shared
    tower's last step)."""

    def __init__(self, problem: Problem, backend: QPBackend | None = None, settings: SqpSettings | None = None) -> None:
        self.problem = problem
        self.backend = backend
        self.settings = s = settings if settings is not None else problem.sqp_settings
        self.model = QPModel(problem)
        self.merit_of = Merit(problem)
        self.blocks = self.merit_of.blocks
        self.projection = Projection(problem, self.model, self.merit_of, backend, s.qp_tolerance)
        self.timing = 1.0
        """The separation's timing allowance (see the module docstring)."""
        self.trust_radius = s.trust_radius
        """The trust radius the SQP starts from, and the scale of its cap (:attr:`radius_cap`) and floor."""
        self.first_radius: float | None = None
        """Trust radius of the first QP when it should differ from :attr:`trust_radius` (a warm start known
        to be close to the solution: :func:`ntgdsl.replanning.replan.replan` with nothing changed); None: the same."""
        self.first_radius_feasible: float | None = None
        """Trust radius of the first QP when the start holds every row to :attr:`feasibility_tolerance` (a warm start
        that is the old optimum re-parameterized exactly: the step left is rounding); None: :attr:`first_radius`."""
        self.stall_tolerance = s.stall_tolerance
        """The stall test: a feasible plan whose merit fell by less than this (relative) over the last
        :attr:`stall_steps` accepted steps, all feasible, has converged. Separation contacts make the end game
        linear (each QP re-linearizes curved contacts a little further; the cost's decrease shrinks by ~8 % per
        step on 32 crossing robots): 3e-4 stops 0.02-0.08 % above where 1e-4 does (random crossings of 16-32
        robots, three seeds), in 20-45 % fewer iterations."""
        self.penalty = s.penalty
        """Initial l1 penalty weight [cost per unit length]."""
        self.feasibility_tolerance = s.feasibility_tolerance
        """Largest violation accepted as feasible."""
        self._it: Iterate | None = None

    @property
    def iterate(self) -> np.ndarray | None:
        """The variables after the last iteration of :meth:`solve` (None before its first one): a live view draws
        their paths."""
        it = self._it
        return None if it is None or not it.history else it.v

    @property
    def bound_rows(self) -> np.ndarray:
        """Mask of the linear rows (``A``) with a single nonzero that the QP holds as variable bounds."""
        return self.model.bound_rows

    def build_qp(
        self, v: np.ndarray, penalty: float | None = None, trust_radius: float | None = None
    ) -> tuple[QP, list[str]]:
        """The QP of one iteration at v, and the kind of each of its rows (no solver involved)."""
        mu = self.penalty if penalty is None else penalty
        radius = self.trust_radius if trust_radius is None else trust_radius
        rows = self.model.rows(v, self.merit_of.values(v), radius, self.timing)
        qp, _, _ = self.model.assemble(v, mu, radius, rows)
        return qp, self.model.kinds(rows)

    # --------------------------------------------------------------- evaluation

    def merit(self, v: np.ndarray, mu: float, radius: float | None = None) -> tuple[float, float, float, Values]:
        """(merit, cost, l1 violation, per-block values) at v (:class:`ntgdsl.sqp.merit.Merit`)."""
        return self.merit_of(v, mu, radius)

    def max_violation(self, vals: Values) -> float:
        """Largest single-row violation."""
        return Merit.max_violation(vals)

    def project(self, v0: np.ndarray, backend: QPBackend | None = None) -> np.ndarray:
        """Closest point to v0 on the linear rows (:meth:`ntgdsl.sqp.projection.Projection.project`)."""
        return self.projection.project(v0, backend)

    def solve_qp(self, backend: QPBackend, qp: QP, x0: np.ndarray | None) -> tuple[QPResult, np.ndarray | None]:
        """Solve ``qp`` in scaled variables (:meth:`ntgdsl.sqp.qp_model.QPModel.solve`)."""
        return self.model.solve(backend, qp, x0)

    @property
    def stalled_message(self) -> str:
        """The status message of a plan the stall test called converged."""
        tol, steps = self.stall_tolerance, self.stall_steps
        return f"converged: the cost fell by less than {tol:g} (relative) over the last {steps} steps"

    # --------------------------------------------------------------- main loop
    def solve(self, v0: np.ndarray, on_iteration: Callable[[Iteration], None] | None = None) -> SqpResult:
        """Run the SQP from v0; ``on_iteration`` (if given) receives each :class:`Iteration` as it ends."""
        if self.backend is None:
            raise BackendError(NO_BACKEND)
        it = Iterate(
            np.asarray(v0, dtype=float),
            self.penalty,
            self.mu_max * self.penalty,
            self.first_radius or self.trust_radius,
            on_iteration,
        )
        self._it = it
        self.timing = 1.0
        # no projection of the start onto the linear rows first: the first QP's hard rows put it there, at the
        # best point of its box instead of the nearest one (unicycle_patrol: 27 -> 13 iterations, same optimum;
        # one QP less for a warm start mended around a new zone); only a start whose rows the box cannot reach
        # is projected, as the QP then says (and there a mission whose linear rows contradict each other is told)
        if self.model.bounds_contradict:  # the QP's bounds would hide it: let the projection tell
            failed = self._onto_rows(it)
            if failed:
                return self._finish(it, *failed)
        self._evaluate(it)
        if (
            self.first_radius_feasible is not None
            and it.feasible
            and self.problem.linear_violation(it.v) <= self.feasibility_tolerance
        ):
            it.radius = self.first_radius_feasible
        it.progress = [(it.phi, it.feasible)]
        try:
            for k in range(self.settings.max_iterations):
                limit = self.settings.time_limit
                if limit is not None and time.perf_counter() - it.t_start > limit:
                    it.status, it.message = Status.TIME_LIMIT, f"time limit {limit:g} s reached"
                    break
                ended = self._iteration(it, k)
                if ended is not None:
                    return ended
                if it.done:
                    break
        except KeyboardInterrupt:  # Ctrl-C (or SIGTERM, which the CLI raises as one): hand up what was done
            raise Interrupted(self._finish(it, Status.INTERRUPTED, f"interrupted after {k} SQP iterations")) from None
        return self._finish(it, it.status, it.message)

    def _evaluate(self, it: Iterate) -> None:
        """The merit, cost, violation and values at the iterate's point."""
        it.phi, it.J, it.V, it.vals = self.merit(it.v, it.mu, it.radius)
        it.feasible = self.max_violation(it.vals) <= self.feasibility_tolerance

    def _onto_rows(self, it: Iterate) -> tuple[Status, str] | None:
        """Project the iterate onto the linear rows; None, or the status and message of why that failed."""
        try:
            it.v = self.project(it.v)
        except LinearInfeasible as e:
            return Status.INFEASIBLE, str(e)
        except BackendError as e:
            return Status.BACKEND_ERROR, str(e)
        it.projected = True
        return None

    def _iteration(self, it: Iterate, k: int) -> SqpResult | None:
        """One QP and what follows from it; a result if the solve ends with an error, else None."""
        assert self.backend is not None
        tb = time.perf_counter()
        rows = self.model.rows(it.v, it.vals, it.radius, self.timing, it.last_d)
        qp, _, g = self.model.assemble(it.v, it.mu, it.radius, rows)
        tb = time.perf_counter() - tb
        try:
            res, x_scaled = self.solve_qp(self.backend, qp, it.x_prev)
        except BackendError as e:
            return self._finish(it, Status.BACKEND_ERROR, str(e))
        it.build_t += tb + res.setup_time
        it.qp_t += res.solve_time
        it.qp_iters += res.iterations
        if res.x is None or not res.status.usable:
            return self._qp_failed(it, k, res, qp, tb)
        it.fails = 0
        self._step(it, k, qp, rows, g, res, x_scaled, tb)
        return None

    def _qp_failed(self, it: Iterate, k: int, res: QPResult, qp: QP, tb: float) -> SqpResult | None:
        """An unusable QP: record it, and mend the iterate or the radius (a result after three in a row)."""
        it.fails += 1
        it.record_qp(k, self.max_violation(it.vals), qp.m, res, tb)
        if it.fails >= 3:
            return self._finish(
                it, Status.BACKEND_ERROR, f"QP backend returned '{res.status.value}' three times in a row"
            )
        off_rows = self.problem.linear_violation(it.v) > 0.0
        if off_rows and (res.status is QPStatus.INFEASIBLE or not it.projected):
            # with slacks only the hard linear rows can contradict the box: v misses them (the start, or an
            # inexact earlier QP) by more than a step in the box can mend; put v on them instead (a start
            # whatever the backend said: not every backend tells an infeasible QP as such)
            if not it.projected:
                failed = self._onto_rows(it)
                if failed:
                    return self._finish(it, *failed)
            else:
                it.v = self.projection.restore(it.v)
            self._evaluate(it)
        else:
            it.radius *= 0.5
        return None

    def _step(
        self,
        it: Iterate,
        k: int,
        qp: QP,
        rows: Rows,
        g: np.ndarray,
        res: QPResult,
        x_scaled: np.ndarray | None,
        tb: float,
    ) -> None:
        """The QP's step: stop at a negligible one, else try it, accept or reject it, and test convergence."""
        s, n = self.settings, self.problem.n
        assert res.x is not None
        d, slack = res.x[:n], np.maximum(res.x[n:], 0.0)
        predicted = it.phi - self._model_merit(it, qp, rows, g, d)
        step = float(np.max(np.abs(d) / self.model.scale)) if n else 0.0
        if (
            res.status is not QPStatus.MAX_ITER  # a QP stopped at its iteration limit certifies nothing
            and predicted <= self.negligible * s.tolerance * max(1.0, abs(it.phi))
            and max(self.max_violation(it.vals), self.problem.linear_violation(it.v)) <= self.feasibility_tolerance
        ):
            # the QP finds nothing worth a step at a feasible iterate: v is the solution (the trial's merit
            # would only say so again; a warm re-solve with nothing changed saves one of its two evaluations)
            it.record_qp(k, self.max_violation(it.vals), qp.m, res, tb, (step, predicted, 0.0, 0.0), stopped=True)
            it.status, it.done = Status.CONVERGED, True
            return
        trial = self._trial(it, d, predicted, res, x_scaled)
        # rows violated at the trial but not in this QP: watch them from now on; they call for the QP again only
        # if d breaks their model (else that QP has the same solution: 8 crossing robots, 28 -> 25 iterations)
        trial.new_rows = self.model.grow_sticky(it.v, rows, trial.vals, d)
        # second-order corrections (Nocedal & Wright 18.3): the same QP with the constraint values at the trial point,
        # which pulls the step back onto curved constraints; only for a step that would be rejected (on an acceptable
        # one it cost a QP and saved no iteration). One, then the half step (a merit evaluation), then the others.
        correct = trial.ratio <= self.eta_accept and not trial.new_rows and len(rows.c) > 0 and predicted > 0
        last = trial
        if correct:
            trial, last = self._corrected(it, trial, last, qp, rows, predicted, 1)
        if not self._acceptable(trial) and not it.polishing:
            trial = self._backtrack(it, trial, qp, rows, g)
        if correct and not self._acceptable(trial):
            trial, _ = self._corrected(it, trial, last, qp, rows, predicted, self.soc_passes - 1)
        taken = float(np.max(np.abs(trial.d) / self.model.scale)) if n else 0.0
        accepted = self._take(it, trial, taken)
        outcome = (taken, trial.predicted, trial.actual, trial.ratio)
        it.record_qp(k, self.max_violation(it.vals), qp.m, trial.res, tb, outcome, accepted)
        log.debug(
            "it %2d J=%.6g viol=%.2e mu=%.0e Δ=%.3g step=%.3g pred=%.3e act=%.3e ρ=%.2f %s",
            k,
            it.J,
            self.max_violation(it.vals),
            it.mu,
            it.radius,
            step,
            predicted,
            trial.actual,
            trial.ratio,
            "acc" if accepted else "rej",
        )
        self._converged(it, accepted, trial.new_rows, predicted, step, slack)

    def _model_merit(self, it: Iterate, qp: QP, rows: Rows, g: np.ndarray, d: np.ndarray) -> float:
        """The QP's model of the merit at the step d (:meth:`ntgdsl.sqp.qp_model.QPModel.merit`)."""
        return self.model.merit(qp, rows, g, d, it.J, it.mu * (it.V - self.problem.linear_violation(it.v)))

    def _trial(self, it: Iterate, d: np.ndarray, predicted: float, res: QPResult, x_scaled: np.ndarray | None) -> Trial:
        """The merit at ``v + d`` and its ratio of actual to ``predicted`` decrease."""
        v_try = it.v + d
        phi_t, J_t, V_t, vals_t = self.merit(v_try, it.mu, it.radius)
        actual = it.phi - phi_t
        ratio = actual / predicted if predicted > 0 else (1.0 if actual >= 0 else -1.0)
        return Trial(d, v_try, phi_t, J_t, V_t, vals_t, actual, ratio, predicted, res, x_scaled)

    def _corrected(
        self, it: Iterate, best: Trial, last: Trial, qp: QP, rows: Rows, predicted: float, passes: int
    ) -> tuple[Trial, Trial]:
        """Up to ``passes`` second-order corrections, each with the rows' values at the ``last`` corrected trial:
        (the best trial, ``best`` or a corrected one that does better and meets no unseen row; the last one)."""
        for _ in range(passes):
            if self._acceptable(best):
                break
            soc = self.projection.second_order_step(qp, rows, it.v, last.d, it.x_prev)
            if soc is None:
                break
            d2, res2, x2_scaled = soc
            it.qp_t += res2.solve_time
            it.build_t += res2.setup_time
            it.qp_iters += res2.iterations
            last = self._trial(it, d2, predicted, res2, x2_scaled)
            if last.ratio > best.ratio:
                if self.model.grow_sticky(it.v, rows, last.vals):
                    break
                last.new_rows = best.new_rows
                best = last
        return best, last

    def _acceptable(self, trial: Trial) -> bool:
        """Whether a trial's merit fell, by enough of what its model predicted."""
        return trial.ratio > self.eta_accept and trial.actual >= 0

    def _backtrack(self, it: Iterate, trial: Trial, qp: QP, rows: Rows, g: np.ndarray) -> Trial:
        """Half the step of a trial that would be rejected, if that is acceptable (its rows violated and not in the
        QP watched from now on); else the trial. One merit evaluation instead of another QP: on 32 crossing robots
        the half step was acceptable on most rejections (median 23 -> 17 SQP iterations over ten seeds)."""
        d = self.backtrack * trial.d
        predicted = it.phi - self._model_merit(it, qp, rows, g, d)
        if predicted <= 0:
            return trial
        half = self._trial(it, d, predicted, trial.res, None)
        if not self._acceptable(half):
            return trial
        half.new_rows = self.model.grow_sticky(it.v, rows, half.vals, d) or trial.new_rows
        return half

    def _take(self, it: Iterate, trial: Trial, step: float) -> bool:
        """Accept or reject a trial (``step``: its length in trust-box units); update the timing allowance and
        the radius. Returns whether it was accepted."""
        accepted = self._acceptable(trial)
        # the timing allowance (see the module docstring): a rejection with no unseen rows blames the model
        if it.polishing:
            pass  # the end game keeps the whole allowance: every step lands feasible
        elif accepted and trial.ratio > self.eta_good:
            self.timing = self.timing / 4.0 if self.timing > 1.0 / 64.0 else 0.0
        elif not accepted and not trial.new_rows:
            self.timing = min(1.0, max(4.0 * self.timing, 1.0 / 16.0))
            it.timing_floor = self.timing_floor
        if not it.polishing:
            self.timing = max(self.timing, it.timing_floor)
        if accepted:
            it.v, it.phi, it.J, it.V, it.vals = trial.v, trial.phi, trial.J, trial.V, trial.vals
            it.x_prev, it.last_d = trial.x_scaled, trial.d
            if self.problem.linear_violation(it.v) > self.polish_above * self.feasibility_tolerance:
                # an inexact QP (ADMM) left v off its hard rows: on them again before the next QP, whose
                # box may be too small to mend it (OSQP then called QPs with slacks infeasible)
                it.v = self.projection.restore(it.v)
                it.phi, it.J, it.V, it.vals = self.merit(it.v, it.mu, it.radius)
            if trial.ratio > self.eta_good and step > 0.9 * it.radius:
                it.radius = min(2.0 * it.radius, self.radius_cap * self.trust_radius)
            elif step < 0.25 * it.radius:
                it.radius = max(4.0 * step, 1e-3 * self.trust_radius)  # track the steps actually taken
        elif not trial.new_rows:
            it.radius = (0.25 if trial.ratio < 0 else 0.5) * min(step, it.radius)
        return accepted

    def _converged(
        self, it: Iterate, accepted: bool, new_rows: bool, predicted: float, step: float, slack: np.ndarray
    ) -> None:
        """The tests after a step: the stall test (and its polish), a small step, a vanishing radius."""
        s = self.settings
        it.feasible = self.max_violation(it.vals) <= self.feasibility_tolerance
        small = (
            predicted <= s.tolerance * max(1.0, abs(it.phi)) or step <= s.tolerance * 1e-2 * self.trust_radius / 20.0
        )
        if accepted and self._stalled(it, new_rows):
            return
        if small and not new_rows:
            if it.feasible:
                it.status, it.done = Status.CONVERGED, True
                return
            if float(slack.sum()) > self.feasibility_tolerance and it.mu < it.mu_max:
                it.mu = min(it.mu * 10.0, it.mu_max)
                it.phi, it.J, it.V, it.vals = self.merit(it.v, it.mu, it.radius)
                it.progress = [(it.phi, it.feasible)]  # merits under another penalty do not compare
                return
            if it.mu >= it.mu_max or float(slack.sum()) > self.feasibility_tolerance:
                it.status, it.done = Status.INFEASIBLE, True
                return
        if it.radius < 1e-11 * self.trust_radius:
            it.status, it.done = (Status.CONVERGED if it.feasible else Status.INFEASIBLE), True

    def _stalled(self, it: Iterate, new_rows: bool) -> bool:
        """After an accepted step: the stall test; True if it ended the solve (converged)."""
        it.progress.append((it.phi, it.feasible))
        recent = it.progress[-(self.stall_steps + 1) :]
        stalled = (
            len(recent) > self.stall_steps
            and not new_rows
            and recent[0][0] - recent[-1][0] <= self.stall_tolerance * max(1.0, abs(it.phi))
        )
        if stalled and all(f for _, f in recent[1:]):
            it.status, it.message, it.done = Status.CONVERGED, self.stalled_message, True
            return True
        if stalled and not it.polishing:
            # first-order contact models leave each step a little infeasible (mm): one exact projection
            # onto the rows' linearizations mends that to second order (the cost moves by the same
            # mm; 24-robot swap: 23 -> 21 iterations, same cost); where it does not, polish with the
            # conservative model, whose steps keep every modelled row
            v_p = self.projection.polish(it.v, it.vals)
            if v_p is not it.v:
                phi_p, J_p, V_p, vals_p = self.merit(v_p, it.mu, it.radius)
                if max(
                    self.max_violation(vals_p), self.problem.linear_violation(v_p)
                ) <= self.feasibility_tolerance and phi_p <= it.phi + self.stall_tolerance * max(1.0, abs(it.phi)):
                    it.v, it.phi, it.J, it.V, it.vals = v_p, phi_p, J_p, V_p, vals_p
                    it.status, it.message, it.done = Status.CONVERGED, self.stalled_message, True
                    return True
            it.polishing, self.timing = True, 1.0
            it.progress = [(it.phi, it.feasible)]
        return False

    def _finish(self, it: Iterate, status: Status, message: str = "") -> SqpResult:
        """The result at the iterate: polished if converged but not exactly on its rows, its violations named."""
        tol = self.feasibility_tolerance
        v, viol, violations = self.projection.final(it.v, status is Status.CONVERGED, tol, self.polish_above)
        if status is Status.CONVERGED and viol > tol:
            status = Status.INFEASIBLE
        backend = self.backend
        assert backend is not None
        return SqpResult(
            status,
            v,
            self.problem.cost(v),
            viol,
            it.history,
            violations,
            backend.label,
            time.perf_counter() - it.t_start,
            it.build_t,
            it.qp_t,
            it.qp_iters,
            backend.setups,
            message or status.message,
        )


__all__ = ["LinearInfeasible", "Sqp"]
