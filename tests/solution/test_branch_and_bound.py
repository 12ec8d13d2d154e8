"""Disjunctive relations: the branch and bound against brute force, its rejections, bounds, caps and output."""

from __future__ import annotations

import itertools
import json

import pytest
from typer.testing import CliRunner

import missions as small
import ntgdsl
from ntg_cli.main import app
from ntgdsl.errors import NoChoiceSolved, TemporalInconsistency
from ntgdsl.solution.branch_and_bound import branch_and_bound, convex_relaxation, is_convex
from ntgdsl.solve import solve
from ntgdsl.temporal.choices import Outcome, resolved_mission
from ntgdsl.verify import verify

runner = CliRunner()

CASES = {
    "pair": lambda: small.shared_target_pair(),
    "trio": lambda: small.shared_target_trio(),
    "trio_convex": lambda: small.shared_target_trio(separation=0.0),
}


def brute_force(mission: ntgdsl.Mission) -> dict[tuple[str, ...], float | None]:
    """Every choice solved one by one with the ordinary pipeline: its cost, or None when its timing cannot hold."""
    ks = [k for k, rel in enumerate(mission.relations) if rel.disjunctive]
    out: dict[tuple[str, ...], float | None] = {}
    for combo in itertools.product(*(mission.relations[k].alternatives for k in ks)):
        m = resolved_mission(mission, dict(zip(ks, combo, strict=True)))
        try:
            ntgdsl.check_temporal(m)
        except TemporalInconsistency:
            out[combo] = None
            continue
        sol = ntgdsl.solve(m)
        assert sol.converged, (combo, sol.result.message)
        out[combo] = sol.cost
    return out


class Spy:
    """solve_one that records every mission handed to the SQP and checks it is an ordinary, consistent one."""

    def __init__(self) -> None:
        self.missions: list[ntgdsl.Mission] = []

    def __call__(self, m, backend, on_iteration, v0=None):  # noqa: ANN001, ANN204
        assert not any(rel.disjunctive for rel in m.relations), "a disjunction reached the SQP"
        ntgdsl.check_temporal(m)  # raises on an inconsistent choice: the search must never solve one
        self.missions.append(m)
        return solve(m, backend, on_iteration, v0=v0)


@pytest.fixture(scope="module", params=list(CASES))
def case(request: pytest.FixtureRequest):
    mission = ntgdsl.loads_mission(CASES[request.param](), source=f"<{request.param}>")
    spy = Spy()
    return request.param, mission, branch_and_bound(mission, solve_one=spy), spy, brute_force(mission)


@pytest.mark.slow
def test_returns_the_minimum_over_all_choices(case) -> None:
    """The branch and bound's plan costs the minimum of the orders solved one by one, with that order's choice."""
    _, mission, sol, _, brute = case
    best = min(c for c in brute.values() if c is not None)
    assert sol.converged and sol.cost == pytest.approx(best, rel=1e-5)
    ks = [k for k, rel in enumerate(mission.relations) if rel.disjunctive]
    chosen = tuple(next(c.relation for c in sol.choices if c.index == k) for k in ks)
    assert brute[chosen] == pytest.approx(best, rel=1e-5)
    assert sol.search is not None and sol.search.proven and not sol.search.stopped


def test_never_solves_an_inconsistent_choice(case) -> None:
    """Every mission the search hands to the SQP is consistent (the spy checks); cyclic orders never get there,
    and at most one SQP solve per consistent choice and node is spent."""
    name, mission, sol, spy, brute = case
    assert spy.missions and len(spy.missions) == sol.search.solves
    if name.startswith("trio"):
        assert sum(c is None for c in brute.values()) == 2  # the two cyclic orders
    leaves = [m for m in spy.missions if len(m.relations) == len(mission.relations)]
    solved = {tuple(r.relation for r in m.relations) for m in leaves}
    for combo, cost in brute.items():
        if cost is None:
            assert combo not in solved


