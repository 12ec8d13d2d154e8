"""The double integrator and the unicycle: solve, verify independently, Jacobians of their terms, bad input.

Solves use piqp on the small missions of :mod:`missions` (``OTHER_DYNAMICS``).
Jacobians are checked against central finite differences at seeded random points around the
initial guess. Known gaps of the library are ``xfail(strict=True)`` with the measured numbers in
the reason, so a fix shows up as an XPASS failure.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import missions as small
import ntgdsl
from ntgdsl.errors import MissionError
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.terms.acceleration import AccelerationTerm
from ntgdsl.transcription.terms.boundary import HeadingContinuityTerm, VelocityContinuityTerm
from ntgdsl.transcription.terms.formation import FormationDistanceTerm
from ntgdsl.transcription.terms.turn_rate import MinSpeedTerm, TurnRateTerm
from ntgdsl.verify import trajectories, verify

SOLVE_SECONDS = 10.0
DI_CHECKS = {"speed", "acceleration", "velocity_continuity", "start_velocity"}
UNICYCLE_CHECKS = {"speed", "min_speed", "turn_rate", "heading_continuity", "heading_at_rest", "start_heading"}
MISSIONS = {**small.OTHER_DYNAMICS, **small.FORMATIONS}


@pytest.fixture(scope="module")
def solved():
    """Converged piqp solutions by mission name (solved once per module)."""
    cache: dict[str, ntgdsl.Solution] = {}

    def get(name: str) -> ntgdsl.Solution:
        if name not in cache:
            sol = ntgdsl.solve(ntgdsl.loads_mission(MISSIONS[name](), source=f"<{name}>"), backend="piqp")
            assert sol.converged, (name, sol.result.message, sol.result.violations[:3])
            assert sol.solve_time < SOLVE_SECONDS, (name, sol.solve_time)
            cache[name] = sol
        return cache[name]

    return get


# --------------------------------------------------------------------------- double integrator


@pytest.mark.parametrize("name", ["di_two_targets", "di_moving_start"])
def test_double_integrator_solves_and_verifies(solved, name):
    sol = solved(name)
    rep = verify(sol)
    assert rep.ok, str(rep)
    assert DI_CHECKS <= {c.name for c in rep.checks}
    assert "input_bounds" not in rep  # no single integrator here


def test_double_integrator_rides_its_bounds(solved):
    """Time-optimal: the acceleration bound is reached (within 1 %) and the speed bound nearly so."""
    rep = verify(solved("di_two_targets"))
    assert -0.02 <= rep["acceleration"].worst <= 0.0  # [m/s^2], bound 2 m/s^2
    assert -0.2 <= rep["speed"].worst <= 0.0  # [m/s], bound 4 m/s


def test_safety_radius_inflates_the_zone(solved):
    """r1 keeps zone radius (2 m) + safety radius (1 m) from the zone's centre, and the zone matters."""
    sol = solved("di_two_targets")
    rep = verify(sol)
    assert rep["keep_out"].ok and "safety radius 1 m" in rep["keep_out"].detail
    zone = sol.mission.zones[0]
    traj = trajectories(sol)[0]
    t = np.linspace(0.0, traj.end, 4001)
    d = np.hypot(*(traj.position(t) - np.asarray(zone.center)).T)
    assert d.min() >= zone.radius + 1.0 - 1e-5
    assert d.min() <= zone.radius + 1.0 + 0.5  # the inflated zone is in the way


def test_start_velocity_and_end_at_rest_false(solved):
    sol = solved("di_moving_start")
    rep = verify(sol)
    assert rep["start_velocity"].ok and rep["end_at_rest"].ok
    # only r2 has to stop; r1 (end_at_rest = false) keeps moving when it finishes
    assert rep["end_at_rest"].robots == ("r2",)
    r1, r2 = trajectories(sol)
    np.testing.assert_allclose(r1.pieces[0].velocity(np.array([0.0]))[0], (2.0, 1.0), atol=1e-6)
    np.testing.assert_allclose(r2.pieces[0].velocity(np.array([0.0]))[0], (0.0, 0.0), atol=1e-6)
    assert np.hypot(*r1.pieces[-1].velocity(np.array([1.0]))[0]) > 0.5
    assert np.hypot(*r2.pieces[-1].velocity(np.array([1.0]))[0]) < 1e-6


