"""The Python API as a Python user meets it: one validation path for a mission built in code, results as
arrays and tables, short reprs and notebook views, type hints that resolve."""

from __future__ import annotations

import doctest
import inspect
import os
import typing
from pathlib import Path

import numpy as np
import pytest

import ntgdsl
from ntgdsl.mission import Activity, Mission, MissionHeader, Relation, Robot, Target
from ntgdsl.replanning.replanned import ReplannedSolution
from ntgdsl.verify import verify

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "lian_murray_2003.toml"


def two_robots(**changes: object) -> Mission:
    """Two single-integrator robots, one target each, r1's visit before r2's (valid unless ``changes`` break it)."""
    targets = [Target(name="a", position=(50.0, 0.0), radius=5.0), Target(name="b", position=(50.0, 40.0), radius=5.0)]
    robots = [
        Robot(
            name="r1",
            start=(0.0, 0.0),
            max_input=(5.0, 5.0),
            activities=[Activity(name="look", target="a", min_duration=1.0)],
        ),
        Robot(
            name="r2",
            start=(0.0, 40.0),
            max_input=(5.0, 5.0),
            activities=[Activity(name="look", target="b", min_duration=1.0)],
        ),
    ]
    relations = [Relation(first="r1.look", relation="before", second="r2.look")]
    fields: dict[str, object] = {"targets": targets, "robots": robots, "relations": relations}
    fields.update(changes)
    return Mission(mission=MissionHeader(name="pair"), **fields)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def paper() -> ntgdsl.Solution:
    return ntgdsl.solve(PAPER)


# ------------------------------------------------------------------ one validation path
def test_a_valid_mission_built_in_python_solves_and_verifies() -> None:
    sol = ntgdsl.solve(two_robots())
    assert sol.converged and verify(sol).ok
    (s1,) = [s for s in sol.robots()[0].segments if s.name == "look"]
    (s2,) = [s for s in sol.robots()[1].segments if s.name == "look"]
    assert s1.end <= s2.start + 1e-6  # r1.look before r2.look


def test_an_unknown_robot_in_a_relation_is_a_mission_error_naming_the_key() -> None:
    bad = two_robots(relations=[Relation(first="r9.look", relation="before", second="r2.look")])
    with pytest.raises(ntgdsl.MissionError, match=r"relations\[0\]\.first: .*'r9"):
        ntgdsl.solve(bad)


def test_an_unknown_target_is_a_mission_error_naming_the_key() -> None:
    robots = [
        Robot(
            name="r1",
            start=(0.0, 0.0),
            max_input=(5.0, 5.0),
            activities=[Activity(name="look", target="zz", min_duration=1.0)],
        )
    ]
    with pytest.raises(ntgdsl.MissionError, match=r"robots\[0\]\.activities\[0\]\.target: .*'zz'"):
        ntgdsl.solve(two_robots(robots=robots, relations=[]))


def test_a_negative_radius_is_a_mission_error_not_an_infeasible_plan() -> None:
    targets = [Target(name="a", position=(50.0, 0.0), radius=-5.0), Target(name="b", position=(50.0, 40.0), radius=5.0)]
    with pytest.raises(ntgdsl.MissionError, match=r"targets\[0\]\.radius: must be > 0"):
        ntgdsl.solve(two_robots(targets=targets))


def test_solve_takes_a_path_as_str_or_pathlike(paper: ntgdsl.Solution) -> None:
    by_str = ntgdsl.solve(str(PAPER))
    assert by_str.converged and by_str.cost == pytest.approx(paper.cost, rel=1e-9)
    assert paper.mission.source == str(PAPER)


def test_solve_of_a_missing_file_names_it() -> None:
    with pytest.raises(ntgdsl.MissionError, match=r"nope\.toml: no such file"):
        ntgdsl.solve(ROOT / "missions" / "nope.toml")


def test_solve_of_something_else_says_what_it_takes() -> None:
    with pytest.raises(TypeError, match=r"takes a Mission .* or the path of a mission \.toml file, not int"):
        ntgdsl.solve(42)  # type: ignore[arg-type]


# ------------------------------------------------------------------ results as arrays and tables
def test_sample_at_one_time_is_the_array_sample_there(paper: ntgdsl.Solution) -> None:
    one = paper.sample(3.5)
    many = paper.sample(np.array([1.0, 3.5]))
    for robot, st in one.items():
        assert isinstance(st["x"], float) and isinstance(st["segment"], str)
        for key in ("x", "y", "vx", "vy"):
            assert st[key] == pytest.approx(many[robot][key][1], abs=1e-12)
        assert st["segment"] == many[robot]["segment"][1]


