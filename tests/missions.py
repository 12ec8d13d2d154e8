"""Small known missions for the solver tests: TOML text factories and their loaded forms.

Every factory returns the TOML source; :func:`load` turns it into a validated
:class:`~ntgdsl.mission.Mission`. They are kept small (1-2 robots, 1-2
activities each) so that an independent SLSQP solve stays fast.

Import as ``import missions as small`` from a test module (``tests/`` is on
``sys.path`` under pytest's default import mode).
"""

from __future__ import annotations

from typing import Callable

from ntgdsl.mission import Mission, loads_mission

_SPLINE_AND_SOLVER = """
[spline]
order = 6
intervals = 4
smoothness = 3

[cost]
time = 1.0
effort = 0.1

[solver]
backend = "piqp"
separation_rate = {rate}
"""


def _header(name: str, description: str, separation: float = 0.0, communication_range: float | None = None,
            rate: float = 10.0) -> str:
    cr = "" if communication_range is None else f"communication_range = {communication_range!r}\n"
    return (f'[mission]\nname = "{name}"\ndescription = "{description}"\nseparation = {separation!r}\n{cr}'
            + _SPLINE_AND_SOLVER.format(rate=rate))


def one_robot_one_target() -> str:
    """r1 from the origin to target t1 = (20, 10), radius 2 m, for at least 1 s."""
    return _header("one_robot_one_target", "one robot, one target") + """
[[targets]]
name = "t1"
position = [20.0, 10.0]
radius = 2.0

[[robots]]
name = "r1"
start = [0.0, 0.0]
max_input = [3.0, 3.0]
activities = [{ name = "look", target = "t1", min_duration = 1.0 }]
"""


def one_robot_keep_out() -> str:
    """r1 visits t1 = (0, 20) then t2 = (30, 20); keep-out zone z1 of radius 6 m at (15, 20) lies in between."""
    return _header("one_robot_keep_out", "one robot, two targets, a keep-out zone in between") + """
[[targets]]
name = "t1"
position = [0.0, 20.0]
radius = 2.0

[[targets]]
name = "t2"
position = [30.0, 20.0]
radius = 2.0

[[zones]]
name = "z1"
center = [15.0, 20.0]
radius = 6.0

[[robots]]
name = "r1"
start = [0.0, 0.0]
max_input = [4.0, 4.0]
activities = [
  { name = "look1", target = "t1", min_duration = 1.0 },
  { name = "look2", target = "t2", min_duration = 1.0 },
]
"""


def two_robots_equals(separation: float = 1.0, radius: float = 4.0, spread: float = 3.0) -> str:
    """r1 and r2, starting at (0, -spread) and (0, spread), both strike t1 = (20, 0) over the same interval
    (``equals``), ``separation`` apart."""
    return _header("two_robots_equals", "two robots strike one target together", separation=separation) + f"""
[[targets]]
name = "t1"
position = [20.0, 0.0]
radius = {radius!r}

[[robots]]
name = "r1"
start = [0.0, {-spread!r}]
max_input = [3.0, 3.0]
activities = [{{ name = "strike", target = "t1", min_duration = 1.0 }}]

[[robots]]
name = "r2"
start = [0.0, {spread!r}]
max_input = [3.0, 3.0]
activities = [{{ name = "strike", target = "t1", min_duration = 1.0 }}]

[[relations]]
first = "r1.strike"
relation = "equals"
second = "r2.strike"
"""


def two_robots_before() -> str:
    """r1 strikes t1 = (20, 0), and only after that r2 (starting next to t2) looks at t2 = (0, 10); separation 1 m."""
    return _header("two_robots_before", "one robot's activity before another's", separation=1.0) + """
[[targets]]
name = "t1"
position = [20.0, 0.0]
radius = 2.0

[[targets]]
name = "t2"
position = [0.0, 10.0]
radius = 2.0

[[robots]]
name = "r1"
start = [0.0, 0.0]
max_input = [3.0, 3.0]
activities = [{ name = "strike", target = "t1", min_duration = 1.0 }]

[[robots]]
name = "r2"
start = [2.0, 6.0]
max_input = [3.0, 3.0]
activities = [{ name = "look", target = "t2", min_duration = 1.0 }]

[[relations]]
first = "r1.strike"
relation = "before"
second = "r2.look"
"""


def two_robots_range(communication_range: float = 15.0) -> str:
    """r1 to t1 = (14, 0) and r2 to t2 = (0, 10), separation 1 m, within ``communication_range`` of each other.

    The target centres are 17.2 m apart, so the range binds where the robots park. r2's activity
    has an earliest start and a latest end.
    """
    return _header("two_robots_range", "two robots that must stay within radio range", separation=1.0,
                   communication_range=communication_range) + """
[[targets]]
name = "t1"
position = [14.0, 0.0]
radius = 2.0

[[targets]]
name = "t2"
position = [0.0, 10.0]
radius = 2.0

[[robots]]
name = "r1"
start = [0.0, 0.0]
max_input = [3.0, 3.0]
activities = [{ name = "strike", target = "t1", min_duration = 1.0 }]

[[robots]]
name = "r2"
start = [2.0, 2.0]
max_input = [3.0, 3.0]
activities = [{ name = "look", target = "t2", min_duration = 1.0, earliest_start = 3.0, latest_end = 30.0 }]
"""


def infeasible_separation() -> str:
    """r1 and r2 must ``equals``-strike t1 of radius 2 m while 10 m apart: temporally fine, spatially impossible.

    They start 30 m apart, so the only conflict is at the target.
    """
    return two_robots_equals(separation=10.0, radius=2.0, spread=15.0).replace(
        'name = "two_robots_equals"', 'name = "infeasible_separation"')


FEASIBLE: dict[str, Callable[[], str]] = {
    "one_robot_one_target": one_robot_one_target,
    "one_robot_keep_out": one_robot_keep_out,
    "two_robots_equals": two_robots_equals,
    "two_robots_before": two_robots_before,
    "two_robots_range": two_robots_range,
}
"""The small missions that have a solution, by name."""


def load(factory: Callable[[], str] | str) -> Mission:
    """The validated mission of a factory (or its name in :data:`FEASIBLE`, or ``"infeasible_separation"``)."""
    if isinstance(factory, str):
        factory = FEASIBLE.get(factory) or {"infeasible_separation": infeasible_separation}[factory]
    return loads_mission(factory(), source=f"<{factory.__name__}>")
