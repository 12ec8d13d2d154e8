"""Loading and validating mission files (ntgdsl.mission)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ntgdsl.errors import MissionError, Problem
from ntgdsl.mission import (
    Activity,
    Mission,
    MissionHeader,
    Relation,
    Robot,
    SplineSettings,
    Target,
    Zone,
    load_mission,
    loads_mission,
    mission_from_dict,
    validate_mission,
)

SRC = "bad.toml"

# Allen's thirteen relations as the README/mission format spells them (written out here, not imported).
THIRTEEN = (
    "before, after, meets, met_by, overlaps, overlapped_by, starts, started_by, "
    "during, contains, finishes, finished_by, equals"
)


def one_problem(text: str, path: str, message: str) -> MissionError:
    """Load ``text`` as SRC, expect exactly the one problem ``SRC: path: message``, return the error."""
    with pytest.raises(MissionError, match="^" + re.escape(f"{SRC}: {path}: {message}") + "$") as info:
        loads_mission(text, source=SRC)
    err = info.value
    assert err.source == SRC
    assert err.problems == [Problem(path, message)]
    return err


# --------------------------------------------------------------------------- loading


def test_load_mission_reads_a_file(tmp_path: Path, mission_toml) -> None:
    """load_mission returns a Mission with the file's content, its path as source and the TOML text."""
    text = mission_toml()
    path = tmp_path / "tiny.toml"
    path.write_text(text, encoding="utf-8")
    m = load_mission(path)
    assert isinstance(m, Mission)
    assert m.name == "tiny"
    assert m.source == str(path)
    assert m.text == text
    assert [r.name for r in m.robots] == ["r1", "r2"]
    assert load_mission(str(path)) == m  # str paths work the same


def test_loads_mission_uses_source_in_errors(mission_toml) -> None:
    """loads_mission names the given source in every rendered problem."""
    text = mission_toml(mission={"separation": -1.0})
    with pytest.raises(MissionError, match=re.escape("from-a-string: mission.separation: must be >= 0 [m], got -1.0")):
        loads_mission(text, source="from-a-string")
    assert loads_mission(mission_toml()).source == "<string>"


def test_defaults_are_applied(mission_toml) -> None:
    """Keys left out take the documented defaults (spline 6/4/3, cost 1.0/0.1, margin 0.1, osqp)."""
    m = loads_mission(mission_toml())
    assert (m.spline.order, m.spline.intervals, m.spline.smoothness) == (6, 4, 3)
    assert (m.cost.time, m.cost.effort) == (1.0, 0.1)
    assert m.mission.temporal_margin == 0.1
    assert m.mission.separation == 0.0
    assert m.mission.communication_range is None
    assert m.solver.backend == "piqp"  # documented default (README: why not osqp)
    assert m.zones == []


def test_paper_mission_content(paper_mission_path: Path) -> None:
    """The Lian & Murray 2003 mission has 3 robots, 5 targets, 2 relations and the paper's settings."""
    m = load_mission(paper_mission_path)
    assert m.name == "lian_murray_2003"
    assert m.mission.separation == 5.0
    assert {t.name: t.position for t in m.targets} == {
        "a": (250.0, 100.0),
        "b": (150.0, 150.0),
        "c": (150.0, 250.0),
        "d": (50.0, 200.0),
        "e": (50.0, 100.0),
    }
    assert all(t.radius == 10.0 for t in m.targets)
    assert m.zones == []
    assert [(r.name, r.dynamics, r.start, r.max_input) for r in m.robots] == [
        ("uav1", "single_integrator", (200.0, 50.0), (10.0, 10.0)),
        ("uav2", "single_integrator", (150.0, 50.0), (10.0, 10.0)),
        ("uav3", "single_integrator", (100.0, 50.0), (10.0, 10.0)),
    ]
    acts = {
        r.name: [
            (a.name, a.target, a.min_duration, a.max_duration, a.earliest_start, a.latest_end) for a in r.activities
        ]
        for r in m.robots
    }
    assert acts == {
        "uav1": [
            ("look_a", "a", 2.0, None, None, None),
            ("look_b", "b", 2.0, None, None, None),
            ("strike_c", "c", 2.0, None, None, None),
        ],
        "uav2": [("strike_b", "b", 2.0, None, None, None), ("hold_d", "d", 2.0, None, None, None)],
        "uav3": [("patrol_e", "e", 2.0, None, None, None), ("strike_c", "c", 2.0, None, None, None)],
    }
    assert [(r.first, r.relation, r.second, r.min_gap, r.max_gap) for r in m.relations] == [
        ("uav2.strike_b", "before", "uav1.look_b", None, None),
        ("uav1.strike_c", "equals", "uav3.strike_c", None, None),
    ]
    assert (m.spline.order, m.spline.intervals, m.spline.smoothness) == (6, 4, 3)
    assert m.spline.coefficients == 4 * (6 - 3) + 3 == 15
    assert (m.cost.time, m.cost.effort) == (1.0, 0.1)
    assert m.robot("uav2").activities[0].name == "strike_b"
    assert m.target("c").position == (150.0, 250.0)


