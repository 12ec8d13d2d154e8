"""The live view (``--live``): a WebSocket client of our own (subprotocol foxglove.sdk.v1) subscribes to every
advertised channel of ``ntg simulate --live`` and ``ntg solve --live`` and receives the log's messages, valid
against the advertised schemas; errors (port in use, foxglove-sdk missing, bad options) exit 2 without a
traceback; Ctrl+C exits 130 with the log complete."""

from __future__ import annotations

import asyncio
import importlib.util
import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ntg_cli.live import DEFAULT_PORT, with_default_port
from ntg_cli.main import app
from ntgdsl.io.live import SUBPROTOCOL

needs_sdk = pytest.mark.skipif(
    importlib.util.find_spec("websockets") is None, reason="the tests' client is websockets (the test extra)"
)

REPO = Path(__file__).resolve().parents[2]
POPUP = REPO / "missions" / "popup_threat.toml"
POPUP_EVENTS = REPO / "missions" / "events" / "popup_threat.events.toml"
runner = CliRunner()


def listening_port(stderr: Path, proc: subprocess.Popen, timeout: float) -> int:
    """The port a ``--live 0`` run listens on, read from its ``live view: ws://HOST:PORT`` line on stderr."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if m := re.search(r"live view: ws://127\.0\.0\.1:(\d+)", stderr.read_text()):
            return int(m.group(1))
        time.sleep(0.05)
    raise AssertionError(f"no live view address on stderr (exit {proc.poll()}): {stderr.read_text()}")


async def _watch(port: int, timeout: float) -> tuple[dict[int, dict], list[tuple[int, int, bytes]]]:
    """Connect, subscribe to every channel as it is advertised, and collect the binary message frames until the
    server closes (at most ``timeout`` [s]): (advertised channels by id, [(channel id, log time, payload)])."""
    import websockets

    end = time.monotonic() + timeout
    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], max_size=None)
            break
        except OSError:
            if time.monotonic() > end:
                raise
            await asyncio.sleep(0.05)
    channels: dict[int, dict] = {}
    subscriptions: dict[int, int] = {}
    frames: list[tuple[int, int, bytes]] = []
    async with ws:
        assert ws.subprotocol == SUBPROTOCOL
        try:
            while True:
                if time.monotonic() > end:
                    raise AssertionError(f"the server still sends after {timeout} s")
                m = await asyncio.wait_for(ws.recv(), max(end - time.monotonic(), 0.1))
                if isinstance(m, str):
                    op = json.loads(m)
                    if op["op"] == "advertise":
                        new = []
                        for c in op["channels"]:
                            channels[c["id"]] = c
                            subscriptions[len(subscriptions) + 1] = c["id"]
                            new.append({"id": len(subscriptions), "channelId": c["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    continue
                assert m[0] == 1  # message data
                sub, log_time = struct.unpack_from("<IQ", m, 1)
                frames.append((subscriptions[sub], log_time, bytes(m[13:])))
        except websockets.ConnectionClosed:
            pass
    return channels, frames


def run_live(
    args: list[str], folder: Path, timeout: float = 60.0
) -> tuple[subprocess.CompletedProcess, dict[str, list]]:
    """Run ``ntg ARGS --live 0`` with a viewer of our own: the process's result and, per advertised topic, the
    messages received [(log time, payload)] (the topic's advertisement under key ``(topic,)``). Its output goes to
    files (a pipe nobody reads could fill and stall it)."""
    out_file, err_file = folder / "stdout.txt", folder / "stderr.txt"
    with out_file.open("w") as o, err_file.open("w") as e:
        proc = subprocess.Popen(
            [sys.executable, "-m", "ntg_cli.main", *args, "--live", "0"], cwd=REPO, stdout=o, stderr=e
        )
    try:
        channels, frames = asyncio.run(_watch(listening_port(err_file, proc, timeout), timeout))
        proc.wait(timeout=timeout)
    finally:
        proc.kill()
    out, err = out_file.read_text(), err_file.read_text()
    by_topic: dict = defaultdict(list)
    for c in channels.values():
        by_topic[(c["topic"],)] = c
    for cid, log_time, payload in frames:
        by_topic[channels[cid]["topic"]].append((log_time, payload))
    return subprocess.CompletedProcess(args, proc.returncode, out, err), by_topic


def stored(log: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Per topic, a log's messages as stored [(log time, bytes)], in log-time order."""
    from mcap.reader import make_reader

    out: dict[str, list] = defaultdict(list)
    with log.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=True):
            out[channel.topic].append((message.log_time, message.data))
    return out


def assert_valid(received: dict, topics: list[str]) -> None:
    """Every message of ``topics`` decodes as JSON and is valid against the schema advertised with its channel."""
    import jsonschema

    for topic in topics:
        c = received[(topic,)]
        assert c["encoding"] == "json" and c["schemaEncoding"] == "jsonschema", c
        schema = json.loads(c["schema"])
        validator = jsonschema.validators.validator_for(schema)(schema)
        for _, payload in received[topic]:
            validator.validate(json.loads(payload))


