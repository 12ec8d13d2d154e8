"""MCAP logs of a solved mission that play back in Foxglove (and Lichtblick), and reading them back.

:func:`write_mcap` writes one chunked, zstd-compressed MCAP file per solution; every message
is JSON with a JSON Schema schema stored in the file. :func:`inspect_mcap` reads the summary
(channels, counts, time range, metadata, attachments) and the ``/plan`` message;
:func:`read_mcap` reads every message too.

Time
----
Mission time t = 0 [s] is logged at :data:`EPOCH_NS`, 2026-01-01T00:00:00Z
(1 767 225 600 s after the Unix epoch): a fixed start > 0, because the viewer rejects a
time range that mixes 0 with real dates. Every message carries a ``timestamp``
``{sec, nsec}`` equal to its log time (the 3D panel looks transforms up at it), and log
times never decrease along a channel.

Channels
--------
``/plan`` (``ntg.Plan``)
    One message at t = 0: exactly :meth:`Solution.to_dict` plus ``timestamp``.
``/robots/<robot>/state`` (``ntg.RobotState``)
    At ``rate`` [Hz], ticks k / rate from 0 to the horizon, plus the horizon itself when it
    falls between ticks: ``{timestamp, t, x, y, vx, vy, speed, segment}``, exact samples of
    the planned trajectory (``t`` [s] is the message's own log time minus the epoch).
``/tf`` (``foxglove.FrameTransforms``)
    Same ticks: ``map`` -> each robot's frame (named like the robot), rotated to the heading.
``/scene`` (``foxglove.SceneUpdate``)
    One message at t = 0 in frame ``map``: targets and keep-out zones as flat cylinders with
    labels, each robot's planned path as a line strip, robot bases as cubes.
``/scene/robots`` (``foxglove.SceneUpdate``)
    Same ticks: each robot as a sphere with a translucent disc of radius = the mission
    separation (no other robot's centre may enter it) and its name. These are on their own
    topic because after a seek the viewer shows only the latest message of each topic:
    on ``/scene`` itself, the per-tick markers would wipe out the static scene.
``/solver/iterations`` (``ntg.SqpIteration``)
    One message per SQP iteration i (0, 1, …), logged at EPOCH + i µs
    (:data:`ITERATION_STEP_NS`): monotonic, and before the first tick; plot them against
    the ``k`` field, not against time.
``/log`` (``foxglove.Log``)
    Info lines at each activity's start and end (``"uav2 starts strike_b"``, ``"uav2 ends
    strike_b"``), and the solve status at t = 0 (a warning when not converged).

Metadata records ``mission`` (``name``, ``source``, ``toml``), ``solver`` (``backend``,
``settings``, ``spline``, ``cost`` as JSON text, and package versions), ``result``
(``status``, ``message``, ``cost``, ``iterations``, ``solve_time``, ``max_violation``,
``horizon``); all values are strings. The mission file is attached (its file name,
``application/toml``).

JSON has no inf or NaN: a field whose value is not finite is left out of its message (the
``ntg.*`` schemas do not require the float fields where that can happen: ``cost`` and
``max_violation`` of ``/plan``, the float fields of ``/solver/iterations``). Every schema
field has a single ``type`` (or, for Foxglove enums, numeric ``oneOf`` constants), which is
all the viewer's JSON Schema reader accepts.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import secrets
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, Iterator

import numpy as np

from ntgdsl.errors import LogFileError
from ntgdsl.foxglove_schemas import foxglove_schema

if TYPE_CHECKING:
    from ntgdsl.mission import Mission
    from ntgdsl.solution import Solution

log = logging.getLogger(__name__)

EPOCH_NS: int = 1_767_225_600 * 1_000_000_000
"""Log time of mission time t = 0: 2026-01-01T00:00:00Z [ns since the Unix epoch]."""

ITERATION_STEP_NS: int = 1_000
"""Spacing of ``/solver/iterations`` messages: iteration i is logged at EPOCH_NS + i µs [ns]."""

MAP_FRAME = "map"
"""The fixed frame of every static scene entity and the parent of every robot frame."""

ROBOT_COLORS: tuple[str, ...] = (
    "#1f77b4", "#d62728", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22",
)
"""Colour of robot i (cycled), shared by the MCAP scene and :mod:`ntgdsl.plot`; no green (targets are green)."""

PACKAGES: tuple[str, ...] = ("numpy", "scipy", "osqp", "piqp", "mcap", "ntg")
"""Distributions whose versions go into the ``solver`` metadata record."""



# --------------------------------------------------------------------------- ntg schemas

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
    "required": ["sec", "nsec"],
    "description": "Log time of the message",
}
_NUM = {"type": "number"}  # one type name per field: the viewer's JSON Schema reader rejects type lists
_DRAFT = "https://json-schema.org/draft/2020-12/schema"

PLAN_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "ntg.Plan",
    "description": "A solved mission: `Solution.to_dict()` plus the log timestamp; times [s] from mission start",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "mission": {"type": "string"},
        "source": {"type": "string", "description": "Mission file the plan was solved from"},
        "status": {"type": "string", "enum": ["converged", "infeasible", "iteration_limit", "backend_error"]},
        "message": {"type": "string"},
        "cost": _NUM,
        "iterations": {"type": "integer", "minimum": 0},
        "solve_time": {"type": "number", "description": "[s]"},
        "backend": {"type": "string"},
        "max_violation": {**_NUM, "description": "[m]"},
        "horizon": {"type": "number", "description": "Time the last robot finishes [s]"},
        "robots": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "name": {"type": "string"},
                    "segments": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {
                                "name": {"type": "string"},
                                "kind": {"type": "string", "enum": ["transit", "action"]},
                                "activity": {"type": "string"},
                                "target": {"type": "string"},
                                "start": {"type": "number", "description": "[s]"},
                                "end": {"type": "number", "description": "[s]"},
                            },
                            "required": ["name", "kind", "activity", "target", "start", "end"],
                        },
                    },
                },
                "required": ["name", "segments"],
            },
        },
        "violations": {"type": "array", "items": {"type": "string"}, "description": "Only when not converged"},
    },
    "required": ["timestamp", "mission", "source", "status", "message", "iterations", "solve_time", "backend",
                 "horizon", "robots"],
}

ROBOT_STATE_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "ntg.RobotState",
    "description": "A robot's planned state, sampled exactly from its trajectory",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "t": {"type": "number", "description": "Mission time [s]"},
        "x": {"type": "number", "description": "[m]"},
        "y": {"type": "number", "description": "[m]"},
        "vx": {"type": "number", "description": "[m/s]"},
        "vy": {"type": "number", "description": "[m/s]"},
        "speed": {"type": "number", "minimum": 0, "description": "hypot(vx, vy) [m/s]"},
        "segment": {"type": "string", "description": "Current segment name, or 'done' after the last one"},
    },
    "required": ["timestamp", "t", "x", "y", "vx", "vy", "speed", "segment"],
}

SQP_ITERATION_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "ntg.SqpIteration",
    "description": "One iteration of the trust-region SQP (ntgdsl.sqp.Iteration); cost in the mission's units, "
                   "violation [m], times [s]",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "index": {"type": "integer", "minimum": 0, "description": "Position in the history (log time = epoch + index µs)"},
        "k": {"type": "integer", "minimum": 0, "description": "SQP iteration number"},
        "cost": _NUM,
        "violation": {**_NUM, "description": "Largest constraint violation [m]"},
        "merit": _NUM,
        "penalty": _NUM,
        "trust_radius": _NUM,
        "step": _NUM,
        "predicted": _NUM,
        "actual": _NUM,
        "ratio": _NUM,
        "accepted": {"type": "boolean"},
        "qp_status": {"type": "string"},
        "qp_iterations": {"type": "integer", "minimum": 0},
        "qp_time": {**_NUM, "description": "[s]"},
        "build_time": {**_NUM, "description": "[s]"},
        "rows": {"type": "integer", "minimum": 0},
    },
    "required": ["timestamp", "index", "k", "accepted", "qp_status", "qp_iterations", "rows"],
}


def schemas() -> dict[str, dict[str, Any]]:
    """Every schema a log holds, by schema name."""
    out = {s["title"]: s for s in (PLAN_SCHEMA, ROBOT_STATE_SCHEMA, SQP_ITERATION_SCHEMA)}
    for name in ("foxglove.FrameTransforms", "foxglove.SceneUpdate", "foxglove.Log"):
        out[name] = foxglove_schema(name)
    return out


# --------------------------------------------------------------------------- small helpers


def mission_time_ns(t: float) -> int:
    """Log time of mission time t [s] -> [ns since the Unix epoch]."""
    return EPOCH_NS + int(round(t * 1e9))


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _finite_or_not_float(v: Any) -> bool:
    return not isinstance(v, (float, np.floating)) or math.isfinite(float(v))


def _jsonable(v: Any) -> Any:
    """Plain JSON types; a dict entry whose value is a non-finite float is left out (None in lists)."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items() if _finite_or_not_float(x)}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return [_jsonable(x) for x in v.tolist()]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    return v