@given(k=st.integers(2, 10), l=st.integers(1, 8), data=st.data())
def test_spline_coefficient_count(k: int, l: int, data) -> None:
    """SplineSettings.coefficients is p = l(k - m) + m."""
    m = data.draw(st.integers(1, k - 1))
    s = SplineSettings(order=k, intervals=l, smoothness=m)
    # l segments of k-m new coefficients each, plus m shared with the left clamp
    assert s.coefficients == l * k - l * m + m


# --------------------------------------------------------------------------- one problem each


def test_duplicate_target_names(mission_dict, to_toml) -> None:
    """Two targets with one name: the second is reported, naming the first."""
    d = mission_dict()
    d["targets"].append({"name": "t1", "position": [50.0, 50.0], "radius": 1.0})
    one_problem(to_toml(d), "targets[2].name", "duplicate name 't1' (already targets[0])")


def test_duplicate_zone_names(mission_toml) -> None:
    """Two zones with one name: the second is reported."""
    zones = [
        {"name": "z", "center": [50.0, -50.0], "radius": 1.0},
        {"name": "z", "center": [-50.0, 50.0], "radius": 1.0},
    ]
    one_problem(mission_toml(zones=zones), "zones[1].name", "duplicate name 'z' (already zones[0])")


def test_duplicate_robot_names(mission_dict, to_toml) -> None:
    """Two robots with one name: the second is reported, and nothing else (relations resolve to the first)."""
    d = mission_dict()
    d["robots"].append(
        {"name": "r1", "start": [50.0, 50.0], "max_input": [1.0, 1.0], "activities": [{"name": "a3", "target": "t2"}]}
    )
    one_problem(to_toml(d), "robots[2].name", "duplicate name 'r1' (already robots[0])")


def test_duplicate_activity_names_in_one_robot(mission_dict, to_toml) -> None:
    """Two activities of one robot with one name: the second is reported."""
    d = mission_dict()
    d["robots"][0]["activities"].append({"name": "a1", "target": "t2"})
    one_problem(to_toml(d), "robots[0].activities[1].name", "duplicate name 'a1' (already robots[0].activities[0])")


def test_same_activity_name_on_two_robots_is_fine(mission_dict, to_toml) -> None:
    """Activity names are per robot: r1.a and r2.a may coexist and be related."""
    d = mission_dict(relations=[{"first": "r1.a", "relation": "before", "second": "r2.a"}])
    d["robots"][0]["activities"][0]["name"] = "a"
    d["robots"][1]["activities"][0]["name"] = "a"
    m = loads_mission(to_toml(d))
    assert [r.activities[0].name for r in m.robots] == ["a", "a"]


def test_unknown_target(mission_dict, to_toml) -> None:
    """An activity's unknown target is reported with the declared targets."""
    d = mission_dict()
    d["robots"][1]["activities"][0]["target"] = "t9"
    one_problem(to_toml(d), "robots[1].activities[0].target", "unknown target 't9' (declared: t1, t2)")


def test_unknown_target_when_none_declared(mission_dict, to_toml) -> None:
    """With no targets at all, the message says none are declared."""
    d = mission_dict(targets=[])
    msgs = {
        p.path: p.message for p in pytest.raises(MissionError, loads_mission, to_toml(d), source=SRC).value.problems
    }
    assert msgs == {
        "robots[0].activities[0].target": "unknown target 't1' (declared: none declared)",
        "robots[1].activities[0].target": "unknown target 't2' (declared: none declared)",
    }
    with pytest.raises(MissionError, match=re.escape("unknown target 't1' (declared: none declared)")):
        loads_mission(to_toml(d), source=SRC)


def test_relation_with_unknown_robot(mission_toml) -> None:
    """A relation naming an unknown robot lists the robots."""
    rel = [{"first": "r1.a1", "relation": "before", "second": "uav9.look_b"}]
    one_problem(mission_toml(relations=rel), "relations[0].second", "unknown activity 'uav9.look_b' (robots: r1, r2)")


def test_relation_with_unknown_activity_of_known_robot(mission_toml) -> None:
    """A relation naming an activity the robot does not have lists that robot's activities."""
    rel = [{"first": "r2.a9", "relation": "before", "second": "r1.a1"}]
    one_problem(mission_toml(relations=rel), "relations[0].first", "unknown activity 'r2.a9' (r2 has: a2)")


@pytest.mark.parametrize("ref", ["r1", "r1.", ".a1", ""])
def test_relation_reference_without_robot_dot_activity(mission_toml, ref: str) -> None:
    """A reference that is not 'robot.activity' is reported as such."""
    rel = [{"first": "r1.a1", "relation": "before", "second": ref}]
    one_problem(mission_toml(relations=rel), "relations[0].second", f"expected 'robot.activity', got '{ref}'")


