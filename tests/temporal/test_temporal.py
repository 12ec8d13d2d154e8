"""Allen relations and the temporal network (ntgdsl.temporal.network)."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from typer.testing import CliRunner

from ntg_cli.main import app
from ntgdsl.errors import TemporalInconsistency
from ntgdsl.mission import load_mission, loads_mission
from ntgdsl.temporal.network import Edge, check_temporal, negative_cycle, network_edges, relation_edges, relation_holds
from ntgdsl.temporal.timeline import build_timeline

MISSIONS = Path(__file__).resolve().parents[2] / "missions"

RELATIONS = [
    "before",
    "after",
    "meets",
    "met_by",
    "overlaps",
    "overlapped_by",
    "starts",
    "started_by",
    "during",
    "contains",
    "finishes",
    "finished_by",
    "equals",
]
CONVERSE = {
    "before": "after",
    "meets": "met_by",
    "overlaps": "overlapped_by",
    "starts": "started_by",
    "during": "contains",
    "finishes": "finished_by",
    "equals": "equals",
}
CONVERSE |= {v: k for k, v in CONVERSE.items()}


def classify(x: tuple[float, float], y: tuple[float, float]) -> str:
    """Allen's relation of X to Y by a decision procedure (Allen 1983), for non-degenerate intervals."""
    (x0, x1), (y0, y1) = x, y
    assert x0 < x1 and y0 < y1
    if x1 < y0:
        return "before"
    if y1 < x0:
        return "after"
    if x1 == y0:
        return "meets"
    if y1 == x0:
        return "met_by"
    # the intervals now share an interior
    if x0 == y0 and x1 == y1:
        return "equals"
    if x0 == y0:
        return "starts" if x1 < y1 else "started_by"
    if x1 == y1:
        return "finishes" if x0 > y0 else "finished_by"
    if y0 < x0 and x1 < y1:
        return "during"
    if x0 < y0 and y1 < x1:
        return "contains"
    return "overlaps" if x0 < y0 else "overlapped_by"


def gap_ok(rel: str, t: list[float], margin: float, min_gap: float | None, max_gap: float | None) -> bool:
    """Whether endpoint times t = [X-, X+, Y-, Y+] satisfy ``rel`` with the gap bounds (before/after only)."""
    gap = t[2] - t[1] if rel == "before" else t[0] - t[3]
    lo = margin if min_gap is None else min_gap
    return gap >= lo and (max_gap is None or gap <= max_gap)


@st.composite
def interval(draw, lo: int = -20, hi: int = 20) -> tuple[int, int]:
    a = draw(st.integers(lo, hi))
    return (a, a + draw(st.integers(1, 10)))


# --------------------------------------------------------------------------- relation_holds


@given(x=interval(), y=interval())
def test_exactly_one_allen_relation_holds(x, y) -> None:
    """For two non-degenerate intervals exactly one of the 13 relations holds, the textbook one."""
    holding = [r for r in RELATIONS if relation_holds(r, x, y)]
    assert holding == [classify(x, y)]


@given(x=interval(), y=interval(), rel=st.sampled_from(RELATIONS))
def test_converse_relations(x, y, rel: str) -> None:
    """X r Y holds iff Y converse(r) X holds."""
    assert relation_holds(rel, x, y) == relation_holds(CONVERSE[rel], y, x)


@given(x=interval(), y=interval(), rel=st.sampled_from(RELATIONS))
def test_margin_one_on_integers_is_strict(x, y, rel: str) -> None:
    """On integer endpoints, a < b and a + 1 <= b agree, so margin 1 gives the strict reading."""
    assert relation_holds(rel, x, y, margin=1.0) == relation_holds(rel, x, y)


@given(x=interval(), y=interval(), rel=st.sampled_from(RELATIONS), margin=st.sampled_from([0.5, 1.0, 2.0, 3.0]))
def test_margin_only_removes_pairs(x, y, rel: str, margin: float) -> None:
    """With a margin, a relation holds only if it holds strictly (a + m <= b implies a < b)."""
    if relation_holds(rel, x, y, margin):
        assert relation_holds(rel, x, y)


