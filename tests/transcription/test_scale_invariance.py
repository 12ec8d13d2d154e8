"""The solver does not care what unit a mission is drawn in: a copy scaled in space (and time) solves alike."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import ntgdsl
from ntgdsl.mission import Mission
from ntgdsl.sqp.backends import make_backend
from ntgdsl.sqp.trust_region import Sqp
from ntgdsl.transcription.initial_guess import initial_guess

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def scaled(m: Mission, s: float, sigma: float = 1.0) -> Mission:
    """``m`` with every length times ``s`` and every time times ``sigma`` (speeds s/sigma, accelerations
    s/sigma^2, turn rates 1/sigma, the sample rate 1/sigma) and cost weights that keep the cost the same
    number: alpha_T / sigma^2 (on T^2) and alpha_u sigma / s^2 (on the integral of |u|^2)."""
    d = m.model_dump()
    v = s / sigma
    for t in d["targets"]:
        t["position"] = [x * s for x in t["position"]]
        t["radius"] *= s
    for z in d["zones"]:
        z["center"] = [x * s for x in z["center"]]
        z["radius"] *= s
    for r in d["robots"]:
        r["start"] = [x * s for x in r["start"]]
        r["safety_radius"] *= s
        for key, unit in (("max_input", v), ("start_velocity", v)):
            if r.get(key) is not None:
                r[key] = [x * unit for x in r[key]]
        for key, unit in (
            ("max_speed", v),
            ("min_speed", v),
            ("max_accel", s / sigma**2),
            ("max_turn_rate", 1 / sigma),
        ):
            if r.get(key) is not None:
                r[key] *= unit
        for a in r["activities"]:
            for key in ("min_duration", "max_duration", "earliest_start", "latest_end"):
                if a.get(key) is not None:
                    a[key] *= sigma
    h = d["mission"]
    h["separation"] *= s
    h["temporal_margin"] *= sigma
    if h.get("communication_range") is not None:
        h["communication_range"] *= s
    for rel in d["relations"]:
        for key in ("min_gap", "max_gap"):
            if rel.get(key) is not None:
                rel[key] *= sigma
    for f in d["formations"]:
        for key in ("min_distance", "max_distance"):
            if f.get(key) is not None:
                f[key] *= s
        if f.get("offsets") is not None:
            f["offsets"] = [[x * s for x in o] for o in f["offsets"]]
    d["cost"]["time"] /= sigma**2
    d["cost"]["effort"] *= sigma / s**2
    d["solver"]["separation_rate"] /= sigma
    return Mission.model_validate(d)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lian_murray_2003", "single_robot_threats", "unicycle_patrol"])
@pytest.mark.parametrize(("s", "sigma"), [(1e-2, 1.0), (1e3, 1.0), (1e3, 10.0)])
def test_a_scaled_copy_solves_alike(name, s, sigma) -> None:
    """The same number of SQP iterations and the same cost (relative 1e-5) for the mission and its copy
    scaled by s in space and sigma in time; the trust radius, penalty, feasibility tolerance, screens and
    the QP's variables follow the mission's length scale. (At 1e3 the paper mission hit the iteration limit.)"""
    base = ntgdsl.load_mission(MISSIONS / f"{name}.toml")
    copy = scaled(base, s, sigma)
    assert copy.length_scale == pytest.approx(base.length_scale * s, rel=1e-12)
    a, b = ntgdsl.solve(base), ntgdsl.solve(copy)
    assert a.converged and b.converged, (a.result.message, b.result.message)
    assert b.iterations == a.iterations
    assert b.cost == pytest.approx(a.cost, rel=1e-5)
    scales = copy.solver_scales
    assert scales.trust_radius == pytest.approx(base.solver_scales.trust_radius * s)
    assert scales.feasibility_tolerance == pytest.approx(base.solver_scales.feasibility_tolerance * s)
    assert scales.penalty == pytest.approx(base.solver_scales.penalty / s)


def test_given_settings_are_kept_in_metres() -> None:
    """A trust radius, penalty or feasibility tolerance set in the mission is used as given (in its units);
    only the defaults follow the mission's length scale, which for the paper mission is its 100 m median leg."""
    m = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    assert m.length_scale == pytest.approx(100.0)
    assert m.solver_scales == (20.0, 100.0, 1e-4)
    big = scaled(m, 1e3)
    given = big.model_copy(
        update={
            "solver": big.solver.model_copy(update={"trust_radius": 5.0, "penalty": 7.0, "feasibility_tolerance": 1e-3})
        }
    )
    assert given.solver_scales == (5.0, 7.0, 1e-3)


