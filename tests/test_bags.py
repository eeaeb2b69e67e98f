"""Recorded bags of the paper's three rails (conftest.loaded_runs): the graph's equal the
reference's, nothing is lost, and two independent readers (rosbags, mcap + mcap-ros2-support)
agree with the metadata; and BagWriter's bytes are rosbags' own."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml
from bag_helpers import assert_same_run
from graph_helpers import assert_same_messages, graph_only
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from hhel_analysis import bag as bag_module
from hhel_analysis.analysis import analyse_bag
from hhel_analysis.bag import TYPESTORE, BagWriter
from hhel_analysis.bag_reader import bag_summary
from hhel_analysis.metrics import compute_metrics
from hhel_analysis.reference_bag import run_reference_bag
from hhel_msgs_py import contract
from hhel_msgs_py.cdr import CDR_MESSAGES
from hhel_spec.runner import stack_wiring


def assert_close(graph, reference, path="metrics", tolerance=1e-9):
    """Nested metrics equal: numbers to `tolerance` (relative and absolute), the rest exactly."""
    if isinstance(reference, dict):
        assert graph.keys() == reference.keys(), path
        for key in reference:
            assert_close(graph[key], reference[key], f"{path}.{key}", tolerance)
    elif isinstance(reference, list):
        assert len(graph) == len(reference), path
        for i, (a, b) in enumerate(zip(graph, reference)):
            assert_close(a, b, f"{path}[{i}]", tolerance)
    elif isinstance(reference, float) and isinstance(graph, float):
        assert math.isclose(graph, reference, rel_tol=tolerance, abs_tol=tolerance) or (
            math.isnan(graph) and math.isnan(reference)), f"{path}: {graph} != {reference}"
    else:
        assert graph == reference, path


@pytest.mark.parametrize("stack", ["smes-ablf", "dac"])
def test_metrics_from_the_graphs_bag_equal_the_reference(composed_runs, rails, rails_reference, stack):
    analysed = analyse_bag(composed_runs[stack] / "bag")
    reference = compute_metrics(rails_reference(stack).record, rails.gains["ablf"].kb)
    assert len(analysed.run.record.time) == rails.step_count
    metrics = {key: value for key, value in analysed.metrics.items() if key != "config"}
    assert_close(metrics, reference)
    assert analysed.metrics["config"]["outcome"] == "finished"


@pytest.mark.parametrize("stack", ["smes-ablf", "dac"])
def test_nothing_is_lost(composed_runs, rails, stack):
    summary = bag_summary(composed_runs[stack] / "bag")
    published = summary.published()
    recorded = {topic: entry.count for topic, entry in summary.topics.items()}
    wiring = stack_wiring(rails, stack)
    nodes = contract.graph_nodes(wiring, tuple(range(1, 9)), record=True)
    assert published == {topic: n for topic, n in recorded.items() if topic != contract.PUBLISHED}
    assert recorded[contract.PUBLISHED] == len(nodes) - 1  # every node but the recorder reports
    per_step = {edge.topic for edge in contract.topology(wiring, tuple(range(1, 9)), True)} - {contract.DIAGNOSTICS}
    assert contract.DEMAND not in recorded  # the paper's demand is +1 throughout: no part of the graph
    for topic in per_step:  # steps 0..N: the state at t_N and its commands are published too
        assert recorded[topic] == rails.step_count + 1, topic


def read_with_rosbags(bag: Path) -> tuple[Counter, dict]:
    """Messages per topic and the last deserialized message of each, read by rosbags."""
    counts, last = Counter(), {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for connection, _, raw in reader.messages():
            counts[connection.topic] += 1
            if connection.topic.startswith("/axle1/"):
                last[connection.topic] = reader.deserialize(raw, connection.msgtype)
    return counts, last


def read_with_mcap(bag: Path) -> tuple[Counter, dict, dict]:
    """Messages per topic, the last decoded message of each and the file's encodings, read by
    mcap with mcap-ros2-support's decoder (no rosbags code involved)."""
    counts, last = Counter(), {}
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        encodings = {
            "profile": reader.get_header().profile,
            "schemas": {s.encoding for s in summary.schemas.values()},
            "channels": {c.message_encoding for c in summary.channels.values()},
        }
        for _, channel, _, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic.startswith("/axle1/") or channel.topic == contract.TRUTH:
                last[channel.topic] = decoded
    return counts, last, encodings


