"""The Python modeling API (ntgdsl.Model): expressions, compiled user terms, solving, refusals, verify."""

from __future__ import annotations

import json
import re

import cvxpy as cp
import numpy as np
import pytest
from scipy.interpolate import BSpline

import missions as small
import ntgdsl
from ntgdsl.errors import LogFileError, ModelError
from ntgdsl.model.model import Model
from ntgdsl.sqp.result import Status
from ntgdsl.transcription.transcription import transcribe
from ntgdsl.verify import trajectories, verify

PAPER = "missions/lian_murray_2003.toml"


def piece(solution: ntgdsl.Solution, robot: str, segment: str):
    """The independently rebuilt scipy piece of one segment (ntgdsl.verify.trajectory)."""
    traj = next(t for t in trajectories(solution) if t.robot == robot)
    return next(p for p in traj.pieces if p.name == segment)


def random_point(model: Model, seed: int = 0) -> np.ndarray:
    """NLP variables with coefficients ~ N(0, 30^2) [m] and durations in [1, 5] s."""
    rng = np.random.default_rng(seed)
    x = 30.0 * rng.standard_normal(model.layout.n)
    x[model.layout.T_slice] = rng.uniform(1.0, 5.0, model.layout.T_slice.stop - model.layout.T_slice.start)
    return x


# --------------------------------------------------------------------------- expressions


def test_expressions_evaluate_like_scipy_splines():
    """position, derivative and control_points at random coefficients equal scipy's B-spline of the segment."""
    model = Model(small.load("two_robots_before"))
    x = random_point(model)
    model.variable.value = x
    sp_ = model.mission.spline
    cols = model.layout.cols(model._segment("r2", "to_look"))
    tau = np.linspace(0.0, 1.0, 7)
    knots = model.basis.knots
    bx, by = (BSpline(knots, x[c], sp_.order - 1) for c in (cols.x, cols.y))
    assert model.position("r2", "to_look", tau).shape == (7, 2)
    np.testing.assert_allclose(model.position("r2", "to_look", tau).value, np.stack([bx(tau), by(tau)], 1), atol=1e-9)
    for k in (1, 2, 3):
        want = np.stack([bx.derivative(k)(tau), by.derivative(k)(tau)], 1)
        np.testing.assert_allclose(model.derivative("r2", "to_look", tau, k).value, want, rtol=1e-9, atol=1e-7)
    np.testing.assert_allclose(model.control_points("r2", "to_look").value, np.stack([x[cols.x], x[cols.y]], 1))
    assert model.position("r2", "to_look", 0.5).shape == (1, 2)


def test_times_are_sums_of_durations():
    """duration is the segment's T; start and end sum the robot's durations up to it; the first start is 0."""
    model = Model(ntgdsl.load_mission(PAPER))
    x = random_point(model, 1)
    model.variable.value = x
    T = x[model.layout.T_slice]
    gids = [model._segment("uav1", s) for s in model.segments("uav1")]
    assert model.duration("uav1", "look_b").value == pytest.approx(T[gids[3]])
    assert model.start("uav1", "look_b").value == pytest.approx(T[gids[:3]].sum())
    assert model.end("uav1", "look_b").value == pytest.approx(T[gids[:4]].sum())
    assert model.start("uav1", "to_look_a").value == 0.0


def test_wrong_names_list_the_valid_ones():
    """An unknown robot lists the robots; an unknown segment lists that robot's segments; bad tau and order say why."""
    model = Model(ntgdsl.load_mission(PAPER))
    with pytest.raises(ModelError, match=re.escape("unknown robot 'uav9' (robots: uav1, uav2, uav3)")):
        model.position("uav9", "look_b", 0.5)
    with pytest.raises(
        ModelError,
        match=re.escape(
            "unknown segment 'look_z' of robot 'uav2' (its segments: to_strike_b, strike_b, to_hold_d, hold_d)"
        ),
    ):
        model.duration("uav2", "look_z")
    with pytest.raises(ModelError, match=r"tau must lie in \[0, 1\].*1\.5"):
        model.position("uav1", "look_b", [0.2, 1.5])
    with pytest.raises(ModelError, match=r"order must be an integer in \[0, 5\]"):
        model.derivative("uav1", "look_b", 0.5, 6)
    model.add_constraint(model.duration("uav1", "look_b") <= 9, name="x")
    with pytest.raises(ModelError, match="the name 'x' is taken"):
        model.add_constraint(model.duration("uav1", "look_b") <= 8, name="x")