def test_to_numpy_round_trips_the_sampled_positions(paper: ntgdsl.Solution) -> None:
    t = np.linspace(0.0, paper.horizon, 41)
    table = paper.to_numpy(t)
    states = paper.sample(t)
    assert len(table) == len(t) * len(paper.mission.robots)
    for robot, st in states.items():
        rows = table[table["robot"] == robot]
        np.testing.assert_array_equal(rows["t"], t)
        for key in ("x", "y", "vx", "vy"):
            np.testing.assert_allclose(rows[key], st[key], atol=1e-12)
        assert list(rows["segment"]) == list(st["segment"])
    # each sample's activity is its segment's, or none once the robot is done
    plans = {(rp.name, s.name): s.activity for rp in paper.robots() for s in rp.segments}
    for row in table:
        assert row["activity"] == plans.get((str(row["robot"]), str(row["segment"])), "")


def test_to_numpy_by_default_covers_the_horizon_at_ten_hertz(paper: ntgdsl.Solution) -> None:
    t = np.unique(paper.to_numpy()["t"])
    assert t[0] == 0.0 and t[-1] == pytest.approx(paper.horizon)
    assert np.diff(t).max() <= 0.1 + 1e-12


def test_to_pandas_round_trips_the_sampled_positions(paper: ntgdsl.Solution) -> None:
    pytest.importorskip("pandas", reason="the pandas extra")
    t = np.array([0.0, 2.0, 10.0])
    df = paper.to_pandas(t)
    assert list(df.columns) == ["t", "robot", "x", "y", "vx", "vy", "segment", "activity"]
    st = paper.sample(t)["uav2"]
    sub = df[df["robot"] == "uav2"]
    np.testing.assert_allclose(sub["x"].to_numpy(), st["x"], atol=1e-12)
    np.testing.assert_allclose(sub["y"].to_numpy(), st["y"], atol=1e-12)


def test_a_replanned_plan_samples_and_tabulates_like_a_plan(paper: ntgdsl.Solution) -> None:
    new = ntgdsl.replan(paper, 5.0)
    assert isinstance(new, ReplannedSolution)
    one, many = new.sample(7.0), new.sample([7.0])
    assert one["uav1"]["x"] == pytest.approx(many["uav1"]["x"][0], abs=1e-12)
    table = new.to_numpy([7.0])
    assert table[table["robot"] == "uav1"]["x"][0] == pytest.approx(one["uav1"]["x"], abs=1e-12)


# ------------------------------------------------------------------ notebooks
def test_reprs_are_one_short_line_and_html_views_exist(paper: ntgdsl.Solution) -> None:
    report = verify(paper)
    replanned = ntgdsl.replan(paper, 5.0)
    m = paper.mission
    distributed = ntgdsl.solve(m.model_copy(update={"solver": m.solver.model_copy(update={"mode": "distributed"})}))
    for obj in (paper, paper.mission, report, replanned, distributed):
        text = repr(obj)
        assert "\n" not in text and len(text) < 200, text
    assert repr(distributed).startswith("DistributedSolution('lian_murray_2003', converged")
    sim = ntgdsl.simulate(m, [], period=100.0)
    assert repr(sim) == "Simulation('lian_murray_2003', completed, 1 re-solves, 0 events, noise 0 m)"
    assert repr(paper).startswith("Solution('lian_murray_2003', converged, cost 1303.5, 6 iterations, 3 robots")
    assert repr(report) == "Report('lian_murray_2003', OK, 8/8 checks passed)"
    for obj in (paper, paper.mission, report):
        page = obj._repr_html_()
        assert page.startswith("<table>") and page.endswith("</table>")
    assert paper._repr_html_().count("<tr>") == 1 + sum(len(rp.segments) for rp in paper.robots())


def test_html_views_escape_names() -> None:
    base = two_robots(relations=[])
    m = base.model_copy(update={"robots": [base.robots[0].model_copy(update={"name": "<b>r1</b>"}), base.robots[1]]})
    assert "<b>r1</b>" not in m._repr_html_() and "&lt;b&gt;r1&lt;/b&gt;" in m._repr_html_()


# ------------------------------------------------------------------ typing for tools
def public_callables() -> list[tuple[str, object]]:
    """Every public function, and every public method, property and ``__init__`` of every public class."""
    out: list[tuple[str, object]] = []
    for name in ntgdsl.__all__:
        obj = getattr(ntgdsl, name)
        if inspect.isclass(obj):
            for member, f in vars(obj).items():
                if isinstance(f, property) and f.fget is not None and not member.startswith("_"):
                    out.append((f"{name}.{member}", f.fget))
                elif inspect.isfunction(f) and (not member.startswith("_") or member == "__init__"):
                    out.append((f"{name}.{member}", f))
        elif callable(obj):
            out.append((name, obj))
    return out


