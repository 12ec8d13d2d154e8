"""Small known missions for the solver tests: TOML text factories and their loaded forms.

Every factory returns the TOML source; :func:`load` turns it into a validated
:class:`~ntgdsl.mission.Mission`. They are kept small (1-2 robots, 1-2
activities each) so that an independent SLSQP solve stays fast.

Import as ``import missions as small`` from a test module (``tests/`` is on
``sys.path`` under pytest's default import mode).
"""

from __future__ import annotations

from collections.abc import Callable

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


def _header(
    name: str, description: str, separation: float = 0.0, communication_range: float | None = None, rate: float = 10.0
) -> str:
    cr = "" if communication_range is None else f"communication_range = {communication_range!r}\n"
    return (
        f'[mission]\nname = "{name}"\ndescription = "{description}"\nseparation = {separation!r}\n{cr}'
        + _SPLINE_AND_SOLVER.format(rate=rate)
    )


def one_robot_one_target() -> str:
    """r1 from the origin to target t1 = (20, 10), radius 2 m, for at least 1 s."""
    return (
        _header("one_robot_one_target", "one robot, one target")
        + """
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
    )


def one_robot_keep_out() -> str:
    """r1 visits t1 = (0, 20) then t2 = (30, 20); keep-out zone z1 of radius 6 m at (15, 20) lies in between."""
    return (
        _header("one_robot_keep_out", "one robot, two targets, a keep-out zone in between")
        + """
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
    )


def two_robots_equals(separation: float = 1.0, radius: float = 4.0, spread: float = 3.0) -> str:
    """r1 and r2, starting at (0, -spread) and (0, spread), both strike t1 = (20, 0) over the same interval
    (``equals``), ``separation`` apart."""
    return (
        _header("two_robots_equals", "two robots strike one target together", separation=separation)
        + f"""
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
    )


def two_robots_before() -> str:
    """r1 strikes t1 = (20, 0), and only after that r2 (starting next to t2) looks at t2 = (0, 10); separation 1 m."""
    return (
        _header("two_robots_before", "one robot's activity before another's", separation=1.0)
        + """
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
    )


