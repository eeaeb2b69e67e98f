"""The one rclpy helper every hhel node is built on: parameters, QoS, stamps, lock-step, the report.

A node subclasses HhelNode and only converts: messages -> core `step` -> messages.
- Parameters: a node class lists them as data (`leading_parameters`, then `parameters`,
  hhel_msgs_py.parameters), which the node declares and its --help prints. `scenario` (built-in
  name or YAML path) gives the defaults; every field of the algorithm's gains dataclass is
  declared as `section.field` with its docstring as description, so `--ros-args -p
  ntsmo.eta1:=0.003` or `--params-file` override the scenario file.
- QoS: per-step topics are reliable, volatile, keep last STEP_QOS_DEPTH; /hhel/* are latched.
  In real time (parameter `realtime`, plant and algorithm nodes) a node's readers of the per-step
  topics keep the newest message only (REALTIME_STEP_QOS): behind, it skips to the newest step.
- Consist: a node in namespace /locoN (a plant) or /locoN/axleM belongs to locomotive N; the
  absolute topics of a locomotive it names as a single locomotive would (/locomotive/velocity,
  /axleM/motor_state, /diagnostics) resolve under /locoN (contract.in_locomotive).
- Messages: published and received as serialized CDR (hhel_msgs_py.cdr), never as Python
  message objects; `self.messages` builds them, the cdr.read_* functions read them.
- Lock-step: `inputs(...)` joins messages of several topics by the step of their stamps and
  calls back once per step with all of them, in step order.
- Readiness is read from the ROS graph (hhel_msgs_py.graph), not announced: the plant takes
  step 0 once every node of the stack is there and its own publishers have matched every
  subscriber; an algorithm node publishes its first output once its publisher has matched its
  readers (hhel_msgs_py.algorithm). Any ROS node can so take the place of one of ours.
- Restart: an algorithm node builds its core with `use_core(factory)`; when the steps it
  processes jump (its inputs stopped while its axle was in fail-safe, see hhel_plant.node)
  or, for the commanding chain (`cold_start`), while /diagnostics reports its axle in
  fail-safe, `follow_step` builds a fresh core, so the algorithm restarts from its initial
  state, as a traction control unit cold-starts when the converter hands control back.
- Counting: every publication is counted per topic; at shutdown the node publishes the counts
  on /hhel/published (latched) and waits until the recorder acknowledged them, so a bag can be
  checked for loss against what was really published.
- Shutdown: the end of the run (/hhel/status finished or error), SIGINT or SIGTERM end the spin
  loop (not the ROS context), so the report still goes out.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.expand_topic_name import expand_topic_name
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from std_msgs.msg import String

from hhel_msgs_py import contract
from hhel_msgs_py.cdr import CDR_MESSAGES, read_status_message
from hhel_msgs_py.echo import message_class
from hhel_msgs_py.graph import GraphView, Unready, fqn
from hhel_msgs_py.middleware import lease_duration, use_profile
from hhel_msgs_py.parameters import Entry, Parameter, declare, with_values
from hhel_msgs_py.usage import print_help, wants_help
from hhel_spec.registry import Wiring, registry
from hhel_spec.sander import with_sanders
from hhel_spec.scenario import Scenario, load_scenario

STEP_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=contract.STEP_QOS_DEPTH,
)
REALTIME_STEP_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=contract.REALTIME_READER_DEPTH,
)
LATCHED_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    depth=contract.LATCHED_QOS_DEPTH,
)


FAIL_SAFE_TEXT = contract.FAIL_SAFE.encode()
"""The start of a fail-safe axle's /diagnostics message, as its bytes in a serialized array."""
SUBSCRIBE_CHECK_PERIOD = 0.02
"""[s of wall-clock time] between two looks for the publishers of the topics not subscribed yet."""
REPORT_ACK_TIMEOUT = 5.0
"""Wall-clock wait [s] for the recorder to acknowledge a node's messages, then its /hhel/published
report (2 s lost the last messages of a run beside two other loaded test runs: the recorder,
starved, acknowledged later; the wait costs its whole length only when the recorder is dead)."""
WAITING_LOG_PERIOD = 2.0
"""[s of wall-clock time] a node waiting for the graph says what it waits for at most once per
this, when it changed, and only once it has waited this long (a graph that gets ready at once,
as the orchestrator starts one, says nothing)."""


