"""Segments and time points of a mission.

Each robot's timeline is transit, action, transit, action, ...: every activity
is an *action* segment (the robot stays inside the target's radius), preceded
by a free-duration *transit* segment. Every segment g has its own duration
variable ``T[g]`` [s]; all robots start at t = 0, so the time of a segment
boundary is a sum of durations, i.e. linear in ``T``.

Time points (nodes) are numbered: node 0 is the origin t = 0 (the start of
every robot); each segment's end is its own node.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp

from ntgdsl.mission import Mission

SegmentKind = Literal["transit", "action"]


@dataclass(frozen=True)
class Segment:
    """One segment of one robot's timeline.

    Attributes
    ----------
    gid
        Global index (also the index of its duration variable).
    robot, robot_index
        Owner name and index in ``mission.robots``.
    index
        Position in the robot's timeline (0, 1, ...).
    kind
        ``"transit"`` or ``"action"``.
    activity
        The activity this segment performs (action) or leads to (transit).
    target
        The activity's target.
    name
        ``<activity>`` for an action, ``to_<activity>`` for a transit.
    start_node, end_node
        Time-point ids of its start and end.
    """

    gid: int
    robot: str
    robot_index: int
    index: int
    kind: SegmentKind
    activity: str
    target: str
    name: str
    start_node: int
    end_node: int


@dataclass(frozen=True)
class Timeline:
    """All segments of a mission and how time points depend on durations."""

    segments: tuple[Segment, ...]
    robot_segments: tuple[tuple[int, ...], ...]
    """Segment gids of each robot, in timeline order."""
    node_of_time: sp.csr_matrix
    """(n_nodes, n_segments) 0/1 matrix E: time of node v = E[v] @ T [s]."""

    @property
    def n_segments(self) -> int:
        """Number of segments (= duration variables)."""
        return len(self.segments)

    @property
    def n_nodes(self) -> int:
        """Number of time points, origin included."""
        return self.node_of_time.shape[0]

    def action(self, robot: str, activity: str) -> Segment:
        """The action segment of ``robot.activity``."""
        return next(s for s in self.segments if s.robot == robot and s.kind == "action" and s.activity == activity)

    def node_times(self, durations: np.ndarray) -> np.ndarray:
        """Times of all nodes [s] for segment durations [s]."""
        return self.node_of_time @ durations

    def boundaries(self, durations: np.ndarray) -> list[np.ndarray]:
        """Per robot, the segment boundary times [0, t1, ..., t_end] [s]."""
        return [self.robot_boundaries(durations, r) for r in range(len(self.robot_segments))]

    def robot_boundaries(self, durations: np.ndarray, r: int) -> np.ndarray:
        """Robot r's segment boundary times [0, t1, ..., t_end] [s]."""
        return np.concatenate([[0.0], np.cumsum(durations[list(self.robot_segments[r])])])


def build_timeline(mission: Mission, resumed: Collection[tuple[str, str]] = ()) -> Timeline:
    """Lay out the segments and time points of a validated mission.

    Parameters
    ----------
    mission
        A validated mission.
    resumed
        ``(robot, activity)`` pairs whose action is already under way (a re-solve from mid-mission,
        :mod:`ntgdsl.replanning.replan`): their action comes without the transit before it.
    """
    resumed = set(resumed)
    segments: list[Segment] = []
    robot_segments: list[tuple[int, ...]] = []
    counts: list[int] = [0]  # entries of each node's row (the origin's: none)
    cols: list[int] = []
    node = 0
    for ri, robot in enumerate(mission.robots):
        gids: list[int] = []
        prev_node = 0
        for act in robot.activities:
            kinds: tuple[SegmentKind, ...] = ("action",) if (robot.name, act.name) in resumed else ("transit", "action")
            for kind in kinds:
                node += 1
                gid = len(segments)
                name = act.name if kind == "action" else f"to_{act.name}"
                segments.append(
                    Segment(gid, robot.name, ri, len(gids), kind, act.name, act.target, name, prev_node, node)
                )
                gids.append(gid)
                # node time = sum of this robot's durations up to and including gid
                counts.append(len(gids))
                cols.extend(gids)
                prev_node = node
        robot_segments.append(tuple(gids))
    # rows in node order, each row's columns increasing: CSR as it stands
    E = sp.csr_matrix(
        (np.ones(len(cols)), np.array(cols, dtype=np.int32), np.cumsum([0, *counts], dtype=np.int32)),
        shape=(node + 1, len(segments)),
    )
    return Timeline(tuple(segments), tuple(robot_segments), E)
