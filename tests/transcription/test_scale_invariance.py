"""The solver does not care what unit a mission is drawn in: a copy scaled in space (and time) solves alike."""

from __future__ import annotations

from pathlib import Path

import pytest

import ntgdsl
from ntgdsl.mission import Mission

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
