"""Foxglove: the shipped layout plots only what the contract carries, and the live view
(`--foxglove`) serves a running graph to a WebSocket client, message for message the bag's,
without changing the run (still the reference, bit for bit).

The client (hhel_bringup.foxglove_client) is written from the protocol's specification with
`websockets`, not with foxglove-sdk: advertise, subscribe, binary message frames."""

from __future__ import annotations

import json
import re
import socket
from pathlib import Path

import numpy as np
from graph_helpers import shortened_paper, start_run
from rosbags.highlevel import AnyReader

from hhel_analysis.bag import TYPESTORE
from hhel_analysis.bag_reader import read_run
from hhel_bringup.foxglove_client import FoxgloveClient, free_port
from hhel_msgs_py import cdr, contract
from hhel_msgs_py.contract import TRUTH_FIELDS
from hhel_spec.runner import run_reference
from hhel_spec.scenario import load_scenario

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "hhel.json"
SCRIPT_OUTPUT = re.compile(r'export const output = "([^"]+)";')
SCRIPT_INPUTS = re.compile(r"export const inputs = \[([^\]]*)\];")


def field_exists(type_name: str, field_path: str) -> bool:
    """Whether `field_path` ('vector.x', 'effort[0]') names a field of `type_name` (an element of a
    sequence or array by [N]), by the Jazzy definitions rosbags ships."""
    for part in field_path.split("."):
        name, indexed = re.fullmatch(r"(\w+)(\[\d+\])?", part).groups()
        fields = dict(TYPESTORE.fielddefs[type_name][1])
        if name not in fields:
            return False
        node, spec = fields[name]
        if indexed:
            if node not in (3, 4):  # ARRAY, SEQUENCE
                return False
            node, spec = spec[0]
        if node == 2:  # NAME: a message type
            type_name = spec
        elif part != field_path.split(".")[-1]:
            return False
    return True


def test_every_plotted_path_is_a_contract_topic_and_field():
    """Each Plot path of docs/foxglove/hhel.json names a contract topic and a field of its type, or
    the output of one of the layout's scripts, which turn an axle's status of /locomotive/truth into numbers."""
    layout = json.loads(LAYOUT.read_text())
    scripts = {}
    for script in layout["userNodes"].values():
        source = script["sourceCode"]
        inputs = json.loads("[" + SCRIPT_INPUTS.search(source).group(1) + "]")
        assert all(contract.message_type(topic) == "diagnostic_msgs/msg/DiagnosticArray"
                   and topic == contract.TRUTH for topic in inputs)
        scripts[SCRIPT_OUTPUT.search(source).group(1)] = inputs
    plots = [config for key, config in layout["configById"].items() if key.startswith("Plot!")]
    assert len(plots) == 24  # three per axle
    for config in plots:
        for entry in config["paths"]:
            topic, _, field = entry["value"].partition(".")
            if topic in scripts:
                assert field in TRUTH_FIELDS, entry["value"]
            else:
                assert field_exists(contract.message_type(topic), field), entry["value"]
    tabs = layout["configById"][layout["layout"]]["tabs"]
    assert [tab["title"] for tab in tabs] == [f"Axle {n}" for n in range(1, 9)]


def test_a_client_receives_the_bags_messages_live(tmp_path):
    """A run with --foxglove: a client subscribes to /axle1/mu_hat and /clock while the run goes
    on; every message it gets is the bag's message of the same stamp, byte for byte, logged at
    that stamp; the run is still the reference's, bit for bit."""
    # 4 s, not 2: the bridge (nice +10) starts, discovers the graph and listens when the run's
    # processes leave it the CPU, and nothing waits for it; 2 s (about 4 s of wall time) was at
    # times over before a client got its 100 messages
    scenario = shortened_paper(tmp_path / "short.yaml", 4.0)
    port = free_port()
    process = start_run(tmp_path / "run", "--scenario", str(scenario), "--no-analysis", "--foxglove", str(port))
    client = FoxgloveClient(f"ws://127.0.0.1:{port}", timeout=60)
    client.subscribe(["/axle1/mu_hat", contract.CLOCK], timeout=60)
    received: dict[str, list[tuple[int, bytes]]] = {}
    for topic, log_time, payload in client.messages():
        received.setdefault(topic, []).append((log_time, payload))
    client.close()
    assert process.wait(timeout=300) == 0, process.stderr.read() if process.stderr else ""
    bridge_log = (tmp_path / "run" / "logs" / "foxglove_bridge.log").read_text()
    assert "FATAL" not in bridge_log and "Error occurred" not in bridge_log, bridge_log  # stopped cleanly
    assert client.errors == []  # no subscription refused
    assert client.channels["/axle1/mu_hat"]["encoding"] == "cdr"
    assert client.channels["/axle1/mu_hat"]["schemaEncoding"] == "ros2msg"
    assert client.channels["/axle1/mu_hat"]["schema"] == TYPESTORE.generate_msgdef(
        "geometry_msgs/msg/Vector3Stamped", ros_version=2)[0]
    bag = tmp_path / "run" / "bag"
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        recorded = {topic: {} for topic in received}
        for connection, log_time, data in reader.messages([c for c in reader.connections if c.topic in received]):
            recorded[connection.topic][log_time] = bytes(data)
    for topic in ("/axle1/mu_hat", contract.CLOCK):
        assert len(received.get(topic, ())) > 100, topic  # it joined a running graph: most of the run
        for log_time, payload in received[topic]:
            assert contract.log_time(payload) == log_time and payload == recorded[topic][log_time], topic
    estimates = [cdr.read_vector(payload) for _, payload in received["/axle1/mu_hat"]]
    assert estimates == [cdr.read_vector(recorded["/axle1/mu_hat"][t]) for t, _ in received["/axle1/mu_hat"]]
    assert any(adhesion > 0.1 for adhesion, _ in estimates)  # mu_hat, T_L hat of a run under way
    run = read_run(bag)
    assert client.server_time == received[contract.CLOCK][-1][0]
    reference = run_reference(load_scenario(str(scenario)), "smes-ablf", "ntsmo").record
    for name, array in reference.numeric_arrays().items():
        np.testing.assert_array_equal(getattr(run.record, name), array, err_msg=f"{name} differs from the reference")


def test_a_taken_port_is_refused_before_anything_runs(tmp_path):
    """--foxglove on a port another server holds: one line naming it, exit code 2; --foxglove
    with the reference runner (no graph to show): the same."""
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        taken = start_run(tmp_path / "taken", "--foxglove", str(port))
        assert taken.wait(timeout=120) == 2
        assert taken.stderr.read().strip() == f"error: --foxglove {port}: 127.0.0.1:{port} is in use"
    reference = start_run(tmp_path / "reference", "--mode", "reference", "--foxglove")
    assert reference.wait(timeout=120) == 2
    assert reference.stderr.read().strip() == "error: --foxglove needs a graph mode (composed, processes or containers)"