def test_unknown_relation(mission_toml) -> None:
    """An unknown relation name is reported with Allen's thirteen."""
    rel = [{"first": "r1.a1", "relation": "befor", "second": "r2.a2"}]
    one_problem(mission_toml(relations=rel), "relations[0].relation", f"unknown relation 'befor' (valid: {THIRTEEN})")


def test_relation_list_is_a_disjunction(mission_toml) -> None:
    """A list of relations loads as a disjunction in the order written; a one-name list is that relation."""
    rel = [
        {"first": "r1.a1", "relation": ["after", "before"], "second": "r2.a2", "min_gap": 1.0},
        {"first": "r1.a1", "relation": ["meets"], "second": "r2.a2"},
    ]
    m = loads_mission(mission_toml(relations=rel))
    a, b = m.relations
    assert a.relation == ("after", "before") and a.alternatives == ("after", "before") and a.disjunctive
    assert a.statement == "r1.a1 {after, before} r2.a2 (min_gap 1 s)"
    assert a.resolved("after").relation == "after" and a.resolved("after").min_gap == 1.0
    assert b.relation == "meets" and not b.disjunctive and b.alternatives == ("meets",)
    with pytest.raises(ValueError, match="'equals' is not one of {after, before}"):
        a.resolved("equals")


@pytest.mark.parametrize(
    "value, path, message",
    [
        (
            [],
            "relations[0].relation",
            f"expected a relation name or a non-empty list of them, got [] (valid: {THIRTEEN})",
        ),
        (["before", "before"], "relations[0].relation[1]", "relation 'before' listed twice in ['before', 'before']"),
        (
            ["before", "aftr"],
            "relations[0].relation[1]",
            f"unknown relation 'aftr' in ['before', 'aftr'] (valid: {THIRTEEN})",
        ),
        (["before", 3], "relations[0].relation[1]", f"unknown relation 3 in ['before', 3] (valid: {THIRTEEN})"),
        (
            3,
            "relations[0].relation",
            f"expected a relation name or a non-empty list of them, got 3 (valid: {THIRTEEN})",
        ),
    ],
)
def test_bad_relation_lists(mission_toml, value, path: str, message: str) -> None:
    """An empty list, a name listed twice, an unknown name in a list, a non-name: the key path (with the list
    index) and the valid choices."""
    rel = [{"first": "r1.a1", "relation": value, "second": "r2.a2"}]
    one_problem(mission_toml(relations=rel), path, message)


@pytest.mark.parametrize("relations", [["meets", "overlaps"], ["during", "equals", "contains"]])
def test_gap_on_a_list_without_before_or_after(mission_toml, relations: list[str]) -> None:
    """min_gap on a list of relations with no before/after member is reported; with one it is accepted."""
    rel = [{"first": "r1.a1", "relation": relations, "second": "r2.a2", "min_gap": 1.0}]
    text = "{" + ", ".join(relations) + "}"
    one_problem(
        mission_toml(relations=rel),
        "relations[0].min_gap",
        f"applies to the before/after members of a relation list, and {text} has none",
    )
    rel[0]["relation"] = [*relations, "after"]
    assert loads_mission(mission_toml(relations=rel)).relations[0].min_gap == 1.0


def test_max_branches_below_one(mission_toml) -> None:
    """solver.max_branches < 1 is reported."""
    one_problem(mission_toml(solver={"max_branches": 0}), "solver.max_branches", "must be >= 1, got 0")


@pytest.mark.parametrize(
    "key",
    [
        "tolerance",
        "stall_tolerance",
        "feasibility_tolerance",
        "qp_tolerance",
        "trust_radius",
        "penalty",
        "separation_rate",
    ],
)
@pytest.mark.parametrize("value", [0.0, -1e-4])
def test_non_positive_solver_tolerances_and_scales(mission_toml, key: str, value: float) -> None:
    """A solver tolerance or scale that is not positive is reported with its key and value."""
    one_problem(mission_toml(solver={key: value}), f"solver.{key}", f"must be > 0, got {value}")


@pytest.mark.parametrize("radius", [0.0, -3.0])
def test_non_positive_target_radius(mission_dict, to_toml, radius: float) -> None:
    """A target radius <= 0 is reported with its value."""
    d = mission_dict()
    d["targets"][1]["radius"] = radius
    one_problem(to_toml(d), "targets[1].radius", f"must be > 0 [m], got {radius}")


@pytest.mark.parametrize("radius", [0.0, -1.5])
def test_non_positive_zone_radius(mission_toml, radius: float) -> None:
    """A keep-out zone radius <= 0 is reported with its value."""
    zones = [{"name": "z", "center": [50.0, -50.0], "radius": radius}]
    one_problem(mission_toml(zones=zones), "zones[0].radius", f"must be > 0 [m], got {radius}")


