r"""The temporal network: Allen relations, durations and windows as an STN.

Time points are segment boundaries (:mod:`ntgdsl.temporal.timeline`). Every timing
statement of a mission becomes difference constraints

.. math:: t_v - t_u \le w,

a Simple Temporal Network. It is consistent iff its distance graph (edge
u -> v of weight w) has no negative cycle; the shortest-path distances d(u, v)
form the minimal network: t_v - t_u ranges over [-d(v, u), d(u, v)], so node v
lies in [-d(v, 0), d(0, v)] from the origin.

Allen's strict inequalities (a < b) are made strict by the mission's
``temporal_margin`` m: a - b <= -m.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ntgdsl.errors import TemporalInconsistency
from ntgdsl.mission import Activity, Mission, Relation
from ntgdsl.temporal.timeline import Segment, Timeline, build_timeline

log = logging.getLogger(__name__)

Endpoint = Literal["X-", "X+", "Y-", "Y+"]

ALLEN_DEFINITIONS: dict[str, tuple[tuple[Endpoint, Literal["<", "="], Endpoint], ...]] = {
    "before": (("X+", "<", "Y-"),),
    "after": (("Y+", "<", "X-"),),
    "meets": (("X+", "=", "Y-"),),
    "met_by": (("Y+", "=", "X-"),),
    "overlaps": (("X-", "<", "Y-"), ("Y-", "<", "X+"), ("X+", "<", "Y+")),
    "overlapped_by": (("Y-", "<", "X-"), ("X-", "<", "Y+"), ("Y+", "<", "X+")),
    "starts": (("X-", "=", "Y-"), ("X+", "<", "Y+")),
    "started_by": (("X-", "=", "Y-"), ("Y+", "<", "X+")),
    "during": (("Y-", "<", "X-"), ("X+", "<", "Y+")),
    "contains": (("X-", "<", "Y-"), ("Y+", "<", "X+")),
    "finishes": (("X+", "=", "Y+"), ("Y-", "<", "X-")),
    "finished_by": (("X+", "=", "Y+"), ("X-", "<", "Y-")),
    "equals": (("X-", "=", "Y-"), ("X+", "=", "Y+")),
}
"""Allen's relation X r Y as endpoint (in)equalities, for intervals X = [X-, X+], Y = [Y-, Y+]."""


@dataclass(frozen=True)
class Edge:
    """Difference constraint t[v] - t[u] <= w [s], with the mission statement it comes from."""

    u: int
    v: int
    w: float
    label: str
    path: str = ""
    """TOML key path of the statement (``relations[2]``, ``robots[0].activities[1].latest_end``); empty if none."""


def relation_edges(
    relation: str,
    x: tuple[int, int],
    y: tuple[int, int],
    margin: float,
    label: str,
    min_gap: float | None = None,
    max_gap: float | None = None,
    path: str = "",
) -> list[Edge]:
    """Edges of ``X relation Y`` for intervals given as (start node, end node), labelled ``label`` (and the key path
    ``path`` of the statement).

    Parameters
    ----------
    relation
        One of Allen's thirteen (:data:`ALLEN_DEFINITIONS`).
    x, y
        Time-point ids of the two intervals' start and end.
    margin
        Strictness margin [s] for ``<``.
    min_gap, max_gap
        For before/after: bounds on the gap between the intervals [s]; ``min_gap``
        replaces the margin when given.
    """
    pts = {"X-": x[0], "X+": x[1], "Y-": y[0], "Y+": y[1]}
    edges: list[Edge] = []
    for a, op, b in ALLEN_DEFINITIONS[relation]:
        ua, ub = pts[a], pts[b]
        if op == "=":
            edges += [Edge(ua, ub, 0.0, label, path), Edge(ub, ua, 0.0, label, path)]
        else:
            # a < b  <=>  a - b <= -gap  <=>  t[a] - t[b] <= -gap  (edge b -> a)
            gap = min_gap if (min_gap is not None and relation in ("before", "after")) else margin
            edges.append(Edge(ub, ua, -gap, label, path))
            if max_gap is not None and relation in ("before", "after"):
                edges.append(Edge(ua, ub, max_gap, label, path))  # b - a <= max_gap
    return edges


