"""What the picture of a simulation log (``ntg simulate -o x.mcap``, then ``ntg plot x.mcap``) adds to a plan's.

A simulation log has a ``/replan`` channel. Its picture draws the *executed* paths (the state channels)
over the *first* plan's paths (thin and dashed, from the first ``/scene``), each keep-out zone with the
times it was there (from the ``/scene`` updates: ``popup (t >= 5 s)``), and the timeline of the final
plan (history plus the last re-solve; a removed robot keeps its history up to its removal).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ntgdsl.io.mcap_.log_time import EPOCH_NS

if TYPE_CHECKING:
    from ntgdsl.io.mcap_ import McapLog


@dataclass(frozen=True)
class TimedZone:
    """A keep-out zone of a simulation and when it was there [s] (``until`` None: to the end)."""

    name: str
    center: tuple[float, float]
    """Centre [m] (a polygon: where its name goes, inside it)."""
    radius: float
    """Radius [m] (a polygon: 0)."""
    since: float
    until: float | None
    outline: np.ndarray | None = None
    """A polygon's vertices (n, 2) [m]; None for a disc."""

    @property
    def label(self) -> str:
        """Its name with its times, for the map."""
        if self.since <= 0 and self.until is None:
            return self.name
        if self.until is None:
            return f"{self.name} (t ≥ {self.since:g} s)"
        if self.since <= 0:
            return f"{self.name} (until t = {self.until:g} s)"
        return f"{self.name} (t = {self.since:g}–{self.until:g} s)"


@dataclass
class SimulationOverlay:
    """The parts of a simulation log's picture (see the module docstring)."""

    planned: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    """The first plan's path of each robot: x, y [m]."""
    zones: list[TimedZone] = field(default_factory=list)
    plan: dict[str, Any] = field(default_factory=dict)
    """The final plan (``/plan`` form) with removed robots' history put back."""
    title: str = ""


def is_simulation(mcap_log: McapLog) -> bool:
    """Whether a log comes from ``ntg simulate`` (it has ``/replan``)."""
    return bool(mcap_log.messages_by_topic.get("/replan"))


def _zone_shape(entity: dict[str, Any]) -> tuple[tuple[float, float], float, np.ndarray | None] | None:
    """(centre [m], radius [m], polygon vertices or None) of a ``zone/`` entity of ``/scene``: a disc's cylinder,
    or a polygon's outline (labelled at its text); None if it has neither."""
    if entity.get("cylinders"):
        cyl = entity["cylinders"][0]
        return (
            (float(cyl["pose"]["position"]["x"]), float(cyl["pose"]["position"]["y"])),
            float(cyl["size"]["x"]) / 2,
            None,
        )
    pts = [p for line in entity.get("lines", []) for p in line.get("points", [])]
    if len(pts) < 4:
        return None
    ring = np.array([(p["x"], p["y"]) for p in pts[:-1]])  # the outline repeats its first vertex
    texts = entity.get("texts", [])
    at = texts[0]["pose"]["position"] if texts else {"x": float(ring[:, 0].mean()), "y": float(ring[:, 1].mean())}
    return (float(at["x"]), float(at["y"])), 0.0, ring


def simulation_overlay(mcap_log: McapLog) -> SimulationOverlay:
    """Read the overlay of a simulation log."""
    scenes = mcap_log.messages_by_topic.get("/scene", [])
    out = SimulationOverlay()
    if scenes:
        for e in scenes[0][1].get("entities", []):
            if str(e.get("id", "")).startswith("path/"):
                pts = [p for line in e.get("lines", []) for p in line.get("points", [])]
                out.planned[e["id"][5:]] = (np.array([p["x"] for p in pts]), np.array([p["y"] for p in pts]))
    seen: dict[str, list[Any]] = {}  # zone name -> [centre, radius, since, until]
    for ns, msg in scenes:
        t = (ns - EPOCH_NS) / 1e9
        here = set()
        for e in msg.get("entities", []):
            eid = str(e.get("id", ""))
            shape = _zone_shape(e) if eid.startswith("zone/") else None
            if shape is None:
                continue
            name = eid[5:]
            here.add(name)
            if name not in seen or seen[name][3] is not None:
                seen.setdefault(name, [shape, None, t, None])
                seen[name][3] = None
        for name, z in seen.items():
            if name not in here and z[3] is None:
                z[3] = t
    out.zones = [TimedZone(n, z[0][0], z[0][1], z[2], z[3], z[0][2]) for n, z in seen.items()]
    plans = [m for _, m in mcap_log.messages_by_topic.get("/plan", [])]
    final = dict(plans[-1]) if plans else dict(mcap_log.plan)
    names = [r["name"] for r in final["robots"]]
    extra = []
    for r in mcap_log.plan["robots"]:
        if r["name"] in names:
            continue
        last = next(p for p in reversed(plans) if r["name"] in [x["name"] for x in p["robots"]])
        states = mcap_log.messages_by_topic.get(f"/robots/{r['name']}/state", [])
        gone = (states[-1][0] - EPOCH_NS) / 1e9 if states else 0.0
        segs = [
            {**s, "end": min(s["end"], gone)}
            for x in last["robots"]
            if x["name"] == r["name"]
            for s in x["segments"]
            if s["start"] < gone
        ]
        extra.append({"name": r["name"], "segments": segs})
    order = [r["name"] for r in mcap_log.plan["robots"]]
    final["robots"] = sorted(final["robots"] + extra, key=lambda r: order.index(r["name"]) if r["name"] in order else 0)
    out.plan = final
    res = mcap_log.metadata.get("result", {})
    out.title = (
        f"{final['mission']}: simulation {res.get('status', '?')}, {len(plans) - 1} re-solves, "
        f"horizon {float(final['horizon']):.2f} s"
    )
    return out
