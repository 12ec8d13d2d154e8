"""Distributed planning (one NTG module per robot, :mod:`ntgdsl.distributed.coordinator`) against the centralized solve.

The joint plan is checked by the independent checker and on a fine grid of the sampled trajectories, never
against the code's own earlier output.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from finite_differences import close, dense, term_fd
from hypothesis import given, settings
from hypothesis import strategies as st

import missions as small
import ntgdsl
from ntgdsl.distributed.modules import ModuleTask, build_modules, robot_groups, solve_module
from ntgdsl.distributed.pinning import PIN_TOLERANCE, STALL_ROUNDS, PinWatch
from ntgdsl.distributed.planner import solve_distributed
from ntgdsl.errors import MissionError
from ntgdsl.temporal.network import check_temporal
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.terms.neighbours import NeighbourTerm, normals, split_planes
from ntgdsl.transcription.transcription import transcribe
from ntgdsl.verify import verify

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def _distributed(m):
    return m.model_copy(update={"solver": m.solver.model_copy(update={"mode": "distributed"})})


def _times(sol) -> dict[str, tuple[float, float]]:
    return {
        f"{rp.name}.{s.activity}": (s.start, s.end) for rp in sol.robots() for s in rp.segments if s.kind == "action"
    }


def test_without_couplings_each_robot_gets_its_own_centralized_plan():
    """Two robots that share nothing (no relation, no separation): the distributed plan of each is the plan the
    centralized solver makes for that robot alone."""
    m = small.load("two_robots_before")
    m = m.model_copy(update={"relations": [], "mission": m.mission.model_copy(update={"separation": 0.0})})
    d = ntgdsl.solve(_distributed(m))
    assert d.mode == "distributed" and d.converged, d.result.message
    assert verify(d).ok
    t = np.linspace(0.0, d.horizon, 801)
    got = d.sample(t)
    total = 0.0
    for robot in m.robots:
        alone = ntgdsl.solve(m.model_copy(update={"robots": [robot]}))
        assert alone.converged
        total += alone.cost
        want = alone.sample(t)[robot.name]
        err = np.hypot(got[robot.name]["x"] - want["x"], got[robot.name]["y"] - want["y"]).max()
        assert err <= 1e-3, f"{robot.name} is {err:.3g} m off its own plan"
    assert d.cost == pytest.approx(total, rel=1e-6)


@pytest.mark.slow
def test_paper_mission_coupled_times_agree_and_the_joint_plan_verifies():
    path = MISSIONS / "lian_murray_2003.toml"
    m = ntgdsl.load_mission(path)
    d = ntgdsl.solve(_distributed(m))
    assert d.converged, d.result.message
    assert verify(d).ok
    assert d.modules == ("uav1", "uav2", "uav3")
    x = _times(d)
    # uav1.strike_c equals uav3.strike_c: both ends agree to 1e-6 s
    assert abs(x["uav1.strike_c"][0] - x["uav3.strike_c"][0]) <= 1e-6
    assert abs(x["uav1.strike_c"][1] - x["uav3.strike_c"][1]) <= 1e-6
    # uav2.strike_b before uav1.look_b, with the mission's strictness margin
    assert x["uav2.strike_b"][1] + m.mission.temporal_margin <= x["uav1.look_b"][0] + 1e-6
    # the last round pinned the coupled times, and the plan is as good as the centralized one
    last = d.rounds[-1]
    assert last.pinned and last.disagreement <= 1e-6 and last.converged == 3
    central = ntgdsl.solve(m)
    assert d.cost <= central.cost * 1.01
    # the joint plan keeps the separation between modules on a fine grid
    t = np.arange(0.0, d.horizon, 0.005)
    s = d.sample(t)
    names = list(s)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            dist = np.hypot(s[a]["x"] - s[b]["x"], s[a]["y"] - s[b]["y"])
            assert dist.min() >= m.mission.separation - 1e-4, (a, b, dist.min())
    js = d.to_dict()
    assert js["mode"] == "distributed" and len(js["rounds"]) == len(d.rounds) and js["modules"] == list(d.modules)


IMPOSSIBLE = """
[mission]
name = "impossible_coupling"
separation = 0.0

[[targets]]
name = "far"
position = [100.0, 0.0]
radius = 2.0

[[targets]]
name = "near"
position = [50.0, 100.0]
radius = 2.0

[[zones]]
name = "wall"
center = [50.0, 0.0]
radius = 40.0

[[robots]]
name = "r1"
start = [0.0, 0.0]
max_input = [10.0, 10.0]
activities = [{ name = "look", target = "far", min_duration = 2.0 }]