def parse_kinds(text: str) -> dict[str, str]:
    """role -> kind from 'role=kind,role=kind' (parameter `kinds`); ValueError naming a bad entry."""
    kinds = {}
    for entry in filter(None, (part.strip() for part in text.split(","))):
        role, _, kind = entry.partition("=")
        if not role or not kind:
            raise ValueError(f"parameter kinds: {entry!r} is not role=kind")
        kinds[role.strip()] = kind.strip()
    return kinds


def kinds_text(kinds: dict[str, str]) -> str:
    """The parameter `kinds` of role -> kind."""
    return ",".join(f"{role}={kind}" for role, kind in kinds.items())


class StepInputs:
    """Joins one message per input topic for each control step, then calls back in step order;
    steps older than a completed one are dropped (inputs arrive in step order on each topic)."""

    def __init__(self, names: tuple[str, ...], callback: Callable[[int, dict], None]) -> None:
        self.names = names
        self.callback = callback
        self.pending: dict[int, dict] = {}

    def add(self, name: str, step: int, message) -> None:
        """Store `message` of input `name` for `step`; fires when the step is complete."""
        slot = self.pending.setdefault(step, {})
        slot[name] = message
        if len(slot) == len(self.names):
            del self.pending[step]
            for stale in [s for s in self.pending if s < step]:
                del self.pending[stale]  # an input of it was lost with a dead publisher (or skipped, in real time)
            self.callback(step, slot)


