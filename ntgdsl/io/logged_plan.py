"""A plan read back from its MCAP log alone (:func:`plan_from_log`), for the independent verifier: the mission from
the stored TOML, the schedule from ``/plan``, and the B-spline pieces from the ``plan_pieces.json`` attachment, so
that ``ntg verify LOG`` checks exactly the trajectories that were planned."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ntgdsl.errors import LogFileError
from ntgdsl.io.mcap_.reader import inspect_mcap
from ntgdsl.io.mcap_.writer import PIECES
from ntgdsl.mission import Mission, Relation
from ntgdsl.solution.solution import RobotPlan, SegmentPlan
from ntgdsl.temporal.choices import resolved_relations


@dataclass
class LoggedPlan:
    """A plan as its log holds it (see the module docstring); what :func:`ntgdsl.verify.verify` reads.

    Attributes
    ----------
    mission
        The mission, from the log's stored TOML.
    status
        How the solve that wrote the log ended (``converged``, ``infeasible``, ...).
    path
        The log file.
    """

    mission: Mission
    status: str
    path: Path
    _robots: list[RobotPlan] = field(default_factory=list)
    _pieces: list[list[tuple[str, float, float, np.ndarray, np.ndarray]]] = field(default_factory=list)
    _choices: dict[int, str] = field(default_factory=dict)

    @property
    def relations(self) -> list[Relation]:
        """The mission's relations as planned: each disjunctive statement with the relation the plan chose."""
        return resolved_relations(self.mission, self._choices)

    def robots(self) -> list[RobotPlan]:
        """Every robot's segments with their start and end times [s], as ``/plan`` gives them."""
        return list(self._robots)

    def spline_pieces(self, robot_index: int) -> list[tuple[str, float, float, np.ndarray, np.ndarray]]:
        """Per segment of a robot: (name, start [s], duration [s], x and y coefficients [m])."""
        return list(self._pieces[robot_index])


def plan_from_log(path: str | os.PathLike[str]) -> LoggedPlan:
    """The plan stored in an ntg log (written by :func:`ntgdsl.io.mcap_.writer.write_mcap`).

    Raises
    ------
    LogFileError
        The file is not a readable ntg log, it holds no plan pieces (a log of ``ntg simulate`` or of an older ntg),
        or they do not match its mission.
    MissionError
        The stored mission is no longer valid.
    """
    summary = inspect_mcap(path)
    data = summary.json_attachments.get(PIECES)
    if data is None:
        raise LogFileError(
            f"{summary.path}: no {PIECES} attachment: not the log of a plan by `ntg solve` (a simulation's log, or one "
            "written before ntg 0.2), so there are no trajectories to check"
        )
    mission = summary.mission(without_user_terms=True)
    try:
        body = json.loads(data)
        pieces = [[_piece(p) for p in body["robots"][r.name]] for r in mission.robots]
        robots = [_robot_plan(r) for r in summary.plan["robots"]]
    except (KeyError, TypeError, ValueError) as e:
        raise LogFileError(f"{summary.path}: {PIECES} or /plan does not match the stored mission ({e!r})") from None
    if body.get("spline") != mission.spline.model_dump():
        raise LogFileError(f"{summary.path}: {PIECES} was written on another [spline] basis than the mission's")
    choices = {int(c["index"]): str(c["relation"]) for c in summary.plan.get("choices", [])}
    return LoggedPlan(mission, str(summary.plan.get("status", "")), summary.path, robots, pieces, choices)


def _piece(p: dict[str, Any]) -> tuple[str, float, float, np.ndarray, np.ndarray]:
    return (
        str(p["segment"]),
        float(p["start"]),
        float(p["duration"]),
        np.asarray(p["cx"], dtype=float),
        np.asarray(p["cy"], dtype=float),
    )


def _robot_plan(r: dict[str, Any]) -> RobotPlan:
    segments = tuple(
        SegmentPlan(s["name"], s["kind"], s["activity"], s["target"], float(s["start"]), float(s["end"]))
        for s in r["segments"]
    )
    return RobotPlan(str(r["name"]), segments)


__all__ = ["LoggedPlan", "plan_from_log"]