def relation_holds(relation: str, x: tuple[float, float], y: tuple[float, float], margin: float = 0.0) -> bool:
    """Whether intervals x = (start, end), y = (start, end) [s] satisfy ``X relation Y``.

    Evaluates the endpoint definition with ``a < b`` read as ``a + margin <= b``
    (``margin = 0`` gives the textbook strict reading) and ``=`` exactly.
    """
    pts = {"X-": x[0], "X+": x[1], "Y-": y[0], "Y+": y[1]}
    ok = True
    for a, op, b in ALLEN_DEFINITIONS[relation]:
        if op == "=":
            ok &= pts[a] == pts[b]
        else:
            ok &= (pts[a] + margin <= pts[b]) if margin > 0 else (pts[a] < pts[b])
    return bool(ok)


def relation_excess(
    relation: str,
    x: tuple[float, float],
    y: tuple[float, float],
    margin: float,
    min_gap: float | None = None,
    max_gap: float | None = None,
) -> float:
    """How far [s] intervals x, y (start, end) are from ``X relation Y`` as the planner states it (<= 0: holds)."""
    pts = {"X-": x[0], "X+": x[1], "Y-": y[0], "Y+": y[1]}
    gaps = relation in ("before", "after")
    gap = min_gap if gaps and min_gap is not None else margin
    worst = -np.inf
    for a, op, b in ALLEN_DEFINITIONS[relation]:
        d = pts[b] - pts[a]
        worst = max(worst, abs(d) if op == "=" else gap - d)
        if op == "<" and gaps and max_gap is not None:
            worst = max(worst, d - max_gap)
    return float(worst)


@dataclass(frozen=True)
class ActivityBounds:
    """Schedule bounds of one activity from the minimal network [s]."""

    robot: str
    activity: str
    target: str
    earliest_start: float
    latest_start: float
    earliest_end: float
    latest_end: float


