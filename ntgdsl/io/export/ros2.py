"""A log's plan as a rosbag2 folder: ``ntg export LOG --format ros2 -o DIR`` (the ``ros`` extra: rosbags).

The folder is a rosbag2 bag with MCAP storage (``metadata.yaml`` and one ``.mcap`` file), written with the rosbags
library (ROS 2 Humble message definitions, CDR serialisation), which ``ros2 bag info`` and rosbags' ``AnyReader``
open. Topics, all in frame ``map`` (x east, y north [m], the mission's local frame):

- ``/<robot>/path`` (nav_msgs/msg/Path): the whole planned path, once, at the plan's start;
- ``/<robot>/pose`` (geometry_msgs/msg/PoseStamped): where the robot is at each sample time;
- ``/tf`` (tf2_msgs/msg/TFMessage): ``map`` -> ``<robot>`` at each sample time.

Message times are mission time after the epoch the MCAP logs use (2026-01-01T00:00:00Z = t 0), in header stamps and
bag times alike. The heading is the robot's own for unicycles, else the direction of its velocity (kept while it
stands still).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ntgdsl.errors import ExportError
from ntgdsl.io.atomic_file import atomic_dir
from ntgdsl.io.export.geo import MapPlan, RobotPath
from ntgdsl.io.mcap_ import EPOCH_NS, MAP_FRAME

INSTALL_HINT = "pip install 'ntg[ros]' (rosbags)"
"""How to install what the rosbag2 export needs."""


def _headings(p: RobotPath) -> np.ndarray:
    """The robot's heading [rad] at each sample: its own, or its velocity's direction held while it stands."""
    if not np.isnan(p.heading).all():
        return np.nan_to_num(p.heading)
    out = np.zeros(len(p.t))
    last = 0.0
    for k, (vx, vy) in enumerate(zip(p.vx.tolist(), p.vy.tolist(), strict=True)):
        if math.hypot(vx, vy) > 1e-6:
            last = math.atan2(vy, vx)
        out[k] = last
    return out


def write_ros2_bag(plan: MapPlan, path: str | os.PathLike[str]) -> Path:
    """Write the plan as a rosbag2 folder ``path`` (replaced whole if it exists; see the module docstring).

    Raises
    ------
    ExportError
        rosbags is not installed (the message names the extra).
    OSError
        The folder cannot be written.
    """
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ExportError(f"--format ros2 needs rosbags, which is not installed here: {INSTALL_HINT}") from None
    store = get_typestore(Stores.ROS2_HUMBLE)
    ty = store.types
    path = Path(path)

    def stamp(ns: int) -> Any:
        return ty["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def pose(x: float, y: float, yaw: float) -> Any:
        return ty["geometry_msgs/msg/Pose"](
            position=ty["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=ty["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
        )

    def header(ns: int, frame: str = MAP_FRAME) -> Any:
        return ty["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame)

    with atomic_dir(path) as tmp, Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as bag:
        conns = {}
        for p in plan.paths:
            conns[p.name] = (
                bag.add_connection(f"/{p.name}/path", "nav_msgs/msg/Path", typestore=store),
                bag.add_connection(f"/{p.name}/pose", "geometry_msgs/msg/PoseStamped", typestore=store),
            )
        tf = bag.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=store)
        ns_of = {p.name: (EPOCH_NS + np.round(p.t * 1e9)).astype(np.int64) for p in plan.paths}
        yaw_of = {p.name: _headings(p) for p in plan.paths}
        for p in plan.paths:  # the whole path at t = 0
            ns = ns_of[p.name]
            poses = [
                ty["geometry_msgs/msg/PoseStamped"](header=header(int(n)), pose=pose(float(x), float(y), float(a)))
                for n, x, y, a in zip(ns.tolist(), p.x.tolist(), p.y.tolist(), yaw_of[p.name].tolist(), strict=True)
            ]
            msg = ty["nav_msgs/msg/Path"](header=header(EPOCH_NS), poses=poses)
            bag.write(conns[p.name][0], EPOCH_NS, store.serialize_cdr(msg, "nav_msgs/msg/Path"))
        events = sorted((int(n), i, k) for i, p in enumerate(plan.paths) for k, n in enumerate(ns_of[p.name].tolist()))
        for n, i, k in events:
            p = plan.paths[i]
            at = pose(float(p.x[k]), float(p.y[k]), float(yaw_of[p.name][k]))
            msg = ty["geometry_msgs/msg/PoseStamped"](header=header(n), pose=at)
            bag.write(conns[p.name][1], n, store.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))
            transform = ty["geometry_msgs/msg/Transform"](
                translation=ty["geometry_msgs/msg/Vector3"](x=at.position.x, y=at.position.y, z=0.0),
                rotation=at.orientation,
            )
            tf_msg = ty["tf2_msgs/msg/TFMessage"](
                transforms=[
                    ty["geometry_msgs/msg/TransformStamped"](
                        header=header(n), child_frame_id=p.name, transform=transform
                    )
                ]
            )
            bag.write(tf, n, store.serialize_cdr(tf_msg, "tf2_msgs/msg/TFMessage"))
    return path


__all__ = ["write_ros2_bag"]