# --------------------------------------------------------------------------- compilation


@pytest.mark.slow
def test_compiled_rows_equal_cvxpys_evaluation():
    """Every compiled row block A v - upper equals CVXPY's own value of lhs - rhs at random points, and
    QuadraticCost equals CVXPY's value of the cost."""
    model = Model(small.load("two_robots_before"))
    tau = np.linspace(0.1, 0.9, 5)
    pos = model.position("r1", "to_strike", tau)
    cons = [
        pos @ np.array([[1.0, 2.0], [3.0, -4.0]]) <= 7.0,
        model.derivative("r1", "to_strike", tau, 2)[:, 1] >= -3.0 * model.duration("r1", "to_strike"),
        model.control_points("r2", "look", 1) == 0.0,
        model.start("r2", "look") - model.end("r1", "strike") >= 1.0,
        cp.sum(model.position("r2", "to_look", [0.25, 0.75])) + 0.5 * model.duration("r2", "look") <= 40.0,
    ]
    blocks = [model.add_constraint(c, name=f"c{i}") for i, c in enumerate(cons)]
    cost_expr = (
        cp.sum_squares(pos - model.position("r2", "to_look", tau))
        + 3.0 * model.duration("r1", "strike")
        + cp.square(model.start("r2", "look") - 4.0)
    )
    cost = model.add_cost(cost_expr)
    for seed in range(3):
        x = random_point(model, seed)
        model.variable.value = x
        for c, rows in zip(cons, blocks, strict=True):
            want = np.asarray(c.expr.value, dtype=float).ravel(order="F")
            np.testing.assert_allclose(rows.A @ x - rows.upper, want, rtol=1e-12, atol=1e-9)
        assert cost.value(x) == pytest.approx(cost_expr.value, rel=1e-12)
    assert blocks[2].lower.tolist() == blocks[2].upper.tolist()  # an equality
    assert np.all(np.isneginf(blocks[0].lower))
    assert blocks[3].robots == ("r1", "r2")
    assert blocks[0].elements[:2] == ("c0[0, 0]", "c0[1, 0]")


def test_user_cost_is_in_the_cost_its_gradient_and_hessian():
    """A user cost coupling two robots enters the transcription's cost; its gradient and the fixed-pattern Hessian
    (upper triangle, diagonal kept) match finite differences."""
    model = Model(small.load("two_robots_before"))
    expr = (
        cp.sum_squares(model.position("r1", "to_strike", [0.3]) - model.position("r2", "to_look", [0.6]))
        + 2.0 * model.duration("r1", "strike")
        + cp.square(model.start("r2", "look") - model.end("r1", "to_strike"))
    )
    model.add_cost(expr)
    tr, base = model.transcription(), transcribe(model.mission)
    x = random_point(model, 3)
    model.variable.value = x
    assert tr.cost(x) == pytest.approx(base.cost(x) + expr.value, rel=1e-12)
    f, g, H = tr.cost_derivatives(x)
    assert f == pytest.approx(tr.cost(x), rel=1e-12)
    assert np.array_equal(H.indices[H.indptr[1:] - 1], np.arange(tr.layout.n))  # diagonal last in every column
    h = 1e-6
    fd_g = np.array([(tr.cost(x + h * e) - tr.cost(x - h * e)) / (2 * h) for e in np.eye(tr.layout.n)])
    np.testing.assert_allclose(g, fd_g, rtol=1e-6, atol=1e-5)
    Hf = H.toarray()
    Hf = Hf + np.triu(Hf, 1).T
    fd_H = np.array(
        [(tr.cost_derivatives(x + h * e)[1] - tr.cost_derivatives(x - h * e)[1]) / (2 * h) for e in np.eye(tr.layout.n)]
    )
    np.testing.assert_allclose(Hf, fd_H, rtol=1e-5, atol=1e-5)
    _, _, H2 = tr.cost_derivatives(x + 1.0)
    assert np.array_equal(H.indices, H2.indices) and np.array_equal(H.indptr, H2.indptr)


# --------------------------------------------------------------------------- solving