class HhelNode(Node):
    """Base of every hhel node."""

    node_name = ""
    """The node's name (plant, recorder, a role, ...)."""
    namespaces = "/"
    """Where the node runs, for its --help."""
    example_namespace = "/"
    """The namespace of its --help's topics and examples."""
    example_arguments: tuple[str, ...] = ()
    """--ros-args of its --help's example of the node alone."""
    per_locomotive = False
    """In a consist, each locomotive has its own node of this class (in /locoN)."""
    holds_first_output = False
    """The node holds its first per-step output until the graph shows its readers ready
    (GraphView.unready), and so follows /hhel/faults meanwhile (on_fault_report)."""

    def __init__(self, cli_args: list[str] | None = None, context=None) -> None:
        super().__init__(self.node_name, cli_args=cli_args, context=context)
        self._published_publisher = self.create_publisher(String, contract.PUBLISHED, LATCHED_QOS)
        """Its loss report at shutdown. Made first, before the scenario is loaded and the
        parameters declared (hundreds of milliseconds on a loaded machine): from the moment the
        graph shows this node by name it shows it as hhel's, whose readers the plant waits for,
        not as someone else's node that reads nothing (hhel_msgs_py.graph)."""
        leading = declare(self.leading_parameters(), None, self.declare_value)
        self.stack, self.record = leading["stack"], leading["record"]
        self.base_scenario = load_scenario(leading["scenario"])
        leading = self.leading_in(leading, self.base_scenario)
        table = self.parameters(self.base_scenario, leading)
        self.parameter_values = leading | declare(table, self.base_scenario, self.declare_value)
        """Every declared parameter's value by name (a section's as its dataclass)."""
        self.wiring = self.graph_wiring(self.parameter_values, self.base_scenario)
        """The graph's stack as this node runs in it (an algorithm node: with its own kind)."""
        self.scenario = with_values(self.base_scenario, table, self.parameter_values)
        """The scenario with the parameters that override it."""
        self.realtime = bool(self.parameter_values.get("realtime", False))
        """The plant steps on the wall clock: per-step readers keep the newest message only, and
        skipped steps do not restart the core."""
        self.locomotive_count = self.base_scenario.locomotive_count
        self.locomotive = contract.split_locomotive(self.get_namespace())[0]
        """N of namespace /locoN or /locoN/axleM (None outside a locomotive of a consist)."""
        if self.locomotive is not None and not self.locomotive <= self.locomotive_count:
            raise ValueError(f"namespace {self.get_namespace()}: scenario {self.base_scenario.name} has "
                             f"{self.locomotive_count} locomotive(s); /locoN needs a consist of at least N")
        self._published: Counter = Counter()
        """Messages published, per publisher (Publisher.topic_name is too slow for every message)."""
        self._step_publishers: dict[str, object] = {}
        self._step_subscriptions: dict[str, object] = {}
        self._unsubscribed: dict[str, Callable[[bytes], None]] = {}
        """Per-step topics whose subscription waits for the graph to show their publisher."""
        self._subscribe_timer = None
        self.messages = CDR_MESSAGES
        self.graph = GraphView(self)
        self.core = None
        self._core_factory: Callable[[], object] | None = None
        self._last_step: int | None = None
        self.fail_safe = False
        """The plant reports this node's axle in fail-safe (cold_start nodes only)."""
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        """This node's wall clock: readiness and watchdog timers must not follow sim time (one
        clock per node, so that no clock carries the timers of a whole composed graph)."""
        self.done = Future()
        """Completed (with the exit code) when the node has finished its work: for most, when the
        plant reports on /hhel/status that the run ended (a node started by hand ends with it)."""
        self.run_status: dict = {"state": "waiting", "step": 0, "message": ""}
        """The plant's latest /hhel/status (state, step, message, faults)."""
        self.status_heard = False
        """run_status is the plant's, not the default."""
        self.create_subscription(String, contract.STATUS, self._on_status, LATCHED_QOS)
        if self.holds_first_output:
            self.create_subscription(String, contract.FAULTS, self.on_fault_report, LATCHED_QOS)
        self.waiting_said: tuple[float, str] | None = None
        """When log_waiting last logged and what (None before its first call)."""

    def _on_status(self, message: String) -> None:
        """Keep the plant's latest /hhel/status; once the run ended (finished or error), this
        node's work is done."""
        self.run_status = yaml.safe_load(message.data)
        self.status_heard = True
        if not self.done.done() and self.run_status.get("state") in ("finished", "error"):
            self.done.set_result(0)

    def output_held(self) -> bool:
        """The node holds its first per-step output for the run's step 0 (holds_first_output
        nodes): a reader that dies now may leave subscriptions standing for its respawned instance."""
        return False

    def on_fault_report(self, message: String) -> None:
        """/hhel/faults (holds_first_output nodes): a node that died while this one holds its
        first output keeps its subscriptions in the graph, matched, until its lease runs out; they
        would count as those of its respawned instance, which then missed this node's first
        output (the run hung at step 0). They count no more (forget_readers)."""
        report = yaml.safe_load(message.data)
        if report.get("event") == "exited" and self.output_held():
            self.forget_readers(str(report.get("node")))

    def forget_readers(self, node: str) -> None:
        """The subscriptions of `node` (FQN) on this node's per-step topics that its readiness
        checks had seen before count no more, for the lease and a second (a user's own profile
        with a longer lease: from then on they count again). Only those seen before: a node
        itself respawned gets the run's earlier deaths from /hhel/faults' history when it
        starts, its peers' new instances perhaps already in the graph under the dead ones'
        names (a respawned container's nodes, forgetting each other's, were not back under
        control before the end of the run)."""
        gids = [gid for topic in self._step_publishers for info in self.get_subscriptions_info_by_topic(topic)
                if fqn(info.node_name, info.node_namespace) == node
                and (gid := tuple(info.endpoint_gid)) in self.graph.looked_at]
        self.graph.forget(gids, lease_duration() + 1.0)

    # parameters -------------------------------------------------------------------------
    @classmethod
    def leading_parameters(cls) -> list[Parameter]:
        """The parameters declared first, whose values shape the others: the scenario that gives
        the defaults, the graph's stack and kinds, whether it records."""
        return [
            Parameter("scenario", "paper", "built-in scenario name or scenario YAML path"),
            Parameter("stack", "smes-ablf", "control stack of the graph", tuple(registry().stacks)),
            Parameter("kinds", "", "kinds replacing the stack's: role=kind,role=kind (e.g. observer=fdso)"),
            Parameter("record", False, "a recorder is part of the graph (it must match before step 0)"),
        ]

    @classmethod
    def leading_in(cls, leading: dict[str, Any], scenario: Scenario) -> dict[str, Any]:
        """The leading parameters' values with what follows from the scenario they name (default:
        as given); ValueError if they do not fit it."""
        return leading

    @classmethod
    def parameters(cls, scenario: Scenario, leading: dict[str, Any]) -> list[Entry]:
        """The node's other parameters, defaults from `scenario` (`leading`: the values of the
        leading ones)."""
        return []

    @classmethod
    def about(cls, values: dict[str, Any]) -> str:
        """What its --help says of the node beyond its module's first paragraph (default: nothing)."""
        return ""

    @classmethod
    def help_namespace(cls, scenario: Scenario) -> str:
        """The namespace of its --help's topics and examples: example_namespace, within the
        first locomotive of a consist for a node each locomotive has."""
        if scenario.locomotive_count == 1 or not cls.per_locomotive:
            return cls.example_namespace
        return contract.locomotive_namespace(1) + cls.example_namespace.rstrip("/")

    def declare_value(self, name: str, default, description: str):
        """Declare one parameter and return its value."""
        return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

    # topics -------------------------------------------------------------------------------
    def resolve(self, topic: str) -> str:
        """A locomotive's absolute topic (LOCOMOTIVE_TOPICS, /axleM/...) under this node's /locoN;
        any other name unchanged (relative names resolve in the namespace)."""
        if self.locomotive is not None and (topic in contract.LOCOMOTIVE_TOPICS or topic.startswith("/axle")):
            return contract.in_locomotive(topic, self.locomotive)
        return topic

    def step_publisher(self, topic: str):
        """Reliable per-step publisher of a contract topic (relative names resolve in the namespace,
        a locomotive's absolute ones by `resolve`)."""
        topic = self.resolve(topic)
        publisher = self.create_publisher(message_class(contract.message_type(topic)), topic, STEP_QOS)
        self._step_publishers[publisher.topic_name] = publisher
        return publisher

    def publish(self, publisher, message: bytes) -> None:
        """Publish a serialized message and count it. Handed to rclpy's publisher handle straight
        (its publish_raw): Publisher.publish's type checks and handle guard cost as much as the
        call into rcl, and no publisher of a node is destroyed while it spins."""
        publisher.handle.publish_raw(message)
        self._published[publisher] += 1

    def published(self) -> dict[str, int]:
        """Messages published so far, per topic."""
        counts: Counter[str] = Counter()
        for publisher, count in self._published.items():
            counts[publisher.topic_name] += count
        return dict(counts)

    def step_subscription(self, topic: str, callback: Callable[[bytes], None]) -> None:
        """Reliable subscription of a contract topic (named as for step_publisher); the callback
        gets the serialized message. A per-step topic's subscription is made only once this
        node's graph shows a publisher of it (subscribe_when_published)."""
        topic = expand_topic_name(self.resolve(topic), self.get_name(), self.get_namespace())
        if contract.is_latched(topic):
            self._subscribe(topic, callback, LATCHED_QOS)
            return
        self._unsubscribed[topic] = callback
        self.subscribe_when_published()
        if self._unsubscribed and self._subscribe_timer is None:
            self._subscribe_timer = self.create_timer(SUBSCRIBE_CHECK_PERIOD, self.subscribe_when_published,
                                                      clock=self.steady)

    def _subscribe(self, topic: str, callback: Callable[[bytes], None], qos: QoSProfile) -> None:
        """Make the subscription of step_subscription."""
        subscription = self.create_subscription(
            message_class(contract.message_type(topic)), topic, callback, qos, raw=True)
        self._step_subscriptions[subscription.topic_name] = subscription

    def subscribe_when_published(self) -> None:
        """Subscribe to each per-step topic waited for whose publisher the graph now shows.

        A subscription made before its participant knows the publisher can be matched by the
        publisher first: the publisher then counts it (what readiness reads) while the
        subscription still ignores its messages, and, being volatile, later starts after them (the recorder
        typed last into a graph by hand lost its first steps so, on a loaded machine). Made once
        the publisher is known, it is matched at once on its own side, before the publisher can
        count it."""
        for topic in [topic for topic in self._unsubscribed if self.count_publishers(topic) > 0]:
            self._subscribe(topic, self._unsubscribed.pop(topic), self.step_reader_qos())
        if not self._unsubscribed and self._subscribe_timer is not None:
            self.destroy_timer(self._subscribe_timer)
            self._subscribe_timer = None

    def step_reader_qos(self) -> QoSProfile:
        """QoS of this node's per-step subscriptions: STEP_QOS in lock-step (a node of the
        lock-step is at most a step behind the plant, which waits for it), REALTIME_STEP_QOS in
        real time (the newest message only: a stale step is not worth answering)."""
        return REALTIME_STEP_QOS if self.realtime else STEP_QOS

    def subscribed_topics(self) -> set[str]:
        """The contract topics this node subscribes to, or will once their publisher shows."""
        return set(self._step_subscriptions) | set(self._unsubscribed)

    def matched_publishers(self, topic: str) -> int:
        """Publishers matched by this node's subscription of `topic` (0 while it waits for one)."""
        subscription = self._step_subscriptions.get(topic)
        return subscription.get_publisher_count() if subscription is not None else 0

    def use_core(self, factory: Callable[[], object], cold_start: bool = False) -> None:
        """Build `self.core` with `factory` now, and again whenever follow_step sees a gap or
        (with `cold_start`) while the plant reports this node's axle in fail-safe."""
        self._core_factory = factory
        self.core = factory()
        if cold_start:
            namespace = self.get_namespace()
            status_name = contract.drive_status_name(contract.axle_of_namespace(namespace),
                                                     contract.split_locomotive(namespace)[0])
            self.create_subscription(DiagnosticArray, self.resolve(contract.DIAGNOSTICS),
                                     lambda data: self._on_diagnostics(data, status_name), self.step_reader_qos(),
                                     raw=True)

    def _on_diagnostics(self, data: bytes, status_name: str) -> None:
        """Follow whether the plant has this node's axle in fail-safe (its status read from the
        serialized array: a DiagnosticArray of eight statuses built as Python messages by each of
        the sixteen readers cost more than the plant's whole step). An array without the words
        of a fail-safe anywhere has no axle in it: the common case, not read further (reading
        this node's status took each reader 5-25 us, all sixteen a burst of ~0.3 ms)."""
        if not self.fail_safe and FAIL_SAFE_TEXT not in data:
            return
        message = read_status_message(data, status_name)
        if message is not None:
            self.fail_safe = message.startswith(contract.FAIL_SAFE)

    def follow_step(self, step: int) -> None:
        """Call with each step processed, in order: a gap in the steps (in lock-step; in real time
        a node behind skips steps), or the axle in fail-safe, restarts the core."""
        gap = self._last_step is not None and step != self._last_step + 1 and not self.realtime
        if (gap or self.fail_safe) and self._core_factory is not None:
            if gap:
                self.get_logger().warn(f"inputs resumed at step {step} after step {self._last_step}: core restarted")
            self.core = self._core_factory()
        self._last_step = step

    def inputs(self, topics: tuple[str, ...], callback: Callable[[int, dict], None]) -> None:
        """Subscribe to `topics` and call `callback(step, {topic: serialized message})` once per
        complete step (one topic: every message is a complete step)."""
        rate = self.control_rate
        if len(topics) == 1:
            (topic,) = topics
            self.step_subscription(topic, lambda data: callback(contract.step_of_cdr(data, rate), {topic: data}))
            return
        join = StepInputs(topics, callback)
        for topic in topics:
            self.step_subscription(topic, lambda data, t=topic: join.add(t, contract.step_of_cdr(data, rate), data))

    @functools.cached_property
    def control_rate(self) -> float:
        """Control rate [Hz] (declared by scenario_with_parameters), read once: the stamps a node
        reads and those it writes are of one rate, and a parameter lookup per message cost more
        than the message's own conversion."""
        return self.get_parameter("control_rate").value

    @classmethod
    def graph_wiring(cls, values: dict[str, Any], scenario: Scenario) -> Wiring:
        """The graph's stack as a node of this class with these parameter values runs in it, in a
        run of `scenario` (its constant signals, Scenario.constant_signals, in no topic; with the
        scenario's sander, if it has sanders)."""
        return with_sanders(scenario, registry().wiring(values["stack"], cls.kind_overrides(values),
                                                        scenario.constant_signals))

    @classmethod
    def kind_overrides(cls, values: dict[str, Any]) -> dict[str, str]:
        """role -> kind replacing the stack's declaration (parameter `kinds`)."""
        return parse_kinds(values["kinds"])

    # the graph ------------------------------------------------------------------------------
    @classmethod
    def topics(cls, namespace: str, values: dict[str, Any], scenario: Scenario) -> tuple[list[str], list[str]]:
        """(read, written): the topics a node of this class in `namespace` with these parameter
        values subscribes to and publishes, as the contract's topology gives them, the run's
        /hhel/status it follows (and /hhel/faults, if it holds_first_output) and its
        /hhel/published report."""
        me = fqn(cls.node_name, namespace)
        edges = contract.topology(cls.graph_wiring(values, scenario), cls.axles_of(namespace, values, scenario),
                                  values["record"], scenario.locomotive_count)
        reads = [edge.topic for edge in edges if me in edge.subscribers]
        writes = [edge.topic for edge in edges if edge.publisher == me]
        follows = [contract.STATUS] + ([contract.FAULTS] if cls.holds_first_output else [])
        return reads + follows, writes + [contract.PUBLISHED]

    @functools.cached_property
    def topology_readers(self) -> dict[str, tuple[str, ...]]:
        """Topic -> the nodes the stack's topology has read it, for the topics this node publishes."""
        me = self.get_fully_qualified_name()
        edges = contract.topology(self.wiring, self.axles(), self.record, self.locomotive_count)
        return {edge.topic: edge.subscribers for edge in edges if edge.publisher == me}

    def publisher_states(self, publishers) -> tuple[list[Unready], tuple]:
        """Why each of `publishers` may not publish yet (GraphView.unready, with the readers the
        topology gives it), and a signature of what the graph showed, for Settling."""
        ours = self.graph.ours()
        states, seen = [], []
        for publisher in publishers:
            state, shown = self.graph.unready(publisher, self.topology_readers.get(publisher.topic_name, ()))
            states.append(state)
            seen.append(shown)
        return states, (frozenset(ours), tuple(seen))

    def log_waiting(self, text: str) -> bool:
        """Log `text`, what this node waits for, if it changed and WAITING_LOG_PERIOD has passed
        since the last time (or since the first call); True if logged."""
        now = time.monotonic()
        if self.waiting_said is None:
            self.waiting_said = (now, "")
        if now - self.waiting_said[0] < WAITING_LOG_PERIOD or text == self.waiting_said[1]:
            return False
        self.waiting_said = (now, text)
        self.get_logger().info(text)
        return True

    def axles(self) -> tuple[int, ...]:
        """Axles in this graph as far as this node's own endpoints are concerned."""
        return self.axles_of(self.get_namespace(), self.parameter_values, self.base_scenario)

    @classmethod
    def axles_of(cls, namespace: str, values: dict[str, Any], scenario: Scenario) -> tuple[int, ...]:
        """The axles a node of this class in `namespace` with these parameter values serves: those
        of its parameter `axles`, if it has one, else its axle's (ValueError outside an axle
        namespace)."""
        if "axles" in values:
            return tuple(values["axles"])
        if contract.split_locomotive(namespace)[0] is None and scenario.locomotive_count > 1:
            raise ValueError(f"scenario {scenario.name} is a consist: per-axle nodes run in namespace "
                             f"/locoL/axleN, got {namespace!r}")
        return (contract.axle_of_namespace(namespace),)

    def on_shutdown(self, executor) -> None:
        """Called when the node stops, in a process of its own or composed, before its report
        (default: nothing)."""

    def report(self, log: bool = True, wait: bool = True) -> bool:
        """At shutdown: (if `wait`, and the run took step 0) let every subscriber acknowledge what
        this node published (flush), log (if `log`) what it published per topic, publish that on
        /hhel/published and (if `wait`) wait for every subscriber to acknowledge the report; True if
        acknowledged (or not waited for). Before step 0 nothing of the run is out yet, and a node
        that died meanwhile would hold the flush for its whole timeout (DDS keeps its readers)."""
        if wait and self.run_status["state"] != "waiting":
            self.flush()
        published = self.published()
        if log:
            counts = ", ".join(f"{topic}={n}" for topic, n in sorted(published.items()))
            self.get_logger().info(f"published: {counts or 'nothing'}")
        text = contract.published_text(self.get_fully_qualified_name(), published)
        self._published_publisher.publish(self.messages.text(text))
        return self.report_acknowledged() if wait else True

    def flush(self, timeout: float = REPORT_ACK_TIMEOUT) -> bool:
        """Wait (`timeout` [s] in all) until every subscriber acknowledged every message this node
        published: a process that exits takes its writers' unacknowledged messages with it, and a
        subscriber that lags (the recorder) would never get them. True if all were acknowledged."""
        deadline = time.monotonic() + timeout
        return all(publisher.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))
                   for publisher in list(self._published))

    def report_acknowledged(self) -> bool:
        """Wait (REPORT_ACK_TIMEOUT at most) until every subscriber acknowledged the report; True if so.
        Nodes sharing a process publish all their reports first, then wait: the waits overlap."""
        return self._published_publisher.wait_for_all_acked(Duration(seconds=REPORT_ACK_TIMEOUT))


