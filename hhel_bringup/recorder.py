"""Recorder node: every topic of the graph, raw (serialized CDR, never re-serialized), into a
rosbag2 MCAP bag (hhel_analysis.bag), as `ros2 bag record -a -s mcap` would.

    python -m hhel_bringup.recorder --ros-args -p bag:=runs/x/bag -p stack:=smes-ablf -p record:=true

- The contract's topics are subscribed at construction, reliable: the recorder is part of the
  topology (contract.topology), so the plant takes no step before it is matched and nothing is
  lost from step 0 on. Any other topic is subscribed as it is discovered, with the publishers'
  reliability and durability (hidden topics and `exclude`, by default /rosout and
  /parameter_events, are not recorded).
- Each message is logged at its sim time: the stamp of a per-step message, the latest /clock
  for the others (contract.log_time).
- At the end the nodes' /hhel/published reports tell what was published; the bag is closed
  once every report is in and every reported message is written (or `drain_timeout` passed),
  with the reports' totals, the run's configuration and its outcome in custom_data.
- A node reported dead on /hhel/faults sends no report: the topics it published are listed as
  unverified (`hhel.unverified`); a respawned node's report counts only its second life, so
  its topics' totals are lower bounds (`hhel.published_partial`). The faults themselves go into
  `hhel.faults`. Other nodes seen publishing on a contract topic (a foreign publisher, whose
  messages are recorded too) go into `hhel.foreign`.
- SIGINT / SIGTERM close the bag the same way: it stays readable up to that point.
- A write the file system refuses (no space, read-only, an I/O error), or the bag's folder
  removed (seen on the discovery timer: on Linux a removed file still takes writes), stops the
  recording: one error line, `write-failed` on /hhel/faults for the plant to end the run (cause
  `write`), and one attempt to close the bag with what it has (BagWriter.close: a removed bag
  is closed and put back into its folder, made anew). Nothing is raised out of a callback.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import yaml
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from hhel_analysis.bag import TYPESTORE, BagWriter, contract_qos, qos
from hhel_msgs_py import contract
from hhel_msgs_py.echo import message_class
from hhel_msgs_py.node import LATCHED_QOS, HhelNode, node_main
from hhel_msgs_py.parameters import AXLES, Entry, Parameter
from hhel_spec.scenario import Scenario

DISCOVERY_PERIOD = 0.2
"""Wall-clock period [s] of the recorder's look at the graph: its bag still there, foreign
publishers on the contract's topics, the graph's nodes (new topics, see TOPIC_LISTING_PERIOD)."""
TOPIC_LISTING_PERIOD = 2.0
"""[s] The longest the recorder goes without listing the graph's topics while its nodes stay the
same (a node already there may open a topic). The listing holds the executor's thread and the GIL
0.7-1.3 ms (the graph's ~100 topics; the nodes' names take 0.04 ms): five times a second, it made
a real-time run late in the period after it half the time (docs/performance.md)."""
SETTLE_TIME = 1.0
"""[s] After the graph's nodes changed, topics are listed at every look for this long: a new
node's publishers reach the graph after the node does."""