def test_both_readers_agree_with_the_metadata(composed_runs):
    bag = composed_runs["smes-ablf"] / "bag"
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert metadata["version"] == 9 and metadata["storage_identifier"] == "mcap"
    assert metadata["relative_file_paths"] == ["bag.mcap"]
    expected = {t["topic_metadata"]["name"]: t["message_count"] for t in metadata["topics_with_message_count"]}
    assert sum(expected.values()) == metadata["message_count"]
    by_rosbags, last_rosbags = read_with_rosbags(bag)
    by_mcap, last_mcap, encodings = read_with_mcap(bag)
    assert dict(by_rosbags) == expected
    assert dict(by_mcap) == expected
    assert encodings == {"profile": "ros2", "schemas": {"ros2msg"}, "channels": {"cdr"}}
    assert last_rosbags["/axle1/mu_hat"].vector.x == last_mcap["/axle1/mu_hat"].vector.x
    assert list(last_rosbags["/axle1/torque_cmd"].effort) == list(last_mcap["/axle1/torque_cmd"].effort)
    assert [status.name for status in last_mcap[contract.TRUTH].status] == [f"axle{a}/truth" for a in range(1, 9)]
    assert last_mcap[contract.TRUTH].status[0].values[-1].key == "surface"


def test_the_graphs_bag_decodes_in_bulk_as_rosbags_reads_it(composed_runs):
    assert_same_run(composed_runs["smes-ablf"] / "bag")


def test_graph_and_reference_bags_hold_the_same_messages(composed_runs, rails, tmp_path):
    reference_bag = tmp_path / "reference"
    run_reference_bag(rails, "smes-ablf", "ntsmo", reference_bag)
    graph_summary, reference_summary = bag_summary(composed_runs["smes-ablf"] / "bag"), bag_summary(reference_bag)
    assert {t: s.type_name for t, s in graph_summary.topics.items() if t not in graph_only()} == {
        t: s.type_name for t, s in reference_summary.topics.items()}
    assert_same_messages(composed_runs["smes-ablf"] / "bag", reference_bag)


def test_a_bag_is_written_byte_for_byte_as_rosbags_writes_it(tmp_path, monkeypatch):
    """BagWriter frames message records and chunks itself (hhel_analysis.mcap_chunk): its .mcap
    file is the one rosbags' McapWriter.write and close_chunk make of the same messages, with
    chunks closed at the same sizes (a dozen chunks of three topics, messages of three sizes)."""
    truth = {key: (0.1, -2.5e-17, 1e300) for key in contract.TRUTH_FIELDS}
    messages = [(topic, contract.log_time(data), data) for k in range(3000) for topic, data in (
        (contract.CLOCK, CDR_MESSAGES.clock(k, 1000.0)),
        ("/axle2/motor_state", CDR_MESSAGES.motor_state(2, k, 1000.0, k / 7, -k / 3)),
        (contract.TRUTH, CDR_MESSAGES.truth(k, 1000.0, truth, ("dry", "wet", "snow" if k % 2 else "x"))))]

    def written(name: str) -> bytes:
        bag = BagWriter(tmp_path / name / "bag")  # the same name: the summary holds it
        for topic, log_time, data in messages:
            bag.add_topic(topic, contract.message_type(topic))
            bag.write(topic, log_time, data)
        assert bag.close()
        return (tmp_path / name / "bag" / "bag.mcap").read_bytes()

    ours = written("ours")
    monkeypatch.setattr(bag_module, "append_message", lambda storage, channel, log_time, data: storage.write(
        SimpleNamespace(id=channel), log_time, data))
    monkeypatch.setattr(bag_module, "close_chunk", lambda storage: storage.close_chunk())
    assert written("rosbags") == ours
    assert len(ours) > 12 * bag_module.CHUNK_SIZE