def node_main(node_class: type[HhelNode]) -> Callable[[], None]:
    """The console-script / `python -m` entry of a node class: exits with run_node's code."""
    return lambda: sys.exit(run_node(node_class))


def catch_stop_signals() -> list[int]:
    """SIGINT and SIGTERM caught from now until the process exits: each one received is appended
    to the list returned, for the spin loop to end on, and nothing is raised. A KeyboardInterrupt
    raised in a callback is logged by the executor as FATAL; one raised while rclpy's objects are
    destroyed (a user's second Ctrl-C, or the orchestrator's and the terminal's) aborts the process
    (pybind11's terminate)."""
    stop: list[int] = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda received, frame: stop.append(received))
    return stop


def run_node(node_class: type[HhelNode], args: list[str] | None = None) -> int:
    """`python -m hhel_<pkg>` entry: init, say in which domain the node started (the first thing
    to check when nodes started by hand do not see each other), spin on an EventsExecutor until
    the node is done or SIGINT / SIGTERM arrives, report what was published; the exit code (0
    when stopped). With -h or --help: print the node's help instead, creating no ROS context
    (hhel_msgs_py.usage). SIGINT and SIGTERM stay caught until the process ends (catch_stop_signals)."""
    args = args if args is not None else sys.argv
    if wants_help(args):
        return print_help(node_class, args)
    stop = catch_stop_signals()
    use_profile()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    executor = EventsExecutor()
    try:
        node = node_class()
        discovery = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET").lower()
        node.get_logger().info(f"started in ROS_DOMAIN_ID={node.context.get_domain_id()} (discovery: {discovery})")
        executor.add_node(node)
        while not node.done.done() and not stop:  # rclpy 7.1's EventsExecutor never returns without a timeout
            executor.spin_until_future_complete(node.done, timeout_sec=0.1)
        return node.done.result() if node.done.done() else 0
    except ExternalShutdownException:
        return 0
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.on_shutdown(executor)
            node.report()
            node.destroy_node()
        rclpy.try_shutdown()