@dataclass(frozen=True)
class TemporalNetwork:
    """A consistent STN of a mission with its minimal network.

    Attributes
    ----------
    timeline
        The segments and time points.
    edges
        All difference constraints with their labels.
    distance
        (n_nodes, n_nodes) shortest-path distances; ``distance[u, v]`` is the
        largest possible t[v] - t[u] [s] (inf when unbounded).
    min_duration, max_duration
        Per segment, its duration bounds as stated (before propagation) [s].
    """

    timeline: Timeline
    edges: tuple[Edge, ...]
    distance: np.ndarray
    min_duration: np.ndarray
    max_duration: np.ndarray

    def earliest(self, node: int) -> float:
        """Earliest time of a time point [s]."""
        return float(-self.distance[node, 0])

    def latest(self, node: int) -> float:
        """Latest time of a time point [s] (inf when unbounded)."""
        return float(self.distance[0, node])

    def activity_bounds(self) -> list[ActivityBounds]:
        """Earliest/latest start and end of every activity."""
        out = []
        for s in self.timeline.segments:
            if s.kind == "action":
                out.append(
                    ActivityBounds(
                        s.robot,
                        s.activity,
                        s.target,
                        self.earliest(s.start_node),
                        self.latest(s.start_node),
                        self.earliest(s.end_node),
                        self.latest(s.end_node),
                    )
                )
        return out

    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        """The network as rows ``lower <= A T <= upper`` on segment durations.

        Edges between the same two time points in opposite directions merge into one
        two-sided row. Returns (A dense (n_rows, n_segments), lower, upper, labels).
        """
        E = self.timeline.node_of_time.toarray()
        pairs: dict[tuple[int, int], list] = {}
        for e in self.edges:
            key = (min(e.u, e.v), max(e.u, e.v))
            lo_hi = pairs.setdefault(key, [-np.inf, np.inf, []])
            if e.u == key[0]:  # t[v] - t[u] <= w with u < v: upper bound on t[hi] - t[lo]
                lo_hi[1] = min(lo_hi[1], e.w)
            else:  # t[lo] - t[hi] <= w  <=>  t[hi] - t[lo] >= -w
                lo_hi[0] = max(lo_hi[0], -e.w)
            if e.label not in lo_hi[2]:
                lo_hi[2].append(e.label)
        A = np.array([E[b] - E[a] for (a, b) in pairs]).reshape(len(pairs), -1)
        lower = np.array([v[0] for v in pairs.values()])
        upper = np.array([v[1] for v in pairs.values()])
        labels = ["; ".join(v[2]) for v in pairs.values()]
        return A, lower, upper, labels


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def network_edges(mission: Mission, timeline: Timeline) -> tuple[list[Edge], np.ndarray, np.ndarray]:
    """All difference constraints of a mission, and per-segment duration bounds [s].

    A disjunctive relation (a list of basic relations) is no difference constraint and is left out: the
    network is then the relaxation of every choice of one relation per such statement."""
    margin = mission.mission.temporal_margin
    targets = {t.name: t for t in mission.targets}
    edges: list[Edge] = []
    n = timeline.n_segments
    lo = np.zeros(n)
    hi = np.full(n, np.inf)
    for ri, robot in enumerate(mission.robots):
        place, slack_prev, where = np.asarray(robot.start, dtype=float), 0.0, "its start"
        for seg_id in timeline.robot_segments[ri]:
            s = timeline.segments[seg_id]
            ai, act = next((i, a) for i, a in enumerate(robot.activities) if a.name == s.activity)
            tgt = targets[act.target]
            key = f"robots[{ri}].activities[{ai}]"
            if s.kind == "transit":
                delta = np.asarray(tgt.position) - place
                need = robot.min_travel_time(delta, slack_prev + tgt.radius)
                if need > margin:
                    lo[seg_id] = need
                    label = f"{robot.name} needs >= {_fmt(need)} s to reach {tgt.name} from {where}"
                    path = f"{key}.target"
                else:
                    lo[seg_id] = margin
                    label = f"every segment lasts >= temporal_margin {_fmt(margin)} s ({robot.name} {s.name})"
                    path = "mission.temporal_margin"
                place, slack_prev, where = np.asarray(tgt.position, dtype=float), tgt.radius, tgt.name
            else:
                ref = f"{robot.name}.{act.name}"
                if act.min_duration > margin:
                    lo[seg_id] = act.min_duration
                    label, path = f"{ref} min_duration {_fmt(act.min_duration)} s", f"{key}.min_duration"
                else:
                    lo[seg_id] = margin
                    label, path = f"{ref} lasts >= temporal_margin {_fmt(margin)} s", "mission.temporal_margin"
                edges += _window_edges(s, act, ref, key)
                if act.max_duration is not None:
                    hi[seg_id] = act.max_duration
                # the next transit leaves from this target (already so after a transit; needed after a resumed action)
                place, slack_prev, where = np.asarray(tgt.position, dtype=float), tgt.radius, tgt.name
            edges.append(Edge(s.end_node, s.start_node, -lo[seg_id], label, path))
    for fi, f in enumerate(mission.formations):
        members = [next(i for i, r in enumerate(mission.robots) if r.name == rn) for rn in f.robots]
        segs = [
            [
                g
                for g in timeline.robot_segments[ri]
                if timeline.segments[g].activity == f.activity and f.phase in ("both", timeline.segments[g].kind)
            ]
            for ri in members
        ]
        for j in range(1, len(members)):
            for g0, gj in zip(segs[0], segs[j], strict=True):
                s0, sj = timeline.segments[g0], timeline.segments[gj]
                label = f"formation '{f.name}' holds {f.robots[0]} and {f.robots[j]} together during {s0.name}"
                for a, b in ((s0.start_node, sj.start_node), (s0.end_node, sj.end_node)):
                    if a != b:
                        key = f"formations[{fi}]"
                        edges += [Edge(a, b, 0.0, label, key), Edge(b, a, 0.0, label, key)]
    for k, rel in enumerate(mission.relations):
        if not isinstance(rel.relation, str):
            # disjunctive: a choice, not a difference constraint (ntgdsl.temporal.allen_network,
            # ntgdsl.solution.branch_and_bound)
            continue
        x = _interval(timeline, rel.first)
        y = _interval(timeline, rel.second)
        edges += relation_edges(
            rel.relation, x, y, margin, _relation_label(rel), rel.min_gap, rel.max_gap, f"relations[{k}]"
        )
    return edges, lo, hi