def test_relation_holds_examples() -> None:
    """Hand-picked examples of each relation on [0, 2] and another interval."""
    x = (0, 2)
    examples = {
        "before": (3, 5),
        "after": (-4, -1),
        "meets": (2, 4),
        "met_by": (-3, 0),
        "overlaps": (1, 3),
        "overlapped_by": (-1, 1),
        "starts": (0, 5),
        "started_by": (0, 1),
        "during": (-1, 3),
        "contains": (0.5, 1.5),
        "finishes": (-1, 2),
        "finished_by": (1, 2),
        "equals": (0, 2),
    }
    for rel, y in examples.items():
        assert [r for r in RELATIONS if relation_holds(r, x, y)] == [rel], rel
    assert not relation_holds("before", (0, 2), (2.5, 3), margin=1.0)  # gap 0.5 < margin
    assert relation_holds("before", (0, 2), (3, 4), margin=1.0)  # gap == margin is enough


# --------------------------------------------------------------------------- relation_edges


def _edges_hold(edges: list[Edge], t: list[float]) -> bool:
    return all(t[e.v] - t[e.u] <= e.w for e in edges)


@given(
    t=st.lists(st.integers(-8, 8), min_size=4, max_size=4),
    rel=st.sampled_from(RELATIONS),
    margin=st.sampled_from([0.5, 1.0, 2.0]),
)
def test_relation_edges_are_the_definition(t: list[int], rel: str, margin: float) -> None:
    """All edges t[v] - t[u] <= w of X rel Y hold iff relation_holds(rel, X, Y, margin)."""
    edges = relation_edges(rel, (0, 1), (2, 3), margin, "lbl")
    assert all(e.label == "lbl" for e in edges)
    assert {e.u for e in edges} | {e.v for e in edges} <= {0, 1, 2, 3}
    assert _edges_hold(edges, t) == relation_holds(rel, (t[0], t[1]), (t[2], t[3]), margin)


@given(
    t=st.lists(st.integers(-8, 8), min_size=4, max_size=4),
    rel=st.sampled_from(["before", "after"]),
    margin=st.sampled_from([0.5, 1.0]),
    min_gap=st.one_of(st.none(), st.sampled_from([0.0, 1.0, 2.5, 4.0])),
    max_gap=st.one_of(st.none(), st.sampled_from([0.0, 2.0, 3.0, 6.0])),
)
def test_relation_edges_with_gaps(t, rel: str, margin: float, min_gap, max_gap) -> None:
    """For before/after, edges hold iff min_gap (or the margin) <= gap <= max_gap."""
    edges = relation_edges(rel, (0, 1), (2, 3), margin, "g", min_gap, max_gap)
    assert _edges_hold(edges, t) == gap_ok(rel, t, margin, min_gap, max_gap)


@pytest.mark.parametrize("rel", [r for r in RELATIONS if r not in ("before", "after")])
def test_gaps_ignored_for_other_relations(rel: str) -> None:
    """min_gap / max_gap change nothing for relations other than before/after."""
    assert relation_edges(rel, (0, 1), (2, 3), 0.5, "x", 3.0, 9.0) == relation_edges(rel, (0, 1), (2, 3), 0.5, "x")


# --------------------------------------------------------------------------- the paper's mission


def _bounds(net) -> dict[str, object]:
    return {f"{b.robot}.{b.activity}": b for b in net.activity_bounds()}


def _travel(start, goal, radius_slack: float, umax: float) -> float:
    """Lower bound on travel time of |u_x|, |u_y| <= umax from start to within radius_slack of goal."""
    dx, dy = abs(goal[0] - start[0]), abs(goal[1] - start[1])
    per_axis = max(dx - radius_slack, 0.0, dy - radius_slack) / umax
    euclid = max(math.hypot(dx, dy) - radius_slack, 0.0) / (umax * math.sqrt(2))
    return max(per_axis, euclid)