def _encode(obj: dict[str, Any]) -> bytes:
    return json.dumps(_jsonable(obj), separators=(",", ":"), allow_nan=False).encode()


def _rgba(hex_color: str, a: float = 1.0) -> dict[str, float]:
    h = hex_color.lstrip("#")
    return {"r": int(h[0:2], 16) / 255, "g": int(h[2:4], 16) / 255, "b": int(h[4:6], 16) / 255, "a": a}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _pose(x: float, y: float, z: float = 0.0, q: dict[str, float] | None = None) -> dict[str, Any]:
    return {"position": {"x": float(x), "y": float(y), "z": float(z)}, "orientation": dict(q or _IDENTITY)}


def _entity(ns: int, eid: str, frame: str = MAP_FRAME, **prims: list) -> dict[str, Any]:
    e: dict[str, Any] = {
        "timestamp": _stamp(ns), "frame_id": frame, "id": eid, "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": [],
    }
    for k, v in prims.items():
        e[k] = v
    return e


def _disc(x: float, y: float, radius: float, color: dict[str, float], height: float = 0.2, z: float = 0.0) -> dict[str, Any]:
    return {"pose": _pose(x, y, z + height / 2), "size": {"x": 2 * radius, "y": 2 * radius, "z": height},
            "bottom_scale": 1.0, "top_scale": 1.0, "color": color}