[[robots]]
name = "r2"
start = [0.0, 100.0]
max_input = [10.0, 10.0]
activities = [{ name = "look", target = "near", min_duration = 2.0, latest_end = 13.0 }]

[[relations]]
first = "r1.look"
relation = "equals"
second = "r2.look"

[solver]
mode = "distributed"
max_rounds = 8
"""


def test_an_impossible_coupling_ends_with_a_status_that_names_it():
    """r1 needs > 13 s around the wall, r2 must be done by 13 s and both look at the same time: the temporal
    network (straight lines) allows it, no plan does. The run stops at max_rounds and says which coupling."""
    m = ntgdsl.loads_mission(IMPOSSIBLE)
    check_temporal(m)  # the network alone does not see it
    d = ntgdsl.solve(m)
    assert not d.converged
    assert d.status.value == "iteration_limit"
    assert len(d.rounds) == 9
    assert "no agreement after 8 rounds" in d.result.message
    assert "r1.look equals r2.look" in d.result.message
    assert not verify(d).ok


def test_the_coordinator_pins_agreed_times_or_a_stalled_negotiation():
    """Pins: times that agree and stand still at once; a negotiation whose proposal keeps moving without a new low of
    either residual after STALL_ROUNDS rounds, but only while the separation holds; never one that still progresses
    (ADMM's residuals fall linearly, not monotonically), nor one whose proposal stands still (nothing is chased)."""

    def first_pin(residuals, separated=True):
        w = PinWatch()
        for k, (r, s) in enumerate(residuals, 1):
            if w.pin(k, r, s, separated):
                assert w.stalled == (r > PIN_TOLERANCE or s > PIN_TOLERANCE)
                return k, r, s, w.progress
        return None

    assert first_pin([(0.5 * PIN_TOLERANCE, 0.5 * PIN_TOLERANCE)], separated=False)[0] == 1
    # linear convergence with ups and downs (each residual within x0.5..x2 of its trend): pinned once agreed
    rng = np.random.default_rng(0)
    noisy = [(0.5 * 0.8**k * rng.uniform(0.5, 2.0), 0.5 * 0.85**k * rng.uniform(0.5, 2.0)) for k in range(1, 80)]
    k, r, s, _ = first_pin(noisy)
    assert r <= PIN_TOLERANCE and s <= PIN_TOLERANCE and k > STALL_ROUNDS
    # a moving target: the proposal drifts 0.19 s a round, the disagreement wanders between 0.03 and 0.2 s
    chase = [(0.03 + 0.17 * abs(np.sin(k)), 0.19) for k in range(1, 40)]
    k, r, s, progress = first_pin(chase)
    assert k == progress + STALL_ROUNDS and r > PIN_TOLERANCE
    assert first_pin(chase, separated=False) is None
    # a proposal that stands still never stalls, whatever the disagreement (a module's own times wander)
    assert first_pin([(0.1, 0.5 * PIN_TOLERANCE)] * 40) is None


def test_formation_members_share_a_module():
    m = ntgdsl.load_mission(MISSIONS / "rendezvous.toml")
    assert robot_groups(m) == [("r1", "r2")]
    m = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    assert robot_groups(m) == [("uav1",), ("uav2",), ("uav3",)]


def test_module_coupled_times_are_the_whole_missions():
    """A module's ``A @ T`` of its own durations gives the same coupled times as the whole mission's timeline."""
    m = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    net = check_temporal(m)
    tr = transcribe(m, net)
    v = initial_guess(tr)
    T = v[tr.layout.T_slice]
    coupled = np.array([1, 5, 12, 14])
    whole = net.timeline.node_times(T)
    mods = build_modules(m, net, coupled)
    seen = 0
    for mod in mods:
        n = mod.network.timeline.n_segments
        local = v[mod.columns][-n:]
        assert np.allclose(mod.A @ local, whole[mod.nodes])
        seen += len(mod.nodes)
    assert seen == len(coupled)


def _random_plans(rng: np.random.Generator, K: int = 40):
    """Two random-walk plans sampled at K times on [0, 1]: times, positions a and b, velocities a and b."""
    t = np.linspace(0.0, 1.0, K)
    pa = np.cumsum(rng.normal(0, 1, (K, 2)), axis=0) + rng.normal(0, 5, 2)
    pb = np.cumsum(rng.normal(0, 1, (K, 2)), axis=0)
    return t, pa, pb, np.gradient(pa, t, axis=0), np.gradient(pb, t, axis=0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.5, 8.0), st.floats(0.05, 3.0))
