"""What a closed-loop simulation (:func:`ntgdsl.replanning.simulate.simulate`) records: every planning call,
the executed motion, the plans and worlds in effect, and the verdict."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from ntgdsl.mission import Mission
from ntgdsl.mission.events import Event, EventKind
from ntgdsl.replanning.replanned import AnySolution
from ntgdsl.sqp.result import Status


class SimulationStatus(StrEnum):
    """How a simulation ended (values are the JSON spellings)."""

    COMPLETED = "completed"
    """Every robot finished, safely, and the final plan meets every relation."""
    FAILED = "failed"
    """See :attr:`Simulation.violations`."""


class Cadence(StrEnum):
    """A planning call of a simulation that no event asked for (values are the JSON spellings)."""

    INITIAL = "initial"
    """The first plan, at t = 0."""
    PERIOD = "period"
    """The periodic re-solve."""


Trigger = Cadence | EventKind
"""What asked for a planning call: the cadence, or the kind of the event."""


class PlanFailure(StrEnum):
    """A planning call of a simulation that gave no plan at all (values are the JSON spellings)."""

    INCONSISTENT = "inconsistent"
    """The timing left cannot hold (:class:`ntgdsl.errors.TemporalInconsistency`)."""
    ERROR = "error"
    """A numerical failure of the re-solve."""


@dataclass(frozen=True)
class ReplanRecord:
    """One planning call of a simulation: the first solve (``trigger`` :attr:`Cadence.INITIAL`) or a re-solve."""

    t: float
    """Mission time [s]."""
    trigger: Trigger
    """What asked for it: :class:`Cadence` or the kind of the event (``add_zone``, ``delay``, …)."""
    status: Status | PlanFailure
    """The SQP's status, or why there was no plan to judge."""
    iterations: int
    solve_time: float
    """Wall time [s] (both attempts when the warm one failed)."""
    cost: float | None
    warm: bool
    """Whether the plan reported came from the warm start."""
    accepted: bool
    """Whether it became the plan in effect."""
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The ``/replan`` message (and ``--json`` line) fields."""
        return {
            "t": self.t,
            "trigger": self.trigger,
            "status": self.status.value,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
            "cost": self.cost,
            "warm": self.warm,
            "accepted": self.accepted,
            "message": self.message,
        }


@dataclass(repr=False)
class Simulation:
    """What :func:`simulate` returns (times [s], positions [m], speeds [m/s]).

    Attributes
    ----------
    mission, events
        As given.
    period, noise, seed, rate
        The settings.
    states
        Per robot the executed motion at its ticks: arrays ``t, x, y, vx, vy, speed, heading`` and
        ``segment`` (its plan's segment, ``done`` once finished); a removed robot's stop at its removal.
    replans
        Every planning call, in order.
    plans
        (t, plan in effect from then on), the first at t = 0.
    worlds
        (t, mission) after each event that changed zones or targets, the first at t = 0.
    log
        (t, level, text, robot or '') lines: events, failed re-solves, stops, activity starts and ends.
    status
        ``completed`` or ``failed``.
    violations
        Why it failed, one sentence each (empty when completed).
    min_separation
        Least distance between two robots at a tick [m] (inf for one robot).
    min_zone_clearance
        Least distance of a robot at a tick from a keep-out zone in effect, beyond the zone's radius and the robot's
        safety radius [m] (negative: inside; inf without zones): how close the run came.
    """

    mission: Mission
    events: list[Event]
    period: float
    noise: float
    seed: int | None
    rate: float
    states: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    replans: list[ReplanRecord] = field(default_factory=list)
    plans: list[tuple[float, AnySolution]] = field(default_factory=list)
    worlds: list[tuple[float, Mission]] = field(default_factory=list)
    log: list[tuple[float, int, str, str]] = field(default_factory=list)
    status: SimulationStatus = SimulationStatus.FAILED
    violations: list[str] = field(default_factory=list)
    min_separation: float = math.inf
    min_zone_clearance: float = math.inf

    def __repr__(self) -> str:
        return (
            f"Simulation({self.mission.name!r}, {self.status.value}, {len(self.replans)} re-solves, "
            f"{len(self.events)} events, noise {self.noise:g} m)"
        )

    @property
    def plan(self) -> AnySolution:
        """The plan in effect at the end."""
        return self.plans[-1][1]
