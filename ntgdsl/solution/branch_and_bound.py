r"""The best choice of one basic relation per disjunctive statement, by branch and bound.

A mission whose ``[[relations]]`` include lists (``relation = ["before", "after"]``) is a family of
ordinary missions, one per *choice* of one listed relation per such statement; each is a temporal
network the usual pipeline plans (:func:`ntgdsl.solve.solve`). The search is depth first over the
statements; a node decides some of them.

* **Rejection without SQP.** A node is dropped when path consistency (:mod:`ntgdsl.temporal.allen_network`) with
  its decisions empties a set, when its timing network has a negative cycle (:func:`check_temporal`), or
  when a load-time check shows the decided relations impossible (two robots at one instant in a target
  too small for the separation, :mod:`ntgdsl.mission.static_checks`). Sets that path consistency narrows to one
  relation are decided without branching.
* **Bound.** A node's lower bound is the cost of its *convex relaxation*: the mission with the undecided
  statements left out and every nonconvex constraint too (separation, communication range, keep-out
  zones, formation distances; every robot a single integrator with ``|u_x|, |u_y| <= max_speed``, which
  its own speed bound implies). That problem has a convex cost and linear rows, so the SQP's optimum is
  its global optimum, and no plan of any choice below the node, local optimum or not, costs less. (The
  relaxation *with* the nonconvex rows kept is no bound: its local optimum often settles one order of
  two robots at a shared target by itself, and may cost more than the other order's plan.) For a convex
  mission the relaxation is the mission itself, and a leaf's relaxation is its plan.
* **Incumbent.** A leaf (every statement decided) is planned by the ordinary pipeline from its own
  initial guess, so a choice's plan does not depend on the path the search took to it; the cheapest
  converged leaf is the incumbent. A node whose bound is within :data:`BOUND_GAP` of it is pruned.
* **Order.** The statement to branch on is the one the relaxation's plan violates most; its relations
  are tried in increasing order of their violation in that plan (the order the relaxed plan already has
  comes first). When the plan satisfies every undecided statement, the choice it shows is solved at
  once (a leaf): for a convex mission that closes the node.
* **Warm starts.** A node's relaxation starts from its parent's relaxed plan (same variables).
* **Caps.** ``[solver] max_branches`` problems handed to the SQP, and ``[solver] time_limit`` for the whole
  search (each SQP gets what is left). The result says whether the search ran to the end (:attr:`Search.proven`).

"Optimal among the choices" is therefore: no choice's plan, as the SQP finds it (a local optimum), costs
less than the one returned (within :data:`BOUND_GAP` and the solver's tolerances).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ntgdsl.errors import NoChoiceSolved, TemporalInconsistency
from ntgdsl.mission import Mission, SingleIntegratorRobot
from ntgdsl.mission.static_checks import static_problems
from ntgdsl.solution.solution import Solution, action_schedule
from ntgdsl.sqp.result import Status
from ntgdsl.temporal.allen_network import AllenNetwork, allen_network
from ntgdsl.temporal.choices import Choice, Outcome, Search, SearchNode, StopReason, resolved_mission
from ntgdsl.temporal.network import check_temporal, relation_excess, statement_paths

log = logging.getLogger(__name__)

SolveOne = Callable[..., Solution]
"""``solve_one(mission, backend, on_iteration, v0=...)``: the ordinary pipeline (:func:`ntgdsl.solve.solve`)."""

BOUND_GAP = 1e-6
"""Relative gap: a node whose bound exceeds ``(1 - BOUND_GAP)`` times the incumbent's cost is pruned."""
HOLD_TOLERANCE = 1e-6
"""[s] A relation holds in a plan when its worst endpoint condition is violated by at most this."""


def is_convex(mission: Mission) -> bool:
    """Whether the mission has no nonconvex constraint: single integrators only, no separation, range,
    keep-out zone or formation distance (its own convex relaxation)."""
    return (
        all(r.dynamics == "single_integrator" for r in mission.robots)
        and not mission.zones
        and not mission.mission.separation
        and mission.mission.communication_range is None
        and all(f.offsets is not None or not f.min_distance for f in mission.formations)
    )


def convex_relaxation(mission: Mission) -> Mission:
    """The mission without its nonconvex constraints (see the module docstring); itself when convex."""
    if is_convex(mission):
        return mission

    robots = [
        r
        if r.dynamics == "single_integrator"
        else SingleIntegratorRobot(
            name=r.name,
            start=r.start,
            safety_radius=r.safety_radius,
            activities=r.activities,
            max_input=(r.speed_bound(),) * 2,
        )
        for r in mission.robots
    ]
    header = mission.mission.model_copy(update={"separation": 0.0, "communication_range": None})
    formations = [
        f if f.offsets is not None else f.model_copy(update={"min_distance": None}) for f in mission.formations
    ]
    return mission.model_copy(update={"mission": header, "robots": robots, "zones": [], "formations": formations})


