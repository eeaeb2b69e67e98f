"""Nodes as ROS sees them: declared parameters with descriptions, the shipped params file, joins;
what a node declares and subscribes to is what its --help says (one table serves both)."""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Callable

import pytest
import rclpy
from graph_helpers import CONFIG
from rclpy.duration import Duration
from rclpy.experimental import EventsExecutor

from hhel_bringup import recorder as recorder_module
from hhel_bringup.isolation import isolated_environment, reserve_domain_id
from hhel_bringup.recorder import RecorderNode
from hhel_msgs_py import contract
from hhel_msgs_py.algorithm import AlgorithmNode
from hhel_msgs_py.cdr import CDR_MESSAGES
from hhel_msgs_py.echo import message_class
from hhel_msgs_py.node import STEP_QOS, StepInputs
from hhel_msgs_py.parameters import rows
from hhel_msgs_py.sander import SanderNode
from hhel_plant.node import PlantNode
from hhel_plant.train_node import TrainNode
from hhel_spec.params import render
from hhel_spec.scenario import load_scenario

ObserverNode = AlgorithmNode.for_role("observer", "ntsmo")


@pytest.fixture
def context(monkeypatch):
    reservation = reserve_domain_id()
    for key, value in isolated_environment(reservation.domain_id).items():
        monkeypatch.setenv(key, value)  # undone after the test: later runs start from a clean environment
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=reservation.domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)
    reservation.release()


NODE_SECTIONS = [
    (PlantNode, "/", (), ("locomotive", "sensors")),
    *((AlgorithmNode.for_role(role), "/axle3", ("-p", f"kind:={kind}"), ("locomotive", kind))
      for role, kind in (("observer", "ntsmo"), ("observer", "fdso"), ("seeker", "smes"), ("controller", "ablf"),
                         ("controller", "smc"), ("controller", "dac"))),
]


@pytest.mark.parametrize("cls,namespace,arguments,sections", NODE_SECTIONS,
                         ids=["plant"] + [c[3][1] for c in NODE_SECTIONS[1:]])
def test_every_constant_is_a_described_parameter(context, cls, namespace, arguments, sections):
    node = cls(["--ros-args", "-r", f"__ns:={namespace}", *arguments], context)
    try:
        paper = load_scenario("paper")
        for section in sections:
            values = paper.gains.get(section) or getattr(paper, section)
            for field in dataclasses.fields(values):
                name = f"{section}.{field.name}"
                assert node.get_parameter(name).value == getattr(values, field.name), name
                description = node.describe_parameters([name])[0].description
                assert description and description != field.name, name
        assert node.get_parameter("control_rate").value == paper.control_rate
    finally:
        node.destroy_node()


def test_parameter_overrides_reach_the_core_and_bad_ones_are_named(context):
    node = ObserverNode(["--ros-args", "-r", "__ns:=/axle2", "-p", "ntsmo.eta1:=0.004"], context)
    assert node.core.gains.eta1 == 0.004
    node.destroy_node()
    with pytest.raises(ValueError, match="ntsmo.*eta5"):
        ObserverNode(["--ros-args", "-r", "__ns:=/axle2", "-p", "ntsmo.eta5:=-1.0"], context)
    with pytest.raises(ValueError, match="namespace /axleN"):
        ObserverNode(["--ros-args", "-r", "__ns:=/loco"], context)


def test_a_sander_runs_in_its_locomotive_namespace_with_sanders(context):
    with pytest.raises(ValueError, match="the sander runs in namespace /locomotive, got '/axle1'"):
        SanderNode(["--ros-args", "-r", "__ns:=/axle1"], context)
    with pytest.raises(ValueError, match="scenario paper has no sanders"):
        SanderNode(["--ros-args", "-r", "__ns:=/locomotive", "-p", "scenario:=paper"], context)
    node = SanderNode(["--ros-args", "-r", "__ns:=/locomotive", "-p", "slip_triggered.hold_time:=0.5"], context)
    assert node.get_fully_qualified_name() == "/locomotive/sander" and node.core.core.hold_periods == 500
    node.destroy_node()


def test_shipped_params_file_is_the_paper_scenario():
    assert (CONFIG / "paper.params.yaml").read_text() == render(load_scenario("paper"))


def test_step_inputs_join_by_step_in_order():
    fired = []
    join = StepInputs(("a", "b"), lambda step, messages: fired.append((step, messages)))
    join.add("a", 0, "a0")
    join.add("a", 1, "a1")
    assert fired == []
    join.add("b", 0, "b0")
    join.add("b", 1, "b1")
    assert fired == [(0, {"a": "a0", "b": "b0"}), (1, {"a": "a1", "b": "b1"})]



