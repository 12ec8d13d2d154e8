"""The live view: a Foxglove WebSocket server carrying the channels of an ntg log (:class:`LiveServer`), the SQP
iterations of a solve as they end (:func:`iteration_view`) and a written log played back in real time
(:func:`play_log`).

Foxglove and Lichtblick connect to it with *Open connection → Foxglove WebSocket → ws://HOST:PORT* (the
WebSocket subprotocol ``foxglove.sdk.v1``). Channels and schemas are those of the MCAP log
(:mod:`ntgdsl.io.mcap_`): the same :class:`~ntgdsl.io.mcap_.messages.Channel` lists, the schemas as the writer stores
them (:func:`~ntgdsl.io.mcap_.schemas.schema_data`), each message encoded by the writer's
:func:`~ntgdsl.io.mcap_.writer.encode`, and :func:`play_log` sends the bytes stored in the file itself. So a
layout of ``ntg layout`` works for both.

A viewer receives only what is sent after it subscribed: :meth:`LiveServer.wait_for_viewer` holds a run until
one has. The server is ``foxglove-sdk``'s.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import foxglove

from ntgdsl.errors import LiveViewError, LogFileError, PortInUse

if TYPE_CHECKING:
    import os

    from ntgdsl.io.mcap_.messages import Channel
    from ntgdsl.solution.solution import Solution
    from ntgdsl.sqp.result import Iteration

log = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"
"""Where the live view listens by default: this machine only."""
DEFAULT_PORT = 8765
"""The live view's default port, the Foxglove WebSocket convention."""
SUBPROTOCOL = "foxglove.sdk.v1"
"""The WebSocket subprotocol the server speaks."""


class LiveServer:
    """A Foxglove WebSocket server for ntg's channels, listening from construction until :meth:`close`.

    Parameters
    ----------
    host
        Address to listen on; ``0.0.0.0`` exposes it to the network.
    port
        TCP port; 0 picks a free one (see :attr:`port`).
    channels
        Channels to advertise from the start (:meth:`add_channels`). Give every channel known beforehand: a
        viewer that subscribes to a channel advertised while it is connected may be told "Unknown channel ID"
        (foxglove-sdk 0.30 advertises it a moment before it can be subscribed to), and miss its first messages.

    Raises
    ------
    LiveViewError
        The server cannot start.
    PortInUse
        Another program listens on ``port``.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, channels: Iterable[Channel] = ()) -> None:
        self.host = host
        self._context = foxglove.Context()  # its own: channels of this server reach no other sink
        self._subscribed = threading.Event()
        self._channels: dict[str, Any] = {}
        self._server: Any = None
        self.add_channels(channels)
        try:
            self._server = foxglove.start_server(
                name="ntg",
                host=host,
                port=port,
                context=self._context,
                server_listener=_listener(self._subscribed),
            )
        # the SDK raises its FoxgloveError, a RuntimeError, when it cannot bind (port in use, bad host), and an
        # OverflowError for a port outside 0-65535
        except (RuntimeError, OverflowError) as e:
            self.close()
            text = str(e).lower()
            if "in use" in text or "only one usage" in text:  # Linux, macOS / Windows
                raise PortInUse(host, port) from e
            raise LiveViewError(f"cannot start the live view on {host}:{port}: {e}") from e
        log.info("live view listening at %s", self.url)

    @property
    def port(self) -> int:
        """The port listened on (the chosen one when constructed with 0)."""
        return int(self._server.port)

    @property
    def url(self) -> str:
        """``ws://HOST:PORT``, what a viewer opens."""
        return f"ws://{self.host}:{self.port}"

    def add_channel(self, topic: str, schema: str, data: bytes | None = None) -> None:
        """Advertise ``topic`` with schema ``schema`` (JSON Schema, JSON messages); nothing if already there.

        ``data`` is the schema's text; default the one a log stores (:func:`~ntgdsl.io.mcap_.schemas.schema_data`).
        """
        if topic in self._channels:
            return
        from ntgdsl.io.mcap_.schemas import schema_data

        spec = foxglove.Schema(name=schema, encoding="jsonschema", data=schema_data(schema) if data is None else data)
        self._channels[topic] = foxglove.Channel(topic, schema=spec, message_encoding="json", context=self._context)

    def add_channels(self, channels: Iterable[Channel]) -> None:
        """Advertise every channel of a log (:func:`~ntgdsl.io.mcap_.messages.solve_channels`, ...)."""
        for c in channels:
            self.add_channel(c.topic, c.schema)

    def send(self, topic: str, log_time: int, message: dict[str, Any] | bytes) -> None:
        """Send a message on an advertised topic to every viewer subscribed to it.

        Parameters
        ----------
        topic
            The channel (see :meth:`add_channel`).
        log_time
            Its log time [ns since the Unix epoch], as in the log.
        message
            The message: a JSON object (encoded as a log encodes it, :func:`~ntgdsl.io.mcap_.writer.encode`), or its
            bytes as stored in a log.
        """
        if not isinstance(message, bytes):
            from ntgdsl.io.mcap_.writer import encode

            message = encode(message)
        self._channels[topic].log(message, log_time=int(log_time))

    def wait_for_viewer(self, timeout: float | None = None, settle: float = 0.5) -> bool:
        """Block until a viewer has subscribed to a channel, then ``settle`` [s] more (its other subscriptions; not
        when one had already subscribed).

        Returns whether one did within ``timeout`` [s] (None: wait for ever; Ctrl+C interrupts).
        """
        if self._subscribed.is_set():
            return True
        end = None if timeout is None else time.monotonic() + timeout
        while not self._subscribed.wait(0.05):  # short waits, so that Ctrl+C gets through
            if end is not None and time.monotonic() >= end:
                return False
        time.sleep(settle)
        return True

    def close(self) -> None:
        """Stop the server (viewers are disconnected); idempotent."""
        for c in self._channels.values():
            c.close()
        self._channels.clear()
        if self._server is not None:
            self._server.stop()
            self._server = None
            log.info("live view stopped")

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _listener(subscribed: threading.Event) -> Any:
    """The server's callbacks (a :class:`foxglove.ServerListener`, whose other callbacks do nothing): sets
    ``subscribed`` at the first subscription."""

    class Listener(foxglove.ServerListener):
        def on_subscribe(self, client: Any, channel: Any) -> None:
            subscribed.set()

    return Listener()


