"""What the plant and a consist's train node share: they take step 0 once the ROS graph shows
everything ready, give up on a step nothing answers, and end the run on /hhel/status.

Ready (read from the graph alone, hhel_msgs_py.graph): every node of the stack is there (its
output topic has a publisher), each of this node's publishers has matched a subscription of every
reader the topology gives it (a node shown as not hhel's only if it subscribes), a subclass's
own conditions hold (`problems`), and the graph has not changed for SETTLE_TIME. Started by
hand, the node waits as long as it takes, saying every few seconds what is missing;
`startup_timeout` sets a limit (the orchestrator's is 60 s) on the time without progress: it
counts from the last time fewer nodes were missing, or fewer things unmatched, than ever before,
so a loaded machine that starts its nodes slowly is no fault, a start-up that stalls is.

Lock-step: the sim waits for the answers of each step, however long the machine makes them take;
lateness is no fault. A step that nothing answers for `hang_timeout` of wall-clock time while
the nodes it waits for are still in the graph (stopped, deadlocked, in a debugger) ends the run
as failed, naming them (cause `hang` on /hhel/status).
"""

from __future__ import annotations

import time

from rclpy.duration import Duration
from std_msgs.msg import String

from hhel_core.signals import SANDER
from hhel_msgs_py import contract
from hhel_msgs_py.graph import Settling, describe, fqn, group_names
from hhel_msgs_py.node import LATCHED_QOS, REPORT_ACK_TIMEOUT, HhelNode, kinds_text
from hhel_msgs_py.parameters import AXLES, CONTROL_RATE, Entry, Parameter, scenario_value
from hhel_spec.registry import registry
from hhel_spec.scenario import Scenario

EXIT_FAILED = 3
START_CHECK_PERIOD = 0.05
"""[s] between two looks at the graph before step 0."""
MONITOR_CHECK_PERIOD = 0.01
"""[s] between two looks at /hhel/status's subscriptions while the monitor is waited for at the end."""
HANG_TIMEOUT = 10.0
"""[s of wall-clock time] default limit for a step nobody answers (parameter hang_timeout)."""


