"""Writing the MCAP log of a solution (:func:`write_mcap`): JSON encoding, metadata, the mission
attachment, one chunked zstd file written atomically."""

from __future__ import annotations

import json
import logging
import math
import os
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np

from ntgdsl.io.atomic_file import atomic_file
from ntgdsl.io.mcap_.log_time import EPOCH_NS
from ntgdsl.io.mcap_.messages import Channel, log_messages
from ntgdsl.io.mcap_.schemas import schema_data
from ntgdsl.mission import Mission
from ntgdsl.replanning.replanned import AnySolution
from ntgdsl.solution.solution import Solution

log = logging.getLogger(__name__)

PACKAGES: tuple[str, ...] = ("numpy", "scipy", "osqp", "piqp", "mcap", "ntg")
"""Distributions whose versions go into the ``solver`` metadata record."""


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


def encode(obj: dict[str, Any]) -> bytes:
    """A message as it is logged (in the MCAP file and on the live view): compact JSON, non-finite floats
    left out (:func:`_jsonable`)."""
    return json.dumps(_jsonable(obj), separators=(",", ":"), allow_nan=False).encode()


def _versions() -> dict[str, str]:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def solver_metadata(solution: AnySolution) -> dict[str, dict[str, str]]:
    """The ``mission``, ``solver`` and ``result`` metadata records of a solution's log (a plan from
    :func:`ntgdsl.solve` or a re-solve's)."""
    return _metadata(solution)


def mission_attachment(m: Mission) -> tuple[str, str, bytes]:
    """The mission file as an attachment: (name, media type, bytes)."""
    return _attachment(m)


def _metadata(solution: AnySolution) -> dict[str, dict[str, str]]:
    m, r = solution.mission, solution.result
    d = solution.to_dict()
    solver = {
        "backend": str(r.backend),
        "settings": m.solver.model_dump_json(),
        "spline": m.spline.model_dump_json(),
        "cost": m.cost.model_dump_json(),
    }
    solver.update(_versions())
    user = _user_terms(solution)
    return {
        **({"user_terms": user} if user else {}),
        "mission": {"name": m.name, "source": m.source, "toml": m.text or m.to_toml()},
        "solver": solver,
        "result": {
            "status": d["status"],
            "message": d["message"],
            "cost": repr(float(r.cost)),
            "iterations": str(r.iterations),
            "solve_time": repr(float(solution.solve_time)),
            "max_violation": repr(float(r.violation)),
            "horizon": repr(float(d["horizon"])),
        },
    }


def _user_terms(solution: AnySolution) -> dict[str, str]:
    """The terms added in Python (:class:`ntgdsl.model.model.Model`) that the plan was made with, which the mission
    file cannot hold: ``constraint:<name>`` -> its CVXPY text, ``cost`` -> whether there is one."""
    tr = getattr(solution, "transcription", None)
    user = None if tr is None else tr.user
    if user is None:
        return {}
    out = {f"constraint:{c.name}": "; ".join(str(k) for k in c.constraints) for c in user.constraints}
    if user.cost is not None:
        out["cost"] = "a quadratic cost added in Python"
    return out


PIECES = "plan_pieces.json"
"""The attachment with the plan's B-spline pieces, from which ``ntg verify`` rebuilds the plan exactly."""


def pieces_attachment(solution: Solution) -> tuple[str, str, bytes]:
    """The plan itself as an attachment: per robot, every segment's name, start [s], duration [s] and its B-spline
    coefficients [m] (the mission's ``[spline]`` basis); JSON numbers keep every bit of a float."""
    robots = {
        robot.name: [
            {"segment": name, "start": start, "duration": duration, "cx": cx.tolist(), "cy": cy.tolist()}
            for name, start, duration, cx, cy in solution.spline_pieces(ri)
        ]
        for ri, robot in enumerate(solution.mission.robots)
    }
    body = {"spline": solution.mission.spline.model_dump(), "robots": robots}
    return PIECES, "application/json", json.dumps(body).encode()


def _attachment(m: Mission) -> tuple[str, str, bytes]:
    """The mission file: its TOML source, or (a mission built in Python) the TOML it writes, which loads back equal."""
    if m.text:
        name = Path(m.source).name if m.source and not m.source.startswith("<") else f"{m.name}.toml"
        return name, "application/toml", m.text.encode()
    return f"{m.name}.toml", "application/toml", m.to_toml().encode()


def write_mcap(solution: Solution, path: str | os.PathLike[str], rate: float = 10.0) -> Path:
    """Write the MCAP log of a solution (see :mod:`ntgdsl.io.mcap_` for its contents).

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
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a positive number [Hz], got {rate!r}")
    channels, msgs = log_messages(solution, float(rate))
    attachments = [_attachment(solution.mission)]
    if isinstance(solution, Solution):
        attachments.append(pieces_attachment(solution))
    return write_channels(path, channels, msgs, _metadata(solution), attachments)


def write_channels(
    path: str | os.PathLike[str],
    channels: list[Channel],
    msgs: list[tuple[int, int, dict[str, Any]]],
    metadata: dict[str, dict[str, str]],
    attachments: list[tuple[str, str, bytes]],
) -> Path:
    """Write channels and their messages (log time [ns], channel index, JSON object) as one chunked zstd MCAP
    file, atomically (see :func:`write_mcap`), with metadata records and (name, media type, bytes) attachments.

    The messages are sorted by log time (stably: same-time messages keep their order).
    """
    from mcap.writer import CompressionType, Writer

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    msgs = sorted(msgs, key=lambda m: m[0])
    versions = _versions()
    with atomic_file(path) as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library=f"ntg {versions['ntg']} (mcap {versions['mcap']})")
        schema_ids = {}
        for c in channels:
            if c.schema not in schema_ids:
                schema_ids[c.schema] = w.register_schema(c.schema, "jsonschema", schema_data(c.schema))
            c.id = w.register_channel(c.topic, "json", schema_ids[c.schema])
        for ns, ci, msg in msgs:
            c = channels[ci]
            w.add_message(c.id, log_time=ns, data=encode(msg), publish_time=ns, sequence=c.sequence)
            c.sequence += 1
        for name, rec in metadata.items():
            w.add_metadata(name, rec)
        for a_name, a_type, a_data in attachments:
            w.add_attachment(create_time=EPOCH_NS, log_time=EPOCH_NS, name=a_name, media_type=a_type, data=a_data)
        w.finish()
    log.info("wrote %s: %d messages on %d channels, %.1f kB", path, len(msgs), len(channels), path.stat().st_size / 1e3)
    return path