def test_min_duration_above_max_duration(mission_dict, to_toml) -> None:
    """max_duration < min_duration is reported with both values."""
    d = mission_dict()
    d["robots"][0]["activities"][0].update(min_duration=3.0, max_duration=2.5)
    one_problem(to_toml(d), "robots[0].activities[0].max_duration", "max_duration 2.5 is less than min_duration 3.0")


def test_latest_end_before_earliest_start(mission_dict, to_toml) -> None:
    """latest_end < earliest_start is reported with both values."""
    d = mission_dict()
    d["robots"][0]["activities"][0].update(earliest_start=30.0, latest_end=20.0)
    one_problem(to_toml(d), "robots[0].activities[0].latest_end", "latest_end 20.0 is before earliest_start 30.0")


@pytest.mark.parametrize(
    ("where", "value"),
    [("start", [1, 2, 3]), ("start", [1]), ("max_input", [1.0, 2.0, 3.0]), ("position", [7.0])],
)
def test_bad_vector_length(mission_dict, to_toml, where: str, value: list) -> None:
    """A vector that is not [x, y] is reported with its length and values."""
    d = mission_dict()
    if where == "position":
        d["targets"][0][where] = value
        path = "targets[0].position"
    else:
        d["robots"][0][where] = value
        path = f"robots[0].{where}"
    one_problem(to_toml(d), path, f"expected [x, y] (2 numbers), got {len(value)} values {value!r}")


def test_vector_not_a_list(mission_dict, to_toml) -> None:
    """A scalar where [x, y] is expected is reported with the value."""
    d = mission_dict()
    d["robots"][1]["start"] = 4.0
    one_problem(to_toml(d), "robots[1].start", "expected [x, y] (2 numbers), got 4.0")


@pytest.mark.parametrize(
    ("edit", "path", "shown"),
    [
        (lambda d: d["targets"][0].update(radius=math.nan), "targets[0].radius", "nan"),
        (lambda d: d["mission"].update(separation=math.inf), "mission.separation", "inf"),
        (
            lambda d: d["robots"][0]["activities"][0].update(min_duration=-math.inf),
            "robots[0].activities[0].min_duration",
            "-inf",
        ),
        (lambda d: d["robots"][0].update(start=[math.nan, 0.0]), "robots[0].start[0]", "nan"),
        (lambda d: d["robots"][1].update(max_input=[1.0, math.inf]), "robots[1].max_input[1]", "inf"),
        (lambda d: d.update(cost={"time": math.nan}), "cost.time", "nan"),
    ],
)
def test_nan_and_inf_are_rejected(mission_dict, to_toml, edit, path: str, shown: str) -> None:
    """TOML nan / inf / -inf in a number are reported as not finite, at the exact key (vector index included)."""
    d = mission_dict()
    edit(d)
    text = to_toml(d)
    assert re.search(r"= .*-?\b(nan|inf)\b", text)  # really written as TOML nan / inf literals
    one_problem(text, path, f"must be a finite number, got {shown}")


def test_start_inside_keep_out_zone(mission_toml) -> None:
    """A robot starting strictly inside a keep-out zone is reported with its start and the zone."""
    zones = [{"name": "z", "center": [1.0, 0.0], "radius": 3.0}]
    one_problem(
        mission_toml(zones=zones),
        "robots[0].start",
        "start [0.0, 0.0] is inside keep-out zone 'z' "
        "(1 m from its centre, closer than its radius 3 m + the robot's safety_radius 0 m)",
    )


def test_start_on_zone_boundary_is_allowed(mission_toml) -> None:
    """A start exactly on a zone's circle (distance == radius) is not inside it."""
    zones = [{"name": "z", "center": [-3.0, 0.0], "radius": 3.0}]
    assert loads_mission(mission_toml(zones=zones)).zones[0].name == "z"


def test_target_centre_inside_keep_out_zone(mission_toml) -> None:
    """A target centre inside a keep-out zone is reported with the target and the zone."""
    zones = [{"name": "rock", "center": [100.0, 1.0], "radius": 2.0}]
    one_problem(
        mission_toml(zones=zones),
        "targets[0].position",
        "target 't1' centre [100.0, 0.0] is inside keep-out zone 'rock'",
    )


@pytest.mark.parametrize("relation", ["before", "equals", "during"])
def test_relation_of_activity_with_itself(mission_toml, relation: str) -> None:
    """Relating an activity to itself is reported."""
    rel = [{"first": "r1.a1", "relation": relation, "second": "r1.a1"}]
    one_problem(mission_toml(relations=rel), "relations[0].second", "relation of activity 'r1.a1' with itself")


