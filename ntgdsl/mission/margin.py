"""The mission a plan is made for when ``[solver] margin`` is set: its limits tightened by the margin.

A robot that follows its plan with a tracking error up to ``margin`` [m] (position noise, a controller's lag)
still keeps the mission's own limits when the plan keeps these: every keep-out zone inflated by the margin
(each robot's ``safety_radius`` grows by it), the separation by twice it (both robots of a pair may stray toward
each other) and the communication range shrunk by twice it (to half of it at most). Target discs stay as they
are: a robot measured just outside a shrunk disc during its action would make the re-solve's start contradict
its own target (seen on ``single_robot_threats`` with noise 0.2 m). The plan is verified against the mission as
written.
"""

from __future__ import annotations

from ntgdsl.mission.schema import Mission


def with_margin(mission: Mission) -> Mission:
    """``mission`` with its limits tightened by its ``[solver] margin`` [m] (itself when the margin is 0), the margin
    then 0: applying it twice changes nothing more."""
    m = mission.solver.margin
    if m <= 0.0:
        return mission
    header = mission.mission
    tight_header = header.model_copy(
        update={
            "separation": header.separation + 2.0 * m if header.separation > 0 else 0.0,
            "communication_range": None
            if header.communication_range is None
            else max(header.communication_range - 2.0 * m, 0.5 * header.communication_range),
        }
    )
    robots = [r.model_copy(update={"safety_radius": r.safety_radius + m}) for r in mission.robots]
    return mission.model_copy(
        update={
            "mission": tight_header,
            "robots": robots,
            "solver": mission.solver.model_copy(update={"margin": 0.0}),
        }
    )


__all__ = ["with_margin"]
