r"""Distributed planning: one NTG module per robot and a coordinator that makes their plans agree.

The paper's architecture (Lian & Murray 2003, Section 2) splits planning into an upper layer that owns the
activities and their timing and per-robot lower layers that generate trajectories; its last sentence asks how
distributed NTG modules compare with one centralized module. :func:`solve_distributed` is that comparison's
distributed side, on the same mission and the same independent checker.

Each module (:mod:`ntgdsl.distributed.modules`) plans its robot over its own coefficients and durations. The
coordinator owns what couples them, in rounds:

* **Coupled times** (time points that relations between modules name): consensus ADMM. Module g's times
  :math:`y_g = A_g T_g` are pulled towards the coordinator's :math:`z_g - u_g` by :math:`\rho/2 |A_g T_g - z_g +
  u_g|^2`; then :math:`z = \Pi_Z(y + u)`, the projection onto the times the whole temporal network allows (the
  minimal network restricted to the coupled points: for a simple temporal network exactly the set of their
  times that extend to a schedule of every time point), and :math:`u \mathrel{+}= y - z`; :math:`\rho` follows
  the residuals (Boyd et al. 2011, Section 3.4.1). Once the times agree to
  :data:`~ntgdsl.distributed.pinning.PIN_TOLERANCE`, the coordinator pins them: every module re-plans with its coupled
  times
  equal to z, so they agree exactly and the relations hold as the network says. In a crowded team the separation's
  negotiation moves the modules' preferred times every round and consensus chases a moving target; when neither
  residual has reached a new low for :data:`~ntgdsl.distributed.pinning.STALL_ROUNDS` rounds
  (:class:`~ntgdsl.distributed.pinning.PinWatch`),
  the coordinator pins z anyway, which is consistent by construction.
* **Separation** between robots of different modules: each keeps to its side of a plane between the two last
  broadcast plans (:mod:`ntgdsl.transcription.terms.neighbours`), so all modules may re-plan in the same round and the
  joint plan still keeps the separation. The split starts at the midpoint and moves, where a module missed its half,
  towards its neighbour by the miss (a price raised where the shared separation binds): a robot held at its target
  by an action, whom another passes, cannot give way, and the other then takes the whole of it.

The run ends when a pinned round leaves every module converged, the cost moved less than
:data:`ROUND_TOLERANCE` and :func:`ntgdsl.verify.verify` passes the joint plan; or after ``max_rounds`` with a
status that names the coupling still violated: never a silently infeasible joint plan.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable

import numpy as np
import scipy.sparse as sp
from numpy.lib.stride_tricks import sliding_window_view

from ntgdsl.distributed.modules import Module, ModuleOutcome, ModuleTask, build_modules, robot_groups, solve_module
from ntgdsl.distributed.result import Round
from ntgdsl.mission import Mission
from ntgdsl.solution.solution import Solution
from ntgdsl.sqp.backends import make_backend
from ntgdsl.sqp.qp import QP, QPStatus
from ntgdsl.sqp.result import SqpResult, Status
from ntgdsl.temporal.network import Edge, TemporalNetwork, check_temporal
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.terms.neighbours import Planes, split_planes
from ntgdsl.transcription.transcription import Transcription, transcribe
from ntgdsl.verify import Report, verify

log = logging.getLogger(__name__)

AGREEMENT = 1e-7
"""[s] How closely a module must meet pinned times (the checker allows 1e-6 s on a relation)."""
ROUND_TOLERANCE = 1e-3
"""A pinned round whose joint cost moved by less than this (relative) ends the run, if the joint plan verifies."""
GRID = 0.02
"""[s] Step of the grid on which the coordinator compares broadcast plans (the planes' tables)."""
PUSH = 0.25
"""Where two broadcast plans keep less than the separation, each robot's half asks it to move this fraction of the
separation further (:func:`~ntgdsl.transcription.terms.neighbours.split_planes`): crowded robots part over a few
rounds."""
RHO = 10.0
"""Initial ADMM penalty weight, times the mission's ``[cost] time`` [cost/s^2] (a duration's own curvature is 2x
that)."""
YIELD_WINDOW = 0.24
"""[s] A module that misses its half of the separation from a neighbour at time t by e gets e more room from the
next round on, over t +- this (a multiple of :data:`GRID`); the neighbour keeps that much further off
(:meth:`Coordinator.planes`)."""


Runner = Callable[[Callable[[ModuleTask], ModuleOutcome], list[ModuleTask]], Iterable[ModuleOutcome]]
"""How a round's modules run: ``runner(solve_module, tasks)`` -> outcomes in order (default: one after another)."""


def _fit(table: np.ndarray, K: int) -> np.ndarray:
    """A grid table cut or padded with zeros to K samples (the grid follows the joint plan's horizon)."""
    return table[:K] if len(table) >= K else np.r_[table, np.zeros(K - len(table))]


class Coordinator:
    """The coordinator's state: modules, coupled time points, ADMM variables, the whole mission's transcription."""

    def __init__(self, mission: Mission, backend: str, run: Runner) -> None:
        self.mission = mission
        self.backend = backend
        self.run = run
        self.network: TemporalNetwork = check_temporal(mission)
        self.tr: Transcription = transcribe(mission, self.network)
        self.tr_tol = mission.solver_scales.feasibility_tolerance
        tl = self.network.timeline
        self.owner = np.full(tl.n_nodes, -1)
        for s in tl.segments:
            self.owner[s.end_node] = s.robot_index
        groups = {}
        for gi, group in enumerate(robot_groups(mission)):
            for name in group:
                groups[name] = gi
        self.group_of_robot = np.array([groups[r.name] for r in mission.robots])
        gnode = np.where(self.owner >= 0, self.group_of_robot[np.maximum(self.owner, 0)], -1)
        self.cross: list[Edge] = [
            e for e in self.network.edges if gnode[e.u] >= 0 and gnode[e.v] >= 0 and gnode[e.u] != gnode[e.v]
        ]
        self.coupled = np.array(sorted({e.u for e in self.cross} | {e.v for e in self.cross}), dtype=int)
        self.modules: list[Module] = build_modules(mission, self.network, self.coupled)
        # per module, where its coupled time points are in ``coupled`` (sorted)
        self.slots = [np.searchsorted(self.coupled, m.nodes) for m in self.modules]
        self.z = np.zeros(len(self.coupled))
        self.u = np.zeros(len(self.coupled))
        self.cut_lo = np.full(len(self.coupled), -np.inf)
        self.cut_hi = np.full(len(self.coupled), np.inf)
        self.rho0 = self.rho = RHO * max(mission.cost.time, 1e-6)
        self.references: list[np.ndarray | None] = [None] * len(self.modules)
        self.histories: list[list] = [[] for _ in self.modules]
        self._proj = self._projection()
        self._favour: dict[tuple[int, int], np.ndarray] = {}
        """Per pair of robots a < b of different modules, how far [m] their split moves towards b on the grid (a gets
        the room; negative: b does), from the misses of the rounds so far."""
        self._index = {r.name: i for i, r in enumerate(mission.robots)}

    # ------------------------------------------------------------------ coupled times
    def _projection(self) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray, np.ndarray]:
        """Rows ``z_v - z_u <= D[u, v]`` and bounds ``-D[v, 0] <= z_v <= D[0, v]`` of the coupled points."""
        D = self.network.distance
        c = self.coupled
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []
        ub: list[float] = []
        for i, a in enumerate(c):
            for j, b in enumerate(c):
                if i != j and math.isfinite(D[a, b]):
                    r = len(ub)
                    rows += [r, r]
                    cols += [j, i]
                    vals += [1.0, -1.0]
                    ub.append(D[a, b])
        A = sp.csc_matrix((vals, (rows, cols)), shape=(len(ub), len(c)))
        return A, np.array(ub), -D[c, 0], D[0, c]

    def project(self, w: np.ndarray) -> np.ndarray | None:
        """The times the temporal network (and the limits modules have shown, :meth:`cut`) allow nearest to ``w``
        [s] (a small QP), or None: none."""
        if not len(w):
            return w
        A, ub, lo, hi = self._proj
        lo, hi = np.maximum(lo, self.cut_lo), np.minimum(hi, self.cut_hi)
        if np.any(lo > hi):
            return None
        n = len(w)
        qp = QP(
            sp.identity(n, format="csc"),
            -np.asarray(w, float),
            A,
            np.full(len(ub), -np.inf),
            ub,
            np.where(np.isfinite(lo), lo, -np.inf),
            np.where(np.isfinite(hi), hi, np.inf),
        )
        res = make_backend("piqp", 1e-10).solve(qp)
        if res.status is not QPStatus.SOLVED or res.x is None:
            return None
        return np.asarray(res.x, dtype=float)

    def cut(self, outcomes: list[ModuleOutcome]) -> list[ModuleOutcome] | None:
        """After a pinned round that some module could not meet: the next pin's times and the plans to start from.

        A module whose SQP failed gets its coupled times fixed at those of its last converged plan (which it is
        known to meet) and starts from that plan again; a module that converged short of a pinned time gets that
        time bounded by the one it reached (it could not go further). The next pin is the nearest consistent
        times within those bounds. None (the bounds dropped): there are none.
        """
        y = self._times(outcomes)
        out = list(outcomes)
        for g, (m, o) in enumerate(zip(self.modules, outcomes, strict=True)):
            idx = self.slots[g]
            if o.status is not Status.CONVERGED:
                out[g] = self.good[g]
                T = self.good[g].v[-m.network.timeline.n_segments :]
                self.cut_lo[idx] = self.cut_hi[idx] = m.A @ T
                continue
            for i in idx:
                if y[i] > self.z[i] + AGREEMENT:
                    self.cut_lo[i] = y[i]
                elif y[i] < self.z[i] - AGREEMENT:
                    self.cut_hi[i] = y[i]
        z = self.project(self.z)
        if z is None:
            self.cut_lo[:] = -np.inf
            self.cut_hi[:] = np.inf
            return None
        self.z = z
        return out

    def _times(self, outcomes: list[ModuleOutcome]) -> np.ndarray:
        """The coupled times of the modules' plans, in the coordinator's order [s]."""
        y = np.zeros(len(self.coupled))
        for idx, m, o in zip(self.slots, self.modules, outcomes, strict=True):
            y[idx] = m.A @ o.v[-m.network.timeline.n_segments :]
        return y

    # ------------------------------------------------------------------ rounds
    def round0(self) -> list[ModuleOutcome]:
        """The coordinator's first broadcast: the whole mission's initial guess (routes kept to the right where
        robots cross, durations that meet the temporal network), cut into the modules' parts."""
        v = initial_guess(self.tr)
        T0 = self.tr.layout.T_slice.start
        out = []
        self.good = []
        for m in self.modules:
            n = m.network.timeline.n_segments
            ref = self.tr.reference_durations[m.columns[-n:] - T0]
            out.append(ModuleOutcome(v[m.columns].copy(), Status.CONVERGED, 0, 0.0, 0.0, ref, [], "initial guess"))
            self.good.append(out[-1])
        self.references = [o.reference for o in out]
        y = self._times(out)
        z = self.project(y)
        assert z is not None, "the initial guess's times extend to no schedule"
        self.z = z
        self.u = np.zeros(len(y))
        self.disagreement = float(np.max(np.abs(y - self.z), initial=0.0))
        self.drift = math.inf
        return out

    def step(
        self, prev: list[ModuleOutcome], planes: dict[int, dict[int, list[Planes]]], pinned: bool, free: bool = False
    ) -> list[ModuleOutcome]:
        """One round: every module re-plans against the proposal and its halves of the separation (in parallel
        with ``runner``); then the ADMM updates.

        ``free``: coupled times are left to the modules (the first round: the initial guess's are no proposal worth
        holding them to); the coordinator's first proposal is then the nearest consistent times.
        """
        horizon = self._horizon
        tasks = []
        for i, m in enumerate(self.modules):
            w = None if free else (self.z if pinned else self.z - self.u)[self.slots[i]]
            tasks.append(
                ModuleTask(
                    m,
                    prev[i].v,
                    self.references[i],
                    w,
                    None if pinned else self.rho,
                    planes.get(i, {}),
                    horizon,
                    self.backend,
                )
            )
        out = list(self.run(solve_module, tasks))
        self._keep(out)
        self._yield(out)
        y = self._times(out)
        if free:
            z = self.project(y)
            assert z is not None, "consistent times exist (the network is)"
            self.z = z
            self.u = np.zeros(len(y))
        if pinned or free:
            self.disagreement = float(np.max(np.abs(y - self.z), initial=0.0))
            return out
        z_old = self.z
        z = self.project(y + self.u)
        self.z = z_old if z is None else z
        self.u = self.u + y - self.z
        r = float(np.max(np.abs(y - self.z), initial=0.0))
        self.drift = float(np.max(np.abs(self.z - z_old), initial=0.0))
        self.disagreement = r
        # residual balancing (Boyd et al. 2011, Section 3.4.1; the scaled dual u = lambda / rho rescales with rho),
        # within a factor 100 of the first weight either way: coupled times that agree only because their
        # relation is slack would otherwise drive it to nothing before the relation binds
        if r > 10.0 * self.drift and self.rho < 100.0 * self.rho0:
            self.rho *= 2.0
            self.u /= 2.0
        elif self.drift > 10.0 * r and self.rho > 0.01 * self.rho0:
            self.rho /= 2.0
            self.u *= 2.0
        return out

    def _keep(self, out: list[ModuleOutcome]) -> None:
        for g, o in enumerate(out):
            self.histories[g].extend(o.history)
            if o.status is Status.CONVERGED:
                self.good[g] = o

    def record(self, outcomes: list[ModuleOutcome], k: int, pinned: bool) -> Round:
        """The round's figures (and the broadcast positions the next round's planes come from)."""
        v = self.joint(outcomes)
        self._grid(v)
        t = time.perf_counter()
        rd = Round(
            k,
            self.disagreement,
            self._shortfall,
            self.tr.cost(v),
            sum(o.iterations for o in outcomes),
            (2 if k else 1) * len(self.modules),
            pinned,
            self.rho if not pinned else 0.0,
            sum(o.status is Status.CONVERGED for o in outcomes),
            t - getattr(self, "_t_round", t),
        )
        self._t_round = t
        log.debug(
            "round %d: disagreement %.3g s, separation shortfall %.3g m, cost %.6g, %d iterations",
            k,
            rd.disagreement,
            rd.separation,
            rd.cost,
            rd.iterations,
        )
        return rd

    def joint(self, outcomes: list[ModuleOutcome]) -> np.ndarray:
        """The whole mission's NLP variables from the modules' plans."""
        v = np.zeros(self.tr.layout.n)
        for m, o in zip(self.modules, outcomes, strict=True):
            v[m.columns] = o.v
        return v

    # ------------------------------------------------------------------ separation between modules
    def _grid(self, v: np.ndarray) -> None:
        """Positions and velocities of every robot on the coordinator's grid, and the worst separation shortfall
        between robots of different modules there."""
        tr = self.tr
        T = v[tr.layout.T_slice]
        H = float(max(b[-1] for b in tr.timeline.boundaries(T)))
        self._horizon = H
        times = np.arange(0.0, H + GRID, GRID)
        info = tr.positions_all(v, times)
        self._pos = [i["p"] for i in info]
        self._vel = [i["dp"] / i["T"][i["local"]][:, None] for i in info]
        d = self.mission.mission.separation
        worst = 0.0
        self._pairs = []
        if d > 0:
            reach = d + max(d, 0.25 * self.mission.length_scale)
            R = len(self.mission.robots)
            for a in range(R):
                for b in range(a + 1, R):
                    if self.group_of_robot[a] == self.group_of_robot[b]:
                        continue
                    dist = np.hypot(*(self._pos[a] - self._pos[b]).T)
                    worst = max(worst, d - float(dist.min()))
                    if dist.min() <= reach:
                        self._pairs.append((a, b))
        self._shortfall = max(worst, 0.0)

    def planes(self, outcomes: list[ModuleOutcome]) -> dict[int, dict[int, list[Planes]]]:
        """Per module and local robot, its halves of the separation from robots of other modules (from the last
        broadcast plans).

        The split between two robots is their plans' midpoint, moved towards the one that has given way less: a
        module whose plan missed its half by e at time t (it could not move there: an action at its target, a pinned
        time) gets e more room over t +- :data:`YIELD_WINDOW` from then on, taken from the neighbour's half (a
        price on the shared separation, raised where it binds)."""
        out: dict[int, dict[int, list[Planes]]] = {}
        d = self.mission.mission.separation
        robots = self.mission.robots
        local = {}
        for gi, m in enumerate(self.modules):
            for li, name in enumerate(m.robots):
                local[name] = (gi, li)
        K = len(self._pos[0]) if self._pos else 0
        for a, b in self._pairs:
            favour = self._favour.get((a, b))
            pa, pb = split_planes(
                self._pos[a],
                self._pos[b],
                self._vel[a],
                self._vel[b],
                d,
                GRID,
                (robots[a].name, robots[b].name),
                (float(self.tr.speed[a]), float(self.tr.speed[b])),
                PUSH * d,
                0.0 if favour is None else _fit(favour, K),
            )
            for r, half in ((a, pa), (b, pb)):
                gi, li = local[robots[r].name]
                out.setdefault(gi, {}).setdefault(li, []).append(half)
        return out

    def _yield(self, outcomes: list[ModuleOutcome]) -> None:
        """After a round: move the splits towards the neighbours of the robots whose plans missed their halves (see
        :meth:`planes`)."""
        d = self.mission.mission.separation
        K = len(self._pos[0]) if self._pos else 0
        w = int(round(YIELD_WINDOW / GRID))
        for m, o in zip(self.modules, outcomes, strict=True):
            for li, neighbour, t, e in o.misses:
                r, q = self._index[m.robots[li]], self._index[neighbour]
                need = np.zeros(K)
                np.maximum.at(need, np.clip(np.rint(t / GRID).astype(int), 0, K - 1), e)
                need = sliding_window_view(np.pad(need, w), 2 * w + 1).max(axis=1)  # over t +- the window
                key = (min(r, q), max(r, q))
                f = _fit(self._favour.get(key, np.zeros(K)), K) + (need if r < q else -need)
                self._favour[key] = np.clip(f, -d, d)

    # ------------------------------------------------------------------ the end
    def verify(self, outcomes: list[ModuleOutcome]) -> Report:
        """The independent checker on the joint plan."""

        v = self.joint(outcomes)
        return verify(Solution(self.mission, self.tr, self.result(v, Status.CONVERGED, ""), 0.0))

    def unmet(self, outcomes: list[ModuleOutcome], rounds: int) -> str:
        """Why the modules did not agree: the coupling violated most (relation, separation, a module's own plan)."""
        v = self.joint(outcomes)
        t = self.network.timeline.node_times(v[self.tr.layout.T_slice])
        parts = []
        if self.cross:
            e = max(self.cross, key=lambda e: t[e.v] - t[e.u] - e.w)
            excess = t[e.v] - t[e.u] - e.w
            if excess > 1e-6:
                parts.append(f"'{e.label}' is off by {excess:.3g} s")
        if self._shortfall > self.tr_tol:
            parts.append(f"robots of different modules come {self._shortfall:.3g} m closer than the separation")
        parts += [
            f"{m.name}: {o.message}"
            for m, o in zip(self.modules, outcomes, strict=True)
            if o.status is not Status.CONVERGED
        ]
        if not parts:
            parts.append("the joint plan does not verify")
        return f"distributed: no agreement after {rounds} rounds: " + "; ".join(parts)

    def result(
        self,
        v: np.ndarray,
        status: Status,
        message: str,
        outcomes: list[ModuleOutcome] | None = None,
        rounds: list[Round] | None = None,
    ) -> SqpResult:
        """The joint plan ``v`` as one result: the modules' iterations, the worst violation and their messages."""
        history = [it for r in (self.histories if outcomes is not None else []) for it in r]
        violation = max([o.violation for o in outcomes or []] + [rounds[-1].separation if rounds else 0.0, 0.0])
        # the modules' QP times and iterations, summed (on several processes they overlap: their sum exceeds the
        # wall time)
        return SqpResult(
            status,
            v,
            self.tr.cost(v),
            violation,
            history,
            [o.message for o in outcomes or [] if o.status is not Status.CONVERGED],
            self.backend,
            0.0,
            sum(it.build_time for it in history),
            sum(it.qp_time for it in history),
            sum(it.qp_iterations for it in history),
            message=message,
            extras={"mode": "distributed", "rounds": len(rounds or []) - 1},
        )