@pytest.mark.parametrize(
    ("edit", "path", "key", "valid"),
    [
        (
            lambda d: d.update(splin={"order": 4}),
            "splin",
            "splin",
            "mission, spline, cost, solver, targets, zones, robots, relations, formations",
        ),
        (
            lambda d: d.update(source="x.toml"),
            "source",
            "source",
            "mission, spline, cost, solver, targets, zones, robots, relations, formations",
        ),
        (
            lambda d: d["mission"].update(separaton=5.0),
            "mission.separaton",
            "separaton",
            "name, description, separation, communication_range, origin, temporal_margin",
        ),
        (lambda d: d.update(spline={"smoothnes": 2}), "spline.smoothnes", "smoothnes", "order, intervals, smoothness"),
        (
            lambda d: d["robots"][1].update(dynamic="single_integrator"),
            "robots[1].dynamic",
            "dynamic",
            "name, dynamics, start, safety_radius, activities, max_input",
        ),  # every robot's keys, then its model's
        (
            lambda d: d["robots"][0]["activities"][0].update(min_durration=2.0),
            "robots[0].activities[0].min_durration",
            "min_durration",
            "name, target, min_duration, max_duration, earliest_start, latest_end",
        ),
        (lambda d: d["targets"][1].update(center=[0.0, 0.0]), "targets[1].center", "center", "name, position, radius"),
        (
            lambda d: d["relations"][0].update(gap=1.0),
            "relations[0].gap",
            "gap",
            "first, relation, second, min_gap, max_gap",
        ),
    ],
)
def test_unknown_keys_list_the_valid_ones(mission_dict, to_toml, edit, path: str, key: str, valid: str) -> None:
    """A misspelt key is reported at its path with the keys valid in that table."""
    d = mission_dict()
    edit(d)
    one_problem(to_toml(d), path, f"unknown key '{key}' (valid: {valid})")


@pytest.mark.parametrize(
    ("edit", "path"),
    [
        (lambda d: d["targets"][0].pop("radius"), "targets[0].radius"),
        (lambda d: d["robots"][1].pop("start"), "robots[1].start"),
        (lambda d: d["robots"][0]["activities"][0].pop("target"), "robots[0].activities[0].target"),
        (lambda d: d["relations"][0].pop("relation"), "relations[0].relation"),
        (lambda d: d.pop("mission"), "mission"),
        (lambda d: d["mission"].pop("name"), "mission.name"),
    ],
)
def test_missing_required_key(mission_dict, to_toml, edit, path: str) -> None:
    """A required key left out is reported at its path."""
    d = mission_dict()
    edit(d)
    one_problem(to_toml(d), path, "required key is missing")


@pytest.mark.parametrize(("order", "smoothness"), [(4, 4), (3, 5), (2, 2)])
def test_smoothness_not_below_order(mission_toml, order: int, smoothness: int) -> None:
    """spline.smoothness >= spline.order is reported with the order."""
    text = mission_toml(spline={"order": order, "intervals": 2, "smoothness": smoothness})
    one_problem(text, "spline.smoothness", f"must be less than order ({order}), got {smoothness}")


@pytest.mark.parametrize("intervals", [0, -2])
def test_intervals_below_one(mission_toml, intervals: int) -> None:
    """spline.intervals < 1 is reported."""
    one_problem(mission_toml(spline={"intervals": intervals}), "spline.intervals", f"must be >= 1 (l), got {intervals}")


@pytest.mark.parametrize("relation", ["meets", "overlaps", "equals", "during"])
@pytest.mark.parametrize("gap", ["min_gap", "max_gap"])
def test_gap_on_non_before_relation(mission_toml, relation: str, gap: str) -> None:
    """min_gap / max_gap on a relation other than before/after is reported."""
    rel = [{"first": "r1.a1", "relation": relation, "second": "r2.a2", gap: 1.0}]
    one_problem(mission_toml(relations=rel), f"relations[0].{gap}", f"only before/after take a gap, not '{relation}'")


@pytest.mark.parametrize("relation", ["before", "after"])
def test_gaps_on_before_and_after_are_accepted(mission_toml, relation: str) -> None:
    """before/after accept min_gap <= max_gap."""
    rel = [{"first": "r1.a1", "relation": relation, "second": "r2.a2", "min_gap": 1.0, "max_gap": 4.0}]
    m = loads_mission(mission_toml(relations=rel))
    assert (m.relations[0].min_gap, m.relations[0].max_gap) == (1.0, 4.0)


def test_max_gap_below_min_gap(mission_toml) -> None:
    """max_gap < min_gap is reported with both values."""
    rel = [{"first": "r1.a1", "relation": "before", "second": "r2.a2", "min_gap": 3.0, "max_gap": 1.0}]
    one_problem(mission_toml(relations=rel), "relations[0].max_gap", "max_gap 1.0 is less than min_gap 3.0")


def test_unknown_dynamics(mission_dict, to_toml) -> None:
    """An unknown dynamics name is reported with the available models (single_integrator among them)."""
    d = mission_dict()
    d["robots"][0]["dynamics"] = "hovercraft"
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    assert len(info.value.problems) == 1
    with pytest.raises(
        MissionError,
        match=re.escape(f"{SRC}: robots[0].dynamics: unknown dynamics 'hovercraft' (available: ")
        + r"[^)]*\bsingle_integrator\b",
    ):
        loads_mission(to_toml(d), source=SRC)