def test_binding_constraint_changes_the_plan_and_holds():
    """r1 flies straight to t1 = (20, 10) (y = 5 halfway); y(0.5) >= 8 binds: the plan moves, the constraint holds
    at its tau to 1e-6 on the independently rebuilt trajectory, and verify reports it by name."""
    mission = small.load("one_robot_one_target")
    free = Model(mission).solve()
    y_free = piece(free, "r1", "to_look").position([0.5])[0, 1]
    assert y_free < 6.0
    model = Model(mission)
    model.add_constraint(model.position("r1", "to_look", [0.5])[0, 1] >= 8.0, name="bridge")
    sol = model.solve()
    assert sol.status is Status.CONVERGED
    y = piece(sol, "r1", "to_look").position([0.5])[0, 1]
    assert y >= 8.0 - 1e-6 and y == pytest.approx(8.0, abs=1e-6)  # binding
    assert sol.cost > free.cost
    report = verify(sol)
    assert report.ok, str(report)
    assert "user:bridge" in report and "user:bridge" in str(report)
    assert report["user:bridge"].worst == pytest.approx(0.0, abs=1e-6)


def test_a_plan_with_python_terms_is_not_re_solved_without_them():
    """ntgdsl.replanning.replan of a Model's plan refuses, naming its terms (a re-solve used to drop them silently: the
    bridge's y >= 8 at mid-transit was lost); a Model without terms re-solves as any plan."""
    from ntgdsl.errors import ReplanError

    mission = small.load("one_robot_one_target")
    model = Model(mission)
    model.add_constraint(model.position("r1", "to_look", [0.5])[0, 1] >= 8.0, name="bridge")
    model.add_cost(cp.square(model.duration("r1", "look") - 3.0))
    sol = model.solve()
    assert sol.converged
    from ntgdsl.replanning.replanned import as_replanned, postponed

    for plan in (sol, as_replanned(sol), postponed(sol, "r1", 0.5, 0.2)):  # wrapped, it is still the Model's plan
        with pytest.raises(ReplanError, match=r"terms added in Python \(constraint 'bridge', a cost\).*will not drop"):
            ntgdsl.replan(plan, 1.0)
    plain = Model(mission).solve()
    assert ntgdsl.replan(plain, 1.0).converged


def test_python_terms_hold_in_every_choice_of_a_disjunctive_mission():
    """A mission with an either-order statement is planned by branch and bound; the Model's constraint and cost
    go into every choice's solve (they were dropped: the plan had no user terms and broke the constraint)."""
    mission = small.load(small.shared_target_pair)
    free = Model(mission).solve()
    y_free = piece(free, "r2", "to_look").position([0.5])[0, 1]
    model = Model(mission)
    model.add_constraint(model.position("r2", "to_look", [0.5])[0, 1] >= y_free + 5.0, name="detour")
    sol = model.solve()
    assert sol.converged and sol.choices and sol.transcription.user is not None
    assert piece(sol, "r2", "to_look").position([0.5])[0, 1] >= y_free + 5.0 - 1e-6
    report = verify(sol)
    assert report.ok and "user:detour" in report, str(report)


def test_corridor_on_control_points_holds_at_every_instant():
    """An affine bound on every control point of the paper's uav3 transit to c (x - y >= -90 m, which its free path
    breaks near c) holds on the whole path, sampled densely."""
    model = Model(ntgdsl.load_mission(PAPER))
    cpts = model.control_points("uav3", "to_strike_c")
    model.add_constraint(cpts[:, 0] - cpts[:, 1] >= -90.0, name="half_plane")
    sol = model.solve()
    assert sol.converged and verify(sol).ok
    tau = np.linspace(0.0, 1.0, 2001)
    p = piece(sol, "uav3", "to_strike_c").position(tau)
    assert (p[:, 0] - p[:, 1]).min() >= -90.0 - 1e-6
    free = ntgdsl.solve(ntgdsl.load_mission(PAPER))
    q = piece(free, "uav3", "to_strike_c").position(tau)
    assert (q[:, 0] - q[:, 1]).min() < -91.0


def test_affine_cost_has_its_known_optimum():
    """One robot, one action with min_duration 1 s: the action costs T^2 (it sits still: no effort), so its optimum
    is T = 1 s; adding -10 T moves it to the minimum of T^2 - 10 T, T = 5 s."""
    mission = small.load("one_robot_one_target")
    base = Model(mission).solve()
    g = base.transcription.timeline.action("r1", "look").gid
    assert base.durations[g] == pytest.approx(1.0, abs=1e-6)
    model = Model(mission)
    model.add_cost(-10.0 * model.duration("r1", "look"))
    sol = model.solve()
    assert sol.converged
    assert sol.durations[g] == pytest.approx(5.0, abs=1e-4)
    # the transit is untouched: the action's length does not enter its cost or rows
    assert sol.durations[g - 1] == pytest.approx(base.durations[g - 1], rel=1e-4)


