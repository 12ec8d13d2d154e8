"""MCAP logs of a solved mission that play back in Foxglove (and Lichtblick), and reading them back.

:func:`write_mcap` (:mod:`~ntgdsl.io.mcap_.writer`) writes one chunked, zstd-compressed MCAP file per
solution; every message is JSON with a JSON Schema schema stored in the file
(:mod:`~ntgdsl.io.mcap_.schemas`); what the channels carry is built in :mod:`~ntgdsl.io.mcap_.messages`.
:func:`inspect_mcap` (:mod:`~ntgdsl.io.mcap_.reader`) reads the summary (channels, counts, time range,
metadata, attachments) and the ``/plan`` message; :func:`read_mcap` reads every message too.
:func:`foxglove_layout` (:mod:`~ntgdsl.io.mcap_.layout`) is the viewer layout for these logs, and
:func:`log_layout` the same built from a log's data (every robot, the camera on its scene).
The live view (:mod:`ntgdsl.io.live`) carries the same channels, schemas and encoded messages over a
Foxglove WebSocket server.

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

from ntgdsl.errors import LogFileError
from ntgdsl.io.mcap_.layout import LAYOUT_FILE, foxglove_layout, log_layout
from ntgdsl.io.mcap_.log_time import EPOCH_NS, ITERATION_STEP_NS, mission_time_ns, tick_times_ns
from ntgdsl.io.mcap_.messages import MAP_FRAME
from ntgdsl.io.mcap_.reader import (
    ChannelInfo,
    McapLog,
    McapSummary,
    first_message,
    inspect_mcap,
    iter_messages,
    read_mcap,
)
from ntgdsl.io.mcap_.schemas import PLAN_SCHEMA, ROBOT_STATE_SCHEMA, SQP_ITERATION_SCHEMA, schemas
from ntgdsl.io.mcap_.writer import PACKAGES, write_mcap
from ntgdsl.io.palette import ROBOT_COLORS

__all__ = [
    "EPOCH_NS",
    "ITERATION_STEP_NS",
    "LAYOUT_FILE",
    "MAP_FRAME",
    "PACKAGES",
    "PLAN_SCHEMA",
    "ROBOT_COLORS",
    "ROBOT_STATE_SCHEMA",
    "SQP_ITERATION_SCHEMA",
    "ChannelInfo",
    "LogFileError",
    "McapLog",
    "McapSummary",
    "first_message",
    "foxglove_layout",
    "inspect_mcap",
    "iter_messages",
    "log_layout",
    "mission_time_ns",
    "read_mcap",
    "schemas",
    "tick_times_ns",
    "write_mcap",
]