def _text(x: float, y: float, z: float, text: str, color: dict[str, float], size: float = 14.0) -> dict[str, Any]:
    return {"pose": _pose(x, y, z), "billboard": True, "font_size": size, "scale_invariant": True, "color": color,
            "text": text}


def _versions() -> dict[str, str]:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def tick_times_ns(horizon: float, rate: float) -> np.ndarray:
    """Log times [ns] of the state ticks: k / rate [s] for k = 0 … floor(horizon * rate), plus the horizon."""
    end = mission_time_ns(horizon) - EPOCH_NS
    n = int(math.floor(end * rate / 1e9 + 1e-9))
    ticks = [int(round(k * 1e9 / rate)) for k in range(n + 1)]
    ticks = [t for t in ticks if t <= end]
    if ticks[-1] < end:
        ticks.append(end)
    return EPOCH_NS + np.asarray(ticks, dtype=np.int64)


# --------------------------------------------------------------------------- writing


@dataclass
class _Channel:
    topic: str
    schema: str
    id: int = -1
    sequence: int = 0


def _messages(solution: Solution, rate: float) -> tuple[list[_Channel], list[tuple[int, int, dict[str, Any]]]]:
    """Channels and (log_time, channel index, message) of a log, unsorted."""
    mission = solution.mission
    plan = solution.to_dict()
    robots = [r.name for r in mission.robots]
    channels = [_Channel("/plan", "ntg.Plan"), _Channel("/tf", "foxglove.FrameTransforms"),
                _Channel("/scene", "foxglove.SceneUpdate"), _Channel("/scene/robots", "foxglove.SceneUpdate"),
                _Channel("/solver/iterations", "ntg.SqpIteration"), _Channel("/log", "foxglove.Log")]
    channels += [_Channel(f"/robots/{r}/state", "ntg.RobotState") for r in robots]
    ch = {c.topic: i for i, c in enumerate(channels)}
    msgs: list[tuple[int, int, dict[str, Any]]] = []
    t0 = EPOCH_NS
    horizon = float(plan["horizon"])

    msgs.append((t0, ch["/plan"], {**plan, "timestamp": _stamp(t0)}))

    # solver history
    for i, it in enumerate(solution.result.history):
        ns = t0 + i * ITERATION_STEP_NS
        msgs.append((ns, ch["/solver/iterations"], {"timestamp": _stamp(ns), "index": i, **dataclasses.asdict(it)}))

    # static scene
    white = _rgba("#ffffff")
    ents = []
    for tg in mission.targets:
        x, y = tg.position
        ents.append(_entity(t0, f"target/{tg.name}", cylinders=[_disc(x, y, tg.radius, _rgba("#2ca02c", 0.35))],
                            texts=[_text(x, y + tg.radius + 2.0, 1.0, tg.name, white)],
                            metadata=[{"key": "radius", "value": f"{tg.radius:g} m"}]))
    for z in mission.zones:
        x, y = z.center
        ents.append(_entity(t0, f"zone/{z.name}", cylinders=[_disc(x, y, z.radius, _rgba("#d62728", 0.3), height=4.0)],
                            texts=[_text(x, y, 5.0, f"{z.name} (keep out)", _rgba("#ff9896"))],
                            metadata=[{"key": "radius", "value": f"{z.radius:g} m"}]))
    dense = np.unique(np.concatenate([np.linspace(0.0, horizon, max(200, int(horizon * 10) + 1)),
                                      [s["start"] for r in plan["robots"] for s in r["segments"]]]))
    path = solution.sample(dense)
    for ri, r in enumerate(robots):
        c = ROBOT_COLORS[ri % len(ROBOT_COLORS)]
        pts = [{"x": float(x), "y": float(y), "z": 0.5} for x, y in zip(path[r]["x"], path[r]["y"])]
        sx, sy = mission.robots[ri].start
        ents.append(_entity(t0, f"path/{r}", lines=[{
            "type": 0, "pose": _pose(0, 0), "thickness": 2.0, "scale_invariant": True, "points": pts,
            "color": _rgba(c), "colors": [], "indices": []}]))
        ents.append(_entity(t0, f"base/{r}",
                            cubes=[{"pose": _pose(sx, sy, 0.5), "size": {"x": 4.0, "y": 4.0, "z": 1.0}, "color": _rgba(c, 0.6)}],
                            texts=[_text(sx, sy - 6.0, 1.0, f"{r} base", _rgba(c))]))
    msgs.append((t0, ch["/scene"], {"deletions": [], "entities": ents}))

    # ticks: states, transforms, robot markers
    ticks = tick_times_ns(horizon, rate)
    t = (ticks - EPOCH_NS) / 1e9
    st = solution.sample(t)
    sep = float(mission.mission.separation)
    heading = {r: 0.0 for r in robots}
    for k, ns in enumerate(ticks.tolist()):
        stamp = _stamp(ns)
        transforms, markers = [], []
        for ri, r in enumerate(robots):
            s = st[r]
            x, y, vx, vy = (float(s[key][k]) for key in ("x", "y", "vx", "vy"))
            speed = math.hypot(vx, vy)
            msgs.append((ns, ch[f"/robots/{r}/state"], {"timestamp": stamp, "t": float(t[k]), "x": x, "y": y,
                                                       "vx": vx, "vy": vy, "speed": speed, "segment": str(s["segment"][k])}))
            if speed > 1e-6:
                heading[r] = math.atan2(vy, vx)
            q = {"x": 0.0, "y": 0.0, "z": math.sin(heading[r] / 2), "w": math.cos(heading[r] / 2)}
            transforms.append({"timestamp": stamp, "parent_frame_id": MAP_FRAME, "child_frame_id": r,
                               "translation": {"x": x, "y": y, "z": 0.0}, "rotation": q})
            c = ROBOT_COLORS[ri % len(ROBOT_COLORS)]
            cyl = [_disc(x, y, sep, _rgba(c, 0.2), height=0.5, z=0.5)] if sep > 0 else []
            markers.append(_entity(ns, f"robot/{r}",
                                   spheres=[{"pose": _pose(x, y, 2.0), "size": {"x": 4.0, "y": 4.0, "z": 4.0}, "color": _rgba(c)}],
                                   cylinders=cyl, texts=[_text(x, y + max(sep, 2.0) + 3.0, 4.0, r, _rgba(c))],
                                   metadata=[{"key": "segment", "value": str(s["segment"][k])},
                                             {"key": "speed", "value": f"{speed:.3f} m/s"}]))
        msgs.append((ns, ch["/tf"], {"transforms": transforms}))
        msgs.append((ns, ch["/scene/robots"], {"deletions": [], "entities": markers}))

    # activity log
    source = mission.source
    ok = plan["status"] == "converged"
    msgs.append((t0, ch["/log"], {"timestamp": _stamp(t0), "level": 2 if ok else 3, "name": "ntg", "file": source,
                                  "line": 0, "message": f"{plan['mission']}: {plan['status']}, cost {plan['cost']:.6g}, "
                                                        f"{plan['iterations']} SQP iterations, horizon {horizon:.2f} s"}))
    events = []
    for r in plan["robots"]:
        for s in r["segments"]:
            if s["kind"] == "action":
                events.append((mission_time_ns(s["start"]), 0, f"{r['name']} starts {s['activity']}", r["name"]))
                events.append((mission_time_ns(s["end"]), 1, f"{r['name']} ends {s['activity']}", r["name"]))
    for ns, _, text, who in sorted(events, key=lambda e: (e[0], e[1])):
        msgs.append((ns, ch["/log"], {"timestamp": _stamp(ns), "level": 2, "message": text, "name": who,
                                      "file": source, "line": 0}))
    return channels, msgs