def test_the_plan_is_the_chosen_missions(case) -> None:
    """The solution keeps the mission as given, one choice per disjunctive statement, and verifies with them."""
    _, mission, sol, _, _ = case
    assert sol.mission is mission
    assert [c.index for c in sol.choices] == [k for k, rel in enumerate(mission.relations) if rel.disjunctive]
    for c in sol.choices:
        assert c.relation in c.allowed and c.allowed == mission.relations[c.index].alternatives
    assert [r.relation for r in sol.relations] == [c.relation for c in sol.choices]
    assert [r.relation for r in sol.transcription.mission.relations] == [c.relation for c in sol.choices]
    assert verify(sol).ok, str(verify(sol))
    d = sol.to_dict()
    assert d["choices"] == [c.to_dict() for c in sol.choices]
    assert d["branches"]["proven"] is True and d["branches"]["explored"] == len(d["branches"]["nodes"])
    assert sum(n["incumbent"] for n in d["branches"]["nodes"]) >= 1
    json.dumps(d, allow_nan=False)


def test_bounds_are_lower_bounds(case) -> None:
    """Every node's bound is at most the cost of every consistent choice below it (it is a relaxation's global
    optimum); pruned nodes' bounds are no lower than the returned cost."""
    _, mission, sol, _, brute = case
    ks = [k for k, rel in enumerate(mission.relations) if rel.disjunctive]
    for node in sol.search.nodes:
        if node.bound is None:
            continue
        decided = dict(node.decided)
        below = [
            c
            for combo, c in brute.items()
            if c is not None and all(decided.get(k, r) == r for k, r in zip(ks, combo, strict=True))
        ]
        assert all(node.bound <= c * (1 + 1e-6) for c in below), (node, below)
        if node.outcome is Outcome.PRUNED:
            assert node.bound >= sol.cost * (1 - 1e-6)


def test_convex_relaxation() -> None:
    """The relaxation drops separation, range, zones and formation distances and makes every robot a single
    integrator with its speed bound on each axis; a convex mission is its own relaxation."""
    m = small.load("di_two_targets")
    assert not is_convex(m)
    r = convex_relaxation(m)
    assert is_convex(r) and not r.zones and r.robots[0].dynamics == "single_integrator"
    assert r.robots[0].max_input == (4.0, 4.0) and r.robots[0].activities == m.robots[0].activities
    assert not ntgdsl.transcribe(r).terms
    trio = ntgdsl.loads_mission(small.shared_target_trio(separation=0.0))
    assert convex_relaxation(trio) is trio


def test_path_consistency_decides_without_branching() -> None:
    """With r1 before r2 and r2 before r3 written as basic relations, r1 {before, after} r3 is decided by path
    consistency: one choice, no branching."""
    text = small.shared_target_trio().replace(
        'first = "r1.look"\nrelation = ["before", "after"]\nsecond = "r2.look"',
        'first = "r1.look"\nrelation = "before"\nsecond = "r2.look"',
        1,
    )
    text = text.replace(
        'first = "r2.look"\nrelation = ["before", "after"]', 'first = "r2.look"\nrelation = "before"', 1
    )
    sol = ntgdsl.solve(ntgdsl.loads_mission(text))
    assert [(c.first, c.relation, c.second) for c in sol.choices] == [("r1.look", "before", "r3.look")]
    assert [n.outcome for n in sol.search.nodes] == [Outcome.LEAF]


def test_max_branches_caps_the_search() -> None:
    """max_branches = 4 stops the search: the best choice found so far, not proven; 1 solves no choice (an error)."""
    text = small.shared_target_trio()
    sol = ntgdsl.solve(ntgdsl.loads_mission(text.replace("[solver]\n", "[solver]\nmax_branches = 4\n")))
    assert sol.search.stopped == "max_branches" and not sol.search.proven and sol.search.solves == 4
    assert sol.converged and len(sol.choices) == 3
    with pytest.raises(NoChoiceSolved, match="max_branches = 1"):
        ntgdsl.solve(ntgdsl.loads_mission(text.replace("[solver]\n", "[solver]\nmax_branches = 1\n")))


