"""A minimal client of the Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1,
written from the protocol's specification, not with the SDK), and the bridge's cost measured
with it.

The server sends `serverInfo` and `advertise` (JSON text frames: each channel's id, topic,
encoding, schemaName, schema, schemaEncoding) and `status` (level, message: a refused
subscription is an error status); the client answers `subscribe` with its own
subscription ids; then each message comes as a binary frame: opcode 1, subscription id
(uint32), log time (uint64, ns), payload (here the CDR bytes); opcode 2 is the server's time
(uint64, ns).
"""

from __future__ import annotations

import json
import resource
import socket
import statistics
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

SUBPROTOCOL = "foxglove.sdk.v1"
"""What foxglove-sdk 0.30 serves (the protocol once named foxglove.websocket.v1, the same frames)."""
MESSAGE_DATA, TIME = 1, 2
"""Binary opcodes from the server."""
STATUS_ERROR = 2
"""Level of an error in a `status` message (0 info, 1 warning)."""


def free_port() -> int:
    """A TCP port of 127.0.0.1 free right now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class FoxgloveClient:
    """One connection to a Foxglove WebSocket server."""

    def __init__(self, url: str, timeout: float = 30.0) -> None:
        """Connect to `url` (ws://host:port), retrying until the server is up or `timeout` [s] passed."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.socket: ClientConnection = connect(url, subprotocols=[SUBPROTOCOL], max_size=None,
                                                                legacy=True)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        self.channels: dict[str, dict] = {}
        """Topic -> its advertised channel."""
        self.topics_by_subscription: dict[int, str] = {}
        self.server_time = 0
        self.errors: list[str] = []
        """The server's error statuses, as they came (a refused subscription: "Unknown channel ID: 41")."""

    def subscribe(self, topics: list[str], timeout: float = 30.0) -> None:
        """Subscribe to each topic's channel once it is advertised (TimeoutError after `timeout` [s])."""
        deadline = time.monotonic() + timeout
        while not all(topic in self.channels for topic in topics):
            if time.monotonic() > deadline:
                raise TimeoutError(f"not advertised within {timeout} s: {sorted(set(topics) - set(self.channels))}")
            self.handle(self.socket.recv(timeout=max(0.01, deadline - time.monotonic())))
        subscriptions = []
        for topic in topics:
            subscription = len(self.topics_by_subscription) + 1
            self.topics_by_subscription[subscription] = topic
            subscriptions.append({"id": subscription, "channelId": self.channels[topic]["id"]})
        self.socket.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def handle(self, frame: str | bytes) -> tuple[str, int, bytes] | None:
        """Take one frame: note advertised channels and the server's time; return a message as
        (topic, log time [ns], payload)."""
        if isinstance(frame, str):
            operation = json.loads(frame)
            if operation["op"] == "advertise":
                self.channels.update({channel["topic"]: channel for channel in operation["channels"]})
            elif operation["op"] == "status" and operation["level"] == STATUS_ERROR:
                self.errors.append(operation["message"])
            return None
        if frame[0] == TIME:
            self.server_time = struct.unpack_from("<Q", frame, 1)[0]
        elif frame[0] == MESSAGE_DATA:
            subscription, log_time = struct.unpack_from("<IQ", frame, 1)
            return self.topics_by_subscription[subscription], log_time, frame[13:]
        return None

    def messages(self, idle_timeout: float = 30.0) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time [ns], payload) of each message, until the server closes or is silent
        for `idle_timeout` [s]."""
        try:
            while True:
                message = self.handle(self.socket.recv(timeout=idle_timeout))
                if message is not None:
                    yield message
        except (ConnectionClosed, TimeoutError):
            return

    def close(self) -> None:
        """Leave."""
        self.socket.close()


LIVE_VIEWS = {
    "one axle's plots": ["/locomotive/truth"] + [f"/axle1/{topic}" for topic in ("mu_hat", "creep_ref", "motor_state",
                                                                                 "torque_cmd")],
    "every axle's plots": ["/locomotive/truth"] + [f"/axle{axle}/{topic}" for axle in range(1, 9)
                                                   for topic in ("mu_hat", "creep_ref", "motor_state", "torque_cmd")],
}
"""What a client subscribes to: one tab of docs/foxglove/hhel.json open, or all eight (with /clock)."""


def measure_live_view(scenario: Path, out: Path, topics: list[str] | None) -> dict:
    """One composed run without recorder, with `--foxglove` and a client subscribed to `topics` from
    the start (None: no live view): wall time per step (mean, p50, p99 [ms]), CPU seconds of every
    process of the run, messages the client received."""
    port = free_port()
    live = [] if topics is None else ["--foxglove", str(port)]
    command = [sys.executable, "-m", "hhel_bringup", "--scenario", str(scenario), "--out", str(out),
               "--no-analysis", "--no-record", "--force", *live]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    received = 0
    if topics is not None:
        client = FoxgloveClient(f"ws://127.0.0.1:{port}")
        client.subscribe(topics)
        received = sum(1 for _ in client.messages(idle_timeout=10.0))
        client.close()
    if process.wait() != 0:
        raise RuntimeError(f"run failed ({process.returncode}): {process.stderr.read()[-2000:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    steps = json.loads((out / "run.json").read_text())["step_seconds"]
    return {"step_mean_ms": steps["mean"] * 1e3, "step_p50_ms": steps["p50"] * 1e3, "step_p99_ms": steps["p99"] * 1e3,
            "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "messages_received": received}


def foxglove_overhead(scenario: Path, work: Path, repeats: int = 3) -> dict[str, dict]:
    """The composed graph's lock-step without a live view and with each of LIVE_VIEWS, run in turn
    `repeats` times (every other time in the reverse order): each configuration's runs, and the
    median step mean's increase over the run without (`overhead`, 0.05 = 5 % slower) and the same
    for the CPU seconds (`cpu_overhead`). Prints nothing; for hhel_bringup.bench."""
    views = {"without": None, **{f"with {name}": [*topics, "/clock"] for name, topics in LIVE_VIEWS.items()}}
    runs: dict[str, list[dict]] = {name: [] for name in views}
    for repeat in range(repeats):
        order = list(views.items()) if repeat % 2 == 0 else list(views.items())[::-1]  # no run always first
        for index, (name, topics) in enumerate(order):
            runs[name].append(measure_live_view(scenario, work / f"{repeat}-{index}", topics))
    step = {name: statistics.median(run["step_mean_ms"] for run in found) for name, found in runs.items()}
    cpu = {name: statistics.median(run["cpu_s"] for run in found) for name, found in runs.items()}
    return {name: {"runs": found, "step_mean_ms": step[name], "cpu_s": cpu[name],
                   "overhead": step[name] / step["without"] - 1.0, "cpu_overhead": cpu[name] / cpu["without"] - 1.0}
            for name, found in runs.items()}