def test_plans_that_keep_the_separation_meet_their_halves(seed, d, push):
    """Halves from plans that keep the separation hold at those plans (every module starts feasible); from plans
    that do not, they miss by at most ``push``; and any two positions that meet both halves keep n . (a - b) >= the
    separation asked for (so |a - b| >= it)."""
    t, pa, pb, va, vb = _random_plans(np.random.default_rng(seed))
    ha, hb = split_planes(pa, pb, va, vb, d, t[1], ("a", "b"), (1.0, 1.0), push)
    assert np.allclose(np.hypot(*ha.n.T), 1.0) and np.allclose(ha.n, -hb.n)
    miss_a = ha.o - np.einsum("ka,ka->k", ha.n, pa)
    miss_b = hb.o - np.einsum("ka,ka->k", hb.n, pb)
    dist = np.hypot(*(pa - pb).T)
    if dist.min() >= d:
        assert miss_a.max() <= 1e-9 and miss_b.max() <= 1e-9
    assert max(miss_a.max(), miss_b.max()) <= push + 1e-9
    # a point on each plane: their distance along n is the two offsets' sum
    qa = ha.n * ha.o[:, None]
    qb = hb.n * hb.o[:, None]
    along = np.einsum("ka,ka->k", ha.n, qa - qb)
    asked = np.minimum(d, np.einsum("ka,ka->k", ha.n, pa - pb) + 2 * push)
    assert np.allclose(along, asked)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.5, 8.0), st.floats(-4.0, 4.0))
def test_a_favoured_robot_gets_the_room_its_neighbour_gives(seed, d, f):
    """``favour``: per sample, a's plane moves that much towards b and b's as much away from a, along the same
    normals, so the halves still add up to the separation asked (any two positions on their sides keep it)."""
    rng = np.random.default_rng(seed)
    t, pa, pb, va, vb = _random_plans(rng)
    favour = f * rng.random(len(t))
    ha0, hb0 = split_planes(pa, pb, va, vb, d, t[1], ("a", "b"), (1.0, 1.0), 0.5)
    ha, hb = split_planes(pa, pb, va, vb, d, t[1], ("a", "b"), (1.0, 1.0), 0.5, favour)
    assert np.array_equal(ha.n, ha0.n) and np.array_equal(hb.n, hb0.n)
    assert np.allclose(ha.o, ha0.o - favour) and np.allclose(hb.o, hb0.o + favour)
    assert np.allclose(ha.o + hb.o, ha0.o + hb0.o)


def test_a_module_that_misses_its_half_gets_room_from_its_neighbour():
    """A module whose plan missed its half of the separation by e at time t: from the next round on, its half there
    (and within YIELD_WINDOW of t) is e wider and its neighbour's e narrower; elsewhere both stay at the midpoint;
    a second miss adds up."""
    from dataclasses import replace

    from ntgdsl.distributed.coordinator import GRID, YIELD_WINDOW, Coordinator
    from ntgdsl.distributed.runners import serial

    m = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    c = Coordinator(m, "piqp", serial)
    outcomes = c.round0()
    c.record(outcomes, 0, False)
    a, b = c._pairs[0]
    names = [r.name for r in m.robots]
    ga = next(i for i, mod in enumerate(c.modules) if names[a] in mod.robots)
    before = c.planes(outcomes)
    t0, e = 4.0, 0.3
    missed = list(outcomes)
    missed[ga] = replace(outcomes[ga], misses=[(0, names[b], np.array([t0]), np.array([e]))])

    def halves(planes):
        mod_b = next(i for i, mod in enumerate(c.modules) if names[b] in mod.robots)
        pa = next(p for p in planes[ga][0] if p.neighbour == names[b])
        pb = next(p for p in planes[mod_b][0] if p.neighbour == names[a])
        return pa.o, pb.o

    c._yield(missed)  # what a round does with its outcomes
    (oa0, ob0), (oa1, ob1) = halves(before), halves(c.planes(missed))
    k = np.arange(len(oa0)) * GRID
    near = np.abs(k - t0) <= YIELD_WINDOW + 1e-9
    assert np.allclose((oa0 - oa1)[near], e) and np.allclose((ob1 - ob0)[near], e)
    assert np.allclose(oa1[~near], oa0[~near]) and np.allclose(ob1[~near], ob0[~near])
    c._yield(missed)
    oa2, _ = halves(c.planes(missed))
    assert np.allclose((oa0 - oa2)[near], 2 * e)