def check_speed(speed: float, name: str = "speed") -> float:
    """``speed`` as a float, or ValueError (naming it ``name``) when it is not a positive finite number."""
    number = isinstance(speed, (int, float))
    if not (number and math.isfinite(speed) and speed > 0):
        raise ValueError(f"{name} must be a number > 0 (1 = real time), got {f'{speed:g}' if number else repr(speed)}")
    return float(speed)


def play_log(
    server: LiveServer,
    path: str | os.PathLike[str],
    speed: float = 1.0,
    skip: Iterable[str] = (),
    sleep: Callable[[float], None] = time.sleep,
    clock: Callable[[], float] = time.monotonic,
) -> int:
    """Send a written MCAP log's messages to the live view in log-time order, in real time scaled by ``speed``.

    Every channel of the log is advertised first (with the schema stored in the file); then message k is sent
    (its stored bytes and log time) when (log time k - first log time) / ``speed`` [s] have passed since the first.

    Parameters
    ----------
    server
        The live view.
    path
        An MCAP log (:func:`~ntgdsl.io.mcap_.write_mcap`, :func:`~ntgdsl.io.mcap_.simulation.write_simulation`).
    speed
        Playback speed: 1 real time, 10 ten times faster [-].
    skip
        Topics not to send (e.g. ``/solver/iterations`` already streamed as the solve ran).
    sleep, clock
        How to wait [s] and read the time [s] (a test replaces both).

    Returns
    -------
    int
        The number of messages sent.

    Raises
    ------
    LogFileError
        A channel of the log has no schema.
    """
    from mcap.reader import make_reader

    speed = check_speed(speed)
    skip = set(skip)
    sent = 0
    with Path(path).open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is not None:
            for c in summary.channels.values():
                s = summary.schemas[c.schema_id]
                server.add_channel(c.topic, s.name, s.data)
        start: tuple[float, int] | None = None
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.topic in skip:
                continue
            if schema is None:  # not an ntg log: each of its channels has a schema
                raise LogFileError(f"{path}: channel {channel.topic} has no schema")
            if start is None:
                start = (clock(), message.log_time)
            delay = start[0] + (message.log_time - start[1]) / 1e9 / speed - clock()
            if delay > 0:
                sleep(delay)
            server.add_channel(channel.topic, schema.name, schema.data)
            server.send(channel.topic, message.log_time, message.data)
            sent += 1
    log.info("played %s at %gx: %d messages", path, speed, sent)
    return sent


def iteration_view(server: LiveServer) -> Callable[[Iteration, Solution], None]:
    """A callback for :func:`ntgdsl.solve.solve`'s ``on_iterate`` that sends each SQP iteration to the live view
    as it ends: its ``/solver/iterations`` message (as in the log) and a full ``/scene`` (targets, zones, bases and
    the iterate's paths), both at the iteration's log time (EPOCH + i µs, i counting the calls)."""
    from ntgdsl.io.mcap_.messages import iteration_message, scene_message
    from ntgdsl.io.palette import robot_colors

    server.add_channel("/solver/iterations", "ntg.SqpIteration")
    server.add_channel("/scene", "foxglove.SceneUpdate")
    count = 0
    colors: dict[str, str] = {}  # the log's robot colours, once the first plan names the robots

    def send(it: Iteration, plan: Solution) -> None:
        nonlocal count
        ns, msg = iteration_message(count, it)
        server.send("/solver/iterations", ns, msg)
        if not colors:
            colors.update(robot_colors([r.name for r in plan.mission.robots]))
        server.send("/scene", ns, scene_message(plan.mission, plan, colors, ns))
        count += 1

    return send
