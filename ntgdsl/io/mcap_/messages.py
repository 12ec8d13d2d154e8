"""What a log holds: the channels of a solved mission and their messages (plan, states, transforms,
scene, robot markers, solver iterations, activity log), before encoding."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ntgdsl.io.mcap_.labels import FONT_PX, Placer, View, fit_view, fixed_box, robot_label_places, scene_discs
from ntgdsl.io.mcap_.location import location_messages, location_topic, origin_of
from ntgdsl.io.mcap_.log_time import EPOCH_NS, ITERATION_STEP_NS, mission_time_ns, tick_times_ns, timestamp
from ntgdsl.io.palette import TARGET_COLOR, ZONE_COLOR, label_color, robot_colors
from ntgdsl.mission.zones import PolygonZone

if TYPE_CHECKING:
    from ntgdsl.solution.solution import Solution
    from ntgdsl.sqp.result import Iteration

MAP_FRAME = "map"
"""The fixed frame of every static scene entity and the parent of every robot frame."""


def _rgba(hex_color: str, a: float = 1.0) -> dict[str, float]:
    h = hex_color.lstrip("#")
    return {"r": int(h[0:2], 16) / 255, "g": int(h[2:4], 16) / 255, "b": int(h[4:6], 16) / 255, "a": a}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _pose(x: float, y: float, z: float = 0.0, q: dict[str, float] | None = None) -> dict[str, Any]:
    return {"position": {"x": float(x), "y": float(y), "z": float(z)}, "orientation": dict(q or _IDENTITY)}


def _entity(ns: int, eid: str, frame: str = MAP_FRAME, **prims: list) -> dict[str, Any]:
    e: dict[str, Any] = {
        "timestamp": timestamp(ns),
        "frame_id": frame,
        "id": eid,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
        "arrows": [],
        "cubes": [],
        "spheres": [],
        "cylinders": [],
        "lines": [],
        "triangles": [],
        "texts": [],
        "models": [],
    }
    for k, v in prims.items():
        e[k] = v
    return e


def _disc(
    x: float, y: float, radius: float, color: dict[str, float], height: float = 0.2, z: float = 0.0
) -> dict[str, Any]:
    return {
        "pose": _pose(x, y, z + height / 2),
        "size": {"x": 2 * radius, "y": 2 * radius, "z": height},
        "bottom_scale": 1.0,
        "top_scale": 1.0,
        "color": color,
    }


LABEL_Z = 6.0
"""Height [m] of the targets', bases' and robots' labels: above the robots' separation discs (0.5-1 m), markers
and the zones' cylinders (0-4 m), which pass under them (at a disc's or a zone's top a fill drawn after a label
dimmed its letters)."""


def _text(x: float, y: float, z: float, text: str, color: dict[str, float], size: float = FONT_PX) -> dict[str, Any]:
    return {
        "pose": _pose(x, y, z),
        "billboard": True,
        "font_size": size,
        "scale_invariant": True,
        "color": color,
        "text": text,
    }


@dataclass
class Channel:
    """A topic of the log and its schema name; ``id`` and ``sequence`` are set while writing."""

    topic: str
    schema: str
    id: int = -1
    sequence: int = 0


def solve_channels(mission: Any) -> list[Channel]:
    """The channels of a solve's log, in order: ``/plan``, ``/tf``, ``/scene``, ``/scene/robots``,
    ``/solver/iterations``, (distributed mode) ``/solver/rounds``, ``/log``, then ``/robots/<robot>/state`` for each
    robot."""
    channels = [
        Channel("/plan", "ntg.Plan"),
        Channel("/tf", "foxglove.FrameTransforms"),
        Channel("/scene", "foxglove.SceneUpdate"),
        Channel("/scene/robots", "foxglove.SceneUpdate"),
        Channel("/solver/iterations", "ntg.SqpIteration"),
    ]
    if getattr(getattr(mission, "solver", None), "mode", "centralized") == "distributed":
        channels.append(Channel("/solver/rounds", "ntg.Round"))
    channels.append(Channel("/log", "foxglove.Log"))
    channels += [Channel(f"/robots/{r.name}/state", "ntg.RobotState") for r in mission.robots]
    if origin_of(mission) is not None:  # on the map: Foxglove's Map panel shows these
        channels += [Channel(location_topic(r.name), "foxglove.LocationFix") for r in mission.robots]
    return channels


def iteration_message(i: int, it: Iteration) -> tuple[int, dict[str, Any]]:
    """The ``/solver/iterations`` message of SQP iteration ``i`` (0, 1, …): (log time [ns], message), logged at
    EPOCH + i µs (:data:`~ntgdsl.io.mcap_.log_time.ITERATION_STEP_NS`)."""
    ns = EPOCH_NS + i * ITERATION_STEP_NS
    return ns, {"timestamp": timestamp(ns), "index": i, **dataclasses.asdict(it)}


def scene_message(
    mission: Any, plan: Any, colors: dict[str, str], ns: int, since: float = 0.0, view: View | None = None
) -> dict[str, Any]:
    """A full ``/scene`` message at log time ``ns`` [ns]: delete everything, then targets, zones, the plan's paths
    from ``since`` [s], bases (after a seek, or on a live view, the scene of that time alone); labels placed at
    ``view`` (default the scene's own, :func:`scene_view`)."""
    ents = scene_entities(mission, plan, colors, ns, view)
    if since > 0:
        paths = {e["id"]: e for e in path_entities(plan, colors, ns, since)}
        ents = [paths.get(e["id"], e) for e in ents]
    return {"deletions": [{"timestamp": timestamp(ns), "type": 1, "id": ""}], "entities": ents}


Message = tuple[int, int, dict[str, Any]]
"""(log time [ns], channel index, message) of one message of a log."""


def log_messages(solution: Solution, rate: float) -> tuple[list[Channel], list[Message]]:
    """Channels and (log_time, channel index, message) of a log, unsorted.

    In order: ``/plan``, the SQP iterations, (distributed mode) the coordinator's rounds, the static ``/scene``,
    the ticks at ``rate`` [Hz] (states, transforms, robot markers), then the ``/log`` lines.
    """
    mission = solution.mission
    plan = solution.to_dict()
    robots = [r.name for r in mission.robots]
    colors = robot_colors(robots)  # the plot's colours (ROBOT_COLORS up to eight robots)
    channels = solve_channels(mission)
    ch = {c.topic: i for i, c in enumerate(channels)}
    t0 = EPOCH_NS
    msgs: list[Message] = [(t0, ch["/plan"], {**plan, "timestamp": timestamp(t0)})]
    msgs += _solver_messages(solution, plan, ch)
    scene = scene_entities(mission, solution, colors, t0)
    msgs.append((t0, ch["/scene"], {"deletions": [], "entities": scene}))
    # ticks: states, transforms, robot markers
    ticks = tick_times_ns(float(plan["horizon"]), rate)
    t = (ticks - EPOCH_NS) / 1e9
    msgs += tick_messages(ch, mission, colors, ticks, solution.sample(t), scene_view(mission, scene))
    msgs += _log_lines(plan, mission.source, ch["/log"])
    return channels, msgs


def _solver_messages(solution: Solution, plan: dict[str, Any], ch: dict[str, int]) -> list[Message]:
    """The ``/solver/iterations`` messages (iteration i at epoch + i µs) and, in distributed mode, the
    ``/solver/rounds`` messages of the coordinator's rounds (round k at epoch + k µs)."""
    msgs: list[Message] = []
    for i, it in enumerate(solution.result.history):
        ns, msg = iteration_message(i, it)
        msgs.append((ns, ch["/solver/iterations"], msg))
    for r in plan.get("rounds", []) if "/solver/rounds" in ch else []:
        ns = EPOCH_NS + r["round"] * ITERATION_STEP_NS
        msgs.append((ns, ch["/solver/rounds"], {"timestamp": timestamp(ns), **r}))
    return msgs


def _log_line(ns: int, channel: int, level: int, name: str, source: str, message: str) -> Message:
    """One ``/log`` message (foxglove.Log) at log time ``ns`` [ns]: ``level`` 2 info, 3 warning."""
    return (
        ns,
        channel,
        {"timestamp": timestamp(ns), "level": level, "name": name, "file": source, "line": 0, "message": message},
    )


def _log_lines(plan: dict[str, Any], source: str, channel: int) -> list[Message]:
    """The ``/log`` messages on channel index ``channel``: the plan's outcome, the branch and bound's nodes as
    explored (both at the epoch), then each action's start and end at its time."""
    t0 = EPOCH_NS
    horizon = float(plan["horizon"])
    ok = plan["status"] == "converged"
    msgs = [
        _log_line(
            t0,
            channel,
            2 if ok else 3,
            "ntg",
            source,
            f"{plan['mission']}: {plan['status']}, cost {plan['cost']:.6g}, "
            f"{plan['iterations']} SQP iterations, horizon {horizon:.2f} s",
        )
    ]
    for node in plan.get("branches", {}).get("nodes", []):  # the branch and bound's nodes, as explored
        what = ", ".join(node.get("statements", [])) or "root"
        value = f", bound {node['bound']:.6g}" if "bound" in node else ""
        value += f", cost {node['cost']:.6g}" if "cost" in node else ""
        detail = "; " + node["detail"] if node["detail"] else ""
        text = f"node {node['index']} ({what}): {node['outcome']}{value}{detail}"
        msgs.append(_log_line(t0, channel, 2, "ntg.branch_and_bound", source, text))
    events = []
    for r in plan["robots"]:
        for s in r["segments"]:
            if s["kind"] == "action":
                events.append((mission_time_ns(s["start"]), 0, f"{r['name']} starts {s['activity']}", r["name"]))
                events.append((mission_time_ns(s["end"]), 1, f"{r['name']} ends {s['activity']}", r["name"]))
    for ns, _, text, who in sorted(events, key=lambda e: (e[0], e[1])):
        # the keys in the order these lines have always been logged in (``message`` before ``name``)
        msg = {"timestamp": timestamp(ns), "level": 2, "message": text, "name": who, "file": source, "line": 0}
        msgs.append((ns, channel, msg))
    return msgs


def target_entity(tg: Any, ns: int, label: tuple[float, float] | None = None) -> dict[str, Any]:
    """The ``/scene`` entity ``target/<name>`` of a target: a flat green disc of its radius, labelled (at ``label``
    [m], default above the disc)."""
    x, y = tg.position
    lx, ly = label if label is not None else (x, y + tg.radius + 2.0)
    return _entity(
        ns,
        f"target/{tg.name}",
        cylinders=[_disc(x, y, tg.radius, _rgba(TARGET_COLOR, 0.35))],
        texts=[_text(lx, ly, LABEL_Z, tg.name, _rgba("#ffffff"))],
        metadata=[{"key": "radius", "value": f"{tg.radius:g} m"}],
    )


def zone_entity(z: Any, ns: int) -> dict[str, Any]:
    """The ``/scene`` entity ``zone/<name>`` of a keep-out zone: a red cylinder of its radius (a polygon: its area in
    triangles and its outline, its vertices as metadata), labelled at its centre (a polygon: inside it)."""
    if isinstance(z, PolygonZone):
        return _polygon_entity(z, ns)
    x, y = z.center
    return _entity(
        ns,
        f"zone/{z.name}",
        cylinders=[_disc(x, y, z.radius, _rgba(ZONE_COLOR, 0.3), height=4.0)],
        texts=[_text(x, y, 5.0, zone_label(z), _rgba("#ff9896"))],
        metadata=[{"key": "radius", "value": f"{z.radius:g} m"}],
    )


def _polygon_entity(z: PolygonZone, ns: int) -> dict[str, Any]:
    """:func:`zone_entity` of a polygon zone."""
    color = _rgba(ZONE_COLOR, 0.3)
    tri = [
        {"x": float(p[k, 0]), "y": float(p[k, 1]), "z": 0.1}
        for p in z.pieces
        for i in range(1, len(p) - 1)
        for k in (0, i, i + 1)
    ]  # each convex piece as a fan
    ring = [{"x": float(x), "y": float(y), "z": 0.2} for x, y in z.outline()]
    x, y = z.label_at()
    return _entity(
        ns,
        f"zone/{z.name}",
        triangles=[{"pose": _pose(0, 0), "points": tri, "color": color, "colors": [], "indices": []}],
        lines=[
            {
                "type": 0,
                "pose": _pose(0, 0),
                "thickness": 2.0,
                "scale_invariant": True,
                "points": ring,
                "color": _rgba(ZONE_COLOR),
                "colors": [],
                "indices": [],
            }
        ],
        texts=[_text(x, y, 5.0, zone_label(z), _rgba("#ff9896"))],
        metadata=[{"key": "polygon", "value": json.dumps([list(v) for v in z.polygon])}],
    )


def zone_label(z: Any) -> str:
    """The text of a zone's label."""
    return f"{z.name} (keep out)"


def scene_view(mission: Any, entities: Iterable[dict[str, Any]] = ()) -> View | None:
    """The view the layout fits to a scene (:func:`ntgdsl.io.mcap_.labels.fit_view` of
    :func:`~ntgdsl.io.mcap_.labels.scene_discs`): the mission's starts, targets and zones and the planned paths among
    the scene's ``entities``."""
    return fit_view(scene_discs(mission, entities))


BASE_CLEARANCE = 3.0
"""Half the base marker's width plus a metre [m]: a base's label keeps that far from it."""


def static_labels(mission: Any, view: View) -> tuple[dict[str, tuple[float, float]], list[np.ndarray]]:
    """Where the labels of targets (``target/<name>``) and bases (``base/<robot>``) go [m] at ``view``, none over a
    zone's label (at its centre), a base's marker or another label placed before it; with every static label's box
    and the bases' markers [m]."""
    anchors = [(z.label_at(), zone_label(z)) for z in mission.zones]
    placer = Placer(view, [fixed_box(view, x, y, text) for (x, y), text in anchors])
    # the bases' markers (4 m cubes), which robots start on: no label over another robot's base
    placer.boxes += [np.array([x - 2.0, y - 2.0, x + 2.0, y + 2.0]) for x, y in (rb.start for rb in mission.robots)]
    where: dict[str, tuple[float, float]] = {}
    for tg in mission.targets:
        _, lx, ly = placer.place(tg.position[0], tg.position[1], tg.radius, tg.name)
        where[f"target/{tg.name}"] = (lx, ly)
    for rb in mission.robots:
        _, lx, ly = placer.place(rb.start[0], rb.start[1], BASE_CLEARANCE, f"{rb.name} base", prefer=1)  # below
        where[f"base/{rb.name}"] = (lx, ly)
    return where, placer.boxes


def path_entities(solution: Any, colors: dict[str, str], ns: int, since: float = 0.0) -> list[dict[str, Any]]:
    """The ``/scene`` entities ``path/<robot>``: each robot's planned path from ``since`` [s] as a line strip."""
    plan = solution.to_dict()
    horizon = float(plan["horizon"])
    dense = np.unique(
        np.concatenate(
            [
                np.linspace(since, max(horizon, since), max(200, int((horizon - since) * 10) + 1)),
                [s["start"] for r in plan["robots"] for s in r["segments"] if s["start"] >= since],
            ]
        )
    )
    path = solution.sample(dense)
    ents = []
    for r in plan["robots"]:
        name = r["name"]
        pts = [{"x": float(x), "y": float(y), "z": 0.5} for x, y in zip(path[name]["x"], path[name]["y"], strict=True)]
        ents.append(
            _entity(
                ns,
                f"path/{name}",
                lines=[
                    {
                        "type": 0,
                        "pose": _pose(0, 0),
                        "thickness": 2.0,
                        "scale_invariant": True,
                        "points": pts,
                        "color": _rgba(colors[name]),
                        "colors": [],
                        "indices": [],
                    }
                ],
            )
        )
    return ents


def scene_entities(
    mission: Any, solution: Any, colors: dict[str, str], ns: int, view: View | None = None
) -> list[dict[str, Any]]:
    """The static ``/scene``: targets, keep-out zones, every robot's planned path and base, labels placed so that
    none covers another at ``view`` (default the layout's view of this scene; :func:`static_labels`)."""
    paths = path_entities(solution, colors, ns)
    view = view if view is not None else scene_view(mission, paths)
    where = static_labels(mission, view)[0] if view is not None else {}
    ents = [target_entity(tg, ns, where.get(f"target/{tg.name}")) for tg in mission.targets]
    ents += [zone_entity(z, ns) for z in mission.zones] + paths
    for rb in mission.robots:
        c = colors[rb.name]
        sx, sy = rb.start
        lx, ly = where.get(f"base/{rb.name}", (sx, sy - 6.0))
        ents.append(
            _entity(
                ns,
                f"base/{rb.name}",
                cubes=[{"pose": _pose(sx, sy, 0.5), "size": {"x": 4.0, "y": 4.0, "z": 1.0}, "color": _rgba(c, 0.6)}],
                texts=[_text(lx, ly, LABEL_Z, f"{rb.name} base", _rgba(label_color(c)))],
            )
        )
    return ents


def robot_marker(
    ns: int,
    robot: str,
    xy: tuple[float, float],
    color: str,
    separation: float,
    label: tuple[float, float],
    segment: str,
    speed: float,
) -> dict[str, Any]:
    """The ``/scene/robots`` entity ``robot/<name>`` at one tick: a sphere at ``xy`` [m], its separation disc, its
    name at ``label`` [m], its segment and speed [m/s] as metadata."""
    x, y = xy
    cyl = [_disc(x, y, separation, _rgba(color, 0.2), height=0.5, z=0.5)] if separation > 0 else []
    return _entity(
        ns,
        f"robot/{robot}",
        spheres=[{"pose": _pose(x, y, 2.0), "size": {"x": 4.0, "y": 4.0, "z": 4.0}, "color": _rgba(color)}],
        cylinders=cyl,
        texts=[_text(label[0], label[1], LABEL_Z, robot, _rgba(label_color(color)))],
        metadata=[{"key": "segment", "value": segment}, {"key": "speed", "value": f"{speed:.3f} m/s"}],
    )


def tick_messages(
    ch: dict[str, int],
    mission: Any,
    colors: dict[str, str],
    ticks: np.ndarray,
    st: dict[str, dict[str, np.ndarray]],
    view: View | None = None,
    worlds: Sequence[tuple[float, Any]] = (),
) -> list[tuple[int, int, dict[str, Any]]]:
    """Per tick (log times ``ticks`` [ns]): each robot's ``/robots/<robot>/state``, the ``/tf`` transforms and the
    ``/scene/robots`` markers, from samples ``st`` at those ticks (x, y, vx, vy, segment; robots missing from
    ``st`` or with fewer samples are left out from then on). Robot labels cover no other label at ``view`` (the
    scene's, :func:`scene_view`; default the mission's alone): the static labels of the world in force at the tick
    (``worlds``: (time [s], mission from then on), in order, as a simulation's zones change; none: ``mission``'s)."""
    msgs: list[tuple[int, int, dict[str, Any]]] = []
    robots = [r.name for r in mission.robots]
    sep = float(mission.mission.separation)
    heading = {r: 0.0 for r in robots}
    view = view if view is not None else scene_view(mission)
    worlds = list(worlds) or [(-math.inf, mission)]
    fixed: dict[int, list[np.ndarray]] = {}  # static label boxes of each world, made when first needed
    places: dict[str, int] = {}
    for k, ns in enumerate(ticks.tolist()):
        stamp = timestamp(ns)
        t_k = (ns - EPOCH_NS) / 1e9
        w = max(i for i, (t_w, _) in enumerate(worlds) if t_w <= t_k or i == 0)
        if w not in fixed:
            fixed[w] = static_labels(worlds[w][1], view)[1] if view is not None else []
        transforms, markers = [], []
        here = [r for r in robots if r in st and k < len(st[r]["x"])]
        xy = np.array([(float(st[r]["x"][k]), float(st[r]["y"][k])) for r in here]).reshape(-1, 2)
        clearance = max(sep, 2.0) + 1.0
        labels = robot_label_places(fixed[w], view, here, xy, clearance, places) if view is not None else {}
        for r in here:
            s = st[r]
            x, y, vx, vy = (float(s[key][k]) for key in ("x", "y", "vx", "vy"))
            speed = math.hypot(vx, vy)
            msgs.append(
                (
                    ns,
                    ch[f"/robots/{r}/state"],
                    {
                        "timestamp": stamp,
                        "t": float(s["t"][k]) if "t" in s else t_k,
                        "x": x,
                        "y": y,
                        "vx": vx,
                        "vy": vy,
                        "speed": speed,
                        "segment": str(s["segment"][k]),
                    },
                )
            )
            if speed > 1e-6:
                heading[r] = math.atan2(vy, vx)
            q = {"x": 0.0, "y": 0.0, "z": math.sin(heading[r] / 2), "w": math.cos(heading[r] / 2)}
            transforms.append(
                {
                    "timestamp": stamp,
                    "parent_frame_id": MAP_FRAME,
                    "child_frame_id": r,
                    "translation": {"x": x, "y": y, "z": 0.0},
                    "rotation": q,
                }
            )
            label = labels.get(r, (x, y + max(sep, 2.0) + 3.0))
            markers.append(robot_marker(ns, r, (x, y), colors[r], sep, label, str(s["segment"][k]), speed))
        msgs.append((ns, ch["/tf"], {"transforms": transforms}))
        msgs.append((ns, ch["/scene/robots"], {"deletions": [], "entities": markers}))
    return msgs + location_messages(ch, mission, ticks, st, {r: _rgba(c) for r, c in colors.items()})