# --------------------------------------------------------------------------- unicycle


def _unicycle_turn_rate(sol, taus_of) -> tuple[float, float]:
    """Largest |turn rate| - max_turn_rate [rad/s] of robot 0 over the rescaled times ``taus_of(piece)``."""
    robot = sol.mission.robots[0]
    worst, at = -math.inf, math.nan
    for piece in trajectories(sol)[0].pieces:
        tau = taus_of(piece)
        d1, d2 = piece.derivatives(tau)
        sq = d1[:, 0] ** 2 + d1[:, 1] ** 2
        moving = np.sqrt(sq) / piece.duration > 1e-3 * robot.max_speed
        w = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])[moving] / sq[moving] / piece.duration
        if len(w) and w.max() - robot.max_turn_rate > worst:
            worst, at = float(w.max() - robot.max_turn_rate), piece.start
    return worst, at


UNICYCLES = ["unicycle_zone", "unicycle_heading"]


@pytest.mark.slow
@pytest.mark.parametrize("name", UNICYCLES)
def test_unicycle_solves_and_verifies_except_turn_rate(solved, name):
    """Every check passes, the turn rate included (imposed on Bernstein coefficients per knot interval,
    so it holds at every instant), and the bound shapes the path: the worst turn rate on a fine grid
    comes within 5 % of max_turn_rate (the Bernstein condition is conservative)."""
    sol = solved(name)
    rep = verify(sol)
    assert UNICYCLE_CHECKS <= {c.name for c in rep.checks}
    assert not rep.failed, str(rep)
    assert rep["start_heading"].ok and "from its velocity" in rep["start_heading"].detail
    worst, _ = _unicycle_turn_rate(sol, lambda p: np.linspace(0.0, 1.0, 2049))
    assert worst <= 1e-6 * sol.mission.robots[0].max_turn_rate
    assert worst >= -0.05 * sol.mission.robots[0].max_turn_rate


@pytest.mark.parametrize("name", UNICYCLES)
def test_unicycle_keeps_moving(solved, name):
    """min_speed (default 0.2 max_speed) holds everywhere, so there is no stop to pivot in."""
    rep = verify(solved(name))
    assert rep["min_speed"].ok and rep["min_speed"].worst <= 1e-6
    assert rep["heading_at_rest"].ok and not math.isfinite(rep["heading_at_rest"].worst)  # never at rest


@pytest.mark.parametrize("name", UNICYCLES)
def test_unicycle_turn_rate_holds_between_samples(solved, name):
    sol = solved(name)
    c = verify(sol)["turn_rate"]
    between, _ = _unicycle_turn_rate(sol, lambda p: np.linspace(0.0, 1.0, 64 * p.intervals + 1))
    assert between == pytest.approx(c.worst, abs=1e-4)  # the verifier reports the true worst
    # the excess is small: under 1 % of the bound
    assert c.worst <= 0.01 * sol.mission.robots[0].max_turn_rate, c.detail
    assert c.ok, c.detail


def test_unicycle_turns_where_the_heading_needs_it(solved):
    """unicycle_heading starts heading north (pi/2) and must reach t1 to the north-east: it turns
    while moving, at the bound, instead of pivoting."""
    rep = verify(solved("unicycle_heading"))
    assert rep["start_heading"].worst <= 1e-3 and rep["heading_continuity"].ok
    assert rep["turn_rate"].worst >= -1e-3


def test_min_speed_key():
    text = small.unicycle_heading().replace("max_turn_rate = 0.5", "max_turn_rate = 0.5\nmin_speed = 1.0")
    m = ntgdsl.loads_mission(text)
    assert m.robots[0].min_speed == 1.0
    _problem(
        text.replace("min_speed = 1.0", "min_speed = 3.0"),
        "robots[0].min_speed",
        "must be less than max_speed (3.0 m/s), got 3.0",
    )
    _problem(
        text.replace("min_speed = 1.0", "min_speed = 0.0"),
        "robots[0].min_speed",
        "must be > 0 [m/s] (a unicycle at rest has no heading), got 0.0",
    )
    _problem(
        small.di_two_targets().replace("max_accel = 2.0", "max_accel = 2.0\nmin_speed = 1.0"),
        "robots[0].min_speed",
        "'min_speed' is not a key of dynamics 'double_integrator'",
    )