def test_unknown_solver_backend(mission_toml) -> None:
    """An unknown QP backend is reported with the installed ones (osqp among them)."""
    text = mission_toml(solver={"backend": "gurobi"})
    with pytest.raises(
        MissionError,
        match=re.escape(f"{SRC}: solver.backend: unknown or not installed backend 'gurobi' (installed: ")
        + r"[^)]*\bosqp\b",
    ) as info:
        loads_mission(text, source=SRC)
    assert len(info.value.problems) == 1


def test_known_solver_backend_accepted(mission_toml) -> None:
    """backend = "osqp" (a declared dependency) validates."""
    assert loads_mission(mission_toml(solver={"backend": "osqp"})).solver.backend == "osqp"


@pytest.mark.parametrize("activities", [[], None])
def test_robot_without_activities(mission_dict, to_toml, activities) -> None:
    """A robot with no activities (empty list or key left out) is reported."""
    d = mission_dict(relations=[])
    if activities is None:
        d["robots"][1].pop("activities")
    else:
        d["robots"][1]["activities"] = activities
    one_problem(to_toml(d), "robots[1].activities", "robot 'r2' needs at least one activity")


def test_no_robots(mission_toml) -> None:
    """A mission without robots is reported."""
    one_problem(mission_toml(robots=[], relations=[]), "robots", "a mission needs at least one [[robots]] entry")


def test_single_integrator_needs_max_input(mission_dict, to_toml) -> None:
    """A single_integrator robot without max_input is reported."""
    d = mission_dict()
    del d["robots"][0]["max_input"]
    one_problem(to_toml(d), "robots[0].max_input", "required for single_integrator: [ux, uy] [m/s]")


def test_single_integrator_max_input_must_be_positive(mission_dict, to_toml) -> None:
    """A zero input bound is reported with its axis."""
    d = mission_dict()
    d["robots"][0]["max_input"] = [10.0, 0.0]
    one_problem(to_toml(d), "robots[0].max_input[1]", "must be > 0 [m/s], got 0.0")


def test_robot_name_with_dot(mission_dict, to_toml) -> None:
    """A robot name containing '.' (the reference separator) is reported."""
    d = mission_dict(relations=[])
    d["robots"][0]["name"] = "r.1"
    one_problem(to_toml(d), "robots[0].name", "must not contain '.', got 'r.1'")


def test_communication_range_must_exceed_separation(mission_toml) -> None:
    """communication_range <= separation is reported with the separation."""
    text = mission_toml(mission={"separation": 5.0, "communication_range": 5.0})
    one_problem(text, "mission.communication_range", "must exceed separation (5.0 m), got 5.0")


def test_temporal_margin_must_be_positive(mission_toml) -> None:
    """temporal_margin <= 0 is reported."""
    one_problem(mission_toml(mission={"temporal_margin": 0.0}), "mission.temporal_margin", "must be > 0 [s], got 0.0")


def test_both_cost_weights_zero(mission_toml) -> None:
    """time = effort = 0 is reported: nothing to optimise."""
    one_problem(
        mission_toml(cost={"time": 0.0, "effort": 0.0}),
        "cost",
        "time and effort weights are both 0: nothing to optimise",
    )


def test_wrong_type(mission_toml) -> None:
    """A string where an integer is expected is reported with the value."""
    with pytest.raises(
        MissionError, match=re.escape(f"{SRC}: spline.order: ") + r".*integer.*" + re.escape("got 'six'")
    ):
        loads_mission(mission_toml(spline={"order": "six"}), source=SRC)


def test_boolean_is_not_a_number(mission_dict, to_toml) -> None:
    """A TOML boolean where a number is expected is rejected (the JSON Schema says type number)."""
    d = mission_dict()
    d["targets"][0]["radius"] = True
    with pytest.raises(MissionError, match=re.escape(f"{SRC}: targets[0].radius: ")):
        loads_mission(to_toml(d), source=SRC)


# --------------------------------------------------------------------------- many problems at once


def test_all_semantic_problems_reported_together(mission_dict, to_toml) -> None:
    """Several semantic problems in one file are all reported, one line each."""
    d = mission_dict(spline={"order": 3, "smoothness": 3})
    d["targets"][0]["radius"] = 0.0
    d["robots"][1]["activities"][0]["target"] = "nowhere"
    d["relations"][0]["second"] = "ghost.x"
    d["robots"][0]["max_input"] = [-1.0, 1.0]
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    err = info.value
    assert len(err.problems) == 5
    assert {p.path for p in err.problems} == {
        "spline.smoothness",
        "targets[0].radius",
        "robots[1].activities[0].target",
        "relations[0].second",
        "robots[0].max_input[0]",
    }
    lines = str(err).splitlines()
    assert len(lines) == 5 and all(line.startswith(f"{SRC}: ") for line in lines)
    with pytest.raises(MissionError, match=re.escape("unknown activity 'ghost.x' (robots: r1, r2)")):
        loads_mission(to_toml(d), source=SRC)