def test_plans_that_meet_pass_on_the_left():
    """Two plans through the same point at the same instant: the normal turns through the relative velocity turned
    right, never flipping within a step."""
    t = np.linspace(-1.0, 1.0, 201)
    pa = np.stack([10 * t, 0 * t], axis=1)
    pb = -pa
    va, vb = np.tile([10.0, 0.0], (201, 1)), np.tile([-10.0, 0.0], (201, 1))
    n = normals(pa, pb, va, vb, 3.0)
    assert np.allclose(n[100], [0.0, -1.0])  # relative velocity +x turned right: -y
    turn = np.degrees(np.arccos(np.clip(np.einsum("ka,ka->k", n[1:], n[:-1]), -1, 1)))
    assert turn.max() < 10.0
    # far from the meeting the normal is that of the plans pushed apart by d: it tilts by atan(d / distance) only
    assert np.allclose(n[0], np.array([-20.0, -3.0]) / np.hypot(20.0, 3.0))
    assert np.allclose(n[-1], np.array([20.0, -3.0]) / np.hypot(20.0, 3.0))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_neighbour_rows_jacobian(seed):
    """The neighbour term's Jacobian (coefficients, and durations through the times the planes are read at)
    against central differences of its values."""
    m = small.load("two_robots_before")
    net = check_temporal(m)
    tr0 = transcribe(m, net)
    v0 = initial_guess(tr0)
    info = tr0.positions_all(v0, np.arange(0.0, 15.0, 0.02))
    p = [i["p"] + np.array([0.0, 1.5]) * k for k, i in enumerate(info)]
    vel = [i["dp"] / i["T"][i["local"]][:, None] for i in info]
    ha, _ = split_planes(p[0], p[1], vel[0], vel[1], 4.0, 0.02, ("r1", "r2"), (3.0, 3.0))
    mod = build_modules(
        m.model_copy(update={"relations": []}), check_temporal(m.model_copy(update={"relations": []})), np.zeros(0, int)
    )[0]
    tr = transcribe(mod.mission, mod.network)
    term = NeighbourTerm(tr, {0: [ha]}, 15.0)
    rng = np.random.default_rng(seed)
    v = initial_guess(tr)
    v[: tr.layout.T_slice.start] += rng.normal(0, 1.0, tr.layout.T_slice.start)
    v[tr.layout.T_slice] *= rng.uniform(0.8, 1.2, tr.layout.n_segments)
    ids, _ = term.values(v)
    pick = ids[rng.choice(len(ids), 40, replace=False)]
    lin = term.linearize(v, np.sort(pick))
    close(dense(lin, tr.layout.n), term_fd(term, v, np.sort(pick)), rtol=1e-4)


def test_a_module_solve_meets_pinned_times():
    """Pinned coupled times are equality rows: the module's plan meets them to 1e-7 s."""
    m = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    net = check_temporal(m)
    tl = net.timeline
    coupled = np.array([tl.action("uav3", "strike_c").start_node, tl.action("uav3", "strike_c").end_node])
    mod = next(x for x in build_modules(m, net, coupled) if x.robots == ("uav3",))
    want = np.array([25.0, 27.5])
    out = solve_module(ModuleTask(mod, None, None, want, None, {}, 0.0, "piqp"))
    assert out.status.value == "converged"
    T = out.v[-mod.network.timeline.n_segments :]
    assert np.abs(mod.A @ T - want).max() <= 1e-7


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("mode", "both", r"solver\.mode"),
        ("max_rounds", 0, r"solver\.max_rounds: must be >= 1, got 0"),
    ],
)
def test_bad_distributed_settings(key, value, match):
    text = (MISSIONS / "lian_murray_2003.toml").read_text() + f"\n[solver]\n{key} = {value!r}\n".replace("'", '"')
    with pytest.raises(MissionError, match=match):
        ntgdsl.loads_mission(text, source="bad.toml")


def test_solve_distributed_takes_a_runner():
    """A round's modules go through the runner (e.g. worker processes); the plan does not depend on it."""
    m = small.load("two_robots_before")
    calls = []

    def runner(fn, tasks):
        calls.append(len(tasks))
        return [fn(t) for t in tasks]

    d = solve_distributed(m, runner=runner)
    assert d.converged and verify(d).ok
    assert calls and all(c == 2 for c in calls)
    assert len(calls) == len(d.rounds) - 1