@pytest.mark.slow
@needs_sdk
def test_simulate_live_streams_the_log_it_writes(tmp_path: Path) -> None:
    """`ntg simulate --live` advertises every channel of its log and sends every message of it (states, scene,
    plans, replans, log), the same bytes in the same order, each valid against the advertised schema."""
    log = tmp_path / "popup.mcap"
    res, received = run_live(
        [
            "simulate",
            str(POPUP),
            "-e",
            str(POPUP_EVENTS),
            "-o",
            str(log),
            "--json",
            "--speed",
            "100",
            "--linger",
            "0.2",
        ],
        tmp_path,
    )
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    summary = json.loads(res.stdout.splitlines()[-1])
    file = stored(log)
    topics = sorted(t for t in received if isinstance(t, str))
    assert sorted(t[0] for t in received if isinstance(t, tuple)) == sorted(file) == topics
    for topic in ("/robots/uav1/state", "/robots/uav2/state", "/tf", "/scene", "/plan", "/replan", "/log"):
        assert received[topic], topic
    assert len(received["/replan"]) == summary["replans"] + 1
    for topic in topics:
        assert received[topic] == file[topic], topic
    assert_valid(received, topics)
    assert received[("/scene",)]["schemaName"] == "foxglove.SceneUpdate"


@pytest.mark.slow
@needs_sdk
def test_solve_live_streams_every_iteration_then_the_plan(tmp_path: Path) -> None:
    """`ntg solve --live` sends one /solver/iterations message per SQP iteration (as many as the run reports) with
    a /scene of the iterate's paths each, then the written log (iterations left out: they went live)."""
    log = tmp_path / "popup.mcap"
    res, received = run_live(
        ["solve", str(POPUP), "-o", str(log), "--json", "--speed", "100", "--linger", "0.2"], tmp_path
    )
    assert res.returncode == 0, res.stderr
    record = json.loads(res.stdout.splitlines()[-1])
    iterations = [json.loads(p) for _, p in received["/solver/iterations"]]
    assert record["iterations"] >= 2
    assert len(iterations) == record["iterations"]
    assert [m["index"] for m in iterations] == list(range(record["iterations"]))
    scenes = [json.loads(p) for _, p in received["/scene"]]
    assert len(scenes) == record["iterations"] + 1  # one per iteration, then the log's
    robots = [r["name"] for r in record["robots"]]
    for scene in scenes:
        ids = {e["id"] for e in scene["entities"]}
        assert {f"path/{r}" for r in robots} <= ids
    first, last = (next(e for e in s["entities"] if e["id"] == f"path/{robots[0]}") for s in (scenes[0], scenes[-2]))
    assert first["lines"][0]["points"] != last["lines"][0]["points"]  # the paths moved as the SQP went
    file = stored(log)
    assert sorted(t[0] for t in received if isinstance(t, tuple)) == sorted(file)
    assert received["/scene"][-1] == file["/scene"][-1]
    for topic in file:
        if topic not in ("/scene", "/solver/iterations"):
            assert received[topic] == file[topic], topic
    assert_valid(received, sorted(t for t in received if isinstance(t, str)))