class RecorderNode(HhelNode):
    """Streams every message it receives into the bag at parameter `bag`."""

    node_name = "recorder"
    example_arguments = ("-p", "record:=true", "-p", "bag:=runs/NAME/bag")

    @classmethod
    def parameters(cls, scenario: Scenario, leading: dict) -> list[Entry]:
        """The axles, the bag, what is not recorded, the wait for the final reports, the mode."""
        return super().parameters(scenario, leading) + [
            AXLES,
            Parameter("bag", "", "bag folder to create (must not exist)"),
            Parameter("exclude", ["/rosout", "/parameter_events"], "topics not recorded"),
            Parameter("drain_timeout", 5.0, "wall-clock wait for the final reports [s]"),
            Parameter("mode", "processes", "how the graph runs (for the bag's metadata)"),
        ]

    @classmethod
    def topics(cls, namespace: str, values: dict, scenario: Scenario) -> tuple[list[str], list[str]]:
        """Every topic of the topology and every latched one (any other as it is discovered); its
        report, and /hhel/faults when the bag cannot be written."""
        edges = contract.topology(cls.graph_wiring(values, scenario), tuple(values["axles"]), True,
                                  scenario.locomotive_count)
        reads = [edge.topic for edge in edges] + list(contract.latched_topics(scenario.locomotive_count))
        return reads, [contract.PUBLISHED, contract.FAULTS]

    def __init__(self, cli_args: list[str] | None = None, context=None) -> None:
        super().__init__(cli_args, context)
        values = self.parameter_values
        path = values["bag"]
        self.exclude = set(values["exclude"])
        self.drain_timeout = values["drain_timeout"]
        self.configuration = {
            "hhel.scenario": self.base_scenario.name,
            "hhel.stack": self.stack,
            "hhel.observer": self.wiring.kinds().get("observer", "-"),
            "hhel.mode": values["mode"],
        }
        if not path:
            raise ValueError("parameter bag: the bag folder to write is required")
        try:
            self.bag: BagWriter | None = BagWriter(Path(path))
        except OSError as error:
            raise ValueError(f"parameter bag: cannot create {path}: {error.strerror or error}") from None
        self.write_failure = ""
        """Why the bag could not be written (BagWriter.failure_text), once that happened."""
        self.faults = self.create_publisher(String, contract.FAULTS, LATCHED_QOS)
        self.latest_clock = 0
        self.status: dict = {"state": "waiting", "step": 0, "message": ""}
        self.reports: dict[str, dict[str, int]] = {}
        self.fault_events: list[dict] = []
        """/hhel/faults reports: a node process exited or was respawned."""
        self.edges = contract.topology(self.wiring, self.axles(), True, self.locomotive_count)
        self.stamped = {edge.topic for edge in self.edges}
        self.latched = set(contract.latched_topics(self.locomotive_count))
        """Topics recorded besides the topology's per-step topics."""
        for topic in sorted(self.stamped):
            self.step_subscription(topic, self.step_writer(topic))
        for topic in sorted(self.latched):
            self.step_subscription(topic, lambda data, t=topic: self.on_message(t, data))
        self.types = {topic: contract.message_type(topic) for topic in self.stamped | self.latched}
        self.subscribed = set(self.types)
        self.publishers_of = {edge.topic: edge.publisher for edge in self.edges}
        self.foreign: dict[str, set[str]] = {}
        """Contract topic -> the other nodes seen publishing on it (their messages are in the bag too)."""
        self.timing_topics = {t for t in self.latched if contract.split_locomotive(t)[1] == contract.TIMING}
        self.timings: dict[str, dict] = {}
        """/hhel/timing (a consist's /locoN/hhel/timing too) by topic: the refused commands."""
        self.graph_nodes: frozenset[tuple[str, str]] = frozenset()
        self.nodes_changed = self.topics_listed = -math.inf
        """When the graph's nodes last changed, when its topics were last listed [s, time.monotonic]."""
        self.discovery = self.create_timer(DISCOVERY_PERIOD, self.discover, clock=self.steady)

    def _subscribe(self, topic: str, callback: Callable[[bytes], None], qos_profile: QoSProfile) -> None:
        """Subscribe (HhelNode._subscribe) and, for a per-step topic, register it in the bag now,
        as rosbag2 does when it subscribes: registering a topic builds its message definition,
        about 1 ms, and the first messages of the graph's 45 per-step topics, all at step 0, held
        the recorder up for 48 ms, the first 24 periods late in real time at 500 Hz."""
        super()._subscribe(topic, callback, qos_profile)
        if topic in self.stamped and self.bag is not None:
            self.bag.add_topic(topic, contract.message_type(topic), [contract_qos(topic)])

    def step_reader_qos(self) -> QoSProfile:
        """STEP_QOS as deep as the run is long: the recorder is no part of the lock-step (the
        plant does not wait for it) and can fall behind by any number of steps. A starved
        recorder process fell over 1000 steps behind in a 1 s run of processes mode on a loaded
        machine, and a history of STEP_QOS_DEPTH lost step 0 of 13 topics. Holding every step of
        the run, its history never drops one; it grows only with the lag (20 subscriptions of
        depth 600 001 took 1.6 MB more than of depth 1000)."""
        return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                          history=HistoryPolicy.KEEP_LAST,
                          depth=max(contract.STEP_QOS_DEPTH, self.scenario.step_count + 1))

    def step_writer(self, topic: str) -> Callable[[bytes], None]:
        """The callback of a per-step topic: each message written at the sim time of its stamp
        (the hot path: one call per message of the run)."""
        clock = topic == contract.CLOCK

        def write(data: bytes) -> None:
            if self.bag is not None:
                log_time = contract.log_time(data)
                if clock:
                    self.latest_clock = log_time
                self.write(topic, log_time, data)
        return write

    def write(self, topic: str, log_time: int, data: bytes) -> bool:
        """One message into the bag (its topic registered on first use); False once the bag
        cannot be written (the graph told, the bag closed with what it has)."""
        if topic not in self.bag.connections:
            self.bag.add_topic(topic, self.types[topic], self.offered_qos(topic))
        self.bag.write(topic, log_time, data)
        if self.bag.failure is not None:
            self.stop_writing()
            return False
        return True

    def on_message(self, topic: str, data: bytes) -> None:
        """Write a latched or discovered topic's message at the latest sim time of /clock; follow
        /hhel/status, the reports, the faults and the timing."""
        if self.bag is None or not self.write(topic, self.latest_clock, data):
            return
        if topic == contract.STATUS:
            self.status = yaml.safe_load(deserialize_message(data, String).data)
        elif topic == contract.PUBLISHED:
            node, counts = contract.read_published(deserialize_message(data, String).data)
            self.reports[node] = counts
        elif topic == contract.FAULTS:
            self.fault_events.append(yaml.safe_load(deserialize_message(data, String).data))
        elif topic in self.timing_topics:
            self.timings[topic] = yaml.safe_load(deserialize_message(data, String).data)

    def offered_qos(self, topic: str) -> list:
        """The QoS the publishers of `topic` offer: the contract's, or as discovered."""
        if topic in self.stamped or topic in self.latched:
            return [contract_qos(topic)]
        return [
            qos(info.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL, info.qos_profile.depth)
            for info in self.get_publishers_info_by_topic(topic)
        ]

    def stop_writing(self) -> None:
        """The bag cannot be written (BagWriter.failure): tell the graph, close the bag with what it has."""
        self.report_write_failure("write")
        self.close_bag()

    def report_write_failure(self, what: str) -> None:
        """One error line (`what`: write or close), and write-failed on /hhel/faults: the plant ends the run."""
        self.write_failure = self.bag.failure_text()
        self.get_logger().error(f"cannot {what} the bag: {self.write_failure}")
        text = contract.fault_text(self.get_fully_qualified_name(), contract.WRITE_FAILED, self.bag.failure.errno,
                                   self.write_failure)
        self.publish(self.faults, self.messages.text(text))

    def discover(self) -> None:
        """Check that the bag's file is still there; note foreign publishers on the contract's
        topics; look for new topics when due."""
        if self.bag is None:
            return
        if not self.bag.check():
            self.stop_writing()
            return
        for topic, publisher in self.publishers_of.items():
            if self.matched_publishers(topic) > 1:
                names = {f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                         for i in self.get_publishers_info_by_topic(topic)}
                if names - {publisher} and not any("_NODE_NAME_UNKNOWN_" in name for name in names):  # else next time
                    self.foreign.setdefault(topic, set()).update(names - {publisher})
        if self.topics_due():
            self.subscribe_new_topics()

    def topics_due(self) -> bool:
        """Whether to list the graph's topics now: its nodes changed within SETTLE_TIME, or the
        last listing is TOPIC_LISTING_PERIOD old."""
        now = time.monotonic()
        nodes = frozenset(self.get_node_names_and_namespaces())
        if nodes != self.graph_nodes:
            self.graph_nodes, self.nodes_changed = nodes, now
        if now - self.nodes_changed < SETTLE_TIME or now - self.topics_listed >= TOPIC_LISTING_PERIOD:
            self.topics_listed = now
            return True
        return False

    def subscribe_new_topics(self) -> None:
        """Subscribe raw to every new topic of a type rosbags knows, with QoS matching its publishers."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscribed or topic in self.exclude or topic.startswith("/_") or len(types) != 1:
                continue
            if types[0] not in TYPESTORE.types:
                self.get_logger().warn(f"not recording {topic}: type {types[0]} unknown to rosbags")
                self.subscribed.add(topic)
                continue
            publishers = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not publishers:
                continue
            reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
            latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
            profile = QoSProfile(
                depth=contract.STEP_QOS_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
            )
            subscription = self.create_subscription(
                message_class(types[0]), topic, lambda data, t=topic: self.on_message(t, data), profile, raw=True)
            self._step_subscriptions[subscription.topic_name] = subscription
            self.types[topic] = types[0]
            self.subscribed.add(topic)

    # the end --------------------------------------------------------------------------
    def node_states(self) -> dict[str, str]:
        """Node FQN -> its last /hhel/faults event (exited or respawned), for the nodes that had one."""
        return {str(event["node"]): str(event["event"]) for event in self.fault_events}

    def published_totals(self, respawned: bool = False) -> dict[str, int]:
        """Messages published per topic, summed over the reports of the nodes that never died
        (and this node's own), or with `respawned` over those of respawned nodes (and, once a
        node died, /hhel/published of all: a lower bound, as the dead one's count is unknown)."""
        states = self.node_states()
        shared = (contract.PUBLISHED,) if states else ()  # a dead node's message is in, its report not
        totals: dict[str, int] = {} if respawned else self.published()
        for node, counts in self.reports.items():
            for topic, count in counts.items():
                if ((node in states) == respawned and topic not in shared) or (respawned and topic in shared):
                    totals[topic] = totals.get(topic, 0) + count
        return totals

    def unverified(self) -> list[str]:
        """Topics whose node sent no report: it died, or it is not hhel's (a user's own node, which
        knows nothing of /hhel/published)."""
        return sorted(edge.topic for edge in self.edges if edge.publisher not in self.reports)

    def complete(self, reporters: set[str]) -> bool:
        """Every live node of `reporters` reported and every message reported is in the bag (or
        the bag is closed: nothing more goes in)."""
        if self.bag is None:
            return True
        dead = {node for node, event in self.node_states().items() if event == "exited"}
        if not reporters - dead <= set(self.reports):
            return False
        totals = self.published_totals(), self.published_totals(respawned=True)
        return all(self.bag.count(topic) >= count for counted in totals for topic, count in counted.items())

    def drain(self, executor, reporters: set[str], timeout: float) -> bool:
        """Spin `executor` until complete(reporters) or `timeout` [s] of wall-clock time; True if complete."""
        deadline = time.monotonic() + timeout
        while not self.complete(reporters) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return self.complete(reporters)

    def close_bag(self) -> None:
        """Write custom_data (configuration, the outcome from /hhel/status or the write failure,
        reported totals) and close the bag (after a write failure: the one attempt to)."""
        if self.bag is None:
            return
        state = self.status.get("state")
        outcome = {"finished": "finished", "error": f"error: {self.status.get('message')}"}.get(
            state, f"stopped before the end (state {state}, step {self.status.get('step')})")
        if self.write_failure:
            outcome = f"the recorder could not write the bag after t = {self.latest_clock / 1e9:.3f} s: " \
                      f"{self.write_failure}"
        if self.status.get("faults"):
            outcome += "; " + contract.fault_summary(self.status["faults"])
        info = {**self.configuration, "hhel.outcome": outcome}
        if not self.write_failure:  # else nobody has reported yet: every topic is unverified
            info["hhel.published"] = yaml.safe_dump(self.published_totals())
        if self.foreign:
            info["hhel.foreign"] = yaml.safe_dump({t: sorted(n) for t, n in sorted(self.foreign.items())})
        if self.fault_events:
            info |= {"hhel.faults": yaml.safe_dump(self.fault_events, sort_keys=False),
                     "hhel.published_partial": yaml.safe_dump(self.published_totals(respawned=True))}
        if self.unverified():
            info["hhel.unverified"] = yaml.safe_dump(self.unverified())
        degraded = contract.degraded_reasons(self.status, list(self.timings.values()))
        if degraded:
            info["hhel.degraded"] = "; ".join(degraded)
        self.bag.set_info(info)
        if not self.bag.close() and not self.write_failure:
            self.report_write_failure("close")
        self.bag = None

    def reporters(self) -> set[str]:
        """The nodes of the graph, wherever they run, whose reports close the bag: those that
        reported, and those of hhel's still in the graph (a user's own node sends none)."""
        expected = set(contract.graph_nodes(self.wiring, self.axles(), False, self.locomotive_count))
        return {node for node in expected if node in self.reports or node in self.graph.ours()}

    def on_shutdown(self, executor) -> None:
        """Own process: wait for the graph's reports, then close the bag."""
        self.drain(executor, self.reporters(), self.drain_timeout)
        self.close_bag()


main = node_main(RecorderNode)

if __name__ == "__main__":
    main()