def test_quadratic_cost_has_its_known_optimum():
    """(T - 3)^2 added to the action's T^2 puts the optimum at T = 3/2 s; its value counts in the plan's cost."""
    mission = small.load("one_robot_one_target")
    model = Model(mission)
    expr = cp.square(model.duration("r1", "look") - 3.0)
    model.add_cost(expr)
    sol = model.solve()
    g = sol.transcription.timeline.action("r1", "look").gid
    assert sol.converged
    assert sol.durations[g] == pytest.approx(1.5, abs=1e-4)
    model.variable.value = sol.v
    assert sol.cost == pytest.approx(transcribe(mission).cost(sol.v) + expr.value, rel=1e-12)


def test_position_cost_pulls_the_way_expected():
    """A cost on the distance of the action's position to t1's centre moves the robot deeper into the target."""
    mission = small.load("one_robot_one_target")
    centre = np.array([20.0, 10.0])
    base = Model(mission).solve()
    model = Model(mission)
    model.add_cost(100.0 * cp.sum_squares(model.position("r1", "look", [0.0]) - centre))
    sol = model.solve()
    d0 = np.linalg.norm(piece(base, "r1", "look").position([0.0])[0] - centre)
    d1 = np.linalg.norm(piece(sol, "r1", "look").position([0.0])[0] - centre)
    assert sol.converged and d0 > 1.5 and d1 < 0.2 * d0


def test_violated_user_constraint_fails_its_check():
    """A user bound that contradicts min_duration leaves no plan; verify's user:<name> check fails, by name."""
    model = Model(small.load("one_robot_one_target"))
    model.add_constraint(model.duration("r1", "look") <= 0.5, name="too_short")
    sol = model.solve()
    assert sol.status is Status.INFEASIBLE
    report = verify(sol)
    assert not report["user:too_short"].ok
    assert "too_short" in report["user:too_short"].detail


@pytest.mark.slow
def test_solution_works_as_any_plan(tmp_path):
    """A Model's solution writes an MCAP log that reads back, plots, and gives the same JSON object."""
    from ntgdsl.io.mcap_ import read_mcap, write_mcap
    from ntgdsl.plot.picture import plot_log, plot_solution

    model = Model(small.load("one_robot_one_target"))
    model.add_constraint(model.position("r1", "to_look", [0.5])[0, 1] >= 8.0, name="bridge")
    sol = model.solve(backend="osqp")
    assert sol.converged and sol.result.backend == "osqp"
    json.dumps(sol.to_dict())
    path = write_mcap(sol, tmp_path / "bridge.mcap")
    log = read_mcap(path)
    assert log.plan["status"] == "converged"
    assert plot_solution(sol, tmp_path / "a.png").stat().st_size > 0
    assert plot_log(log, tmp_path / "b.png").stat().st_size > 0


def test_iteration_callback_and_transcription_labels():
    """The user rows carry their kind user:<name>, robots and segments; on_iteration sees every iteration."""
    model = Model(small.load("two_robots_before"))
    model.add_constraint([model.duration("r1", "strike") >= 2.0, model.end("r2", "look") <= 30.0], name="timing")
    tr = model.transcription()
    kinds = tr.labels.kinds()
    rows = np.flatnonzero(kinds == "user:timing")
    assert len(rows) == 2
    assert tr.labels[rows[0]].robots == ("r1", "r2") and tr.labels[rows[1]].detail == "timing[1]"
    seen = []
    sol = model.solve(on_iteration=seen.append)
    assert len(seen) == sol.iterations > 0


# --------------------------------------------------------------------------- refusals


@pytest.fixture(scope="module")
def paper_model() -> Model:
    return Model(ntgdsl.load_mission(PAPER))


