"""Plant node: the whole locomotive, stepping in lock-step with every axle's controller.

Step k: publish /clock, the measurements (/locomotive/velocity, /locomotive/acceleration,
/axleN/motor_state; /locomotive/demand when the scenario has a demand schedule) and the truth
(/locomotive/odometry, /locomotive/truth) of t_k; wait for the /axleN/torque_cmd of step k from every
controlled axle; integrate to t_{k+1}. Step 0 is taken
once the ROS graph shows the run ready (hhel_plant.stepping: every node of the stack there, the
plant's publishers matched to every subscriber) and each command topic has exactly its
commanding node as publisher. After the last period the state at t_N is published, the run
waits for the commands of step N (so every node has seen it) and reports `finished`.

Commands (hhel_plant.failsafe, docs/faults.md):
- a command that is not finite is rejected: the axle gets the fail-safe torque for that period;
- a command beyond the motor's limits is saturated (Locomotive.limit_torque);
- a command whose stamp is not the current step (stale, future) or repeats one is ignored;
- while a topic /axleN/torque_cmd has any publisher but /axleN/<commanding node> (another
  process in the domain), none of its commands is applied: rclpy gives no publisher identity
  per message, so a topic with two writers cannot be trusted at all;
all counted per axle on /diagnostics.
In lock-step a late command is no fault: the sim waits (a step nobody answers for `hang_timeout`
ends the run as hung, hhel_plant.stepping). An axle faults when the orchestrator reports on
/hhel/faults that one of its nodes died, when one of them leaves the ROS graph (a node of
another host or of the user's own, which no supervisor watches; DDS notices within the node's
lease), or when a foreign publisher appears. With `fault_policy:=fail-safe` (default) the
axle goes to the fail-safe torque law (ERROR on /diagnostics naming the node or publisher) and
the other axles run on without waiting for it; it is handed back to its controller once its
nodes deliver commands again (respawned, or no longer foreign-driven) and the fail-safe torque
has reached zero, so the controller restarts from zero torque and creep as at standstill.
With `fault_policy:=stop` the run ends with an error instead (exit code 3). The recorder's
`write-failed` on /hhel/faults (it cannot write the bag) ends the run with an error, cause
`write`, whatever the policy: a run that is not recorded is not worth going on with.

Sanders (scenario section `sanding`): the plant also takes /locomotive/sand_cmd of step k from
the sander node /locomotive/sander (one 0 or 1 per bogie) and applies it over [t_k, t_{k+1}];
in lock-step it waits for it as for the torque commands. A sand command that is not one 0 or 1
per bogie gives no sand for its period (counted rejected), one stamped for another step or
repeating one is ignored (counted); a dead sander (on /hhel/faults, or gone from the graph) is
a fault: no sand and no wait for it until it commands again (with `fault_policy:=stop` the run
ends). Without a command no bogie sands.

Real-time mode (`realtime:=true`, hardware-in-the-loop style): the plant steps on a wall-clock
timer at the control rate instead of waiting. Each period it applies the commands of the step
that arrived in time and, for an axle whose command did not, the last command applied (a
traction converter holds its torque reference); a late command is dropped. Late commands are
counted per axle, raise WARN on /diagnostics and go into /hhel/timing with the deadline-miss
rate and the number of ticks that came more than 1.5 periods after the previous one (the
plant itself late). An axle without any command (late ones included) for `command_timeout`
faults as above. A sand command that misses its period gives no sand for it (counted late).

Consist (hhel_plant.train): the plant of locomotive N runs in namespace /locoN, its topics under
/locoN, its own status and timing on /locoN/hhel/status and /locoN/hhel/timing. It takes step k
when the train's state of step k (/train/odometry, /train/acceleration) is in (step 0 once its
own locomotive is ready too), and after integrating the period it
publishes the locomotive's mean tractive force (/locoN/locomotive/traction) and waits for the
next state. The train node publishes /clock and ends the run. Real-time mode is for a single
locomotive only.
"""

from __future__ import annotations

import math
import time

import numpy as np
import yaml
from std_msgs.msg import String