def _metadata(solution: Solution) -> dict[str, dict[str, str]]:
    m, r = solution.mission, solution.result
    d = solution.to_dict()
    solver = {"backend": str(r.backend), "settings": m.solver.model_dump_json(), "spline": m.spline.model_dump_json(),
              "cost": m.cost.model_dump_json()}
    solver.update(_versions())
    return {
        "mission": {"name": m.name, "source": m.source, "toml": m.text or _mission_toml_fallback(m)},
        "solver": solver,
        "result": {"status": d["status"], "message": d["message"], "cost": repr(float(r.cost)),
                   "iterations": str(r.iterations), "solve_time": repr(float(solution.solve_time)),
                   "max_violation": repr(float(r.violation)), "horizon": repr(float(d["horizon"]))},
    }


def _mission_toml_fallback(m: Mission) -> str:
    return "# mission built in Python; no TOML source. JSON of the model:\n# " + m.model_dump_json()


def _attachment(m: Mission) -> tuple[str, str, bytes]:
    if m.text:
        name = Path(m.source).name if m.source and not m.source.startswith("<") else f"{m.name}.toml"
        return name, "application/toml", m.text.encode()
    return f"{m.name}.json", "application/json", m.model_dump_json(indent=2).encode()


def write_mcap(solution: Solution, path: str | os.PathLike[str], rate: float = 10.0) -> Path:
    """Write the MCAP log of a solution (see the module docstring for its contents).

    The file is written to a temporary name in the same directory and renamed when complete,
    so an interrupted write never leaves a truncated log under ``path``; the temporary file is
    removed on any failure (Ctrl-C included). Missing parent directories are created.

    Parameters
    ----------
    solution
        Any solution, converged or not (its status is in ``/plan``).
    path
        The ``.mcap`` file to write (replaced if it exists).
    rate
        State, transform and robot-marker rate [Hz], > 0.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        ``rate`` is not a positive finite number.
    OSError
        The file cannot be written.
    """
    from mcap.writer import CompressionType, Writer

    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a positive number [Hz], got {rate!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    channels, msgs = _messages(solution, float(rate))
    msgs.sort(key=lambda m: m[0])  # stable: same-time messages keep their order
    all_schemas = schemas()
    versions = _versions()
    # a fresh hidden name next to the target; "xb" creates it with the usual permissions (umask)
    tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    f = tmp.open("xb")
    done = False
    try:
        with f:
            w = Writer(f, compression=CompressionType.ZSTD)
            w.start(profile="", library=f"ntg {versions['ntg']} (mcap {versions['mcap']})")
            schema_ids = {}
            for c in channels:
                if c.schema not in schema_ids:
                    schema_ids[c.schema] = w.register_schema(c.schema, "jsonschema", json.dumps(all_schemas[c.schema]).encode())
                c.id = w.register_channel(c.topic, "json", schema_ids[c.schema])
            for ns, ci, msg in msgs:
                c = channels[ci]
                w.add_message(c.id, log_time=ns, data=_encode(msg), publish_time=ns, sequence=c.sequence)
                c.sequence += 1
            for name, rec in _metadata(solution).items():
                w.add_metadata(name, rec)
            a_name, a_type, a_data = _attachment(solution.mission)
            w.add_attachment(create_time=EPOCH_NS, log_time=EPOCH_NS, name=a_name, media_type=a_type, data=a_data)
            w.finish()
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        done = True
    finally:
        if not done:
            tmp.unlink(missing_ok=True)
    log.info("wrote %s: %d messages on %d channels, %.1f kB", path, len(msgs), len(channels), path.stat().st_size / 1e3)
    return path


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class ChannelInfo:
    """One channel of a log."""

    topic: str
    schema: str
    encoding: str
    messages: int


@dataclass
class McapSummary:
    """What :func:`inspect_mcap` reads: the summary section, metadata, attachments and ``/plan``.

    Attributes
    ----------
    start_ns, end_ns
        First and last message log time [ns since the Unix epoch].
    metadata
        Metadata records by name.
    attachments
        (name, media_type, size [bytes]) of every attachment.
    plan
        The ``/plan`` message (``Solution.to_dict()`` plus ``timestamp``).
    """

    path: Path
    profile: str
    library: str
    channels: list[ChannelInfo]
    start_ns: int
    end_ns: int
    metadata: dict[str, dict[str, str]]
    attachments: list[tuple[str, str, int]]
    plan: dict[str, Any]
    chunks: int = 0
    compression: str = ""

    @property
    def messages(self) -> int:
        """Total number of messages."""
        return sum(c.messages for c in self.channels)

    @property
    def start(self) -> float:
        """First log time as mission time [s]."""
        return (self.start_ns - EPOCH_NS) / 1e9

    @property
    def end(self) -> float:
        """Last log time as mission time [s]."""
        return (self.end_ns - EPOCH_NS) / 1e9

    @property
    def mission_text(self) -> str:
        """The mission TOML stored in the ``mission`` metadata record ('' if absent)."""
        return self.metadata.get("mission", {}).get("toml", "")

    def mission(self) -> Mission:
        """The mission parsed back from the stored TOML.

        Raises
        ------
        MissionError
            The stored TOML is missing or no longer valid.
        """
        from ntgdsl.mission import loads_mission

        source = self.metadata.get("mission", {}).get("source", str(self.path))
        return loads_mission(self.mission_text, source=f"{self.path} (mission from {source})")


@dataclass
class McapLog(McapSummary):
    """A whole log (:func:`read_mcap`): the summary plus every decoded message.

    Attributes
    ----------
    messages_by_topic
        Per topic, ``(log_time [ns], message)`` in file order.
    schemas_by_topic
        Per topic, ``(schema name, JSON Schema)`` as stored in the file.
    """

    messages_by_topic: dict[str, list[tuple[int, dict[str, Any]]]] = field(default_factory=dict)
    schemas_by_topic: dict[str, tuple[str, dict[str, Any]]] = field(default_factory=dict)

    def robots(self) -> list[str]:
        """Robot names, in plan order."""
        return [r["name"] for r in self.plan["robots"]]

    def states(self) -> dict[str, dict[str, np.ndarray]]:
        """Per robot, arrays t [s], x, y [m], vx, vy, speed [m/s] and segment (object array) from its state channel."""
        out = {}
        for r in self.robots():
            msgs = [m for _, m in self.messages_by_topic.get(f"/robots/{r}/state", [])]
            d: dict[str, np.ndarray] = {k: np.array([m[k] for m in msgs], dtype=float)
                                        for k in ("t", "x", "y", "vx", "vy", "speed")}
            d["segment"] = np.array([m["segment"] for m in msgs], dtype=object)
            out[r] = d
        return out

    def iterations(self) -> list[dict[str, Any]]:
        """The ``/solver/iterations`` messages."""
        return [m for _, m in self.messages_by_topic.get("/solver/iterations", [])]

    def log_lines(self) -> list[tuple[float, str]]:
        """(mission time [s], text) of every ``/log`` message."""
        return [((ns - EPOCH_NS) / 1e9, m["message"]) for ns, m in self.messages_by_topic.get("/log", [])]


def _open_reader(path: Path) -> BinaryIO:
    if not path.exists():
        raise LogFileError(f"{path}: no such file")
    if path.is_dir():
        raise LogFileError(f"{path}: is a directory, expected an .mcap file")
    return path.open("rb")


def _summary(path: Path, f: Any) -> McapSummary:
    from mcap.reader import make_reader

    try:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise LogFileError(f"{path}: MCAP file without summary or statistics (unfinished write?)")
        stats = summary.statistics
        channels = [ChannelInfo(c.topic, summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "",
                                c.message_encoding, int(stats.channel_message_counts.get(cid, 0)))
                    for cid, c in sorted(summary.channels.items())]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [(a.name, a.media_type, len(a.data)) for a in reader.iter_attachments()]
        plan = None
        for _, _, msg in reader.iter_messages(topics=["/plan"]):
            plan = json.loads(msg.data)
            break
        compression = ",".join(sorted({ci.compression or "none" for ci in summary.chunk_indexes}))
    except LogFileError:
        raise
    except Exception as e:  # the reader raises many types on damaged input (struct.error, zstd errors, …)
        raise LogFileError(f"{path}: not a readable MCAP file ({type(e).__name__}: {e})") from e
    if plan is None:
        raise LogFileError(f"{path}: no /plan message; not an ntg log")
    return McapSummary(path, header.profile, header.library, channels, int(stats.message_start_time),
                       int(stats.message_end_time), metadata, attachments, plan,
                       chunks=len(summary.chunk_indexes), compression=compression)


def inspect_mcap(path: str | os.PathLike[str]) -> McapSummary:
    """Channels, message counts, time range, metadata, attachments and ``/plan`` of an ntg log.

    Raises
    ------
    LogFileError
        Missing, not MCAP, unfinished, or without ``/plan``.
    """
    path = Path(path)
    with _open_reader(path) as f:
        return _summary(path, f)


def iter_messages(path: str | os.PathLike[str]) -> Iterator[tuple[str, str, dict[str, Any], int, dict[str, Any]]]:
    """Every message in file order as (topic, schema name, JSON Schema, log_time [ns], decoded message).

    Raises
    ------
    LogFileError
        Not a readable MCAP file, or a message that is not JSON.
    """
    from mcap.reader import make_reader

    path = Path(path)
    with _open_reader(path) as f:
        parsed: dict[int, dict[str, Any]] = {}
        try:
            for schema, channel, msg in make_reader(f).iter_messages(log_time_order=False):
                if schema is None:
                    raise LogFileError(f"{path}: channel {channel.topic} has no schema")
                if schema.id not in parsed:
                    parsed[schema.id] = json.loads(schema.data)
                yield channel.topic, schema.name, parsed[schema.id], msg.log_time, json.loads(msg.data)
        except LogFileError:
            raise
        except Exception as e:  # the reader raises many types on damaged input (struct.error, zstd errors, …)
            raise LogFileError(f"{path}: not a readable MCAP file ({type(e).__name__}: {e})") from e


def read_mcap(path: str | os.PathLike[str]) -> McapLog:
    """Read a whole ntg log: summary, metadata, ``/plan`` and every decoded message.

    Raises
    ------
    LogFileError
        Missing, not MCAP, unfinished, or without ``/plan``.
    """
    summary = inspect_mcap(path)
    by_topic: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    schemas_by_topic: dict[str, tuple[str, dict[str, Any]]] = {}
    for topic, sname, schema, ns, msg in iter_messages(path):
        by_topic.setdefault(topic, []).append((ns, msg))
        schemas_by_topic.setdefault(topic, (sname, schema))
    return McapLog(**{f.name: getattr(summary, f.name) for f in dataclasses.fields(McapSummary)},
                   messages_by_topic=by_topic, schemas_by_topic=schemas_by_topic)


# --------------------------------------------------------------------------- Foxglove layout


LAYOUT_FILE = Path(__file__).resolve().parent / "data" / "foxglove_layout.json"
"""The layout shipped with the package (package data)."""


def foxglove_layout(mission: Mission | None = None) -> dict[str, Any]:
    """The Foxglove / Lichtblick layout shipped with ntg, as a JSON object.

    A 3D panel on ``map`` seen from above (orthographic) showing ``/scene``, ``/scene/robots``
    and ``/tf``; plots of ``/solver/iterations`` cost, merit and violation against the
    iteration number ``k``; a plot of every robot's speed from ``/robots/<robot>/state``;
    a log panel on ``/log``. The shipped file is set up for the paper mission (uav1–uav3
    around (150, 150) m); given a mission, the speed plot lists its robots and the camera
    and grid frame its targets, zones and starts.
    """
    layout = json.loads(LAYOUT_FILE.read_text(encoding="utf-8"))
    if mission is None:
        return layout
    pts = [r.start for r in mission.robots] + [t.position for t in mission.targets] + [z.center for z in mission.zones]
    rad = [0.0] * len(mission.robots) + [t.radius for t in mission.targets] + [z.radius for z in mission.zones]
    xs = [p[0] - r for p, r in zip(pts, rad)] + [p[0] + r for p, r in zip(pts, rad)]
    ys = [p[1] - r for p, r in zip(pts, rad)] + [p[1] + r for p, r in zip(pts, rad)]
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    extent = max(max(xs) - min(xs), max(ys) - min(ys), 10.0) * 1.2
    cfg = layout["configById"]
    cfg["3D!ntg-map"]["cameraState"]["targetOffset"] = [cx, cy, 0]
    cfg["3D!ntg-map"]["cameraState"]["distance"] = 1.5 * extent
    grid = cfg["3D!ntg-map"]["layers"]["ntg-grid"]
    step = 10.0 ** math.floor(math.log10(extent / 4))
    grid["size"] = math.ceil(extent / step) * step
    grid["divisions"] = int(round(grid["size"] / step))
    grid["label"] = f"Grid ({step:g} m)"
    grid["position"] = [cx, cy, 0]
    template = cfg["Plot!ntg-speed"]["paths"][0]
    cfg["Plot!ntg-speed"]["paths"] = [{**template, "value": f"/robots/{r.name}/state.speed", "label": r.name}
                                      for r in mission.robots]
    return layout