class SteppingNode(HhelNode):
    """Base of the nodes that step a run: readiness, the hang limit, the end.

    A subclass names the nodes it needs (`expected_outputs`), the publishers whose readers must
    match (`step_publishers`), anything else that keeps it from step 0 (`problems`), and takes it
    (`begin`)."""

    what = "graph"
    """What is not ready, for the start-up messages."""
    holds_first_output = True

    @classmethod
    def parameters(cls, scenario: Scenario, leading: dict) -> list[Entry]:
        """The run's scalars, the axles and the start-up and hang limits."""
        return super().parameters(scenario, leading) + [
            CONTROL_RATE,
            scenario_value("duration", "simulated time of the run [s]"),
            scenario_value("plant_substeps", "RK4 sub-steps per control period"),
            scenario_value("initial_vehicle_speed", "train speed at t = 0 [m/s]"),
            AXLES,
            Parameter("startup_timeout", 0.0,
                      "wall-clock limit [s] of start-up without progress before step 0 (0: no limit)"),
            Parameter("hang_timeout", HANG_TIMEOUT,
                      "wall-clock limit [s] for a step nobody answers (lock-step; 0: no limit)"),
            Parameter("monitored", False,
                      "an orchestrator's /monitor follows the run: it must have /hhel/status before this node exits"),
        ]

    def __init__(self, cli_args: list[str] | None = None, context=None) -> None:
        super().__init__(cli_args, context)
        self.startup_timeout = self.parameter_values["startup_timeout"]
        self.hang_timeout = self.parameter_values["hang_timeout"]
        count = self.scenario.locomotive.axle_count
        self.controlled = tuple(self.parameter_values["axles"])
        """The axles with a controller (of each locomotive)."""
        if not self.controlled or any(not 1 <= a <= count for a in self.controlled):
            raise ValueError(f"parameter axles: {list(self.controlled)} must name axles 1..{count}")
        self.expected_outputs: dict[str, str] = {}
        """Node FQN -> the topic it publishes: its node is there once something publishes it (a
        node's name can lag behind its endpoints in the graph; the endpoints do not)."""
        self.started = False
        """Step 0 was taken."""
        self.progress = (self.steady.now(), (float("inf"), float("inf")))
        """When start-up last came nearer to step 0, and the fewest (missing nodes, problems) yet."""
        self.settling = Settling(self.steady)
        self.hinted = False
        self.startup_timer = self.create_timer(START_CHECK_PERIOD, self.try_start, clock=self.steady)

    def output_held(self) -> bool:
        """Step 0 is not taken yet."""
        return not self.started

    def step_publishers(self) -> list:
        """The per-step publishers whose readers must be matched before step 0."""
        raise NotImplementedError

    def problems(self) -> list[str]:
        """What else keeps this node from step 0 (default: nothing)."""
        return []

    def begin(self) -> None:
        """Take step 0 (the run's status is `running`)."""
        raise NotImplementedError

    def missing_nodes(self) -> list[str]:
        """The nodes of `expected_outputs` that nothing stands for yet: none publishes their topic."""
        return [node for node, topic in self.expected_outputs.items() if not self.graph.publishes(topic)]

    def not_ready(self) -> tuple[list[str], list[str]]:
        """Everything that keeps this node from step 0 ([] once nothing does), and the nodes not in
        the graph (nothing publishes their topic, or they subscribe to none of this node's topics
        they read); the problems name those first, then what the others have not subscribed or
        matched yet."""
        publishers = self.step_publishers()
        states, seen = self.publisher_states(publishers)
        readers_of = [self.topology_readers.get(publisher.topic_name, ()) for publisher in publishers]
        readers = {reader for topic_readers in readers_of for reader in topic_readers}
        absent = {reader for reader in readers
                  if all(reader in state.unsubscribed for state, topic_readers in zip(states, readers_of)
                         if reader in topic_readers)}
        missing = sorted(set(self.missing_nodes()) | absent)
        expected = set(self.expected_outputs) | readers
        problems = [f"waiting for {len(missing)} of {len(expected)} nodes: {group_names(missing)}"] if missing else []
        problems += describe(states, missing) + self.problems()
        settled = self.settling.settled((tuple(missing), seen))
        return problems or ([] if settled else ["the graph is still changing"]), missing

    def try_start(self) -> None:
        """Start-up timer: begin once nothing is missing; say what is, now and then (and once how
        to start the missing nodes); fail once `startup_timeout` [s of wall-clock time] (if one is
        set) has passed without progress (`made_progress`)."""
        if self.started or self.done.done():  # an expiry queued before the timer was destroyed
            return
        problems, missing = self.not_ready()
        if problems:
            if self.log_waiting("; ".join(problems)) and missing and not self.hinted:
                self.hinted = True
                self.get_logger().info(self.start_hint(missing))
            stalled = self.stalled_for(len(missing), len(problems))
            if self.startup_timeout > 0 and stalled > self.startup_timeout:
                self.fail(f"{self.what} not ready: no progress for {self.startup_timeout} s: {'; '.join(problems)}")
            return
        self.destroy_timer(self.startup_timer)
        self.started = True
        self.get_logger().info(f"{self.what} ready: step 0")
        self.report_status("running")
        self.begin()

    def stalled_for(self, missing: int, problems: int) -> float:
        """[s of wall-clock time] since start-up last came nearer to step 0: since fewer nodes were
        `missing` than ever before, or as few with fewer `problems`."""
        now = self.steady.now()
        if (missing, problems) < self.progress[1]:
            self.progress = (now, (missing, problems))
        return (now - self.progress[0]).nanoseconds * 1e-9

    def start_hint(self, missing: list[str]) -> str:
        """How to start the `missing` nodes (FQNs) in this node's domain, with its graph's
        parameters: all with the orchestrator, or each with its script."""
        values, overrides = self.parameter_values, self.changed_kinds()
        domain = self.context.get_domain_id()
        graph = [f"--domain-id {domain}", "--out runs/NAME"]
        graph += [f"--scenario {values['scenario']}"] if values["scenario"] != "paper" else []
        graph += [f"--stack {self.stack}"] if self.stack != "smes-ablf" else []
        graph += [f"--observer {overrides['observer']}"] if "observer" in overrides else []
        graph += [] if self.record else ["--no-record"]
        lines = [f"to start them, in another terminal with ROS_DOMAIN_ID={domain} (the same --params-file, if any):"]
        if set(overrides) <= {"observer"}:  # the orchestrator has no option for another role's kind
            lines += ["  all at once with the orchestrator,",
                      f"    python -m hhel_bringup {' '.join(graph)} --nodes {' '.join(self.start_patterns(missing))}"]
        lines += ["  or each with its script (its --help lists its parameters and topics), e.g.",
                  f"    {self.start_command(missing[0])}"]
        return "\n".join(lines)

    def changed_kinds(self) -> dict[str, str]:
        """role -> kind of the parameter `kinds` that differ from the stack's own (the orchestrator
        passes every role's kind)."""
        declared = registry().wiring(self.stack).kinds()
        return {role: kind for role, kind in self.kind_overrides(self.parameter_values).items()
                if declared.get(role) != kind}

    def start_patterns(self, missing: list[str]) -> list[str]:
        """--nodes patterns of the orchestrator that start the `missing` nodes (default: their FQNs)."""
        return missing

    def start_command(self, node: str) -> str:
        """The command that starts `node` (FQN) on its own, in this node's graph."""
        namespace, _, name = node.rpartition("/")
        values, changed = self.parameter_values, self.changed_kinds()
        common = [f"-p scenario:={values['scenario']}"] if values["scenario"] != "paper" else []
        common += [f"-p stack:={self.stack}"] if self.stack != "smes-ablf" else []
        common += [f"-p kinds:={kinds_text(changed)}"] if changed else []
        common += ["-p record:=true"] if self.record else []
        remap = [f"-r __ns:={namespace}"] if namespace else []
        if name == "recorder":
            return " ".join(["python -m hhel_bringup.recorder --ros-args", *common, "-p bag:=runs/NAME/bag"])
        if name == "plant":
            return " ".join(["python -m hhel_plant --ros-args", *remap, *common])
        if name == SANDER:
            return " ".join(["python -m hhel_msgs_py.sander --ros-args", *remap, *common])
        kind = self.wiring.kinds()[name]
        return " ".join([f"python -m hhel_msgs_py.algorithm {name} --ros-args", *remap, f"-p kind:={kind}", *common])

    def flush(self, timeout: float = REPORT_ACK_TIMEOUT) -> bool:
        """HhelNode.flush (every matched reader, the recorder among them, acknowledges all this
        node published, `timeout` [s] at most); then, if this node owns /hhel/status and is
        `monitored`, and the graph has not shown the orchestrator's monitor on it, wait for the
        monitor to come and be matched (`timeout` at most again): a run short enough can end
        before the monitor discovered this node, and without a recorder's bag nothing else tells
        the orchestrator how it ended. The topic is transient local: once matched, the monitor
        gets the run's last status. True if all was acknowledged."""
        flushed = super().flush(timeout)
        status = self.status
        if not self.parameter_values["monitored"] or status.topic_name != contract.STATUS or self.monitor_shown():
            return flushed
        deadline, before = time.monotonic() + timeout, status.get_subscription_count()
        while not (self.monitor_shown() and status.get_subscription_count() > before) and time.monotonic() < deadline:
            time.sleep(MONITOR_CHECK_PERIOD)
        return status.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic()))) and flushed

    def monitor_shown(self) -> bool:
        """The graph shows the orchestrator's monitor subscribed to /hhel/status."""
        return any(fqn(info.node_name, info.node_namespace) == contract.MONITOR
                   for info in self.graph.subscribers(contract.STATUS))

    def check_hang(self, since: float, awaited: list[str]) -> None:
        """Lock-step: end the run if the step waited for since `since` [time.monotonic()] for
        `awaited` (node FQNs) has taken hang_timeout."""
        if self.hang_timeout > 0 and awaited and time.monotonic() - since > self.hang_timeout:
            names = ", ".join(sorted(awaited))
            self.fail(f"no answer from {names} for step {self.current_step()} within {self.hang_timeout} s of "
                      "wall-clock time, still in the ROS graph: hung (or waiting on a node that is), or dead "
                      "with no supervisor to say so (DDS drops a dead node after its lease)", cause="hang")

    def current_step(self) -> int:
        """The step this node is at."""
        raise NotImplementedError

    def report_status(self, state: str, message: str = "", cause: str = "") -> None:
        """Publish the run's (or this plant's) status."""
        raise NotImplementedError

    def report_timing(self) -> None:
        """Publish the wall-clock timing of the steps taken."""
        raise NotImplementedError

    def fail(self, reason: str, cause: str = "error") -> None:
        """End the run with an error (exit code EXIT_FAILED); `cause` says what kind (contract.CAUSES)."""
        if self.done.done():
            return
        self.get_logger().error(reason)
        self.report_timing()
        self.report_status("error", reason, cause)
        self.done.set_result(EXIT_FAILED)


def status_publisher(node: HhelNode, locomotive: int | None = None):
    """The latched /hhel/status publisher of a run (a consist plant's own /locoN/hhel/status)."""
    return node.create_publisher(String, contract.in_locomotive(contract.STATUS, locomotive), LATCHED_QOS)
