"""The SQP's starting point: durations from the temporal network, straight-line paths.

Transit durations are first asked to allow the straight line at a fraction of the
speed bound; if the network cannot accommodate that, its bare earliest schedule
is used. Either way the schedule is the earliest-time solution of a consistent
STN, so every timing relation holds at the start. Action segments stay put at a
point inside the target (offset per robot, so robots sharing a target do not
start on top of each other).
"""

from __future__ import annotations

import logging

import numpy as np

from ntgdsl.dynamics import MODELS
from ntgdsl.temporal import Edge, negative_cycle, shortest_paths
from ntgdsl.transcription import Transcription

log = logging.getLogger(__name__)


def _places(tr: Transcription) -> dict[int, np.ndarray]:
    """Point [m] each action segment holds in the initial guess."""
    m = tr.mission
    targets = {t.name: t for t in m.targets}
    n = max(len(m.robots), 1)
    out = {}
    for s in tr.timeline.segments:
        if s.kind == "action":
            t = targets[s.target]
            ang = 2 * np.pi * s.robot_index / n + 0.3
            out[s.gid] = np.asarray(t.position) + 0.5 * t.radius * np.array([np.cos(ang), np.sin(ang)])
    return out


def initial_durations(tr: Transcription) -> np.ndarray:
    """Durations [s] of a schedule satisfying the temporal network."""
    net = tr.network
    tl = tr.timeline
    m = tr.mission
    places = _places(tr)
    pref = net.min_duration.copy()
    for ri, robot in enumerate(m.robots):
        model = MODELS[robot.dynamics]
        here = np.asarray(robot.start, dtype=float)
        for g in tl.robot_segments[ri]:
            s = tl.segments[g]
            if s.kind == "transit":
                nxt = places[g + 1]
                need = model.min_travel_time(robot, nxt - here, 0.0) / model.initial_speed_fraction()
                pref[g] = max(pref[g], need)
                here = nxt
    edges = list(net.edges) + [Edge(s.end_node, s.start_node, -pref[s.gid], "initial guess")
                               for s in tl.segments]
    if negative_cycle(tl.n_nodes, edges) is None:
        D = shortest_paths(tl.n_nodes, edges)
    else:
        log.info("preferred transit times do not fit the timing; starting from the earliest schedule")
        D = net.distance
    earliest = -D[:, 0]
    return np.array([earliest[s.end_node] - earliest[s.start_node] for s in tl.segments])


def initial_guess(tr: Transcription) -> np.ndarray:
    """NLP variables ``v`` of the starting point."""
    L, basis = tr.layout, tr.basis
    v = np.zeros(L.n)
    v[L.T_slice] = initial_durations(tr)
    places = _places(tr)
    gr = basis.greville
    for ri, robot in enumerate(tr.mission.robots):
        here = np.asarray(robot.start, dtype=float)
        for g in tr.timeline.robot_segments[ri]:
            nxt = places[g] if g in places else places[g + 1]
            c = L.cols(g)
            v[c.x] = here[0] + (nxt[0] - here[0]) * gr
            v[c.y] = here[1] + (nxt[1] - here[1]) * gr
            here = nxt
    return v