@pytest.mark.slow
@needs_sdk
@pytest.mark.parametrize("command", ["simulate", "solve"])
def test_port_in_use_exits_2_naming_it(command: str, tmp_path: Path) -> None:
    """A port another program listens on: exit 2, the port named and another suggested, no traceback."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "ntg_cli.main",
                command,
                str(POPUP),
                "-o",
                str(tmp_path / "x.mcap"),
                "--live",
                str(port),
            ],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert res.returncode == 2, res.stderr
    assert f"port {port} on 127.0.0.1 is in use" in res.stderr
    assert f"--live {port + 1}" in res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["simulate", str(POPUP), "--speed", "2"], "--speed is for the live view"),
        (["solve", str(POPUP), "--linger", "2"], "--linger is for the live view"),
        (["simulate", str(POPUP), "--live", "0", "--speed", "0"], "--speed must be a number > 0"),
        (["solve", str(POPUP), "--live", "0", "--linger", "-1"], "--linger must be a number >= 0"),
        (["solve", str(POPUP), str(POPUP), "--live", "0"], "--live streams one mission, but 2 were given"),
        (["solve", str(POPUP), "--live", "0", "--no-log"], "drop --no-log"),
        (["solve", str(POPUP), "--live", "0", "--jobs", "2"], "drop --jobs"),
    ],
)
def test_bad_live_options_exit_2(args: list[str], message: str) -> None:
    """Bad or misplaced live-view options: exit 2 and a message that says what to change."""
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    assert message in res.stderr


def test_live_alone_means_the_default_port() -> None:
    """`--live` with no port after it (at the end, before an option or a file) gets the default port."""
    d = str(DEFAULT_PORT)
    assert with_default_port(["solve", "m.toml", "--live"]) == ["solve", "m.toml", "--live", d]
    assert with_default_port(["solve", "--live", "m.toml"]) == ["solve", "--live", d, "m.toml"]
    assert with_default_port(["solve", "m.toml", "--live", "--speed", "3"]) == [
        "solve",
        "m.toml",
        "--live",
        d,
        "--speed",
        "3",
    ]
    assert with_default_port(["solve", "m.toml", "--live", "9000"]) == ["solve", "m.toml", "--live", "9000"]
    assert with_default_port(["solve", "m.toml", "--live=9000"]) == ["solve", "m.toml", "--live=9000"]
    assert with_default_port(["solve", "--", "--live"]) == ["solve", "--", "--live"]


@pytest.mark.slow
@needs_sdk
def test_ctrl_c_stops_cleanly_with_the_log_complete(tmp_path: Path) -> None:
    """Ctrl+C while the live view waits for a viewer: exit 130, no traceback, the log written and readable."""
    from ntgdsl.io.mcap_ import read_mcap

    log = tmp_path / "popup.mcap"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ntg_cli.main",
            "simulate",
            str(POPUP),
            "--period",
            "100",
            "-o",
            str(log),
            "--live",
            "0",
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        end = time.monotonic() + 60
        while not log.exists() and time.monotonic() < end and proc.poll() is None:
            time.sleep(0.05)
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    assert read_mcap(log).plan["status"] == "converged"
    assert not [p for p in os.listdir(tmp_path) if p != log.name]  # no temporary file left


@needs_sdk
def test_invalid_mission_with_live_is_reported_without_waiting(tmp_path: Path) -> None:
    """`ntg solve --live` of an invalid mission reports it and exits 2 at once (no viewer awaited)."""
    bad = tmp_path / "bad.toml"
    bad.write_text('[mission]\nname = "x"\n')
    res = runner.invoke(app, ["solve", str(bad), "-o", str(tmp_path / "bad.mcap"), "--live", "0"])
    assert res.exit_code == 2, res.output
    assert "at least one [[robots]] entry" in res.stderr
    assert "waiting for a viewer" not in res.stderr


@needs_sdk
def test_inconsistent_timing_with_live_is_reported_without_waiting(tmp_path: Path) -> None:
    """A mission that loads but whose timing cannot hold fails inside the solve, before its first SQP iteration:
    reported at once (exit 2), not after a viewer connected."""
    text = (REPO / "missions" / "lian_murray_2003.toml").read_text()
    bad = tmp_path / "loop.toml"
    bad.write_text(text + '\n[[relations]]\nfirst = "uav1.look_b"\nrelation = "before"\nsecond = "uav2.strike_b"\n')
    res = runner.invoke(app, ["solve", str(bad), "-o", str(tmp_path / "loop.mcap"), "--live", "0"])
    assert res.exit_code == 2, res.output
    assert "waiting for a viewer" not in res.stderr
    assert not (tmp_path / "loop.mcap").exists()


def test_play_log_keeps_the_log_s_pace_at_speed(tmp_path: Path) -> None:
    """play_log sends every message of a log in log-time order, the stored bytes, each when (its log time - the
    first one's) / speed has passed on the clock (a fake clock that the fake sleep advances: no real waiting)."""
    from ntgdsl import solve as solve_mission
    from ntgdsl.io.live import play_log
    from ntgdsl.io.mcap_ import write_mcap

    log = write_mcap(solve_mission(_paper()), tmp_path / "paper.mcap", rate=2.0)
    now = [100.0]
    sent: list[tuple[float, str, int, bytes]] = []

    class Server:  # what play_log needs of a LiveServer
        def add_channel(self, topic: str, schema: str, data: bytes | None = None) -> None:
            pass

        def send(self, topic: str, log_time: int, message: bytes) -> None:
            sent.append((now[0], topic, log_time, message))

    def sleep(dt: float) -> None:
        assert dt > 0
        now[0] += dt

    speed = 4.0
    n = play_log(Server(), log, speed, skip=["/log"], sleep=sleep, clock=lambda: now[0])
    file = [(t, p) for topic, msgs in stored(log).items() if topic != "/log" for t, p in msgs]
    assert n == len(sent) == len(file)
    assert sorted((t, p) for _, _, t, p in sent) == sorted(file)
    assert [t for _, _, t, _ in sent] == sorted(t for _, _, t, _ in sent)  # in log-time order
    t0, first = sent[0][0], sent[0][2]
    for at, _, log_time, _ in sent:
        assert at == pytest.approx(t0 + (log_time - first) / 1e9 / speed, abs=1e-9)
    assert sent[-1][0] - t0 == pytest.approx((sent[-1][2] - first) / 1e9 / speed) and sent[-1][0] - t0 > 1.0


def _paper():
    """The paper mission."""
    import ntgdsl

    return ntgdsl.load_mission(REPO / "missions" / "lian_murray_2003.toml")