@pytest.mark.parametrize(
    ("name", "order", "smoothness", "path", "message"),
    [
        ("di_two_targets", 4, 1, "spline.smoothness", "dynamics 'double_integrator' needs smoothness >= 2"),
        ("unicycle_heading", 4, 1, "spline.smoothness", "dynamics 'unicycle' needs smoothness >= 2"),
        ("di_two_targets", 2, 1, "spline.order", "dynamics 'double_integrator' needs order >= 3, got 2"),
        ("unicycle_heading", 2, 1, "spline.order", "dynamics 'unicycle' needs order >= 3, got 2"),
    ],
)
def test_spline_too_rough_for_the_model(name, order, smoothness, path, message):
    """Smoothness 1 would let z' jump at interior breakpoints (velocity / heading jumps inside a segment),
    order 2 has no z'' (no acceleration, no turn rate)."""
    _problem(_with_spline(MISSIONS[name](), order, 4, smoothness), path, message)


def _with_spline(text: str, order: int, intervals: int, smoothness: int) -> str:
    return (
        text.replace("order = 6", f"order = {order}")
        .replace("intervals = 4", f"intervals = {intervals}")
        .replace("smoothness = 3", f"smoothness = {smoothness}")
    )


# --------------------------------------------------------------------------- Jacobians

H = 1e-6


def _random_point(tr, seed: int, spread: float = 1.0) -> np.ndarray:
    """The initial guess with coefficients moved by N(0, spread^2) [m] and durations scaled by U(0.7, 1.3)."""
    rng = np.random.default_rng(seed)
    v = initial_guess(tr).copy()
    L = tr.layout
    v[: L.T_slice.start] += rng.normal(0.0, spread, L.T_slice.start)
    v[L.T_slice] *= rng.uniform(0.7, 1.3, L.n_segments)
    assert np.all(v[L.T_slice] > 0)
    return v


_TR: dict[str, ntgdsl.Transcription] = {}


def _tr(name: str) -> ntgdsl.Transcription:
    if name not in _TR:
        _TR[name] = ntgdsl.transcribe(ntgdsl.loads_mission(MISSIONS[name]()))
    return _TR[name]


JACOBIAN_CASES = [
    (name, cls, seed)
    for name, cls in [
        ("di_two_targets", AccelerationTerm),
        ("di_two_targets", VelocityContinuityTerm),
        ("di_moving_start", AccelerationTerm),
        ("di_moving_start", VelocityContinuityTerm),
        ("unicycle_heading", TurnRateTerm),
        ("unicycle_heading", HeadingContinuityTerm),
        ("unicycle_zone", TurnRateTerm),
        ("unicycle_zone", MinSpeedTerm),
        ("unicycle_heading", MinSpeedTerm),
        ("formation_trio", FormationDistanceTerm),
    ]
    for seed in (0, 1, 2)
]


