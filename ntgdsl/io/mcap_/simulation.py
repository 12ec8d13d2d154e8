"""The MCAP log of a closed-loop simulation (``ntg simulate``): :func:`write_simulation`.

Channels, beyond those of a solve's log (:mod:`ntgdsl.io.mcap_`):

``/robots/<robot>/state`` (``ntg.RobotState``), ``/tf``, ``/scene/robots``
    The *executed* motion at the simulation's ticks (noise included); a removed robot's end at its removal.
``/plan`` (``ntg.Plan``)
    One message per planning call: the plan in effect from then on (history plus future, the schema of a
    solve's ``/plan``), the first at t = 0. When a re-solve fails, the plan kept is logged again.
``/replan`` (``ntg.Replan``)
    One message per planning call: ``{t, trigger, status, iterations, solve_time, cost, warm, accepted, message}``.
``/scene`` (``foxglove.SceneUpdate``)
    The whole scene (targets, zones, the plan's remaining paths, bases) at t = 0, at every change of the
    world (a zone appears or vanishes, a target moves) and at every accepted re-solve; each message first
    deletes everything, so after a seek the viewer shows the scene of that time.
``/solver/iterations`` (``ntg.SqpIteration``)
    The first solve's SQP iterations.
``/log`` (``foxglove.Log``)
    Events, failed re-solves, stops, activity starts and ends (executed), and the verdict at the end.

Metadata: ``mission``, ``solver`` (of the first solve), ``result`` (the verdict) and ``simulation``
(settings, replans, violations); attachments: the mission file and the events file.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ntgdsl.io.mcap_.log_time import mission_time_ns, timestamp
from ntgdsl.io.mcap_.messages import (
    Channel,
    iteration_message,
    path_entities,
    scene_message,
    scene_view,
    solve_channels,
    tick_messages,
)
from ntgdsl.io.mcap_.writer import mission_attachment, solver_metadata, write_channels
from ntgdsl.io.palette import robot_colors

if TYPE_CHECKING:
    from ntgdsl.replanning.simulation import Simulation


def simulation_channels(mission: Any) -> list[Channel]:
    """The channels of a simulation's log, in order: ``/plan``, ``/replan``, ``/tf``, ``/scene``, ``/scene/robots``,
    ``/solver/iterations``, ``/log``, then ``/robots/<robot>/state`` for each robot."""
    channels = solve_channels(mission)
    return channels[:1] + [Channel("/replan", "ntg.Replan")] + channels[1:]


def simulation_messages(sim: Simulation) -> tuple[list[Channel], list[tuple[int, int, dict[str, Any]]]]:
    """Channels and (log time [ns], channel index, message) of a simulation's log, unsorted."""
    mission = sim.mission
    robots = [r.name for r in mission.robots]
    colors = robot_colors(robots)
    channels = simulation_channels(mission)
    ch = {c.topic: i for i, c in enumerate(channels)}
    msgs: list[tuple[int, int, dict[str, Any]]] = []
    # sim.plans holds the first plan, then one plan per accepted re-solve, in order
    j, last_plan = 0, sim.plans[0][1]
    for k, rec in enumerate(sim.replans):
        ns = mission_time_ns(rec.t)
        msgs.append(
            (
                ns,
                ch["/replan"],
                {"timestamp": timestamp(ns), **{k: v for k, v in rec.to_dict().items() if v is not None}},
            )
        )
        if k > 0 and rec.accepted:
            j += 1
            last_plan = sim.plans[j][1]
        msgs.append((ns, ch["/plan"], {**last_plan.to_dict(), "timestamp": timestamp(ns)}))
    worlds = list(sim.worlds)
    for i, it in enumerate(sim.plans[0][1].result.history):
        ns, msg = iteration_message(i, it)
        msgs.append((ns, ch["/solver/iterations"], msg))
    # the scene at t = 0, at each change of the world and each accepted re-solve, with the world and plan of then
    times = sorted({0.0} | {t for t, _ in worlds} | {t for t, _ in sim.plans})
    plan_at = sorted(sim.plans, key=lambda p: p[0])
    # one view for every scene and tick: the one the layout fits to the first scene (labels placed at its zoom)
    view = scene_view(mission, path_entities(plan_at[0][1], colors, mission_time_ns(0.0)))
    for t in times:
        world = [w for tw, w in worlds if tw <= t][-1]
        plan = [p for tp, p in plan_at if tp <= t][-1]
        ns = mission_time_ns(t)
        msgs.append((ns, ch["/scene"], scene_message(world, plan, colors, ns, t, view)))
    # executed motion
    longest = max(sim.states.values(), key=lambda s: len(s["t"]), default=None)
    if longest is not None and len(longest["t"]):
        ticks = np.array([mission_time_ns(float(t)) for t in longest["t"]], dtype=np.int64)
        msgs += tick_messages(ch, mission, colors, ticks, sim.states, view, worlds)
    for t, level, text, who in sim.log:
        ns = mission_time_ns(t)
        msgs.append(
            (
                ns,
                ch["/log"],
                {
                    "timestamp": timestamp(ns),
                    "level": level,
                    "message": text,
                    "name": who or "ntg",
                    "file": mission.source,
                    "line": 0,
                },
            )
        )
    end = max((float(s["t"][-1]) for s in sim.states.values() if len(s["t"])), default=0.0)
    ns = mission_time_ns(end)
    verdict = f"{mission.name}: simulation {sim.status}, {len(sim.replans) - 1} re-solves" + (
        "" if not sim.violations else "; " + "; ".join(sim.violations)
    )
    msgs.append(
        (
            ns,
            ch["/log"],
            {
                "timestamp": timestamp(ns),
                "level": 2 if sim.status == "completed" else 4,
                "message": verdict,
                "name": "ntg",
                "file": mission.source,
                "line": 0,
            },
        )
    )
    return channels, msgs


def write_simulation(sim: Simulation, path: str | os.PathLike[str], events: tuple[str, bytes] | None = None) -> Path:
    """Write a simulation's MCAP log atomically (see the module docstring).

    Parameters
    ----------
    sim
        The simulation.
    path
        The ``.mcap`` file (replaced if it exists; parents created).
    events
        The events file to attach: (name, bytes).
    """
    channels, msgs = simulation_messages(sim)
    meta = solver_metadata(sim.plans[0][1])
    meta["result"] = {
        "status": sim.status,
        "replans": str(len(sim.replans) - 1),
        "min_separation": repr(float(sim.min_separation)),
        "min_zone_clearance": repr(float(sim.min_zone_clearance)),
        "violations": json.dumps(sim.violations),
        "horizon": repr(float(sim.plan.horizon)),
        "cost": repr(float(sim.plan.cost)),
        "message": "; ".join(sim.violations) or "completed",
    }
    meta["simulation"] = {
        "period": repr(sim.period),
        "noise": repr(sim.noise),
        "seed": str(sim.seed),
        "rate": repr(sim.rate),
        "events": json.dumps([{"at": e.at, e.kind: e.value} for e in sim.events]),
        "max_solve_time": repr(max((r.solve_time for r in sim.replans), default=math.nan)),
    }
    attachments = [mission_attachment(sim.mission)]
    if events is not None:
        attachments.append((events[0], "application/toml", events[1]))
    return write_channels(path, channels, msgs, meta, attachments)