@pytest.mark.parametrize("s", [1e-2, 1e2, 1e3])
def test_a_scaled_copy_with_the_same_weights_converges(s) -> None:
    """The paper mission drawn s times larger (speeds too, times the same) with its cost weights unchanged: its cost
    is now another trade-off (at 1e3 the effort, ~s^2, outweighs the time term and the optimum flies ~100 times
    slower), but it converges, verified, within 2 x the original's 6 iterations + 5. Three things make it: the first
    guess flies each leg in the time that is cheapest for it at constant speed when that is longer than the speed
    bound's; the default penalty is at least 10 times the cost's largest gradient on a control point at that guess;
    and the trust radius may grow to 64 times its start (at 4 it took 49 iterations). Before: 22 iterations at 1e2,
    the iteration limit at 1e3."""
    base = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    copy = scaled(base, s)
    copy = copy.model_copy(update={"cost": base.cost})
    sol = ntgdsl.solve(copy)
    assert sol.converged, sol.result.message
    assert ntgdsl.verify(sol).ok
    assert sol.iterations <= 2 * 6 + 5
    tr = ntgdsl.transcribe(copy)
    g = tr.cost_derivatives(initial_guess(tr))[1][: tr.layout.T_slice.start]  # cost per m of a control point's move
    floor = 10.0 * float(np.max(np.abs(g)))
    assert sol.result.history[0].penalty == pytest.approx(max(copy.solver_scales.penalty, floor), rel=1e-9)


def test_a_given_penalty_is_not_raised_to_the_floor() -> None:
    """A ``[solver] penalty`` the mission sets is the first penalty, however small against the cost's gradient."""
    base = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    copy = scaled(base, 1e3).model_copy(update={"cost": base.cost})
    copy = copy.model_copy(update={"solver": copy.solver.model_copy(update={"penalty": 0.5})})
    tr = ntgdsl.transcribe(copy)
    assert tr.sqp_settings.penalty == 0.5 < tr.penalty_floor
    res = Sqp(tr, make_backend("piqp"), dataclasses.replace(tr.sqp_settings, max_iterations=1)).solve(initial_guess(tr))
    assert res.history[0].penalty == 0.5


def test_the_first_guess_flies_each_leg_no_faster_than_is_cheapest() -> None:
    """Each transit of the first guess lasts at least ``(alpha_u L^2 / (2 alpha_T))^(1/3)``, the minimizer of
    ``alpha_T T^2 + alpha_u L^2 / T`` (a straight leg of length L flown at constant speed): on the paper mission as
    drawn, and on its copy 1 000 times larger with the same weights (whose legs that makes 100 times longer in time
    than the speed bound's)."""
    m = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    for mission in (m, scaled(m, 1e3).model_copy(update={"cost": m.cost})):
        tr = ntgdsl.transcribe(mission)
        v = initial_guess(tr)
        T = v[tr.layout.T_slice]
        a_T, a_u = mission.cost.time, mission.cost.effort
        for g, seg in enumerate(tr.timeline.segments):
            if seg.kind != "transit":
                continue
            c = tr.layout.cols(g)
            # the guess's control points lie on the leg's polyline: its length is at least the straight distance
            start = np.array([v[c.x][0], v[c.y][0]])
            end = np.array([v[c.x][-1], v[c.y][-1]])
            L = float(np.hypot(*(end - start)))
            assert T[g] >= (a_u * L**2 / (2 * a_T)) ** (1 / 3) * (1 - 1e-9)


@pytest.mark.parametrize("offset", [1e4, 1e6])
def test_a_scene_far_from_the_origin_solves_alike(offset) -> None:
    """The paper mission moved ``offset`` metres along both axes (map coordinates of a local grid, say): the same
    iterations and cost (relative 1e-6), verified."""
    base = ntgdsl.load_mission(MISSIONS / "lian_murray_2003.toml")
    d = base.model_dump()
    for t in d["targets"]:
        t["position"] = [x + offset for x in t["position"]]
    for z in d["zones"]:
        z["center"] = [x + offset for x in z["center"]]
    for r in d["robots"]:
        r["start"] = [x + offset for x in r["start"]]
    far = Mission.model_validate(d)
    a, b = ntgdsl.solve(base), ntgdsl.solve(far)
    assert b.converged and ntgdsl.verify(b).ok
    assert b.iterations == a.iterations
    assert b.cost == pytest.approx(a.cost, rel=1e-6)
