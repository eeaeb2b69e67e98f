"""Plant node: the whole locomotive, stepping in lock-step with every axle's controller.

Step k: publish /clock, the measurements (/locomotive/velocity, /locomotive/acceleration,
/axleN/motor_state) and the truth (/locomotive/odometry, /axleN/truth) of t_k; wait for the
/axleN/torque_cmd of step k from every controlled axle; integrate to t_{k+1}. Step 0 is taken
only once every endpoint of the graph is matched and every node has announced itself on
/hhel/ready. After the last period the state at t_N is published, the run waits for the
commands of step N (so every node has seen it) and reports `finished` on /hhel/status.
A command that does not arrive within `command_timeout` seconds of wall-clock time ends the
run with an error naming the axle and the node (exit code 3); so does a non-finite command.

Real-time mode (`realtime:=true`, hardware-in-the-loop style): the plant steps on a wall-clock
timer at the control rate instead of waiting. Each period it applies the commands of the step
that arrived in time and, for an axle whose command did not, the last command applied (a
traction converter holds its torque reference); a late command is dropped. Late commands are
counted per axle, raise WARN on /diagnostics and go into /hhel/timing with the deadline-miss
rate and the number of ticks that came more than 1.5 periods after the previous one (the
plant itself late).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from std_msgs.msg import String

from hhel_bringup.reference import build_plant
from hhel_msgs_py import cdr, contract
from hhel_msgs_py.node import LATCHED_QOS, HhelNode
from hhel_plant.health import DIAGNOSTICS_PERIOD, SKID_MARGIN, HealthMonitor
from hhel_plant.outputs import plant_messages

EXIT_FAILED = 3


class PlantNode(HhelNode):
    """The lock-step plant simulator."""

    def __init__(self, cli_args: list[str] | None = None, context=None) -> None:
        super().__init__("plant", cli_args, context)
        scenario = self.scenario_with_parameters(("locomotive", "sensors"), {
            "duration": "simulated time of the run [s]",
            "plant_substeps": "RK4 sub-steps per control period",
            "initial_vehicle_speed": "train speed at t = 0 [m/s]",
        })
        count = scenario.locomotive.axle_count
        self.controlled = tuple(self.declare_value("axles", list(range(1, count + 1)), "axles with a controller"))
        if not self.controlled or any(not 1 <= a <= count for a in self.controlled):
            raise ValueError(f"parameter axles: {list(self.controlled)} must name axles 1..{count}")
        self.command_timeout = self.declare_value("command_timeout", 5.0, "wall-clock wait for a command [s]")
        self.realtime = self.declare_value(
            "realtime", False, "step on the wall clock at the control rate; a command that misses its period is "
            "replaced by the last one applied, as a traction converter holds its torque reference")
        self.health = HealthMonitor(
            count,
            self.declare_value("warn_creep_margin", scenario.gains["ablf"].kb, "WARN when v_s > v_opt + this [m/s]"),
            self.declare_value("skid_creep_margin", SKID_MARGIN, "ERROR (skid) when v_s > v_opt + this [m/s]"),
            self.declare_value("diagnostics_period", DIAGNOSTICS_PERIOD, "steps between /diagnostics"),
        )
        self.scenario = scenario
        self.plant = build_plant(scenario)
        self.rate = scenario.control_rate
        self.commander = contract.commanding_node(self.stack)
        self.step_index = 0
        self.commands: dict[int, float] = {}
        self.started = False
        self.ready: set[str] = set()
        self.created = self.steady.now()
        self.last_progress = self.steady.now()

        per_axle = [contract.axle_topic(a, t) for a in range(1, count + 1) for t in (contract.MOTOR_STATE, contract.TRUTH)]
        self.publishers_by_topic = {
            topic: self.step_publisher(topic)
            for topic in (contract.CLOCK, contract.VELOCITY, contract.ACCELERATION, contract.ODOMETRY, *per_axle)
        }
        self.diagnostics = self.step_publisher(contract.DIAGNOSTICS)
        for axle in self.controlled:
            self.step_subscription(
                contract.axle_topic(axle, contract.TORQUE_CMD), lambda m, a=axle: self.on_command(a, m)
            )
        self.status = self.create_publisher(String, contract.STATUS, LATCHED_QOS)
        self.timing = self.create_publisher(String, contract.TIMING, LATCHED_QOS)
        self.step_seconds: list[float] = []
        self.step_started = 0.0
        self.held = np.zeros(count)
        self.overruns = 0
        self.ticks = 0
        self.last_tick = 0.0
        scenario_text = Path(scenario.source).read_text()
        self.publish(self.create_publisher(String, contract.SCENARIO, LATCHED_QOS), self.messages.text(scenario_text))
        self.create_subscription(String, contract.READY, lambda m: self.ready.add(m.data), LATCHED_QOS)
        self.expected_nodes = set(contract.graph_nodes(self.stack, self.controlled, self.record)) - {contract.PLANT}
        self.startup_timer = self.create_timer(0.02, self.try_start, clock=self.steady)
        self.watchdog = self.create_timer(0.1, self.check_progress, clock=self.steady)
        self.report_status("waiting")

    def axles(self) -> tuple[int, ...]:
        """The controlled axles (for the expected matches)."""
        return self.controlled

    def try_start(self) -> None:
        """Take step 0 once the whole graph is matched and ready."""
        if self.started or self.done.done():  # an expiry queued before the timer was destroyed
            return
        waiting_for = self.expected_nodes - self.ready
        if self.unmatched() or waiting_for:
            self.last_progress = self.steady.now()
            if (self.steady.now() - self.created).nanoseconds * 1e-9 > self.startup_timeout:
                self.fail(f"graph not ready within {self.startup_timeout} s: waiting for {sorted(waiting_for)}, "
                          f"unmatched {self.unmatched()}")
            return
        self.destroy_timer(self.startup_timer)
        self.started = True
        self.report_status("running")
        if self.realtime:
            self.create_timer(1.0 / self.rate, self.tick, clock=self.steady)
        self.publish_step()

    def publish_step(self) -> None:
        """Everything the plant publishes at t_k."""
        self.step_started = time.perf_counter()
        k, plant = self.step_index, self.plant
        truth = plant.truth()
        for topic, message in plant_messages(self.messages, k, self.rate, plant, plant.measure(), truth):
            self.publish(self.publishers_by_topic[topic], message)
        entries = self.health.update(k, truth)
        if entries is not None:
            self.publish(self.diagnostics, self.messages.diagnostics(k, self.rate, entries))

    def on_command(self, axle: int, message: bytes) -> None:
        """Collect the torque command of one axle of the current step (a late one is dropped); in
        lock-step, advance once every controlled axle's is in."""
        if not self.started or self.done.done() or contract.step_of_cdr(message, self.rate) != self.step_index:
            return
        self.commands[axle] = cdr.read_torque_command(message)
        if len(self.commands) < len(self.controlled):
            return
        self.step_seconds.append(time.perf_counter() - self.step_started)
        if not self.realtime:
            self.advance()

    def tick(self) -> None:
        """Real-time mode, every control period of wall-clock time: advance with the commands that
        arrived, the last applied one for each axle whose command did not."""
        if self.done.done():
            return
        late = np.zeros(self.plant.parameters.axle_count, dtype=bool)
        for axle in self.controlled:
            late[axle - 1] = axle not in self.commands
        self.health.record_late(late)
        self.ticks += 1
        now = time.perf_counter()
        if self.ticks > 1 and now - self.last_tick > 1.5 / self.rate:
            self.overruns += 1  # a period passed without a tick: the plant itself was late
        self.last_tick = now
        self.advance()

    def advance(self) -> None:
        """Apply this step's commands over one period and publish the next step (or finish)."""
        self.last_progress = self.steady.now()
        if self.step_index == self.scenario.step_count:
            self.finish()
            return
        command = self.held.copy()
        for a, torque in self.commands.items():
            command[a - 1] = torque
        self.held = command
        self.commands = {}
        try:
            report = self.plant.step(command)
        except ValueError as error:
            self.fail(f"t = {self.plant.time:.3f} s: {error}")
            return
        self.health.record_saturation(report.saturated)
        self.step_index += 1
        self.publish_step()

    def check_progress(self) -> None:
        """Watchdog (lock-step): end the run if a controlled axle's command is overdue."""
        if not self.started or self.done.done() or self.realtime:
            return
        if (self.steady.now() - self.last_progress).nanoseconds * 1e-9 <= self.command_timeout:
            return
        missing = [a for a in self.controlled if a not in self.commands]
        errors = {a: f"no torque command from {contract.axle_namespace(a)}/{self.commander}" for a in missing}
        entries = self.health.entries(self.plant.truth(), errors)
        self.publish(self.diagnostics, self.messages.diagnostics(self.step_index, self.rate, entries))
        names = ", ".join(f"axle {a} ({contract.axle_namespace(a)}/{self.commander})" for a in missing)
        self.fail(f"no torque command for step {self.step_index} (t = {self.plant.time:.3f} s) "
                  f"from {names} within {self.command_timeout} s")

    def report_status(self, state: str, message: str = "") -> None:
        """Latched /hhel/status."""
        self.publish(self.status, self.messages.text(contract.status_text(state, self.step_index, message)))

    def report_timing(self) -> None:
        """Latched /hhel/timing: wall time per step, from publishing step k to its last command; in
        real-time mode also the late commands per axle, the deadline-miss rate and plant overruns."""
        extra: dict = {"sim_steps": self.step_index}
        if self.realtime:
            late = [int(self.health.late_commands[a - 1]) for a in self.controlled]
            periods = max(1, self.ticks) * len(self.controlled)
            extra |= {"realtime": True, "late_commands": late, "deadline_miss_rate": sum(late) / periods,
                     "plant_overruns": self.overruns}
        self.publish(self.timing, self.messages.text(contract.timing_text(self.step_seconds, extra)))

    def finish(self) -> None:
        """The scenario ran to its end."""
        self.report_timing()
        self.report_status("finished")
        saturated = self.health.saturated_periods.tolist()
        self.get_logger().info(f"finished {self.step_index} steps; saturated periods {saturated}")
        self.done.set_result(0)

    def fail(self, reason: str) -> None:
        """End the run with an error."""
        self.get_logger().error(reason)
        self.report_timing()
        self.report_status("error", reason)
        if not self.done.done():
            self.done.set_result(EXIT_FAILED)