def test_in_real_time_a_node_behind_takes_the_newest_step_and_keeps_its_core(context):
    lockstep = ObserverNode(["--ros-args", "-r", "__ns:=/axle2"], context)
    realtime = ObserverNode(["--ros-args", "-r", "__ns:=/axle3", "-p", "realtime:=true"], context)
    try:
        assert lockstep.step_reader_qos().depth == contract.STEP_QOS_DEPTH
        assert realtime.step_reader_qos().depth == contract.REALTIME_READER_DEPTH == 1
        for node in (lockstep, realtime):
            node.follow_step(0)
            node.follow_step(1)
        cores = (lockstep.core, realtime.core)
        for node in (lockstep, realtime):
            node.follow_step(5)  # steps 2..4 skipped
        assert lockstep.core is not cores[0]  # lock-step: a gap is a restart (the axle was in fail-safe)
        assert realtime.core is cores[1]  # real time: the node fell behind and took the newest step
    finally:
        lockstep.destroy_node()
        realtime.destroy_node()


ROS_OWN = {"/rosout", "/parameter_events", "use_sim_time", "start_type_description_service"}
"""What rclpy gives every node (its log and parameter events, two parameters of its own)."""
HELPED_NODES = [
    (PlantNode, "/", ()),
    (PlantNode, "/loco2", ("-p", "scenario:=consist")),
    (TrainNode, "/", ()),
    (RecorderNode, "/", ("-p", "record:=true")),
    *((AlgorithmNode.for_role(role), "/axle3", ("-p", f"kind:={kind}"))
      for role, kind in (("observer", "ntsmo"), ("observer", "fdso"), ("seeker", "smes"), ("controller", "ablf"),
                         ("controller", "smc"), ("controller", "dac"))),
    (AlgorithmNode.for_role("observer"), "/loco1/axle2", ("-p", "kind:=ntsmo", "-p", "scenario:=consist")),
    (PlantNode, "/", ("-p", "scenario:=leaf_patch_sand")),
    (SanderNode, "/locomotive", ()),
    (PlantNode, "/", ("-p", "scenario:=braking")),
    (AlgorithmNode.for_role("seeker"), "/axle3", ("-p", "kind:=smes", "-p", "scenario:=braking")),
    (AlgorithmNode.for_role("controller"), "/axle3", ("-p", "kind:=dac", "-p", "stack:=dac", "-p",
                                                       "scenario:=braking")),
]


@pytest.mark.parametrize("cls,namespace,arguments", HELPED_NODES,
                         ids=["plant", "consist-plant", "train", "recorder", "ntsmo", "fdso", "smes", "ablf", "smc",
                              "dac", "consist-ntsmo", "sanded-plant", "sander", "braking-plant", "braking-smes",
                              "braking-dac"])
def test_the_help_tables_are_what_the_node_declares_and_uses(context, tmp_path, cls, namespace, arguments):
    bag = ("-p", f"bag:={tmp_path / 'bag'}") if cls is RecorderNode else ()
    node = cls(["--ros-args", "-r", f"__ns:={namespace}", *arguments, *bag], context)
    try:
        values = node.parameter_values
        table = rows(cls.leading_parameters(), None) + rows(cls.parameters(node.base_scenario, values),
                                                            node.base_scenario)
        declared = [name for name in node.list_parameters([], 0).names if name not in ROS_OWN]
        assert sorted(declared) == sorted(name for name, _, _ in table)
        given = {argument.partition(":=")[0] for argument in arguments + bag if ":=" in argument}
        for name, default, description in table:
            assert node.describe_parameters([name])[0].description == description, name
            if name not in given:
                assert node.get_parameter(name).value == default, name
        reads, writes = cls.topics(namespace, values, node.base_scenario)
        assert ({s.topic_name for s in node.subscriptions} | node.subscribed_topics()) - ROS_OWN == set(reads)
        assert {p.topic_name for p in node.publishers} - ROS_OWN == set(writes)
    finally:
        node.destroy_node()


@pytest.mark.parametrize("scenario,carried", [("paper", False), ("braking", True)])
def test_the_demand_is_published_and_read_only_with_a_demand_schedule(context, scenario, carried):
    """Without a schedule d = +1 throughout: no /locomotive/demand, no subscription, d held by the wiring."""
    arguments = ["--ros-args", "-p", f"scenario:={scenario}"]
    plant = PlantNode(arguments, context)
    seeker = AlgorithmNode.for_role("seeker")([*arguments, "-r", "__ns:=/axle3"], context)
    try:
        assert (contract.DEMAND in {p.topic_name for p in plant.publishers}) == carried
        assert (contract.DEMAND in seeker.subscribed_topics()) == carried
        assert seeker.node.constants == ({} if carried else {"demand": 1.0})
    finally:
        seeker.destroy_node()
        plant.destroy_node()