def test_all_schema_problems_reported_together(mission_dict, to_toml) -> None:
    """Several key/type problems in one file are all reported together."""
    d = mission_dict()
    d["mission"]["colour"] = "red"
    del d["targets"][1]["radius"]
    d["robots"][0]["start"] = [0.0, math.nan]
    d["relations"][0]["relation"] = "near"
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    assert len(info.value.problems) == 4
    assert {p.path for p in info.value.problems} == {
        "mission.colour",
        "targets[1].radius",
        "robots[0].start[1]",
        "relations[0].relation",
    }
    with pytest.raises(MissionError, match=re.escape(f"{SRC}: targets[1].radius: required key is missing")):
        loads_mission(to_toml(d), source=SRC)


# --------------------------------------------------------------------------- files that are not missions


def test_file_not_toml(tmp_path: Path) -> None:
    """A file that is not TOML is reported as such with the parser's position."""
    p = tmp_path / "x.toml"
    p.write_text("this is = not [toml\n", encoding="utf-8")
    with pytest.raises(MissionError, match="^" + re.escape(f"{p}: not valid TOML: ") + r".*line 1") as info:
        load_mission(p)
    assert len(info.value.problems) == 1


@pytest.mark.parametrize("content", ["", "   \n\n\t\n"])
def test_empty_file(tmp_path: Path, content: str) -> None:
    """An empty (or whitespace-only) file says what a mission needs."""
    p = tmp_path / "empty.toml"
    p.write_text(content, encoding="utf-8")
    with pytest.raises(
        MissionError,
        match="^" + re.escape(f"{p}: empty file; a mission needs at least [mission] name = ... and [[robots]]") + "$",
    ):
        load_mission(p)


def test_missing_file(tmp_path: Path) -> None:
    """A path that does not exist is reported as no such file, with where the bundled examples are."""
    p = tmp_path / "nope.toml"
    hint = " (`ntg examples` lists the bundled example missions)"
    with pytest.raises(MissionError, match="^" + re.escape(f"{p}: no such file{hint}") + "$"):
        load_mission(p)


def test_a_missing_file_named_like_an_example_names_the_example(tmp_path: Path) -> None:
    p = tmp_path / "unicycle_patrl.toml"
    with pytest.raises(
        MissionError,
        match=re.escape(
            f"{p}: no such file (bundled examples of a name like it: "
            "unicycle_patrol; `ntg examples --copy DIR` copies them)"
        ),
    ):
        load_mission(p)


def test_directory(tmp_path: Path) -> None:
    """A directory is reported as not a mission file."""
    with pytest.raises(
        MissionError, match="^" + re.escape(f"{tmp_path}: is a directory, expected a mission .toml file") + "$"
    ):
        load_mission(tmp_path)


def test_binary_file(tmp_path: Path) -> None:
    """A non-UTF-8 file is reported with the offending byte's offset."""
    p = tmp_path / "image.toml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    with pytest.raises(
        MissionError, match="^" + re.escape(f"{p}: not a UTF-8 text file (byte 0); expected TOML") + "$"
    ):
        load_mission(p)


def test_toml_without_mission_table(tmp_path: Path) -> None:
    """Valid TOML that is not a mission reports the missing [mission] table and the stray keys."""
    p = tmp_path / "pyproject.toml"
    p.write_text('[project]\nname = "x"\n', encoding="utf-8")
    with pytest.raises(MissionError, match=re.escape(f"{p}: mission: required key is missing")) as info:
        load_mission(p)
    assert {q.path for q in info.value.problems} == {"mission", "project"}


# --------------------------------------------------------------------------- Python-built missions


def _python_mission(**kw) -> Mission:
    robots = kw.pop(
        "robots",
        [
            Robot(
                name="r1",
                start=(0.0, 0.0),
                max_input=(10.0, 10.0),
                activities=[Activity(name="a1", target="t1", min_duration=1.0)],
            ),
            Robot(
                name="r2",
                start=(10.0, 0.0),
                max_input=(10.0, 10.0),
                activities=[Activity(name="a2", target="t2", min_duration=1.0)],
            ),
        ],
    )
    return Mission(
        mission=MissionHeader(name="tiny", description="two robots, two targets"),
        targets=[
            Target(name="t1", position=(100.0, 0.0), radius=5.0),
            Target(name="t2", position=(0.0, 100.0), radius=5.0),
        ],
        robots=robots,
        relations=kw.pop("relations", [Relation(first="r1.a1", relation="before", second="r2.a2")]),
        **kw,
    )


def test_python_built_mission_equals_toml_one(mission_toml) -> None:
    """A mission built from the models validates and equals the same mission loaded from TOML."""
    m = _python_mission()
    assert validate_mission(m) is m
    assert m.model_dump() == loads_mission(mission_toml()).model_dump()