from hhel_core.signals import COMMAND, bogie_count
from hhel_msgs_py import cdr, contract
from hhel_msgs_py.convert import AxleDiagnostic
from hhel_msgs_py.graph import group_names
from hhel_msgs_py.node import LATCHED_QOS
from hhel_msgs_py.parameters import REALTIME, Entry, Parameter, Section
from hhel_plant.failsafe import FailSafeSettings, fail_safe_torque
from hhel_plant.health import DIAGNOSTICS_PERIOD, SKID_MARGIN, HealthMonitor, diagnostics_steps
from hhel_plant.locomotive import Truth
from hhel_plant.outputs import step_inputs, truth_message
from hhel_plant.stepping import SteppingNode
from hhel_spec.build import build_plant
from hhel_spec.scenario import Scenario

FAULT_POLICIES = ("fail-safe", "stop")
PRESENCE_PERIOD = 0.5
"""[s of wall-clock time] between two looks at which of the axles' nodes are in the graph."""
UNIDENTIFIED = "unidentified publisher"
"""A publisher whose node name discovery has not delivered yet: untrusted until it has."""


class PlantNode(SteppingNode):
    """The lock-step plant simulator."""

    node_name = "plant"
    namespaces = "/ (in a consist, locomotive N's plant: /locoN, -r __ns:=/locoN)"
    per_locomotive = True

    @classmethod
    def parameters(cls, scenario: Scenario, leading: dict) -> list[Entry]:
        """Real time or lock-step, fault handling, the health margins, the locomotive, its sensors
        and the fail-safe law."""
        return super().parameters(scenario, leading) + [
            REALTIME,
            Parameter("command_timeout", 2.0, "real time: wall-clock time [s] without a command before an axle faults"),
            Parameter("fault_policy", "fail-safe", "on an axle fault: fail-safe torque on it, or stop the run",
                      FAULT_POLICIES),
            Parameter("warn_creep_margin", lambda s: s.creep_barrier, "WARN when v_s > v_opt + this [m/s]"),
            Parameter("skid_creep_margin", SKID_MARGIN, "ERROR (skid) when v_s > v_opt + this [m/s]"),
            Parameter("diagnostics_period", DIAGNOSTICS_PERIOD, "sim time between periodic /diagnostics [s]"),
            Section("locomotive"),
            Section("sensors"),
            Section("fail_safe", FailSafeSettings()),
        ]

    @classmethod
    def topics(cls, namespace: str, values: dict, scenario: Scenario) -> tuple[list[str], list[str]]:
        """The topology's, and its own status, timing and (single locomotive) scenario."""
        reads, writes = super().topics(namespace, values, scenario)
        own = contract.split_locomotive(namespace)[0] if scenario.consist is not None else None
        latched = [contract.in_locomotive(topic, own) for topic in (contract.STATUS, contract.TIMING)]
        return reads, writes + latched + ([] if own else [contract.SCENARIO])

    def __init__(self, cli_args: list[str] | None = None, context=None) -> None:
        super().__init__(cli_args, context)
        values, scenario = self.parameter_values, self.scenario
        count = scenario.locomotive.axle_count
        self.command_timeout = values["command_timeout"]
        if not (math.isfinite(self.command_timeout) and self.command_timeout > 0):
            raise ValueError(f"parameter command_timeout: must be a positive number of seconds, "
                             f"got {self.command_timeout}")
        self.fault_policy = values["fault_policy"]
        self.fail_safe_settings = values["fail_safe"]
        self.health = HealthMonitor(count, values["warn_creep_margin"], values["skid_creep_margin"],
                                    diagnostics_steps(values["diagnostics_period"], scenario.control_rate))
        self.consist = scenario.consist is not None
        if self.consist and self.locomotive is None:
            raise ValueError(f"scenario {scenario.name} is a consist: each plant runs in namespace /locoN")
        if self.consist and self.realtime:
            raise ValueError("parameter realtime: a consist steps in lock-step with its train node only")
        self.plant = build_plant(scenario, self.locomotive)
        self.waiting_for_train = self.consist
        """In a consist: the period is integrated and the train's next state not yet in."""
        self.rate = scenario.control_rate
        self.commander = self.wiring.commander
        self.step_index = 0
        self.commands: dict[int, float | None] = {}
        """Axle -> this step's command [N m]; None for a rejected (non-finite) one."""
        self.last_progress = time.monotonic()
        self.measured_creep = np.zeros(count)
        self.fault_step: dict[int, int] = {}
        self.faults: list[dict] = []
        """Every axle fault of the run: axle, step, reason, resumed_step (None while in fail-safe)."""
        self.open_faults: dict[int, dict] = {}
        self.alive: set[int] = set()
        """Axles in fail-safe whose commanding node has sent a command since the fault."""
        self.resumed_at: dict[int, int] = {}
        self.dead_nodes: set[str] = set()
        self.trust: dict[int, tuple[int, str | None]] = {}
        self.last_command = dict.fromkeys(self.controlled, time.monotonic())
        self.sander = None if self.wiring.sander is None else contract.sander_name(self.locomotive)
        """FQN of the locomotive's sander node (None without sanders)."""
        self.sand: np.ndarray | None = None
        """The valves of the current step once the sander's command is in (bool per bogie; a
        rejected command: all shut); None before, and without a sander."""
        self.sander_fault: dict | None = None
        """The open fault of the sander (no sand meanwhile), as in `faults`."""
        self.sander_alive = False
        """The faulted sander has sent a command since the fault."""
        self.sander_resumed_at = 0
        """The step from which a recovered sander's commands count (earlier ones: catching up)."""
        self.bogies = bogie_count(count)
        self.sand_commands = dict.fromkeys(("rejected_commands", "ignored_commands", "late_commands"), 0)
        """Sand commands refused (not one 0 or 1 per bogie; stale, future, repeated) or, in real time, missed."""

        motor_states = [contract.axle_topic(a, contract.MOTOR_STATE) for a in range(1, count + 1)]
        clock = () if self.consist else (contract.CLOCK,)
        measured = tuple(contract.signal_topic(signal) for signal in contract.locomotive_signals(self.wiring))
        self.publishes_demand = contract.DEMAND in measured
        """The run carries the driver's demand (the scenario has a demand schedule)."""
        topics = (*clock, *measured, contract.ODOMETRY, *motor_states, contract.TRUTH)
        self.publishers_by_topic = {topic: self.step_publisher(topic) for topic in topics}
        self.diagnostics = self.step_publisher(contract.DIAGNOSTICS)
        self.command_topics = {axle: contract.axle_topic(axle, contract.TORQUE_CMD, self.locomotive)
                               for axle in self.controlled}
        self.command_readers = {axle: cdr.SignalReader(COMMAND, axle, 1) for axle in self.controlled}
        for axle, topic in self.command_topics.items():
            self.step_subscription(topic, lambda m, a=axle: self.on_command(a, m))
        if self.sander is not None:
            self.step_subscription(contract.SAND_CMD, self.on_sand_command)
        if self.consist:
            self.traction = self.step_publisher(contract.TRACTION)
            self.inputs(contract.TRAIN_STATE, self.on_train_state)
        own = self.locomotive if self.consist else None
        self.status = self.create_publisher(String, contract.in_locomotive(contract.STATUS, own), LATCHED_QOS)
        self.timing = self.create_publisher(String, contract.in_locomotive(contract.TIMING, own), LATCHED_QOS)
        self.step_seconds = np.zeros(scenario.step_count + 1)
        """Wall time [s] of each step, from publishing it to its last command (preallocated: a
        long run's memory stays flat)."""
        self.timed_steps = 0
        self.step_started = 0.0
        self.records: tuple[int, Truth, list[AxleDiagnostic] | None] | None = None
        """(k, truth, /diagnostics entries or None) of the step published last, until publish_records."""
        self.began: float | None = None
        """perf_counter() [s] at step 0 (None before it)."""
        self.held = np.zeros(count)
        self.overruns = 0
        self.ticks = 0
        self.last_tick = 0.0
        if not self.consist:  # a consist's train node publishes it
            scenario_publisher = self.create_publisher(String, contract.SCENARIO, LATCHED_QOS)
            self.publish(scenario_publisher, self.messages.text(scenario.text))
        self.axle_outputs = {axle: {f"{contract.axle_namespace(axle, self.locomotive)}/{node.role}":
                                    contract.signal_topic_of(node.output.name, axle, self.locomotive)
                                    for node in self.wiring.nodes} for axle in self.controlled}
        """Axle -> {node FQN: the topic it publishes}: each node of the axle, as the graph shows it."""
        self.expected_outputs = {node: topic for outputs in self.axle_outputs.values()
                                 for node, topic in outputs.items()}
        self.sand_topic = contract.in_locomotive(contract.SAND_CMD, self.locomotive)
        if self.sander is not None:
            self.expected_outputs[self.sander] = self.sand_topic
        self.pending_train_state: tuple[int, dict[str, bytes]] | None = None
        """A consist's train state of step 0, if it came before this locomotive was ready."""
        self.last_presence = 0.0
        self.watchdog = self.create_timer(0.1, self.check_progress, clock=self.steady)
        self.free_run = self.create_timer(0.0, self.try_advance, clock=self.steady)
        """Steps the plant while no axle is under control (every one in fail-safe)."""
        self.free_run.cancel()
        self.report_status("waiting")

    def start_patterns(self, missing: list[str]) -> list[str]:
        """'/axle*' (a consist's '/locoN/axle*') for the nodes of every axle when none of them is
        there yet, any other missing node by name."""
        axle_nodes = set(self.expected_outputs)
        if len(self.controlled) < self.scenario.locomotive.axle_count or not axle_nodes <= set(missing):
            return missing
        every = f"'{contract.locomotive_namespace(self.locomotive)}/axle*'"
        return [every] + [node for node in missing if node not in axle_nodes]

    def awaited(self) -> set[int]:
        """Axles whose command of the current step the plant waits for (not in fail-safe)."""
        return set(self.controlled) - set(self.health.faults)

    def sander_awaited(self) -> bool:
        """The plant takes the sander's command each step (it has one, and it is not faulted)."""
        return self.sander is not None and self.sander_fault is None

    def awaiting_sand(self) -> bool:
        """Lock-step: the sander's command of the current step is not in yet."""
        return self.sander_awaited() and self.sand is None

    def step_publishers(self) -> list:
        """Every per-step publisher of the plant."""
        return [*self.publishers_by_topic.values(), self.diagnostics, *([self.traction] if self.consist else [])]

    def problems(self) -> list[str]:
        """Each command topic is published by its commanding node only (the topics whose publisher
        discovery has not named yet in one line)."""
        verdicts = {verdict for axle in self.controlled if (verdict := self.trust_verdict(axle))}
        unnamed = [self.command_topics[axle] for axle in self.controlled
                   if f"{UNIDENTIFIED} on {self.command_topics[axle]}" in verdicts]
        named = sorted(verdict for verdict in verdicts if not verdict.startswith(UNIDENTIFIED))
        return named + ([f"{UNIDENTIFIED} on {group_names(unnamed)}"] if unnamed else [])

    def begin(self) -> None:
        """Step 0: publish it (in a consist: take the train's state of step 0, or wait for it)."""
        self.last_progress = time.monotonic()
        self.began = time.perf_counter()
        if self.realtime:
            self.create_timer(1.0 / self.rate, self.tick, clock=self.steady)
        self.last_command = dict.fromkeys(self.controlled, time.monotonic())
        if not self.consist:
            self.publish_step()
        elif self.pending_train_state is not None:
            self.on_train_state(*self.pending_train_state)

    def current_step(self) -> int:
        """k of the step being taken."""
        return self.step_index

    def on_train_state(self, step: int, messages: dict[str, bytes]) -> None:
        """Consist: the train's state at t_k; take step k on it (kept until this plant is ready)."""
        if not self.started:
            self.pending_train_state = (step, messages)
            return
        if step != self.step_index or not self.waiting_for_train or self.done.done():
            return
        distance, speed = cdr.read_odometry(messages[contract.TRAIN_ODOMETRY])
        self.plant.couple(speed, distance, cdr.read_vector(messages[contract.TRAIN_ACCELERATION])[0])
        self.waiting_for_train = False
        self.last_progress = time.monotonic()
        self.publish_step()
        if not self.awaited():
            self.try_advance()

    def publish_step(self) -> None:
        """The inputs of step k (t_k): the clock and the measurements; its records wait (publish_records)."""
        self.step_started = time.perf_counter()
        k, plant = self.step_index, self.plant
        truth = plant.truth()
        measurement = plant.measure()
        self.measured_creep = (measurement.motor_speed * plant.parameters.speed_per_motor_speed
                               - measurement.vehicle_speed)
        for topic, message in step_inputs(self.messages, k, self.rate, plant, measurement,
                                          demand=self.publishes_demand, clock=not self.consist):
            self.publish(self.publishers_by_topic[topic], message)
        self.records = (k, truth, self.health.update(k, truth))

    def publish_records(self) -> None:
        """The records of the step published last, once: its truth and, when due, /diagnostics.
        They go out when the step's commands are in (at its tick in real time if they are not),
        not with its inputs: no axle's node reads them, and ahead of the answers they took the
        executor's thread from the axles (a periodic report: the plant's build and the deliveries
        to sixteen cold-start nodes and the recorder, a late period in real time after most)."""
        if self.records is None:
            return
        (k, truth, entries), self.records = self.records, None
        truth_bytes = truth_message(self.messages, k, self.rate, self.plant, truth)
        self.publish(self.publishers_by_topic[contract.TRUTH], truth_bytes)
        if entries is not None:
            self.publish(self.diagnostics, self.messages.diagnostics(k, self.rate, entries, self.locomotive))

    def on_shutdown(self, executor) -> None:
        """Stopped mid-run (SIGINT, SIGTERM, the orchestrator's stop): the last step's records go
        out before the report, so the bag has the truth of every step whose inputs it has."""
        self.publish_records()

    # commands -----------------------------------------------------------------------------
    def trust_verdict(self, axle: int) -> str | None:
        """Why the commands on /axleN/torque_cmd cannot be trusted now (a publisher other than the
        commanding node, or one not yet identified), or None. Re-checked whenever the number of
        matched publishers changes (a C call per command; the graph query only then)."""
        count = self.matched_publishers(self.command_topics[axle])
        cached = self.trust.get(axle)
        if cached is not None and cached[0] == count:
            return cached[1]
        topic = self.command_topics[axle]
        expected = f"{contract.axle_namespace(axle, self.locomotive)}/{self.commander}"
        names = [f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in self.get_publishers_info_by_topic(topic)]
        if len(names) != count or any("_NODE_NAME_UNKNOWN_" in name for name in names):
            return f"{UNIDENTIFIED} on {topic}"  # discovery not complete yet: ask again next time
        others = sorted({name for name in names if name != expected})
        if others:
            verdict = f"foreign publisher {', '.join(others)} on {topic} (only {expected} may drive axle {axle})"
        elif names.count(expected) > 1 and expected not in self.dead_nodes:
            verdict = f"a second node named {expected} publishes {topic}"
        else:
            verdict = None  # after a respawn the dead instance lingers in discovery until its lease ends
        self.trust[axle] = (count, verdict)
        return verdict

    def on_command(self, axle: int, message: bytes) -> None:
        """Take the torque command of one axle for the current step, or refuse it (counted); in
        lock-step, advance once every awaited axle's is in."""
        if not self.started or self.done.done():
            return
        verdict = self.trust_verdict(axle)
        if verdict:
            self.health.record_refused(axle, "ignored_commands")
            self.fault(axle, verdict)
            return
        step = contract.step_of_cdr(message, self.rate)
        self.last_command[axle] = time.monotonic()  # the node is alive, even if this command comes late
        if axle in self.health.faults:
            if step > self.fault_step[axle]:  # a step published after the fault: the node works again
                self.alive.add(axle)
            return
        if step != self.step_index or axle in self.commands:
            catching_up = step < self.resumed_at.get(axle, 0)
            late = self.realtime and step < self.step_index  # counted as late at its tick
            if not (catching_up or late):
                self.health.record_refused(axle, "ignored_commands")
            return
        (torque,) = self.command_readers[axle](message)
        if not math.isfinite(torque):
            self.health.record_refused(axle, "rejected_commands")
            self.commands[axle] = None
        else:
            self.commands[axle] = torque
        if self.realtime and self.awaited() <= set(self.commands):
            self.record_step_time()
            self.publish_records()
        self.try_advance()

    def on_sand_command(self, message: bytes) -> None:
        """Take the sander's command of the current step (one that is not one 0 or 1 per bogie: no
        sand, counted as rejected), or ignore it (counted); in lock-step, advance once it and
        every awaited axle's command are in."""
        if not self.started or self.done.done():
            return
        step = contract.step_of_cdr(message, self.rate)
        if self.sander_fault is not None:
            self.sander_alive = self.sander_alive or step > self.sander_fault["step"]
            return
        if step != self.step_index or self.sand is not None:
            catching_up = step < self.sander_resumed_at
            late = self.realtime and step < self.step_index  # counted as late at its tick
            if not (catching_up or late):
                self.sand_commands["ignored_commands"] += 1
            return
        valves = cdr.read_sand_command(message)
        if len(valves) != self.bogies or any(valve not in (0.0, 1.0) for valve in valves):
            if not self.sand_commands["rejected_commands"]:
                self.get_logger().error(f"{self.sander}: sand command {list(valves)} of step {step} rejected (not one "
                                        f"0 or 1 per bogie, {self.bogies}): no sand for its period; the next such "
                                        "commands are only counted")
            self.sand_commands["rejected_commands"] += 1
            valves = (0.0,) * self.bogies
        self.sand = np.array(valves) == 1.0
        self.try_advance()

    def record_step_time(self) -> None:
        """The current step's wall time, from publishing it to its last command."""
        if self.timed_steps < len(self.step_seconds):
            self.step_seconds[self.timed_steps] = time.perf_counter() - self.step_started
            self.timed_steps += 1

    def try_advance(self) -> None:
        """Lock-step: advance once every awaited axle's command of the step is in, and the sander's
        (at once when neither an axle nor the sander is awaited, on the free-run timer)."""
        if self.realtime or not self.started or self.done.done() or self.waiting_for_train \
                or not self.awaited() <= set(self.commands) or self.awaiting_sand():
            return
        self.record_step_time()
        self.advance()
        if self.consist or self.awaited() or self.sander_awaited() or self.done.done():
            # a consist's next step comes with the train's state, a sander's command calls again
            self.free_run.cancel()
        elif self.free_run.is_canceled():
            self.free_run.reset()

    def tick(self) -> None:
        """Real-time mode, every control period of wall-clock time: advance with the commands that
        arrived, the last applied one for each awaited axle whose command did not."""
        if self.done.done():
            return
        late = np.zeros(self.plant.parameters.axle_count, dtype=bool)
        for axle in self.awaited():
            late[axle - 1] = axle not in self.commands
        self.health.record_late(late)
        self.sand_commands["late_commands"] += self.awaiting_sand()
        self.ticks += 1
        now = time.perf_counter()
        if self.ticks > 1 and now - self.last_tick > 1.5 / self.rate:
            self.overruns += 1  # a period passed without a tick: the plant itself was late
        self.last_tick = now
        self.advance()

    def advance(self) -> None:
        """Apply this step's commands over one period (the fail-safe law for axles in fail-safe
        and rejected commands), hand recovered axles back and publish the next step (or finish)."""
        self.last_progress = time.monotonic()
        self.publish_records()
        if self.step_index == self.scenario.step_count:
            self.finish()
            return
        command = self.held.copy()
        for axle, torque in self.commands.items():
            if torque is not None:
                command[axle - 1] = torque
        self.held = command.copy()
        safe = sorted(set(self.health.faults) | {a for a, t in self.commands.items() if t is None})
        if safe:
            index = np.array(safe) - 1
            command[index] = fail_safe_torque(self.plant.applied_torque[index], self.measured_creep[index],
                                              self.scenario.control_period, self.fail_safe_settings)
            self.health.record_fail_safe(safe)
        self.commands = {}
        sand, self.sand = self.sand, None
        try:
            report = self.plant.step(command, sand)
        except ValueError as error:
            self.fail(f"t = {self.plant.time:.3f} s: {error}")
            return
        self.health.record_saturation(report.saturated)
        self.step_index += 1
        self.hand_back()
        if self.consist:
            self.waiting_for_train = True
            period = self.step_index - 1
            self.publish(self.traction, self.messages.traction(period, self.rate, self.plant.mean_traction))
        else:
            self.publish_step()

    def fail(self, reason: str, cause: str = "error") -> None:
        """SteppingNode.fail, the current step's records published first."""
        self.publish_records()
        super().fail(reason, cause)

    # faults -------------------------------------------------------------------------------
    def fault(self, axle: int, reason: str) -> None:
        """Axle `axle` lost its controller: fail-safe torque law (or, with policy stop, end the run).
        An axle already in fail-safe for an unidentified publisher gets the name once discovery has it."""
        if self.done.done():
            return
        if axle in self.health.faults:
            record = self.open_faults.get(axle)
            if record and record["reason"].startswith(UNIDENTIFIED) and not reason.startswith(UNIDENTIFIED):
                record["reason"] = reason
                self.health.faults[axle] = f"{contract.FAIL_SAFE}: {reason}"
            return
        if self.fault_policy == "stop":
            self.publish_records()  # the step's own report first: this one supersedes it
            entries = self.health.entries(self.plant.truth(), {axle: reason})
            message = self.messages.diagnostics(self.step_index, self.rate, entries, self.locomotive)
            self.publish(self.diagnostics, message)
            self.fail(f"axle {axle}: {reason} (fault policy stop)")
            return
        self.health.faults[axle] = f"{contract.FAIL_SAFE}: {reason}"
        self.fault_step[axle] = self.step_index
        self.alive.discard(axle)
        self.commands.pop(axle, None)
        where = {"locomotive": self.locomotive} if self.consist else {}
        self.open_faults[axle] = {**where, "axle": axle, "step": self.step_index, "reason": reason,
                                  "resumed_step": None}
        self.faults.append(self.open_faults[axle])
        self.get_logger().error(f"axle {axle}: fail-safe torque from step {self.step_index} "
                                f"(t = {self.plant.time:.3f} s): {reason}")
        self.try_advance()

    def fault_sander(self, reason: str) -> None:
        """The sander is lost: no sand from the current step on, and the lock-step no longer waits
        for it (until it commands again: hand_back); with policy stop, the run ends instead."""
        if self.done.done() or self.sander_fault is not None:
            return
        if self.fault_policy == "stop":
            self.fail(f"{self.sander}: {reason} (fault policy stop)")
            return
        where = {"locomotive": self.locomotive} if self.consist else {}
        self.sander_fault = {**where, "sander": self.sander, "step": self.step_index, "reason": reason,
                             "resumed_step": None}
        self.faults.append(self.sander_fault)
        self.sander_alive = False
        self.sand = None
        self.get_logger().error(f"{self.sander}: no sand from step {self.step_index} (t = {self.plant.time:.3f} s): "
                                f"{reason}")
        self.try_advance()

    def hand_back(self) -> None:
        """Axles in fail-safe whose commanding node delivers again and whose torque has ramped
        down to zero go back under control from the next step; so does a faulted sander that
        commands again."""
        if self.sander_fault is not None and self.sander_alive:
            self.sander_fault["resumed_step"] = self.sander_resumed_at = self.step_index
            self.sander_fault = None
            self.get_logger().info(f"{self.sander}: sanding back under its command from step {self.step_index}")
        for axle in sorted(self.alive & set(self.health.faults)):
            if self.plant.applied_torque[axle - 1] == 0.0 and self.trust_verdict(axle) is None:
                del self.health.faults[axle]
                self.alive.discard(axle)
                self.resumed_at[axle] = self.step_index
                self.last_command[axle] = time.monotonic()
                self.open_faults.pop(axle)["resumed_step"] = self.step_index
                self.get_logger().info(f"axle {axle}: back under control from step {self.step_index}")

    def on_fault_report(self, message: String) -> None:
        """/hhel/faults: from the orchestrator, an axle's node died (fault its axle at once) or was
        respawned; from the recorder, it cannot write the bag (end the run, cause write). Before
        step 0, a dead node's subscriptions count no more (HhelNode.on_fault_report)."""
        super().on_fault_report(message)
        report = yaml.safe_load(message.data)
        node, event = str(report.get("node")), report.get("event")
        if event == contract.WRITE_FAILED:
            self.fail(f"the recorder cannot write the bag: {report.get('reason')}", cause="write")
            return
        if event != "exited":
            return
        self.dead_nodes.add(node)
        self.trust.clear()
        if node == self.sander and self.started:
            self.fault_sander(f"node {node} exited with code {report.get('code')}")
            return
        try:
            axle = contract.axle_of_namespace(node.rsplit("/", 1)[0])
        except ValueError:
            return
        if contract.split_locomotive(node)[0] != self.locomotive:
            return
        if axle in self.controlled and self.started:
            self.fault(axle, f"node {node} exited with code {report.get('code')}")

    def check_progress(self) -> None:
        """Watchdog (steady clock): foreign command publishers, axle nodes that left the graph; in
        real time axles without a command for command_timeout, in lock-step a step nobody answers."""
        if not self.started or self.done.done():
            return
        for axle in self.controlled:
            verdict = self.trust_verdict(axle)
            if verdict:
                self.fault(axle, verdict)
        self.check_presence()
        if self.realtime:
            now = time.monotonic()
            for axle in [a for a in self.awaited() if now - self.last_command[a] > self.command_timeout]:
                self.fault(axle, f"no torque command from {self.commander_of(axle)} for step {self.step_index} "
                                 f"(t = {self.plant.time:.3f} s) within {self.command_timeout} s")
        elif not self.waiting_for_train:
            awaited = [self.commander_of(a) for a in self.awaited() if a not in self.commands]
            self.check_hang(self.last_progress, awaited + ([self.sander] if self.awaiting_sand() else []))

    def commander_of(self, axle: int) -> str:
        """FQN of the node that commands `axle`."""
        return f"{contract.axle_namespace(axle, self.locomotive)}/{self.commander}"

    def check_presence(self) -> None:
        """About every PRESENCE_PERIOD: an axle one of whose nodes has left the ROS graph faults
        (dead, as far as DDS can tell: a node no supervisor watches). A node is there while its
        output topic has a publisher: endpoints leave the graph with their node, reliably."""
        now = time.monotonic()
        if now - self.last_presence < PRESENCE_PERIOD:
            return
        self.last_presence = now
        for axle in self.awaited():
            gone = [(node, topic) for node, topic in self.axle_outputs[axle].items() if not self.graph.publishes(topic)]
            if gone:
                self.fault(axle, f"node {gone[0][0]} left the ROS graph (nothing publishes {gone[0][1]} any more)")
        if self.sander_awaited() and not self.graph.publishes(self.sand_topic):
            self.fault_sander(f"node {self.sander} left the ROS graph (nothing publishes {self.sand_topic} any more)")

    # the end ------------------------------------------------------------------------------
    def report_status(self, state: str, message: str = "", cause: str = "") -> None:
        """Latched /hhel/status."""
        text = contract.status_text(state, self.step_index, message, self.faults, cause)
        self.publish(self.status, self.messages.text(text))

    def report_timing(self) -> None:
        """Latched /hhel/timing: wall time per step, from publishing step k to its last command;
        the wall time [s] from step 0 to now (`lockstep_wall`: over the steps taken, the plant's
        integration after each step's last command included); the refused commands and
        fail-safe periods per axle; in real-time mode also the late commands per axle, the
        deadline-miss rate and plant overruns."""
        counts = self.health.counts
        extra: dict = {"sim_steps": self.step_index, "commands": {
            name: [int(counts[name][a - 1]) for a in self.controlled]
            for name in ("rejected_commands", "ignored_commands", "fail_safe_periods")}}
        if self.began is not None:
            extra["lockstep_wall"] = time.perf_counter() - self.began
        if self.sander is not None:
            extra["sand_commands"] = dict(self.sand_commands)
        if self.realtime:
            late = [int(self.health.late_commands[a - 1]) for a in self.controlled]
            periods = max(1, self.ticks) * len(self.controlled)
            extra |= {"realtime": True, "late_commands": late, "deadline_miss_rate": sum(late) / periods,
                      "plant_overruns": self.overruns}
        timed = self.step_seconds[: self.timed_steps].tolist()
        self.publish(self.timing, self.messages.text(contract.timing_text(timed, extra)))

    def finish(self) -> None:
        """The scenario ran to its end."""
        self.report_timing()
        self.report_status("finished")
        saturated = self.health.saturated_periods.tolist()
        self.get_logger().info(f"finished {self.step_index} steps; saturated periods {saturated}")
        if not self.consist:  # in a consist the train ends the run, once every plant has finished
            self.done.set_result(0)
