"""One NTG module per robot: a mission split into the sub-missions that distributed planning solves apart.

A module is the single-robot mission of one robot (its activities, the targets and zones, the relations among
its own activities), or, for robots that fly in a formation, of the formation's members together (a formation
holds positions together at every instant, not only times: its members share one module). What couples
modules is left to the coordinator (:mod:`ntgdsl.distributed.coordinator`): the time points that relations between
modules name, and the separation between robots of different modules.

:func:`solve_module` solves one module's NLP for one round: its own transcription and trust-region SQP, with
the coordinator's proposal for its coupled times (a quadratic penalty, or pinned as equality rows) and its
halves of the separation from the other modules' broadcast plans
(:class:`~ntgdsl.transcription.terms.neighbours.NeighbourTerm`).
It is a plain function of plain data, so that a round's modules can run in other processes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ntgdsl.mission import Mission
from ntgdsl.sqp.backends import make_backend
from ntgdsl.sqp.result import Iteration, Status
from ntgdsl.sqp.trust_region import Sqp
from ntgdsl.temporal.network import TemporalNetwork, check_temporal
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.terms.neighbours import NeighbourTerm, Planes
from ntgdsl.transcription.transcription import Layout, transcribe
from ntgdsl.transcription.user_terms import QuadraticCost, UserRows, UserTerms


@dataclass(frozen=True)
class Module:
    """One module's sub-mission and where its variables and time points sit in the whole mission's.

    Attributes
    ----------
    robots
        Its robots, in mission order.
    mission
        The sub-mission (solver lengths as the whole mission's).
    network
        The sub-mission's temporal network.
    columns
        (n,) for each of the module's NLP variables, its column in the whole mission's layout.
    nodes
        Whole-mission ids of the module's coupled time points (named by relations with other modules).
    A
        (len(nodes), segments) the coupled times as ``A @ T`` of the module's durations [s].
    """

    robots: tuple[str, ...]
    mission: Mission
    network: TemporalNetwork
    columns: np.ndarray
    nodes: np.ndarray
    A: np.ndarray

    @property
    def name(self) -> str:
        """``r1`` or ``r1+r2+r3`` (a formation)."""
        return "+".join(self.robots)


def robot_groups(mission: Mission) -> list[tuple[str, ...]]:
    """The robots of each module: one each, formation members together (in mission order)."""
    names = [r.name for r in mission.robots]
    root = {n: n for n in names}

    def find(n: str) -> str:
        while root[n] != n:
            n = root[n]
        return n

    for f in mission.formations:
        for other in f.robots[1:]:
            root[find(other)] = find(f.robots[0])
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(find(n), []).append(n)
    return [tuple(g) for g in groups.values()]


def build_modules(mission: Mission, network: TemporalNetwork, coupled: np.ndarray) -> list[Module]:
    """The modules of a mission without disjunctive relations.

    Parameters
    ----------
    mission
        The whole mission.
    network
        Its temporal network.
    coupled
        Whole-mission ids of the time points that relations between modules name.
    """
    tl = network.timeline
    solver = mission.solver_with_scales()
    index = {r.name: i for i, r in enumerate(mission.robots)}
    p = mission.spline.coefficients
    whole = Layout(p, tl.n_segments)
    node_owner = {tl.segments[g].end_node: (tl.segments[g].robot, tl.segments[g].index) for g in range(tl.n_segments)}
    out = []
    for group in robot_groups(mission):
        members = set(group)
        sub = mission.model_copy(
            update={
                "name": f"{mission.name}:{'+'.join(group)}",
                "robots": [mission.robots[index[n]] for n in group],
                "relations": [
                    r for r in mission.relations if {r.first.partition(".")[0], r.second.partition(".")[0]} <= members
                ],
                "formations": [f for f in mission.formations if set(f.robots) <= members],
                "solver": solver,
            }
        )
        net = check_temporal(sub)
        stl = net.timeline
        local = Layout(p, stl.n_segments)
        columns = np.zeros(local.n, dtype=int)
        for r_local, name in enumerate(group):
            for g_local, g in zip(stl.robot_segments[r_local], tl.robot_segments[index[name]], strict=True):
                a, b = local.cols(g_local), whole.cols(g)
                columns[np.r_[a.x, a.y, a.T]] = np.r_[b.x, b.y, b.T]
        nodes = np.array([v for v in coupled if node_owner[int(v)][0] in members], dtype=int)
        E = stl.node_of_time.toarray()
        rows = []
        for v in nodes:
            robot, k = node_owner[int(v)]
            rows.append(E[stl.segments[stl.robot_segments[group.index(robot)][k]].end_node])
        A = np.array(rows).reshape(len(nodes), stl.n_segments)
        out.append(Module(group, sub, net, columns, nodes, A))
    return out


@dataclass(frozen=True)
class ModuleTask:
    """What a module gets for one round.

    Attributes
    ----------
    module
        The module.
    v0
        Warm start (its last plan), or None: its initial guess.
    reference
        Reference durations [s] (its first round's), or None: its initial guess's.
    times
        The coordinator's times for its coupled time points [s] (``A @ T`` should meet them), or None (first round).
    rho
        Weight of the penalty ``rho / 2 |A T - times|^2`` [cost/s^2]; None: the times are pinned (equality rows).
    planes
        Its robots' halves of the separation from other modules' robots, by local robot index.
    horizon
        How long the planes reach [s] (the whole plan's end).
    backend
        QP backend name.
    """

    module: Module
    v0: np.ndarray | None
    reference: np.ndarray | None
    times: np.ndarray | None
    rho: float | None
    planes: dict[int, list[Planes]]
    horizon: float
    backend: str


@dataclass(frozen=True)
class ModuleOutcome:
    """A module's plan after one round."""

    v: np.ndarray
    status: Status
    iterations: int
    cost: float
    """The module's mission cost (without the coordinator's penalty)."""
    violation: float
    reference: np.ndarray
    history: list[Iteration]
    message: str
    misses: list[tuple[int, str, np.ndarray, np.ndarray]] = field(default_factory=list)
    """Where its plan misses its halves of the separation (:meth:`NeighbourTerm.misses`): robot index in the
    module, neighbour, times [s] and amounts [m]."""


def _coupling(task: ModuleTask, n: int, T0: int) -> UserTerms | None:
    """The coordinator's proposal as terms of the module's NLP: a penalty, or equality rows (pinned)."""
    m = task.module
    if task.times is None or not len(m.nodes):
        return None
    A = sp.csr_matrix(m.A)
    A = sp.csr_matrix((A.data, A.indices + T0, A.indptr), shape=(A.shape[0], n))
    if task.rho is None:
        tl = m.network.timeline
        rows = UserRows(
            "coupled_times",
            A,
            task.times.copy(),
            task.times.copy(),
            tuple(f"time point {v}" for v in m.nodes),
            m.robots,
            tuple(f"{s.robot}.{s.name}" for s in tl.segments),
        )
        return UserTerms(None, {}, n, [rows])
    P = task.rho * (A.T @ A).tocsc()
    q = -task.rho * np.asarray(A.T @ task.times).ravel()
    return UserTerms(None, {}, n, [], QuadraticCost(P, q, 0.5 * task.rho * float(task.times @ task.times)))


def solve_module(task: ModuleTask) -> ModuleOutcome:
    """One module's trust-region SQP for one round (see the module docstring)."""
    m = task.module
    tl = m.network.timeline
    L = Layout(m.mission.spline.coefficients, tl.n_segments)
    user = _coupling(task, L.n, L.T_slice.start)
    tr = transcribe(m.mission, m.network, user, reference_durations=task.reference)
    neighbours = NeighbourTerm(tr, task.planes, task.horizon) if task.planes else None
    if neighbours is not None:
        tr.terms.append(neighbours)
    solver = m.mission.solver
    sqp = Sqp(tr, make_backend(task.backend, solver.qp_tolerance, solver.time_limit))
    res = sqp.solve(initial_guess(tr) if task.v0 is None else task.v0)
    penalty = user.cost.value(res.v) if user is not None and user.cost is not None else 0.0
    misses = neighbours.misses(res.v, sqp.feasibility_tolerance) if neighbours is not None else []
    return ModuleOutcome(
        res.v,
        res.status,
        res.iterations,
        res.cost - penalty,
        res.violation,
        tr.reference_durations.copy(),
        res.history,
        res.message,
        misses,
    )