def test_paper_mission_earliest_starts(paper_mission_path: Path) -> None:
    """Paper mission: consistent, and earliest starts/ends match a hand computation of travel and relations."""
    m = load_mission(paper_mission_path)
    net = check_temporal(m)
    b = _bounds(net)
    assert set(b) == {
        "uav1.look_a",
        "uav1.look_b",
        "uav1.strike_c",
        "uav2.strike_b",
        "uav2.hold_d",
        "uav3.patrol_e",
        "uav3.strike_c",
    }
    margin = m.mission.temporal_margin
    # uav2 (150, 50) -> b (150, 150), radius 10: 90 m along y at 10 m/s
    assert b["uav2.strike_b"].earliest_start == pytest.approx(9.0)
    assert b["uav2.strike_b"].earliest_start >= (100.0 - 10.0) / math.hypot(10.0, 10.0)
    assert b["uav2.strike_b"].earliest_end == pytest.approx(11.0)
    # uav2 b -> d (50, 200): |dx| = 100, slack 10 + 10: 8 s
    assert b["uav2.hold_d"].earliest_start == pytest.approx(11.0 + 8.0)
    # uav1 (200, 50) -> a (250, 100): diagonal sqrt(5000) - 10 at 10 sqrt(2) m/s = 5 - 1/sqrt(2)
    look_a = 5.0 - 1.0 / math.sqrt(2.0)
    assert b["uav1.look_a"].earliest_start == pytest.approx(look_a)
    assert b["uav1.look_a"].earliest_end == pytest.approx(look_a + 2.0)
    # uav1 a -> b: |dx| = 100 - 20 = 80 m at 10 m/s; the relation (after strike_b ends + margin) does not bind
    look_b = look_a + 2.0 + 8.0
    assert b["uav1.look_b"].earliest_start == pytest.approx(look_b)
    assert b["uav1.look_b"].earliest_start >= b["uav2.strike_b"].earliest_end + margin
    # uav1 b -> c: |dy| = 100 - 20 at 10 m/s; uav3 e -> c is faster (13 s from 6.29), so uav1 sets the pace
    assert b["uav1.strike_c"].earliest_start == pytest.approx(look_b + 2.0 + 8.0)
    u3 = b["uav3.patrol_e"].earliest_end + _travel((50, 100), (150, 250), 20.0, 10.0)
    assert u3 < b["uav1.strike_c"].earliest_start
    assert b["uav3.patrol_e"].earliest_start == pytest.approx(_travel((100, 50), (50, 100), 10.0, 10.0))
    # equals: identical bounds
    s1, s3 = b["uav1.strike_c"], b["uav3.strike_c"]
    assert (s1.earliest_start, s1.latest_start, s1.earliest_end, s1.latest_end) == pytest.approx(
        (s3.earliest_start, s3.latest_start, s3.earliest_end, s3.latest_end)
    )
    # nothing bounds the mission from above
    assert all(math.isinf(x.latest_start) and math.isinf(x.latest_end) for x in b.values())


def test_before_relation_binds_when_it_is_the_slower_path(paper_mission_path: Path) -> None:
    """With strike_b lasting >= 10 s, look_b's earliest start is strike_b's earliest end + margin."""
    text = paper_mission_path.read_text().replace(
        '{ name = "strike_b", target = "b", min_duration = 2.0 }',
        '{ name = "strike_b", target = "b", min_duration = 10.0 }',
    )
    m = loads_mission(text)
    b = _bounds(check_temporal(m))
    assert b["uav2.strike_b"].earliest_end == pytest.approx(19.0)
    assert b["uav1.look_b"].earliest_start == pytest.approx(19.0 + m.mission.temporal_margin)


def test_windows_give_latest_times(mission_dict, to_toml) -> None:
    """latest_end and max_duration bound latest starts/ends; earliest_start bounds earliest start."""
    d = mission_dict(relations=[])
    d["robots"][0]["activities"][0].update(earliest_start=20.0, latest_end=40.0, max_duration=5.0, min_duration=2.0)
    b = _bounds(check_temporal(loads_mission(to_toml(d))))["r1.a1"]
    assert (b.earliest_start, b.latest_start, b.earliest_end, b.latest_end) == pytest.approx((20.0, 38.0, 22.0, 40.0))


# --------------------------------------------------------------------------- inconsistency