@pytest.mark.parametrize(
    ("name", "cls", "seed"), JACOBIAN_CASES, ids=[f"{n}-{c.__name__}-{s}" for n, c, s in JACOBIAN_CASES]
)
def test_term_jacobian_matches_finite_differences(name, cls, seed):
    tr = _tr(name)
    terms = [t for t in tr.terms if type(t) is cls]
    assert terms, f"{name} has no {cls.__name__}"
    v = _random_point(tr, seed)
    rng = np.random.default_rng(100 + seed)
    for term in terms:
        ids, c = term.values(v)
        assert len(ids) == len(c) > 0 and np.all(np.isfinite(c))
        assert np.all(np.diff(ids) > 0)  # the Term contract: strictly increasing row ids
        # all rows, and a random subset in random order (row indexes into ids)
        for sel in (ids, rng.permutation(ids)[: max(1, len(ids) // 3)]):
            lin = term.linearize(v, sel)
            np.testing.assert_array_equal(lin.ids, sel)
            pos = {int(i): k for k, i in enumerate(ids)}
            np.testing.assert_allclose(lin.value, c[[pos[int(i)] for i in sel]], rtol=1e-12, atol=1e-12)
            J = np.zeros((len(sel), tr.layout.n))
            np.add.at(J, (lin.row, lin.col), lin.val)
            rows = np.array([pos[int(i)] for i in sel])
            fd = np.empty_like(J)
            for j in range(tr.layout.n):  # every column: entries in another segment's or robot's columns show up
                e = np.zeros_like(v)
                e[j] = H
                fd[:, j] = (term.values(v + e)[1][rows] - term.values(v - e)[1][rows]) / (2 * H)
            scale = np.maximum(1.0, np.abs(fd).max(axis=1, keepdims=True))
            err = np.abs(J - fd) / scale
            r, k = np.unravel_index(int(np.argmax(err)), err.shape)
            assert err[r, k] <= 1e-6, (
                f"{cls.__name__} row {sel[r]} column {k}: analytic {J[r, k]}, finite differences {fd[r, k]}"
            )


# --------------------------------------------------------------------------- bad input


def _problem(text: str, path: str, message: str) -> None:
    with pytest.raises(MissionError, match=re.escape(f"<t>: {path}: {message}")):
        ntgdsl.loads_mission(text, source="<t>")


def test_unknown_dynamics_lists_the_available_ones():
    text = small.di_two_targets().replace('dynamics = "double_integrator"', 'dynamics = "tank"')
    _problem(
        text,
        "robots[0].dynamics",
        "unknown dynamics 'tank' (available: double_integrator, single_integrator, unicycle)",
    )


def test_double_integrator_needs_max_accel():
    text = small.di_two_targets().replace("max_accel = 2.0\n", "")
    _problem(text, "robots[0].max_accel", "required for dynamics 'double_integrator' [m/s^2]")


def test_double_integrator_needs_max_speed():
    text = small.di_two_targets().replace("max_speed = 4.0\n", "")
    _problem(text, "robots[0].max_speed", "required for dynamics 'double_integrator' [m/s]")


def test_unicycle_needs_max_turn_rate():
    text = small.unicycle_heading().replace("max_turn_rate = 0.5\n", "")
    _problem(text, "robots[0].max_turn_rate", "required for dynamics 'unicycle' [rad/s]")


@pytest.mark.parametrize(
    ("factory", "line", "key", "model", "keys"),
    [
        (
            small.di_two_targets,
            "max_input = [1.0, 1.0]",
            "max_input",
            "double_integrator",
            "max_speed, max_accel, start_velocity, end_at_rest",
        ),
        (
            small.di_two_targets,
            "start_heading = 0.5",
            "start_heading",
            "double_integrator",
            "max_speed, max_accel, start_velocity, end_at_rest",
        ),
        (
            small.unicycle_heading,
            "max_accel = 1.0",
            "max_accel",
            "unicycle",
            "max_speed, max_turn_rate, start_heading, min_speed",
        ),
        (
            small.unicycle_heading,
            "end_at_rest = true",
            "end_at_rest",
            "unicycle",
            "max_speed, max_turn_rate, start_heading, min_speed",
        ),
        (small.one_robot_one_target, "max_speed = 3.0", "max_speed", "single_integrator", "max_input"),
    ],
)
def test_key_of_another_model_names_the_models_keys(factory, line, key, model, keys):
    text = factory().replace("start = [0.0, 0.0]\n", f"start = [0.0, 0.0]\n{line}\n", 1)
    _problem(text, f"robots[0].{key}", f"'{key}' is not a key of dynamics '{model}' (its keys: {keys})")


@pytest.mark.parametrize("factory", [small.di_two_targets, small.unicycle_heading, small.one_robot_one_target])
def test_negative_safety_radius(factory):
    text = factory().replace("start = [0.0, 0.0]\n", "start = [0.0, 0.0]\nsafety_radius = -0.5\n", 1)
    text = text.replace("safety_radius = 1.0\n", "")
    _problem(text, "robots[0].safety_radius", "must be >= 0 [m], got -0.5")


@pytest.mark.parametrize(
    ("old", "new", "path", "message"),
    [
        ("max_accel = 2.0", "max_accel = 0.0", "robots[0].max_accel", "must be > 0 [m/s^2], got 0.0"),
        ("max_speed = 4.0", "max_speed = -1.0", "robots[0].max_speed", "must be > 0 [m/s], got -1.0"),
        (
            "start_velocity = [2.0, 1.0]",
            "start_velocity = [4.0, 3.0]",
            "robots[0].start_velocity",
            "speed 5 m/s exceeds max_speed 4.0 m/s",
        ),
    ],
)
def test_bad_double_integrator_values(old, new, path, message):
    _problem(small.di_moving_start().replace(old, new, 1), path, message)