def _refusals(m: Model):
    p = m.position("uav1", "to_look_b", [0.5])
    T = m.duration("uav1", "to_look_b")
    c = np.array([200.0, 120.0])
    return {
        "product": (lambda: m.add_constraint(p[0, 0] * T <= 3.0), r"not DCP: .*product"),
        "soc": (lambda: m.add_constraint(cp.norm(p[0] - c) <= 3.0), r"convex but not quadratic: it uses norm"),
        "soc_object": (lambda: m.add_constraint(cp.SOC(T, p[0] - c)), r"SOC constraints are not supported"),
        "quadratic_constraint": (
            lambda: m.add_constraint(cp.sum_squares(p[0] - c) <= 9.0),
            r"convex quadratic constraint is not supported",
        ),
        "quadratic_equality": (lambda: m.add_constraint(cp.square(T) == 4.0), r"an equality needs both sides affine"),
        "concave_le": (lambda: m.add_constraint(-cp.square(T) <= -4.0), r"not DCP: concave <= constant"),
        "abs": (lambda: m.add_constraint(cp.abs(p[0, 0] - 200.0) <= 3.0), r"two affine constraints"),
        "constant": (lambda: m.add_constraint(cp.Constant(1.0) <= 2.0), r"does not depend on the model's variables"),
        "numpy_bool": (lambda: m.add_constraint(np.ones(2) <= 2.0), r"expected a CVXPY constraint"),
        "foreign": (lambda: m.add_constraint(cp.Variable() + T <= 3.0), r"not this model's"),
        "parameter": (lambda: m.add_constraint(cp.Parameter(value=2.0) * T <= 3.0), r"parameters"),
        "cost_concave": (lambda: m.add_cost(-cp.sum_squares(p)), r"the cost is concave"),
        "cost_product": (lambda: m.add_cost(p[0, 0] * T), r"not DCP"),
        "cost_norm": (lambda: m.add_cost(cp.norm(p[0] - c)), r"convex but not quadratic: it uses norm"),
        "cost_huber": (lambda: m.add_cost(cp.huber(p[0, 0] - 200.0)), r"not those of one quadratic"),
        "cost_vector": (lambda: m.add_cost(p[0]), r"must be a scalar"),
        "cost_abs": (lambda: m.add_cost(cp.abs(T - 3.0)), r"convex but not quadratic: it uses abs"),
    }


@pytest.mark.parametrize("case", sorted(_refusals(Model(ntgdsl.load_mission(PAPER)))))
def test_unsupported_terms_are_refused_with_the_reason(paper_model, case):
    """Non-DCP, cone, non-quadratic, quadratic-constraint, constant and foreign terms raise ModelError saying why."""
    add, why = _refusals(paper_model)[case]
    with pytest.raises(ModelError, match=why):
        add()
    assert not paper_model.constraints and paper_model.cost is None  # nothing half-added


def test_model_validates_the_mission():
    """A mission built in Python is validated when a Model is made of it (every problem listed)."""
    from ntgdsl.mission import Activity, Mission, MissionHeader, Robot

    bad = Mission(
        mission=MissionHeader(name="bad"),
        robots=[
            Robot(name="r", start=(0.0, 0.0), max_input=(1.0, 1.0), activities=[Activity(name="a", target="nowhere")])
        ],
    )
    with pytest.raises(ntgdsl.MissionError, match="unknown target 'nowhere'"):
        Model(bad)


@pytest.mark.slow
def test_corridor_example_runs(tmp_path, capsys):
    """examples/corridor.py plans the paper mission with its corridor, verifies it and writes its three pictures
    where it is told (nothing into the repository)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "corridor.py"
    spec = importlib.util.spec_from_file_location("corridor_example", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["corridor.py", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["after.png", "before.png", "corridor.png"]
    assert "user:valley" in capsys.readouterr().out


def test_python_built_mission_logs_its_toml(tmp_path):
    """A mission built in Python and planned by a Model logs the TOML it writes: the log's mission reads back equal."""
    from ntgdsl.io.mcap_ import read_mcap, write_mcap
    from ntgdsl.mission import Activity, Mission, MissionHeader, Robot, Target

    mission = Mission(
        mission=MissionHeader(name="py_bridge"),
        targets=[Target(name="bank", position=(100.0, 0.0), radius=5.0)],
        robots=[
            Robot(
                name="r1",
                start=(0.0, 0.0),
                max_input=(5.0, 5.0),
                activities=[Activity(name="survey", target="bank", min_duration=2.0)],
            )
        ],
    )
    model = Model(mission)
    mid = model.position("r1", "to_survey", 0.5)
    model.add_constraint([mid[0, 0] == 50.0, mid[0, 1] >= 20.0], name="bridge")
    sol = model.solve()
    assert sol.converged and verify(sol).ok
    log = read_mcap(write_mcap(sol, tmp_path / "py.mcap"))
    assert log.mission(without_user_terms=True) == mission
    # the log names the terms the stored mission lacks, and a re-solve from it must say it drops them
    assert list(log.user_terms) == ["constraint:bridge"] and "50.0" in log.user_terms["constraint:bridge"]
    with pytest.raises(LogFileError, match=r"made with terms added in Python \(constraint:bridge\)"):
        log.mission()