def test_python_built_mission_reports_like_toml(mission_dict, to_toml) -> None:
    """validate_mission reports the same problems for a Python-built mission as the loader for TOML."""
    m = _python_mission(
        zones=[Zone(name="z", center=(0.0, 1.0), radius=2.0)],
        relations=[Relation(first="r1.a1", relation="meets", second="r9.a", min_gap=1.0)],
    )
    with pytest.raises(MissionError) as info:
        validate_mission(m)
    py = info.value
    assert py.source == "<string>"
    d = mission_dict(
        zones=[{"name": "z", "center": [0.0, 1.0], "radius": 2.0}],
        relations=[{"first": "r1.a1", "relation": "meets", "second": "r9.a", "min_gap": 1.0}],
    )
    with pytest.raises(MissionError) as info2:
        loads_mission(to_toml(d))
    assert py.problems == info2.value.problems
    assert len(py.problems) == 3
    with pytest.raises(
        MissionError, match=re.escape("<string>: robots[0].start: start [0.0, 0.0] is inside keep-out zone 'z'")
    ):
        validate_mission(m)


def test_python_built_mission_with_source(mission_toml) -> None:
    """A Python-built mission with a source names it in problems."""
    m = _python_mission(robots=[], relations=[], source="built-in")
    with pytest.raises(
        MissionError, match="^" + re.escape("built-in: robots: a mission needs at least one [[robots]] entry") + "$"
    ):
        validate_mission(m)


def test_activity_named_like_a_transit_is_rejected(mission_dict, to_toml) -> None:
    """An activity called 'to_<other activity>' would clash with that activity's transit segment."""
    d = mission_dict()
    acts = d["robots"][0]["activities"]
    acts.append({**acts[0], "name": f"to_{acts[0]['name']}"})
    with pytest.raises(MissionError, match=re.escape(f"is the name of the transit to '{acts[0]['name']}'")):
        loads_mission(to_toml(d), source=SRC)


def test_typo_and_cross_reference_errors_reported_together(mission_dict, to_toml) -> None:
    """A misspelt key and an unknown target in the same file are both reported in one pass."""
    d = mission_dict()
    d["mission"]["seperation"] = 5.0
    d["robots"][0]["activities"][0]["target"] = "zz"
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    text = str(info.value)
    assert "mission.seperation: unknown key 'seperation'" in text
    assert "robots[0].activities[0].target: unknown target 'zz'" in text
    assert len(info.value.problems) == 2


def test_bad_required_value_reports_only_the_type_error(mission_dict, to_toml) -> None:
    """When a required value is unusable the cross-reference checks are not guessed at."""
    d = mission_dict()
    d["targets"][0]["radius"] = "ten"
    d["robots"][0]["activities"][0]["target"] = "zz"
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    assert [p.path for p in info.value.problems] == ["targets[0].radius"]


def test_non_table_in_an_array_of_tables_is_reported_with_the_others(mission_dict, to_toml) -> None:
    """An element of [[robots]] that is not a table is named by index, with the problems after it, and
    no cross-reference is guessed at (without the robots every relation would be 'unknown')."""
    d = mission_dict()
    d["robots"] = [-0.0, {**d["robots"][1], "colour": "red"}]
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    assert [p.path for p in info.value.problems] == ["robots[0]", "robots[1].colour"]
    assert str(info.value).splitlines()[0] == f"{SRC}: robots[0]: expected a table, got -0.0"


@pytest.mark.parametrize(
    "table, value, message",
    [
        ("targets", ["t1", 3], "targets[0]: expected a table, got 't1'"),
        ("robots", "r1", "robots: expected an array, got 'r1'"),
        ("spline", 3, "spline: expected a table, got 3"),
    ],
)
def test_unusable_table_reports_only_the_type_error(mission_dict, to_toml, table, value, message) -> None:
    """A table or array of tables of the wrong type is reported alone: the names it declares are not guessed."""
    d = mission_dict()
    d[table] = value
    d["relations"][0]["second"] = "ghost.x"  # would be reported if the robots were readable
    with pytest.raises(MissionError) as info:
        loads_mission(to_toml(d), source=SRC)
    assert str(info.value).splitlines()[0] == f"{SRC}: {message}"
    assert all("ghost" not in p.message and "unknown target" not in p.message for p in info.value.problems)


def test_key_that_is_not_bare_is_quoted_in_the_path(mission_dict) -> None:
    """An unknown key with a dot or a newline is quoted as TOML writes it, so each problem stays one line."""
    d = mission_dict()
    d["mission"]["a.b\nc"] = 1
    with pytest.raises(
        MissionError, match="^" + re.escape(f'{SRC}: mission."a.b\\nc": unknown key "a.b\\nc" (valid: ')
    ):
        mission_from_dict(d, source=SRC)
