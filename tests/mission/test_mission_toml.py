"""Missions written back as TOML (Mission.to_toml, ntgdsl.mission.toml_writer) and missions built in Python."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ntgdsl
from ntgdsl.mission import (
    Activity,
    CostWeights,
    Formation,
    Mission,
    MissionHeader,
    Relation,
    Robot,
    SolverSettings,
    SplineSettings,
    Target,
    Zone,
    load_mission,
    loads_mission,
    validate_mission,
)

REPO = Path(__file__).resolve().parents[2]
FILES = sorted((REPO / "missions").glob("*.toml")) + sorted((REPO / "tests" / "data").glob("*.toml"))


def python_mission(description: str = "built in Python") -> Mission:
    """A mission of every robot model, zones, relations and a formation, built from the pydantic models."""
    act = lambda name, target, **kw: Activity(name=name, target=target, **kw)  # noqa: E731
    return Mission(
        mission=MissionHeader(name="python_built", description=description, separation=2.0, communication_range=400.0),
        spline=SplineSettings(order=6, intervals=4, smoothness=3),
        cost=CostWeights(time=1.0, effort=0.05),
        solver=SolverSettings(backend="piqp", max_iterations=150, trust_radius=15.0, time_limit=60.0),
        targets=[
            Target(name="a", position=(60.0, 0.0), radius=5.0),
            Target(name="b", position=(60.0, 40.0), radius=8.0),
            Target(name="c", position=(0.0, 60.0), radius=5.0),
        ],
        zones=[Zone(name="z", center=(30.0, 20.0), radius=6.0)],
        robots=[
            Robot(
                name="si",
                start=(0.0, 0.0),
                max_input=(5.0, 5.0),
                safety_radius=0.5,
                activities=[act("look", "a", min_duration=1.0, max_duration=5.0), act("meet", "b", min_duration=1.0)],
            ),
            Robot(
                name="di",
                dynamics="double_integrator",
                start=(0.0, 10.0),
                max_speed=6.0,
                max_accel=3.0,
                start_velocity=(1.0, 0.0),
                end_at_rest=True,
                activities=[act("meet", "b", min_duration=1.0)],
            ),
            Robot(
                name="uni",
                dynamics="unicycle",
                start=(0.0, 30.0),
                max_speed=5.0,
                max_turn_rate=1.0,
                start_heading=0.5,
                activities=[act("scan", "c", min_duration=2.0, earliest_start=1.0, latest_end=60.0)],
            ),
        ],
        relations=[
            Relation(first="si.look", relation="before", second="uni.scan", min_gap=0.5),
            Relation(first="si.meet", relation="equals", second="di.meet"),
        ],
        formations=[Formation(name="pair", robots=["si", "di"], activity="meet", phase="action", max_distance=12.0)],
    )


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_shipped_missions_round_trip(path: Path):
    """Every shipped mission written as TOML loads back equal, and writing it again gives the same text."""
    m = load_mission(path)
    text = m.to_toml()
    back = loads_mission(text)
    assert back == m
    assert back.to_toml() == text


def test_python_built_mission_round_trips_and_validates():
    """A mission built from the pydantic models (every robot model) validates, and its TOML loads back equal."""
    m = validate_mission(python_mission())
    assert [type(r).__name__ for r in m.robots] == ["SingleIntegratorRobot", "DoubleIntegratorRobot", "UnicycleRobot"]
    text = m.to_toml()
    back = loads_mission(text, source="py.toml")
    assert back == m and back.source == "py.toml" and back.text == text
    data = tomllib.loads(text)
    assert data["robots"][1]["dynamics"] == "double_integrator"
    assert "dynamics" not in data["robots"][0]  # left out in Python: the default model, left out in TOML
    assert "region_facets" not in data["solver"]  # only the keys set are written


def test_equality_is_about_the_statements():
    """Missions from different sources are equal when their tables are; a changed value makes them differ."""
    m = python_mission()
    assert loads_mission(m.to_toml(), source="x.toml") == m
    assert python_mission("another description") != m
    moved = m.model_copy(update={"zones": [Zone(name="z", center=(30.0, 21.0), radius=6.0)]})
    assert moved != m
    assert m != "python_built"


def test_written_mission_plans_like_the_original(tmp_path: Path):
    """The paper mission read back from its written TOML plans to the same cost."""
    m = load_mission(REPO / "missions" / "lian_murray_2003.toml")
    path = tmp_path / "again.toml"
    path.write_text(m.to_toml(), encoding="utf-8")
    a, b = ntgdsl.solve(m), ntgdsl.solve(load_mission(path))
    assert b.cost == pytest.approx(a.cost, rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    text=st.text(st.characters(exclude_categories=("Cs",)), max_size=40),
    w=st.floats(min_value=0.0, max_value=1e12, allow_nan=False, allow_infinity=False),
    far=st.floats(min_value=1e3, max_value=1e12, allow_nan=False, allow_infinity=False),
)
def test_any_text_and_number_round_trip(text: str, w: float, far: float):
    """Any string (quotes, backslashes, control characters, DEL, any script) and any finite double survive."""
    m = python_mission(description=text)
    m = m.model_copy(
        update={
            "cost": CostWeights(time=w, effort=0.05),
            "zones": [
                Zone(
                    name=text if text.strip() else "z",  # a blank name is refused
                    center=(-far, far / 3.0),
                    radius=6.0,
                )
            ],
        }
    )
    back = loads_mission(m.to_toml())
    assert back == m
    assert back.cost.time == w and back.zones[0].center == (-far, far / 3.0)