def spin_until(executor, done: Callable[[], bool], seconds: float) -> None:
    """Spin `executor` until `done()` or `seconds` of wall time have passed."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not done():
        executor.spin_once(timeout_sec=0.05)


@contextlib.contextmanager
def recorder_with_a_clock(context, tmp_path):
    """A recorder (its bag in tmp_path) on its own executor, and a /clock publisher of another
    context matched with it: (recorder, publisher, executor)."""
    recorder = RecorderNode(["--ros-args", "-p", f"bag:={tmp_path / 'bag'}"], context)
    publishing = rclpy.Context()
    rclpy.init(context=publishing, domain_id=context.get_domain_id())
    plant = rclpy.create_node("plant", context=publishing)
    clock = plant.create_publisher(message_class(contract.message_type(contract.CLOCK)), contract.CLOCK, STEP_QOS)
    executor = EventsExecutor(context=context)
    executor.add_node(recorder)
    try:
        spin_until(executor, lambda: recorder.matched_publishers(contract.CLOCK) > 0
                   and clock.get_subscription_count() > 0, 30.0)
        yield recorder, clock, executor
    finally:
        recorder.close_bag()
        executor.shutdown()
        recorder.destroy_node()
        plant.destroy_node()
        rclpy.try_shutdown(context=publishing)


def test_a_recorder_far_behind_the_graph_loses_no_step(context, tmp_path):
    """The recorder is no part of the lock-step: its executor can fall behind by more steps than
    STEP_QOS_DEPTH (a starved process) and still writes every message it was sent."""
    with recorder_with_a_clock(context, tmp_path) as (recorder, clock, executor):
        rate, steps = 1000.0, contract.STEP_QOS_DEPTH + 500
        for step in range(steps):  # the recorder's executor takes none meanwhile
            clock.publish(CDR_MESSAGES.clock(step, rate))
        assert clock.wait_for_all_acked(Duration(seconds=10.0))
        spin_until(executor, lambda: recorder.bag.count(contract.CLOCK) >= steps, 30.0)
        assert recorder.bag.count(contract.CLOCK) == steps


def test_the_recorder_registers_a_per_step_topic_when_it_subscribes(context, tmp_path):
    """As rosbag2 does, before the topic's first message: registering builds its message
    definition (about 1 ms), which for every per-step topic at step 0 held a real-time run's
    first periods up."""
    with recorder_with_a_clock(context, tmp_path) as (recorder, _, _):
        assert contract.CLOCK in recorder.bag.connections and recorder.bag.count(contract.CLOCK) == 0


def test_the_recorder_lists_the_topics_while_the_graph_changes_and_then_every_listing_period(context, tmp_path,
                                                                                              monkeypatch):
    """Listing the graph's topics holds the executor ~1 ms: at a look more than SETTLE_TIME after
    the graph's nodes last changed the recorder lists them only every TOPIC_LISTING_PERIOD; a
    topic that a node already in the graph opens then is still found and recorded."""
    settle, period = recorder_module.SETTLE_TIME, recorder_module.TOPIC_LISTING_PERIOD
    with recorder_with_a_clock(context, tmp_path) as (recorder, _, executor):
        settled = []  # (last listing, listed now) at each look SETTLE_TIME or more after the nodes changed
        due = recorder.topics_due

        def watched() -> bool:
            listed = due()
            if time.monotonic() - recorder.nodes_changed >= settle:
                settled.append((recorder.topics_listed, listed))
            return listed
        monkeypatch.setattr(recorder, "topics_due", watched)
        spin_until(executor, lambda: len(settled) >= 3 * period / recorder_module.DISCOVERY_PERIOD, 60.0)
        listings = [at for at, listed in settled if listed]
        assert len(listings) < len(settled), "the recorder listed the topics at every look"
        assert all(later - earlier >= period for earlier, later in zip(listings, listings[1:])), listings
        note = recorder.create_publisher(message_class("std_msgs/msg/String"), "/operator/note", 10)
        spin_until(executor, lambda: "/operator/note" in recorder.subscribed and note.get_subscription_count() > 0,
                   30.0)
        assert note.get_subscription_count() > 0, "a node's new topic was never subscribed"
        note.publish(message_class("std_msgs/msg/String")(data="wet rail ahead"))
        spin_until(executor, lambda: recorder.bag.count("/operator/note") == 1, 10.0)
        assert recorder.bag.count("/operator/note") == 1


def test_the_plant_publishes_a_steps_truth_and_report_after_its_inputs_once_the_step_is_answered(context,
                                                                                                  monkeypatch):
    """No axle's node reads /locomotive/truth or /diagnostics: step k's go out when its commands
    are in (advance, or the last command in real time), each once, not ahead of the answers."""
    plant = PlantNode(["--ros-args"], context)
    try:
        published = []
        monkeypatch.setattr(plant, "publish", lambda publisher, data: published.append(
            (publisher.topic_name, contract.step_of_cdr(data, plant.rate))))
        plant.publish_step()
        inputs = [topic for topic, _ in published]
        assert contract.TRUTH not in inputs and contract.DIAGNOSTICS not in inputs
        assert inputs[0] == contract.CLOCK and contract.axle_topic(8, contract.MOTOR_STATE) in inputs
        published.clear()
        plant.advance()  # the step's commands are in (none here: the held torque)
        records = [(contract.TRUTH, 0), (contract.DIAGNOSTICS, 0)]  # the report of step 0 is periodic
        assert published == records + [(topic, 1) for topic in inputs]
        published.clear()
        plant.publish_records()
        plant.publish_records()
        assert published == [(contract.TRUTH, 1)]  # step 1's, once; no report due
    finally:
        plant.destroy_node()