def test_cyclic_before_is_inconsistent(mission_toml) -> None:
    """a before b and b before a (two robots) cannot hold; the error names both relations."""
    rels = [
        {"first": "r1.a1", "relation": "before", "second": "r2.a2"},
        {"first": "r2.a2", "relation": "before", "second": "r1.a1"},
    ]
    m = loads_mission(mission_toml(relations=rels), source="cyc.toml")
    with pytest.raises(
        TemporalInconsistency, match=re.escape("cyc.toml: inconsistent timing, these statements cannot all hold: ")
    ) as info:
        check_temporal(m)
    err = info.value
    assert "r1.a1 before r2.a2" in err.cycle and "r2.a2 before r1.a1" in err.cycle
    assert re.search(re.escape("r1.a1 before r2.a2") + ".*", str(err))
    assert re.search(re.escape("r2.a2 before r1.a1"), str(err))


def test_latest_end_too_early_for_travel(mission_dict, to_toml) -> None:
    """latest_end below the travel time is inconsistent, naming the travel bound and the latest_end."""
    d = mission_dict(relations=[])
    d["robots"][0]["activities"][0]["latest_end"] = 5.0  # r1 needs (100 - 5) / 10 = 9.5 s to reach t1
    m = loads_mission(to_toml(d), source="late.toml")
    with pytest.raises(TemporalInconsistency, match=re.escape("r1 needs >= 9.5 s to reach t1 from its start")) as info:
        check_temporal(m)
    assert "r1.a1 latest_end 5 s" in info.value.cycle
    with pytest.raises(TemporalInconsistency, match=re.escape("latest_end")):
        check_temporal(m)


def test_same_robot_order_contradiction(mission_dict, to_toml) -> None:
    """Requiring a later activity of one robot to come before an earlier one is inconsistent."""
    d = mission_dict(relations=[{"first": "r1.b1", "relation": "before", "second": "r1.a1"}])
    d["robots"][0]["activities"].append({"name": "b1", "target": "t2"})
    with pytest.raises(TemporalInconsistency, match=re.escape("r1.b1 before r1.a1")):
        check_temporal(loads_mission(to_toml(d)))


def test_max_duration_below_margin_is_inconsistent(mission_dict, to_toml) -> None:
    """max_duration shorter than the temporal margin (every segment's least length) is inconsistent."""
    d = mission_dict(relations=[])
    d["robots"][0]["activities"][0].update(min_duration=0.0, max_duration=0.05)
    with pytest.raises(TemporalInconsistency, match=re.escape("r1.a1 max_duration 0.05 s")) as info:
        check_temporal(loads_mission(to_toml(d)))
    assert "r1.a1 lasts >= temporal_margin 0.1 s" in info.value.cycle


def test_cli_check_prints_the_cycle(tmp_path: Path, mission_toml) -> None:
    """ntg check on an inconsistent mission exits 2 and prints the contradicting statements, no traceback."""
    rels = [
        {"first": "r1.a1", "relation": "before", "second": "r2.a2"},
        {"first": "r2.a2", "relation": "before", "second": "r1.a1"},
    ]
    p = tmp_path / "cyc.toml"
    p.write_text(mission_toml(relations=rels))
    r = CliRunner().invoke(app, ["check", str(p)])
    assert r.exit_code == 2
    assert "inconsistent timing" in r.stderr
    assert "r1.a1 before r2.a2" in r.stderr and "r2.a2 before r1.a1" in r.stderr
    assert "Traceback" not in r.output


@pytest.mark.parametrize("bad_first", [False, True])
def test_cli_check_good_and_bad_file(tmp_path: Path, mission_toml, paper_mission_path: Path, bad_first: bool) -> None:
    """With one good and one bad file, ntg check prints the good one's table, the bad one's error, and exits 2."""
    rels = [
        {"first": "r1.a1", "relation": "after", "second": "r2.a2"},
        {"first": "r1.a1", "relation": "before", "second": "r2.a2"},
    ]
    bad = tmp_path / "bad.toml"
    bad.write_text(mission_toml(relations=rels))
    files = [str(bad), str(paper_mission_path)] if bad_first else [str(paper_mission_path), str(bad)]
    r = CliRunner().invoke(app, ["check", *files])
    assert r.exit_code == 2
    assert "temporally consistent" in r.stdout and "strike_c" in r.stdout and "lian_murray_2003" in r.stdout
    assert f"{bad}: inconsistent timing" in r.stderr
    assert "Traceback" not in r.output