def branch_and_bound(
    mission: Mission, backend: str | None = None, on_iteration: Callable | None = None, *, solve_one: SolveOne
) -> Solution:
    """Plan a mission with disjunctive relations: the best choice of one relation per such statement.

    Parameters
    ----------
    mission
        A validated mission.
    backend
        QP backend name; default: the mission's.
    on_iteration
        Passed to every SQP solve.
    solve_one
        The pipeline for one ordinary mission: ``solve_one(mission, backend, on_iteration, v0=...)``.

    Returns
    -------
    Solution
        The best choice's plan (its ``mission`` is the one given; ``choices`` and ``search`` say what was
        chosen and explored). When no choice converged, the least violated one's.

    Raises
    ------
    TemporalInconsistency
        No choice can hold (path consistency, or every choice's timing network has a negative cycle).
    NoChoiceSolved
        The caps stopped the search before any choice was solved.
    """
    return _BranchAndBound(mission, backend, on_iteration, solve_one).run()


class _BranchAndBound:
    def __init__(
        self, mission: Mission, backend: str | None, on_iteration: Callable | None, solve_one: SolveOne
    ) -> None:
        self.mission, self.backend, self.on_iteration, self.solve_one = mission, backend, on_iteration, solve_one
        self.t0 = time.perf_counter()
        self.convex = is_convex(mission)
        self.margin = mission.mission.temporal_margin
        self.nodes: dict[int, SearchNode] = {}
        self.next_index = 0
        self.solved = 0
        self.exact = True
        self.stopped: StopReason | None = None
        self.incumbent: Solution | None = None
        self.incumbent_choice: dict[int, str] = {}
        self.leaves: dict[frozenset, tuple[int, Solution]] = {}
        self.rejections: list[str] = []
        self.algebra: AllenNetwork

    # ------------------------------------------------------------------ the search

    def run(self) -> Solution:
        """Search, then return the best plan (see :func:`branch_and_bound`)."""
        self.algebra = allen_network(self.mission, check_temporal(self.mission))
        domains = {s.index: s.tightened for s in self.algebra.disjunctive}
        decided = {k: d[0] for k, d in domains.items() if len(d) == 1}
        check_temporal(resolved_mission(self.mission, decided))  # raises when no choice can hold
        log.info(
            "branch and bound of %s: %d disjunctive statements, %d decided by path consistency, %s",
            self.mission.name,
            len(domains),
            len(decided),
            "convex" if self.convex else "nonconvex: convex relaxations bound",
        )
        self._visit(decided, domains, None, None)
        search = Search([self.nodes[i] for i in sorted(self.nodes)], self.stopped, self.solved, self.convex, self.exact)
        best, choice = self.incumbent, self.incumbent_choice
        if best is None:
            failed = [(i, sol) for i, sol in self.leaves.values()]
            if not failed:
                if self.stopped:
                    raise NoChoiceSolved(
                        f"{self.mission.source}: the branch and bound stopped at [solver] "
                        f"{self._cap_text()} before it solved any choice; raise it"
                    )
                labels = list(dict.fromkeys(self.rejections))
                raise TemporalInconsistency(self.mission.source, labels, statement_paths(self.mission, labels))
            i, best = min(failed, key=lambda x: x[1].result.violation)
            choice = dict(self.nodes[i].decided)
        choices = tuple(
            Choice(k, rel.first, rel.second, choice[k], rel.alternatives)
            for k, rel in enumerate(self.mission.relations)
            if rel.disjunctive
        )
        elapsed = time.perf_counter() - self.t0
        log.info(
            "branch and bound of %s: %d nodes (%d SQP solves), %s; chose %s; %s, cost %.6g, %.3f s",
            self.mission.name,
            len(search.nodes),
            search.solves,
            "proven" if search.proven else f"stopped by {self.stopped}",
            ", ".join(f"{c.first} {c.relation} {c.second}" for c in choices),
            best.status.value,
            best.cost,
            elapsed,
        )
        return dataclasses.replace(best, mission=self.mission, choices=choices, search=search, solve_time=elapsed)

    def _visit(
        self,
        decided: dict[int, str],
        domains: dict[int, tuple[str, ...]],
        parent: int | None,
        v_parent: np.ndarray | None,
    ) -> None:
        """Solve a consistent node's relaxation, then prune it, solve it as a leaf, or branch."""
        if self._solved_already(decided, domains, parent) or not self._budget():
            return
        t = time.perf_counter()
        index = self._reserve()
        relaxed = self._solve(convex_relaxation(resolved_mission(self.mission, decided)), v_parent)
        if relaxed.transcription.terms:  # not expected: convex_relaxation leaves no nonlinear row
            log.warning("the relaxation of %s keeps nonlinear rows; its bounds are not exact", self.mission.name)
            self.exact = False
        bound = relaxed.cost if relaxed.converged else None
        iters = relaxed.iterations
        node: dict[str, Any] = dict(
            index=index,
            parent=parent,
            depth=len(decided),
            decided=tuple(sorted(decided.items())),
            bound=bound,
            iterations=iters,
        )
        if self._closed(relaxed, bound, node, t):
            return
        undecided = [k for k in domains if k not in decided]
        if not undecided:
            self._leaf(index, decided, relaxed, node, t)
            return
        pick, order, holding = self._branching(relaxed, undecided, domains)
        detail = f"branch on {self.mission.relations[pick].statement}"
        if holding is not None:  # the relaxed plan shows a choice: solve it now
            leaf = self._jump(index, decided, holding, relaxed)
            if leaf is not None and self._prunes(bound):
                detail = f"its plan satisfies every undecided statement: that choice (node {leaf}) closes it"
        self._record(
            SearchNode(
                **node,
                outcome=Outcome.RELAXED if bound is not None else Outcome.FAILED,
                time=time.perf_counter() - t,
                detail=detail if bound is not None else f"relaxation {relaxed.status.value}: {detail}",
            )
        )
        for r in order:
            if self._prunes(bound) or not self._budget():
                return
            child = self._extend(decided, {pick: r}, index)
            if child is not None:
                self._visit(*child, index, relaxed.v if relaxed.converged else v_parent)

    def _solved_already(self, decided: dict[int, str], domains: dict[int, tuple[str, ...]], parent: int | None) -> bool:
        """Record a node whose every statement is decided as a choice solved already (by a jump), if it is one."""
        key = frozenset(decided.items())
        if key not in self.leaves or not all(k in decided for k in domains):
            return False
        first, sol = self.leaves[key]
        self._record(
            SearchNode(
                self._reserve(),
                parent,
                len(decided),
                tuple(sorted(decided.items())),
                Outcome.LEAF if sol.converged else Outcome.FAILED,
                self.nodes[first].bound,
                self.nodes[first].cost,
                detail=f"the choice of node {first}",
            )
        )
        return True

    def _closed(self, relaxed: Solution, bound: float | None, node: dict[str, Any], t: float) -> bool:
        """Record a node whose relaxation is impossible, or whose bound the incumbent prunes, as closed."""
        if relaxed.status is Status.INFEASIBLE and not relaxed.transcription.terms:
            outcome, detail = Outcome.IMPOSSIBLE, f"its relaxation has no feasible point: {relaxed.result.message}"
        elif self._prunes(bound) and self.incumbent is not None and bound is not None:
            outcome, detail = Outcome.PRUNED, f"bound {bound:.6g} >= best {self.incumbent.cost:.6g}"
        else:
            return False
        self._record(SearchNode(**node, outcome=outcome, time=time.perf_counter() - t, detail=detail))
        return True

    def _leaf(self, index: int, decided: dict[int, str], relaxed: Solution, node: dict, t: float) -> None:
        """Every statement decided: the choice's own plan (its relaxation's, for a convex mission)."""
        key = frozenset(decided.items())
        if self.convex:
            sol, detail = relaxed, relaxed.result.message
        elif not self._budget():
            self._record(
                SearchNode(
                    **node,
                    outcome=Outcome.RELAXED,
                    time=time.perf_counter() - t,
                    detail=f"stopped ({self.stopped}) before its plan",
                )
            )
            return
        else:
            sol = self._solve(resolved_mission(self.mission, decided), None)
            node["iterations"] += sol.iterations
            detail = sol.result.message
        self.leaves[key] = (index, sol)
        better = sol.converged and (self.incumbent is None or sol.cost < self.incumbent.cost)
        if better:
            self.incumbent, self.incumbent_choice = sol, dict(decided)
        self._record(
            SearchNode(
                **node,
                outcome=Outcome.LEAF if sol.converged else Outcome.FAILED,
                cost=sol.cost if sol.converged else None,
                time=time.perf_counter() - t,
                detail=detail,
                incumbent=better,
            )
        )

    def _jump(self, parent: int, decided: dict[int, str], holding: dict[int, str], relaxed: Solution) -> int | None:
        """Solve the choice a relaxed plan already satisfies, as a child leaf (warm from that plan); its index."""
        child = self._extend(decided, holding, parent)
        if child is None or not self._budget():
            return None
        leaf_decided, _ = child
        if frozenset(leaf_decided.items()) in self.leaves:
            return self.leaves[frozenset(leaf_decided.items())][0]
        t = time.perf_counter()
        index = self._reserve()
        if self.convex:
            sol = self._solve(resolved_mission(self.mission, leaf_decided), relaxed.v)
            bound = sol.cost if sol.converged else None
        else:
            sol, bound = None, relaxed.cost  # a relaxation of the leaf too: the leaf's own is no lower
        node: dict[str, Any] = dict(
            index=index,
            parent=parent,
            depth=len(leaf_decided),
            decided=tuple(sorted(leaf_decided.items())),
            bound=bound,
            iterations=sol.iterations if sol is not None else 0,
        )
        self._leaf(index, leaf_decided, sol if sol is not None else relaxed, node, t)
        return index

    def _extend(
        self, decided: dict[int, str], more: dict[int, str], parent: int
    ) -> tuple[dict[int, str], dict[int, tuple[str, ...]]] | None:
        """A child's decisions and remaining sets, or None (recorded) when it cannot hold."""
        d = {**decided, **more}
        check = self.algebra.with_choices(d)
        outcome, detail = None, ""
        if check.domains is None:
            outcome, detail = Outcome.INCONSISTENT, "path consistency: " + "; ".join(check.conflict)
            self.rejections += check.conflict
        else:
            d.update({k: v[0] for k, v in check.domains.items() if k not in d and len(v) == 1})
            m = resolved_mission(self.mission, d)
            try:
                check_temporal(m)
            except TemporalInconsistency as e:
                outcome, detail = Outcome.INCONSISTENT, "timing: " + "; ".join(e.cycle)
                self.rejections += e.cycle
            else:
                problems = [p.message for p in static_problems(m) if p.path.startswith("relations")]
                if problems:
                    outcome, detail = Outcome.IMPOSSIBLE, problems[0]
                    self.rejections += [self.mission.relations[k].resolved(r).statement for k, r in more.items()]
        if outcome is None:
            assert check.domains is not None  # no outcome: path consistency kept every set
            return d, check.domains
        self._record(SearchNode(self._reserve(), parent, len(d), tuple(sorted(d.items())), outcome, detail=detail))
        return None

    def _branching(
        self, relaxed: Solution, undecided: list[int], domains: dict[int, tuple[str, ...]]
    ) -> tuple[int, list[str], dict[int, str] | None]:
        """The statement to branch on, its relations in the order to try, and the choice the plan shows (or None)."""
        if not relaxed.converged:
            k = undecided[0]
            return k, list(domains[k]), None
        sched = action_schedule(relaxed.robots())
        excess: dict[int, list[tuple[float, int, str]]] = {}
        for k in undecided:
            rel = self.mission.relations[k]
            x, y = sched[rel.first], sched[rel.second]
            excess[k] = sorted(
                (relation_excess(r, x, y, self.margin, rel.min_gap, rel.max_gap), i, r)
                for i, r in enumerate(domains[k])
            )
        pick = max(undecided, key=lambda k: (excess[k][0][0], -k))
        holding = {k: e[0][2] for k, e in excess.items()} if excess[pick][0][0] <= HOLD_TOLERANCE else None
        return pick, [r for _, _, r in excess[pick]], holding

    # ------------------------------------------------------------------ bookkeeping

    def _prunes(self, bound: float | None) -> bool:
        return (
            bound is not None
            and self.incumbent is not None
            and bound >= self.incumbent.cost - BOUND_GAP * abs(self.incumbent.cost)
        )

    def _budget(self) -> bool:
        """Whether another node may be solved; sets :attr:`stopped` when not."""
        s = self.mission.solver
        if self.solved >= s.max_branches:
            self.stopped = self.stopped or StopReason.MAX_BRANCHES
        elif s.time_limit is not None and time.perf_counter() - self.t0 >= s.time_limit:
            self.stopped = self.stopped or StopReason.TIME_LIMIT
        return not self.stopped

    def _cap_text(self) -> str:
        s = self.mission.solver
        if self.stopped is StopReason.MAX_BRANCHES:
            return f"max_branches = {s.max_branches}"
        return f"time_limit = {s.time_limit:g} s"

    def _solve(self, m: Mission, v0: np.ndarray | None) -> Solution:
        self.solved += 1
        limit = self.mission.solver.time_limit
        if limit is not None:
            left = max(limit - (time.perf_counter() - self.t0), 1e-3)
            m = m.model_copy(update={"solver": m.solver.model_copy(update={"time_limit": left})})
        return self.solve_one(m, self.backend, self.on_iteration, v0=v0)

    def _reserve(self) -> int:
        self.next_index += 1
        return self.next_index - 1

    def _record(self, node: SearchNode) -> None:
        self.nodes[node.index] = node
        what = ", ".join(self.mission.relations[k].resolved(r).statement for k, r in node.decided) or "root"
        log.info(
            "branch and bound node %d (%s): %s%s%s",
            node.index,
            what,
            node.outcome.value,
            "" if node.bound is None else f", bound {node.bound:.6g}",
            f"; {node.detail}" if node.detail else "",
        )