def test_time_limit_caps_the_search(tmp_path) -> None:
    """A time limit reached before any choice is solved: no plan, exit 1 with the reason."""
    f = tmp_path / "quick.toml"
    f.write_text(small.shared_target_pair().replace("[solver]\n", "[solver]\ntime_limit = 1e-9\n"))
    with pytest.raises(NoChoiceSolved, match="time_limit"):
        ntgdsl.solve(ntgdsl.load_mission(f))
    r = runner.invoke(app, ["solve", "--no-log", str(f)])
    assert r.exit_code == 1 and "before it solved any choice" in r.stderr


def test_no_consistent_choice_is_a_timing_error(tmp_path) -> None:
    """r1 may look only in [7.5, 9.6] s and r2 must be done by 9.5 s (it arrives at 7.33 s): either fits alone,
    neither order fits both. `ntg check` and `ntg solve` exit 2 naming the statement and the windows, no SQP."""
    f = tmp_path / "tight.toml"
    f.write_text(
        small.shared_target_pair()
        .replace(
            '{ name = "look", target = "t", min_duration = 2.0 }, { name = "go"',
            '{ name = "look", target = "t", min_duration = 2.0, earliest_start = 7.5, latest_end = 9.6 }, '
            '{ name = "go"',
        )
        .replace(
            '{ name = "look", target = "t", min_duration = 2.0 }]\n\n[[relations]]',
            '{ name = "look", target = "t", min_duration = 2.0, latest_end = 9.5 }]\n\n[[relations]]',
        )
    )
    with pytest.raises(TemporalInconsistency) as e:
        ntgdsl.solve(ntgdsl.load_mission(f))
    assert e.value.cycle[0] == "r1.look {before, after} r2.look"
    assert {"r1.look latest_end 9.6 s", "r1.look earliest_start 7.5 s", "r2.look latest_end 9.5 s"} <= set(
        e.value.cycle
    )
    for cmd in (["check"], ["solve", "--no-log", "--json"]):
        r = runner.invoke(app, [*cmd, str(f)])
        assert r.exit_code == 2, r.output
        assert "inconsistent timing, these statements cannot all hold: r1.look {before, after} r2.look" in r.stderr
    assert json.loads(r.stdout)["cycle"] == e.value.cycle


def test_cli_solve_shows_the_choices(tmp_path) -> None:
    """`ntg solve` prints each chosen relation and the search's verdict; --json has choices and branches."""
    f = tmp_path / "pair.toml"
    f.write_text(small.shared_target_pair())
    r = runner.invoke(app, ["solve", "--no-log", str(f)])
    assert r.exit_code == 0, r.output
    assert "chose: r1.look before r2.look (of before, after)" in r.stdout
    assert "optimal among the choices: proven" in r.stdout
    r = runner.invoke(app, ["solve", "--no-log", "--json", str(f)])
    d = json.loads(r.stdout)
    assert d["choices"] == [
        {"first": "r1.look", "second": "r2.look", "relation": "before", "allowed": ["before", "after"], "index": 0}
    ]
    assert d["branches"]["proven"] is True and d["branches"]["stopped"] == ""


def test_a_load_time_contradiction_rejects_a_choice_without_sqp() -> None:
    """r1.look {after, equals} r2.look with separation 5 m in a target of radius 2 m: 'equals' puts both robots in
    it at once, which the load-time check shows impossible; the search never hands it to the SQP."""
    text = small.shared_target_pair(separation=5.0).replace(
        'relation = ["before", "after"]', 'relation = ["after", "equals"]'
    )
    spy = Spy()
    sol = branch_and_bound(ntgdsl.loads_mission(text), solve_one=spy)
    assert [c.relation for c in sol.choices] == ["after"] and sol.search.proven
    assert all(rel.relation != "equals" for m in spy.missions for rel in m.relations)
    impossible = [n for n in sol.search.nodes if n.outcome is Outcome.IMPOSSIBLE]
    assert [n.decided for n in impossible] == [((0, "equals"),)]
    assert "at one instant" in impossible[0].detail