# --------------------------------------------------------------------------- the minimal network on random missions

_TARGETS = {"t1": (100.0, 0.0), "t2": (0.0, 100.0), "t3": (60.0, 60.0)}


@st.composite
def random_mission(draw) -> dict:
    """Dict of a small random mission: 2-3 robots, 1-2 activities each, random windows and relations."""
    n_robots = draw(st.integers(2, 3))
    robots = []
    refs = []
    for i in range(n_robots):
        acts = []
        for j in range(draw(st.integers(1, 2))):
            a = {"name": f"a{j}", "target": draw(st.sampled_from(sorted(_TARGETS)))}
            mn = draw(st.sampled_from([0.0, 1.0, 3.0]))
            a["min_duration"] = mn
            if draw(st.booleans()):
                a["max_duration"] = mn + draw(st.sampled_from([0.5, 2.0, 10.0]))
            es = draw(st.one_of(st.none(), st.integers(0, 40)))
            if es is not None:
                a["earliest_start"] = float(es)
            if draw(st.booleans()):
                a["latest_end"] = float((es or 0) + draw(st.integers(1, 60)))
            acts.append(a)
            refs.append(f"r{i}.a{j}")
        start = [float(draw(st.integers(-50, 50))), float(draw(st.integers(-50, -20)))]
        robots.append(
            {
                "name": f"r{i}",
                "start": start,
                "max_input": [10.0, float(draw(st.sampled_from([5, 10])))],
                "activities": acts,
            }
        )
    rels = []
    for _ in range(draw(st.integers(0, 3))):
        first, second = draw(st.sampled_from(refs)), draw(st.sampled_from(refs))
        if first == second:
            continue
        rel = {"first": first, "relation": draw(st.sampled_from(RELATIONS)), "second": second}
        if rel["relation"] in ("before", "after") and draw(st.booleans()):
            rel["max_gap"] = float(draw(st.integers(0, 30)))
        rels.append(rel)
    return {
        "mission": {"name": "random", "temporal_margin": 0.5},
        "targets": [{"name": k, "position": list(v), "radius": 3.0} for k, v in _TARGETS.items()],
        "robots": robots,
        "relations": rels,
    }


def _lp_earliest(n: int, edges: list[Edge], node: int) -> float | None:
    """min t[node] s.t. t[v] - t[u] <= w, t[0] = 0, by linear programming (None if infeasible)."""
    A = np.zeros((len(edges), n))
    for i, e in enumerate(edges):
        A[i, e.v] += 1.0
        A[i, e.u] -= 1.0
    b = np.array([e.w for e in edges])
    c = np.zeros(n)
    c[node] = 1.0
    bounds = [(0.0, 0.0)] + [(None, None)] * (n - 1)
    res = linprog(c, A_ub=A, b_ub=b, bounds=bounds, method="highs")
    return float(res.fun) if res.status == 0 else None


@pytest.mark.slow
@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mission=random_mission(), data=st.data())
def test_random_missions_minimal_network(to_toml, mission: dict, data) -> None:
    """Random missions: consistent ones' earliest schedule meets every edge at LP-minimal times; inconsistent ones
    have a negative cycle."""
    m = loads_mission(to_toml(mission))
    tl = build_timeline(m)
    edges, lo, hi = network_edges(m, tl)
    n = tl.n_nodes
    try:
        net = check_temporal(m)
    except TemporalInconsistency as e:
        assert _lp_earliest(n, edges, 0) is None
        cyc = negative_cycle(n, edges)
        assert cyc is not None
        assert all(a.v == b.u for a, b in zip(cyc, cyc[1:] + cyc[:1], strict=True))  # closed walk
        assert sum(ed.w for ed in cyc) < 0
        assert set(e.cycle) == {ed.label for ed in cyc}
        return
    t = np.array([net.earliest(v) for v in range(n)])
    assert t[0] == 0.0
    for e in edges:
        assert t[e.v] - t[e.u] <= e.w + 1e-9, e.label
    # the durations implied by the schedule respect each segment's stated bounds
    for s in tl.segments:
        dur = t[s.end_node] - t[s.start_node]
        assert lo[s.gid] - 1e-9 <= dur <= hi[s.gid] + 1e-9
    # the schedule is a mission schedule: windows and relations hold (within rounding)
    bounds = {f"{b.robot}.{b.activity}": b for b in net.activity_bounds()}
    for r in m.robots:
        for a in r.activities:
            b = bounds[f"{r.name}.{a.name}"]
            if a.earliest_start is not None:
                assert b.earliest_start >= a.earliest_start - 1e-9
            if a.latest_end is not None:
                assert b.earliest_end <= a.latest_end + 1e-9
                assert b.latest_end <= a.latest_end + 1e-9
            assert b.earliest_start <= b.latest_start and b.earliest_end <= b.latest_end
    node = data.draw(st.integers(1, n - 1))
    best = _lp_earliest(n, edges, node)
    assert best is not None
    assert net.earliest(node) == pytest.approx(best, abs=1e-6)
    # the latest schedule (where finite) is also feasible
    late = np.array([net.latest(v) for v in range(n)])
    if np.isfinite(late).all():
        for e in edges:
            assert late[e.v] - late[e.u] <= e.w + 1e-9, e.label


