"""Reading an ntg log back: its summary, metadata, attachments and ``/plan`` (:func:`inspect_mcap`),
every decoded message (:func:`iter_messages`), or all of it (:func:`read_mcap`)."""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from ntgdsl.errors import LogFileError
from ntgdsl.io.mcap_.log_time import EPOCH_NS
from ntgdsl.mission import Mission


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
    json_attachments: dict[str, bytes] = field(default_factory=dict)
    """The bytes of every JSON attachment, by name (the plan's pieces)."""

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

    @property
    def user_terms(self) -> dict[str, str]:
        """The terms added in Python the plan was made with (``constraint:<name>`` -> its text; ``cost``), which the
        stored mission does not hold; empty for a plan of the mission alone."""
        return dict(self.metadata.get("user_terms", {}))

    def mission(self, without_user_terms: bool = False) -> Mission:
        """The mission parsed back from the stored TOML.

        Parameters
        ----------
        without_user_terms
            Accept that the plan was made with terms added in Python (:attr:`user_terms`), which the mission alone
            does not hold: a re-solve of it is another problem.

        Raises
        ------
        MissionError
            The stored TOML is missing or no longer valid.
        LogFileError
            The plan was made with user terms and ``without_user_terms`` is False.
        """
        from ntgdsl.mission import loads_mission

        if self.user_terms and not without_user_terms:
            raise LogFileError(
                f"{self.path}: the plan was made with terms added in Python ({', '.join(self.user_terms)}), which "
                "the stored mission does not hold: add them again with ntgdsl.Model(mission), or call "
                "mission(without_user_terms=True) to plan the mission alone"
            )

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
            d: dict[str, np.ndarray] = {
                k: np.array([m[k] for m in msgs], dtype=float) for k in ("t", "x", "y", "vx", "vy", "speed")
            }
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


_UNREADABLE = "not a readable MCAP file"
"""What a damaged file is called in a :class:`~ntgdsl.errors.LogFileError` (with the reader's error)."""


def _unreadable(path: Path, e: Exception) -> LogFileError:
    """The error for a file the MCAP reader fails on, naming the reader's error."""
    return LogFileError(f"{path}: {_UNREADABLE} ({type(e).__name__}: {e})")


def _summary(path: Path, f: Any) -> McapSummary:
    from mcap.reader import make_reader

    # only the reading is in the try: on damaged input the reader and its decompressors raise many unrelated
    # types (McapError, struct.error, zstd errors, KeyError, UnicodeDecodeError, ...), each the file's fault
    try:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise LogFileError(f"{path}: MCAP file without summary or statistics (unfinished write?)")
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        found = list(reader.iter_attachments())
        attachments = [(a.name, a.media_type, len(a.data)) for a in found]
        data = {a.name: bytes(a.data) for a in found if a.media_type == "application/json"}
        plan = None
        for _, _, msg in reader.iter_messages(topics=["/plan"]):
            plan = json.loads(msg.data)
            break
    except LogFileError:
        raise
    except Exception as e:  # see above; re-raised as LogFileError with the reader's error
        raise _unreadable(path, e) from e
    if plan is None:
        raise LogFileError(f"{path}: no /plan message; not an ntg log")
    stats = summary.statistics
    channels = [
        ChannelInfo(
            c.topic,
            summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "",
            c.message_encoding,
            int(stats.channel_message_counts.get(cid, 0)),
        )
        for cid, c in sorted(summary.channels.items())
    ]
    return McapSummary(
        path,
        header.profile,
        header.library,
        channels,
        int(stats.message_start_time),
        int(stats.message_end_time),
        metadata,
        attachments,
        plan,
        chunks=len(summary.chunk_indexes),
        json_attachments=data,
        compression=",".join(sorted({ci.compression or "none" for ci in summary.chunk_indexes})),
    )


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
        except Exception as e:  # the reader's many types on damaged input (see _summary)
            raise _unreadable(path, e) from e


def first_message(path: str | os.PathLike[str], topic: str) -> dict[str, Any] | None:
    """The first decoded message on ``topic`` (``None`` if it has none), reading only that topic's chunks.

    Raises
    ------
    LogFileError
        Missing or not a readable MCAP file.
    """
    from mcap.reader import make_reader

    path = Path(path)
    with _open_reader(path) as f:
        try:
            for _, _, msg in make_reader(f).iter_messages(topics=[topic]):
                return json.loads(msg.data)
        except Exception as e:  # the reader's many types on damaged input (see _summary)
            raise _unreadable(path, e) from e
    return None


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
    return McapLog(
        **{f.name: getattr(summary, f.name) for f in dataclasses.fields(McapSummary)},
        messages_by_topic=by_topic,
        schemas_by_topic=schemas_by_topic,
    )