@pytest.mark.slow
def test_cli_distributed_json_and_log_rounds(tmp_path):
    """``ntg solve --mode distributed --json`` gives the mode and one figure per round; the log carries the same
    rounds on /solver/rounds, every message valid against its stored schema (which the viewer can read)."""
    import json

    import jsonschema
    from typer.testing import CliRunner
    from viewer_schema import viewer_accepts

    from ntg_cli.main import app
    from ntgdsl.io.mcap_ import iter_messages

    src = tmp_path / "pair.toml"
    src.write_text(small.two_robots_before())
    log = tmp_path / "pair.mcap"
    res = CliRunner().invoke(app, ["solve", str(src), "--mode", "distributed", "--json", "-o", str(log)])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output.strip().splitlines()[-1])
    assert d["mode"] == "distributed" and d["status"] == "converged" and d["modules"] == ["r1", "r2"]
    assert [r["round"] for r in d["rounds"]] == list(range(len(d["rounds"])))
    rounds, seen = [], set()
    for topic, name, schema, _, msg in iter_messages(log):
        if name not in seen:
            viewer_accepts(schema, name)
            seen.add(name)
        jsonschema.validate(msg, schema)
        if topic == "/solver/rounds":
            rounds.append(msg)
    assert [r["cost"] for r in rounds] == [r["cost"] for r in d["rounds"]]
    assert "ntg.Round" in seen


@pytest.mark.slow
def test_cli_distributed_modules_on_worker_processes(tmp_path):
    """``--mode distributed --jobs 2``: each round's modules run on two worker processes; the plan is the one made
    in this process (the rounds do not depend on where the modules run)."""
    import json

    from typer.testing import CliRunner

    from ntg_cli.main import app

    src = tmp_path / "pair.toml"
    src.write_text(small.two_robots_before())
    res = CliRunner().invoke(app, ["solve", str(src), "--mode", "distributed", "--jobs", "2", "--json", "--no-log"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output.strip().splitlines()[-1])
    here = solve_distributed(small.load("two_robots_before"))
    assert d["status"] == "converged" and len(d["rounds"]) == len(here.rounds)
    assert d["cost"] == pytest.approx(here.cost, rel=1e-12)


def _broken_module(task):
    raise RuntimeError(f"no plan for {task.module.name}")


def test_a_module_that_raises_ends_the_solve_naming_it():
    from ntgdsl.batch.tasks import Serial
    from ntgdsl.distributed.runners import ExecutorRunner
    from ntgdsl.errors import BatchError

    m = small.load("two_robots_before")
    with pytest.raises(BatchError, match=r"module r1: raised: .*no plan for r1"):
        solve_distributed(m, runner=lambda fn, tasks: ExecutorRunner(Serial())(_broken_module, tasks))


# ------------------------------------------------------------------ every term, every mode: honoured or refused
MODE_MISSIONS = sorted((Path(__file__).resolve().parents[2] / "missions").glob("*.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["centralized", "distributed"])
@pytest.mark.parametrize("path", MODE_MISSIONS, ids=lambda p: p.stem)
def test_every_mission_term_is_honoured_in_every_mode(path: Path, mode: str) -> None:
    """The shipped missions hold every kind of term between them (separation, communication range, zones,
    formations, windows, Allen relations, disjunctions, three robot models): each mode's plan verifies."""
    m = ntgdsl.load_mission(path)
    m = m.model_copy(update={"solver": m.solver.model_copy(update={"mode": mode})})
    sol = ntgdsl.solve(m)
    assert sol.converged and ntgdsl.verify(sol).ok


@pytest.mark.parametrize("kind", ["constraint", "cost"])
def test_terms_added_in_python_are_refused_by_distributed_mode_naming_them(kind: str) -> None:
    """The issue's case: uav3's x <= 190 m at its activity's midpoint in distributed mode was dropped without a word
    (the plan had x = 200 m, status converged); now the solve refuses and names the mode and the term."""
    m = ntgdsl.load_mission(Path(__file__).resolve().parents[2] / "missions" / "lian_murray_2003.toml")
    m = m.model_copy(update={"solver": m.solver.model_copy(update={"mode": "distributed"})})
    model = ntgdsl.Model(m)
    segment = model.segments("uav3")[1]
    if kind == "constraint":
        model.add_constraint(model.position("uav3", segment, 0.5)[0, 0] <= 190.0, name="x_cap")
        match = r"solver\.mode = 'distributed' .*Python \(constraint 'x_cap' \(uav3\)\)"
    else:
        model.add_cost(model.duration("uav3", segment), name="quick")
        match = r"solver\.mode = 'distributed' .*Python \(a cost\): solve with solver\.mode = 'centralized'"
    with pytest.raises(ntgdsl.ModelError, match=match):
        model.solve()
    centralized = ntgdsl.Model(m.model_copy(update={"solver": m.solver.model_copy(update={"mode": "centralized"})}))
    centralized.add_constraint(centralized.position("uav3", segment, 0.5)[0, 0] <= 190.0, name="x_cap")
    sol = centralized.solve()
    assert sol.converged and ntgdsl.verify(sol).ok and ntgdsl.verify(sol)["user:x_cap"].ok