@given(
    n=st.integers(2, 6),
    raw=st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5), st.integers(-6, 6)), min_size=1, max_size=14),
)
@pytest.mark.slow
def test_negative_cycle_certificate(n: int, raw) -> None:
    """negative_cycle returns None iff potentials satisfying every edge exist; a returned cycle is closed and
    negative."""
    edges = [Edge(u % n, v % n, float(w), f"e{i}") for i, (u, v, w) in enumerate(raw) if u % n != v % n]
    assume(edges)
    cyc = negative_cycle(n, edges)
    A = np.zeros((len(edges), n))
    for i, e in enumerate(edges):
        A[i, e.v] += 1.0
        A[i, e.u] -= 1.0
    feasible = (
        linprog(np.zeros(n), A_ub=A, b_ub=[e.w for e in edges], bounds=[(None, None)] * n, method="highs").status == 0
    )
    if feasible:
        assert cyc is None
    else:
        assert cyc is not None
        assert all(a.v == b.u for a, b in zip(cyc, cyc[1:] + cyc[:1], strict=True))
        assert sum(e.w for e in cyc) < 0


def _at(data: dict, path: str) -> object:
    """The value at a TOML key path such as ``robots[1].activities[0].latest_end``."""
    node: object = data
    for part in path.split("."):
        name, _, index = part.partition("[")
        assert isinstance(node, dict) and name in node, (path, part)
        node = node[name]
        if index:
            assert isinstance(node, list)
            node = node[int(index[:-1])]
    return node


@pytest.mark.parametrize(
    ("edit", "named"),
    [
        (("latest_end = 40.0", "latest_end = 4.0"), "robots[1].activities[1].latest_end"),
        (("earliest_start = 30.0", "earliest_start = 30.0, latest_end = 31.0"), "robots[2].activities[0].latest_end"),
    ],
)
def test_a_timing_contradiction_names_every_statement_at_its_key_path(edit, named) -> None:
    """Each statement of a timing contradiction comes with the TOML key path it is written at: in the message, after
    the statement, and in ``paths`` (aligned with ``cycle``). Every path resolves in the file, a duration or window
    to the number the statement quotes, a travel time to the activity's target, which the statement names."""
    text = (MISSIONS / "shared_tower.toml").read_text()
    assert edit[0] in text
    text = text.replace(*edit)
    with pytest.raises(TemporalInconsistency, match=re.escape(f"({named})")) as info:
        check_temporal(loads_mission(text, source="t.toml"))
    e = info.value
    assert named in e.paths and len(e.paths) == len(e.cycle)
    data = tomllib.loads(text)
    for statement, path in zip(e.cycle, e.paths, strict=True):
        value = _at(data, path)
        if path.endswith(("latest_end", "earliest_start", "min_duration", "max_duration")):
            assert f"{value:.3g} s" in statement, (statement, path, value)
        elif path.endswith(".target"):
            assert f"to reach {value} " in statement, (statement, path)
        assert f"{statement} ({path})" in str(e)