def two_robots_range(communication_range: float = 15.0) -> str:
    """r1 to t1 = (14, 0) and r2 to t2 = (0, 10), separation 1 m, within ``communication_range`` of each other.

    The target centres are 17.2 m apart, so the range binds where the robots park. r2's activity
    has an earliest start and a latest end.
    """
    return (
        _header(
            "two_robots_range",
            "two robots that must stay within radio range",
            separation=1.0,
            communication_range=communication_range,
        )
        + """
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
    )


def infeasible_separation() -> str:
    """r1 and r2 must both strike t1 = (20, 0), radius 2 m, during [10, 11] s (their time windows) while
    10 m apart: temporally fine, spatially impossible.

    They start 30 m apart and r2 ends at t2 = (20, 40), so the only conflict is at t1, and the load-time
    checks (which read relations and formations, not time windows) cannot see it: the solver must.
    """
    return (
        _header("infeasible_separation", "two robots forced into one small target at once", separation=10.0)
        + """
[[targets]]
name = "t1"
position = [20.0, 0.0]
radius = 2.0

[[targets]]
name = "t2"
position = [20.0, 40.0]
radius = 2.0

[[robots]]
name = "r1"
start = [0.0, -15.0]
max_input = [3.0, 3.0]
activities = [{ name = "strike", target = "t1", min_duration = 1.0, earliest_start = 10.0, latest_end = 11.0 }]

[[robots]]
name = "r2"
start = [0.0, 15.0]
max_input = [3.0, 3.0]
activities = [
  { name = "strike", target = "t1", min_duration = 1.0, earliest_start = 10.0, latest_end = 11.0 },
  { name = "look", target = "t2", min_duration = 1.0 },
]
"""
    )


def one_robot_polygon(clockwise: bool = False) -> str:
    """r1 visits t1 = (0, 20) then t2 = (30, 20) past an L-shaped keep-out polygon between them (listed clockwise or
    counter-clockwise) and a keep-out disc beside it."""
    ring = [[10.0, 14.0], [20.0, 14.0], [20.0, 18.0], [14.0, 18.0], [14.0, 26.0], [10.0, 26.0]]
    if clockwise:
        ring = ring[::-1]
    return (
        _header("one_robot_polygon", "one robot, two targets, an L-shaped keep-out polygon in between")
        + f"""
[[targets]]
name = "t1"
position = [0.0, 20.0]
radius = 2.0

[[targets]]
name = "t2"
position = [30.0, 20.0]
radius = 2.0

[[zones]]
name = "building"
polygon = {ring}

[[zones]]
name = "tree"
center = [24.0, 28.0]
radius = 2.0

[[robots]]
name = "r1"
start = [0.0, 0.0]
max_input = [4.0, 4.0]
safety_radius = 1.0
activities = [
  {{ name = "look1", target = "t1", min_duration = 1.0 }},
  {{ name = "look2", target = "t2", min_duration = 1.0 }},
]
"""
    )


FEASIBLE: dict[str, Callable[[], str]] = {
    "one_robot_one_target": one_robot_one_target,
    "one_robot_keep_out": one_robot_keep_out,
    "two_robots_equals": two_robots_equals,
    "two_robots_before": two_robots_before,
    "two_robots_range": two_robots_range,
}
"""The small missions that have a solution, by name."""


# --------------------------------------------------------------------------- other dynamics


def di_two_targets() -> str:
    """A double integrator (|v| <= 4 m/s, |a| <= 2 m/s^2) from rest at the origin to t1 = (15, 5) and
    t2 = (25, 15), ending at rest; keep-out zone z1 of radius 2 m at (21, 9) between the targets, inflated
    by the robot's safety radius of 1 m."""
    return (
        _header("di_two_targets", "double integrator, two targets, a keep-out zone, a safety radius")
        + """
[[targets]]
name = "t1"
position = [15.0, 5.0]
radius = 2.0

[[targets]]
name = "t2"
position = [25.0, 15.0]
radius = 2.0

[[zones]]
name = "z1"
center = [21.0, 9.0]
radius = 2.0

[[robots]]
name = "r1"
dynamics = "double_integrator"
start = [0.0, 0.0]
max_speed = 4.0
max_accel = 2.0
safety_radius = 1.0
activities = [
  { name = "look1", target = "t1", min_duration = 1.0 },
  { name = "look2", target = "t2", min_duration = 1.0 },
]
"""
    )


def di_moving_start() -> str:
    """Two double integrators, separation 1 m: r1 starts at (0, 0) moving at (2, 1) m/s and need not stop
    (``end_at_rest = false``) after looking at t1 = (12, 0); r2 starts at rest at (0, 6), looks at t2 = (12, 8)
    and stops."""
    return (
        _header("di_moving_start", "double integrators with a start velocity, one not ending at rest", separation=1.0)
        + """
[[targets]]
name = "t1"
position = [12.0, 0.0]
radius = 2.0

[[targets]]
name = "t2"
position = [12.0, 8.0]
radius = 2.0

[[robots]]
name = "r1"
dynamics = "double_integrator"
start = [0.0, 0.0]
max_speed = 4.0
max_accel = 2.0
start_velocity = [2.0, 1.0]
end_at_rest = false
activities = [{ name = "look", target = "t1", min_duration = 1.0 }]

[[robots]]
name = "r2"
dynamics = "double_integrator"
start = [0.0, 6.0]
max_speed = 4.0
max_accel = 2.0
activities = [{ name = "look", target = "t2", min_duration = 1.0 }]
"""
    )


def unicycle_heading() -> str:
    """A unicycle (|v| <= 3 m/s, |turn rate| <= 0.5 rad/s) starting at the origin heading north (pi/2)
    visits t1 = (10, 10) then t2 = (20, 0)."""
    return (
        _header("unicycle_heading", "unicycle with a start heading, two targets")
        + """
[[targets]]
name = "t1"
position = [10.0, 10.0]
radius = 2.0

[[targets]]
name = "t2"
position = [20.0, 0.0]
radius = 2.0

[[robots]]
name = "r1"
dynamics = "unicycle"
start = [0.0, 0.0]
max_speed = 3.0
max_turn_rate = 0.5
start_heading = 1.5707963267948966
activities = [
  { name = "look1", target = "t1", min_duration = 1.0 },
  { name = "look2", target = "t2", min_duration = 1.0 },
]
"""
    )


def unicycle_zone() -> str:
    """A unicycle (|v| <= 3 m/s, |turn rate| <= 0.3 rad/s) starting at the origin heading 0.3 rad reaches
    t1 = (20, 0) around keep-out zone z1 of radius 3 m at (10, 0); the turn rate shapes the detour."""
    return (
        _header("unicycle_zone", "unicycle with a start heading, around a keep-out zone")
        + """
[[targets]]
name = "t1"
position = [20.0, 0.0]
radius = 2.0

[[zones]]
name = "z1"
center = [10.0, 0.0]
radius = 3.0

[[robots]]
name = "r1"
dynamics = "unicycle"
start = [0.0, 0.0]
max_speed = 3.0
max_turn_rate = 0.3
start_heading = 0.3
activities = [{ name = "look", target = "t1", min_duration = 1.0 }]
"""
    )


# --------------------------------------------------------------------------- formations


def formation_trio(phase: str = "both") -> str:
    """r1, r2, r3 from (0, 0), (4, 0), (0, 4) to t1 = (20, 10) of radius 4 m, in formation ``wedge`` during
    ``phase`` of their activity ``go``: pairwise 1.5 m <= distance <= 6 m; mission separation 1 m."""
    robots = "".join(
        f"""
[[robots]]
name = "{name}"
start = [{x!r}, {y!r}]
max_input = [3.0, 3.0]
activities = [{{ name = "go", target = "t1", min_duration = 1.0 }}]
"""
        for name, x, y in (("r1", 0.0, 0.0), ("r2", 4.0, 0.0), ("r3", 0.0, 4.0))
    )
    return (
        _header("formation_trio", "three robots in formation", separation=1.0)
        + """
[[targets]]
name = "t1"
position = [20.0, 10.0]
radius = 4.0
"""
        + robots
        + f"""
[[formations]]
name = "wedge"
robots = ["r1", "r2", "r3"]
activity = "go"
phase = "{phase}"
min_distance = 1.5
max_distance = 6.0
"""
    )


def formation_offsets() -> str:
    """r1 at (0, 0) and r2 at (0, 2) (double integrators) keep r2 exactly 2 m north of r1 (offsets) on the
    transit to t1 = (15, 5) of radius 3 m and while they look at it; separation 1 m."""
    return (
        _header("formation_offsets", "two robots with fixed relative positions", separation=1.0)
        + """
[[targets]]
name = "t1"
position = [15.0, 5.0]
radius = 3.0

[[robots]]
name = "r1"
dynamics = "double_integrator"
start = [0.0, 0.0]
max_speed = 4.0
max_accel = 2.0
activities = [{ name = "look", target = "t1", min_duration = 1.0 }]

[[robots]]
name = "r2"
dynamics = "double_integrator"
start = [0.0, 2.0]
max_speed = 4.0
max_accel = 2.0
activities = [{ name = "look", target = "t1", min_duration = 1.0 }]

[[formations]]
name = "pair"
robots = ["r1", "r2"]
activity = "look"
phase = "both"
offsets = [[0.0, 0.0], [0.0, 2.0]]
"""
    )


OTHER_DYNAMICS: dict[str, Callable[[], str]] = {
    "di_two_targets": di_two_targets,
    "di_moving_start": di_moving_start,
    "unicycle_heading": unicycle_heading,
    "unicycle_zone": unicycle_zone,
}
"""Small feasible missions of the double integrator and the unicycle, by name."""

FORMATIONS: dict[str, Callable[[], str]] = {
    "formation_trio": formation_trio,
    "formation_offsets": formation_offsets,
}
"""Small feasible formation missions, by name."""


# --------------------------------------------------------------------------- disjunctive relations


def shared_target_pair(separation: float = 1.0) -> str:
    """r1 (near, at (0, -4)) and r2 (far, at (-12, 6)) inspect one target t = (12, 0), radius 2 m, for 2 s each,
    one at a time in either order (``["before", "after"]``); r1 then flies on to u = (12, -16)."""
    return (
        _header("shared_target_pair", "two robots share one target, one at a time", separation=separation)
        + """
[[targets]]
name = "t"
position = [12.0, 0.0]
radius = 2.0

[[targets]]
name = "u"
position = [12.0, -16.0]
radius = 2.0

[[robots]]
name = "r1"
start = [0.0, -4.0]
max_input = [3.0, 3.0]
activities = [{ name = "look", target = "t", min_duration = 2.0 }, { name = "go", target = "u", min_duration = 1.0 }]

[[robots]]
name = "r2"
start = [-12.0, 6.0]
max_input = [3.0, 3.0]
activities = [{ name = "look", target = "t", min_duration = 2.0 }]

[[relations]]
first = "r1.look"
relation = ["before", "after"]
second = "r2.look"
"""
    )


def shared_target_trio(separation: float = 1.0) -> str:
    """r1, r2, r3 from three bases inspect one target t = (15, 0), radius 2 m, one at a time, every pair in either
    order (three ``["before", "after"]`` statements, a 0.5 s gap between r1 and r3): six orders, and two cyclic
    choices (r1 before r2 before r3 before r1, and its reverse) that no schedule meets."""
    return (
        _header("shared_target_trio", "three robots share one target, one at a time", separation=separation)
        + """
[[targets]]
name = "t"
position = [15.0, 0.0]
radius = 2.0

[[robots]]
name = "r1"
start = [0.0, -6.0]
max_input = [3.0, 3.0]
activities = [{ name = "look", target = "t", min_duration = 2.0 }]

[[robots]]
name = "r2"
start = [3.0, 3.0]
max_input = [3.0, 3.0]
activities = [{ name = "look", target = "t", min_duration = 1.5 }]

[[robots]]
name = "r3"
start = [-6.0, 8.0]
max_input = [3.0, 3.0]
activities = [{ name = "look", target = "t", min_duration = 2.5 }]

[[relations]]
first = "r1.look"
relation = ["before", "after"]
second = "r2.look"

[[relations]]
first = "r2.look"
relation = ["before", "after"]
second = "r3.look"

[[relations]]
first = "r1.look"
relation = ["before", "after"]
second = "r3.look"
min_gap = 0.5
"""
    )


DISJUNCTIVE: dict[str, Callable[[], str]] = {
    "shared_target_pair": shared_target_pair,
    "shared_target_trio": shared_target_trio,
}
"""Small missions with disjunctive relations (shared targets), by name."""


def load(factory: Callable[[], str] | str) -> Mission:
    """The validated mission of a factory (or its name in :data:`FEASIBLE`, or ``"infeasible_separation"``)."""
    if isinstance(factory, str):
        factory = (
            FEASIBLE.get(factory)
            or OTHER_DYNAMICS.get(factory)
            or FORMATIONS.get(factory)
            or DISJUNCTIVE.get(factory)
            or {"infeasible_separation": infeasible_separation, "one_robot_polygon": one_robot_polygon}[factory]
        )
    return loads_mission(factory(), source=f"<{factory.__name__}>")
