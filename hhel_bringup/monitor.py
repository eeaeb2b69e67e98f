"""The orchestrator's own node: follows /hhel/status, /hhel/timing (a consist's plants' too) and
the sim time of /clock, reports the node processes that die or are respawned on /hhel/faults, and
hears there the recorder's write-failed (it cannot write the bag).

It is not part of the topology (nothing waits for it): /clock is read best effort, one
message deep, so watching the run costs the plant nothing.
"""

from __future__ import annotations

from pathlib import Path

import yaml
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from hhel_analysis.bag_reader import read_messages
from hhel_msgs_py import contract
from hhel_msgs_py.node import LATCHED_QOS, HhelNode


class MonitorNode(HhelNode):
    """Latest /hhel/status and the latest step seen on /clock; publisher of /hhel/faults."""

    node_name = "monitor"

    def __init__(self, cli_args: list[str] | None = None, context=None) -> None:
        super().__init__(cli_args, context)
        self.rate = self.base_scenario.control_rate
        self.step = 0
        self.timing: dict = {}
        self.faults = self.create_publisher(String, contract.FAULTS, LATCHED_QOS)
        self.write_failure = ""
        """Why the recorder could not write the bag, as it said on /hhel/faults ("" if it did not)."""
        self.create_subscription(String, contract.FAULTS, self.on_fault, LATCHED_QOS)
        self.create_subscription(String, contract.TIMING, self.on_timing, LATCHED_QOS)
        self.plant_timing: dict[int, dict] = {}
        for number in contract.locomotives(self.locomotive_count):
            if number is not None:
                self.create_subscription(String, contract.in_locomotive(contract.TIMING, number),
                                         lambda m, n=number: self.plant_timing.update({n: yaml.safe_load(m.data)}),
                                         LATCHED_QOS)
        self.create_subscription(Clock, contract.CLOCK, self.on_clock,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)

    def report_fault(self, node: str, event: str, code: int | None = None) -> None:
        """/hhel/faults: node process `node` (FQN) `exited` with `code` or was `respawned`."""
        self.get_logger().error(f"{node} {event}" + (f" with code {code}" if code is not None else ""))
        self.publish(self.faults, self.messages.text(contract.fault_text(node, event, code)))

    def on_fault(self, message: String) -> None:
        """/hhel/faults: keep the recorder's write-failed reason."""
        report = yaml.safe_load(message.data)
        if report.get("event") == contract.WRITE_FAILED:
            self.write_failure = str(report.get("reason"))

    def on_timing(self, message: String) -> None:
        """The plant's wall-clock timing of the run (contract.timing_text)."""
        self.timing = yaml.safe_load(message.data)

    def on_clock(self, data: bytes) -> None:
        """Latest step k of the run (/clock taken serialized: in composed mode this runs on the
        lock-step's thread, each step)."""
        self.step = contract.step_of_cdr(data, self.rate)

    def hear_from_bag(self, bag: Path) -> bool:
        """Take the run's last /hhel/status and /hhel/timing from the closed `bag` (the recorder
        recorded them): for node processes that exited before this monitor heard the run end (a
        short run can end before it discovered the plant). True if the last status is the end
        (finished or error)."""
        messages = read_messages(bag, {contract.STATUS, contract.TIMING})
        if not messages.get(contract.STATUS):
            return False
        status = yaml.safe_load(messages[contract.STATUS][-1].data)
        if status.get("state") not in ("finished", "error"):
            return False
        self.run_status = status
        if messages.get(contract.TIMING):
            self.timing = yaml.safe_load(messages[contract.TIMING][-1].data)
        return True

    def run_timing(self) -> dict:
        """/hhel/timing; a consist's with `plants`: {locomotive: /locoN/hhel/timing}."""
        return self.timing | ({"plants": dict(sorted(self.plant_timing.items()))} if self.plant_timing else {})

    @property
    def state(self) -> str:
        """waiting, running, finished or error."""
        return str(self.run_status.get("state"))

    @property
    def status(self) -> dict:
        """The plant's latest /hhel/status (HhelNode follows it)."""
        return self.run_status