def test_type_hints_resolve_on_every_public_callable() -> None:
    unresolved = []
    for name, f in public_callables():
        try:
            typing.get_type_hints(f)
        except NameError as e:
            unresolved.append(f"{name}: {e}")
    assert not unresolved
    assert typing.get_type_hints(ntgdsl.solve)["mission"] == Mission | str | os.PathLike[str]


def test_the_docstring_examples_run(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    finder = doctest.DocTestFinder()
    ran = 0
    for f in (ntgdsl.solve, ntgdsl.Solution.sample):
        for test in finder.find(f, globs={"ntgdsl": ntgdsl}):
            ran += len(test.examples)
            runner.run(test)
    assert ran >= 4 and runner.failures == 0


# ------------------------------------------------------------------ infeasibility names what cannot hold
def test_an_infeasible_user_constraint_is_named_in_the_plans_message() -> None:
    model = ntgdsl.Model(two_robots(relations=[]))
    model.add_constraint(model.duration("r1", "look") <= 0.5, name="short_look")  # min_duration is 1 s
    sol = model.solve()
    assert sol.status is ntgdsl.Status.INFEASIBLE and not sol.converged
    assert "user constraint 'short_look'" in sol.result.message
    assert "the timing (durations, windows, relations)" in sol.result.message
    assert "target regions" not in sol.result.message


def test_user_constraints_that_hold_are_not_named() -> None:
    model = ntgdsl.Model(two_robots(relations=[]))
    model.add_constraint(model.duration("r1", "look") >= 3.0, name="long_look")
    sol = model.solve()
    assert sol.converged and "long_look" not in sol.result.message
    assert sol.durations[[s.gid for s in model.timeline.segments if (s.robot, s.name) == ("r1", "look")]] >= 3.0 - 1e-6


def test_every_entry_point_validates_a_mission_built_in_python(paper: ntgdsl.Solution) -> None:
    bad = two_robots(relations=[Relation(first="r1.look", relation="before", second="r2.nap")])
    match = r"relations\[0\]\.second: .*'r2\.nap'"
    with pytest.raises(ntgdsl.MissionError, match=match):
        ntgdsl.Model(bad)
    with pytest.raises(ntgdsl.MissionError, match=match):
        ntgdsl.solve_distributed(bad)
    with pytest.raises(ntgdsl.MissionError, match=match):
        ntgdsl.simulate(bad, [])
    zones = [ntgdsl.Zone(name="popup", center=(90.0, 160.0), radius=-10.0)]
    with pytest.raises(ntgdsl.MissionError, match=r"zones\[0\]\.radius: must be > 0"):
        ntgdsl.replan(paper, 5.0, paper.mission.model_copy(update={"zones": zones}))


def test_a_model_shows_its_mission_and_terms_in_one_line() -> None:
    model = ntgdsl.Model(two_robots(relations=[]))
    assert repr(model) == "Model('pair', 2 robots, constraints: none, costs: none)"
    model.add_constraint(model.duration("r1", "look") >= 3.0, name="long_look")
    model.add_cost(model.duration("r2", "look"), name="quick")
    assert repr(model) == "Model('pair', 2 robots, constraints: long_look, costs: quick)"


def test_every_entry_point_takes_a_path_and_says_what_else_it_takes(paper: ntgdsl.Solution) -> None:
    assert ntgdsl.Model(PAPER).mission == paper.mission
    assert ntgdsl.replan(paper, 5.0, str(PAPER)).converged
    for entry, call in (
        ("ntgdsl.Model", lambda: ntgdsl.Model(3.5)),  # type: ignore[arg-type]
        ("ntgdsl.simulate", lambda: ntgdsl.simulate([], [])),  # type: ignore[arg-type]
        ("ntgdsl.solve_distributed", lambda: ntgdsl.solve_distributed({})),  # type: ignore[arg-type]
    ):
        with pytest.raises(TypeError, match=rf"{entry} takes a Mission .* not (float|list|dict)"):
            call()


def test_a_table_set_by_model_copy_is_validated_too(paper: ntgdsl.Solution) -> None:
    """pydantic's model_copy(update=...) takes values as given (a dict for a table): the entry points check them
    as a file's, and plan a well-formed one."""
    m = paper.mission
    ok = m.model_copy(update={"solver": {"max_iterations": 3}})
    assert ntgdsl.solve(ok).result.iterations <= 3
    bad = m.model_copy(update={"solver": {"max_iterations": -3}})
    with pytest.raises(ntgdsl.MissionError, match=r"solver\.max_iterations: must be >= 1, got -3"):
        ntgdsl.solve(bad)
    with pytest.raises(ntgdsl.MissionError, match=r"targets\[0\]\.radius: must be > 0 \[m\], got -1"):
        ntgdsl.Model(m.model_copy(update={"targets": [{"name": "a", "position": (1.0, 2.0), "radius": -1.0}]}))