def _window_edges(s: Segment, act: Activity, ref: str, key: str) -> list[Edge]:
    """The edges of an action's max_duration, earliest_start and latest_end (``ref``: robot.activity; ``key``: the
    activity's key path)."""
    out = []
    if act.max_duration is not None:
        out.append(
            Edge(
                s.start_node,
                s.end_node,
                act.max_duration,
                f"{ref} max_duration {_fmt(act.max_duration)} s",
                f"{key}.max_duration",
            )
        )
    if act.earliest_start is not None:
        out.append(
            Edge(
                s.start_node,
                0,
                -act.earliest_start,
                f"{ref} earliest_start {_fmt(act.earliest_start)} s",
                f"{key}.earliest_start",
            )
        )
    if act.latest_end is not None:
        label = f"{ref} latest_end {_fmt(act.latest_end)} s"
        out.append(Edge(0, s.end_node, act.latest_end, label, f"{key}.latest_end"))
    return out


def _interval(timeline: Timeline, ref: str) -> tuple[int, int]:
    robot, _, act = ref.partition(".")
    s = timeline.action(robot, act)
    return (s.start_node, s.end_node)


def statement_paths(mission: Mission, labels: list[str]) -> list[str]:
    """The TOML key path of each statement label (empty where none is known): every timing edge's, and each
    relation's own statement (a disjunctive one's too)."""
    known = {e.label: e.path for e in network_edges(mission, build_timeline(mission))[0]}
    for k, rel in enumerate(mission.relations):
        known.setdefault(_relation_label(rel), f"relations[{k}]")
    return [known.get(label, "") for label in labels]


def _relation_label(rel: Relation) -> str:
    return rel.statement


def negative_cycle(n_nodes: int, edges: list[Edge]) -> list[Edge] | None:
    """A negative cycle of the distance graph (Bellman-Ford from a virtual source), or None."""
    dist = np.zeros(n_nodes)
    pred: list[Edge | None] = [None] * n_nodes
    u = np.array([e.u for e in edges], dtype=int)
    v = np.array([e.v for e in edges], dtype=int)
    w = np.array([e.w for e in edges])
    tol = 1e-9
    last = -1
    for _ in range(n_nodes + 1):
        cand = dist[u] + w
        better = cand < dist[v] - tol
        if not better.any():
            return None
        # apply improvements edge by edge order (a Jacobi sweep is enough for detection)
        for i in np.flatnonzero(better):
            if dist[u[i]] + w[i] < dist[v[i]] - tol:
                dist[v[i]] = dist[u[i]] + w[i]
                pred[v[i]] = edges[i]
                last = int(v[i])
    # still relaxing after n+1 rounds: walk back n steps to land on the cycle
    node = last
    for _ in range(n_nodes):
        e = pred[node]
        assert e is not None
        node = e.u
    cycle: list[Edge] = []
    cur = node
    while True:
        e = pred[cur]
        assert e is not None
        cycle.append(e)
        cur = e.u
        if cur == node:
            break
    cycle.reverse()
    return cycle


def shortest_paths(n_nodes: int, edges: list[Edge]) -> np.ndarray:
    """All-pairs shortest paths (Floyd-Warshall, vectorised over rows) of a consistent network."""
    D = np.full((n_nodes, n_nodes), np.inf)
    np.fill_diagonal(D, 0.0)
    for e in edges:
        if e.w < D[e.u, e.v]:
            D[e.u, e.v] = e.w
    for k in range(n_nodes):
        D = np.minimum(D, D[:, k : k + 1] + D[k : k + 1, :])
    return D


def check_temporal(mission: Mission, timeline: Timeline | None = None) -> TemporalNetwork:
    """Build the mission's STN and check it before any solver runs.

    Raises
    ------
    TemporalInconsistency
        Naming the chain of mission statements on a negative cycle.
    """
    timeline = timeline or build_timeline(mission)
    edges, lo, hi = network_edges(mission, timeline)
    cycle = negative_cycle(timeline.n_nodes, edges)
    if cycle is not None:
        labels: list[str] = []
        paths: list[str] = []
        for e in cycle:
            if e.label not in labels:
                labels.append(e.label)
                paths.append(e.path)
        log.info("temporal network of %s inconsistent: %s", mission.source, labels)
        raise TemporalInconsistency(mission.source, labels, paths)
    D = shortest_paths(timeline.n_nodes, edges)
    log.debug("temporal network: %d time points, %d edges, consistent", timeline.n_nodes, len(edges))
    return TemporalNetwork(timeline, tuple(edges), D, lo, hi)
