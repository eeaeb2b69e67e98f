"""The node of any registered algorithm (hhel_spec.registry): one class serves them all.

    python -m hhel_msgs_py.algorithm ROLE --ros-args -r __ns:=/axle3 -p kind:=KIND [-p KIND.FIELD:=...]

The node is named after its role (observer, seeker, controller, or a plug-in's) in its axle's
namespace. Each control step it joins one message of every signal its algorithm reads (by the
step of their stamps), as the run's wiring has them: a signal the scenario holds constant (the
demand without a schedule, Scenario.constant_signals) has no topic, and its quantities keep their
constant values. It steps the core with the quantities it names and publishes its output signal
stamped with the same step.

It publishes its first output only when no reader would miss it (the ROS graph shows it,
hhel_msgs_py.graph): every node the stack has read that output has subscribed to it (but a node
the graph shows as not hhel's, which reads what it needs), its publisher has matched every
subscription on its topic, and the graph has not changed for SETTLE_TIME. Steps that arrive
before are kept and taken then, if they start at step 0 (the run's start); a node joining a
running graph (respawned) drops them instead: its outputs of past steps would come too late.

Its gains are the parameters `KIND.FIELD`, defaulting to the scenario's; the nominal drive is
`locomotive.*`. `python -m hhel_observer`, `hhel_smes`, `hhel_ablf` and `hhel_dac` are this node
with their role and default kind.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from hhel_core.drive import measured_creep_speed
from hhel_core.plugin import Algorithm
from hhel_core.signals import SANDER, quantities_of
from hhel_msgs_py import cdr, contract
from hhel_msgs_py.convert import signal_message
from hhel_msgs_py.graph import Settling, describe
from hhel_msgs_py.node import HhelNode, node_main, run_node
from hhel_msgs_py.parameters import CONTROL_RATE, REALTIME, Entry, Parameter, Section
from hhel_msgs_py.usage import HELP, read_command_line
from hhel_spec.build import build_core
from hhel_spec.registry import registry, step_parameters
from hhel_spec.scenario import Scenario

START_CHECK_PERIOD = 0.02
"""[s of wall-clock time] between two looks at the graph before the first output."""


class AlgorithmNode(HhelNode):
    """One algorithm of one axle: input signals of step k -> core.step -> output signal of step k."""

    role = ""
    """The node's role (its name); set by `for_role`."""
    default_kind = ""
    """The kind run when parameter `kind` is not given ('' : the role's only algorithm)."""
    namespaces = "/axleN, N = 1..8 (in a consist: /locoL/axleN), -r __ns:=/axleN"
    holds_first_output = True
    example_namespace = "/axle1"
    per_locomotive = True

    @classmethod
    def leading_parameters(cls) -> list[Parameter]:
        """Every node's, and `kind`: which of the role's algorithms the node runs."""
        kinds = registry().kinds(cls.role)
        default = cls.default_kind or (kinds[0] if len(kinds) == 1 else "")
        return super().leading_parameters() + [Parameter("kind", default, f"{cls.role} algorithm", kinds)]

    @classmethod
    def parameters(cls, scenario: Scenario, leading: dict) -> list[Entry]:
        """The control rate, real time or not, the nominal drive and the gains of its kind."""
        return super().parameters(scenario, leading) + [CONTROL_RATE, REALTIME, Section("locomotive"),
                                                        Section(leading["kind"])]

    @classmethod
    def kind_overrides(cls, values: dict) -> dict[str, str]:
        """The graph's kinds (parameter `kinds`), with this node's own in its role."""
        return {**super().kind_overrides(values), cls.role: values["kind"]}

    @classmethod
    def topics(cls, namespace: str, values: dict, scenario: Scenario) -> tuple[list[str], list[str]]:
        """The topology's, and /diagnostics for an algorithm that cold-starts while its axle is in fail-safe."""
        reads, writes = super().topics(namespace, values, scenario)
        cold = registry().algorithm(values["kind"], cls.role).cold_start
        return reads + ([contract.in_locomotive(contract.DIAGNOSTICS, contract.split_locomotive(namespace)[0])]
                        if cold else []), writes

    @classmethod
    def about(cls, values: dict) -> str:
        """Its role and kind, and what the kind's algorithm is."""
        algorithm = registry().algorithm(values["kind"], cls.role)
        return f"This node: the {cls.role}, kind {algorithm.kind}: {algorithm.description or algorithm.kind}."

    def __init__(self, cli_args: list[str] | None = None, context=None) -> None:
        super().__init__(cli_args, context)
        self.kind = self.parameter_values["kind"]
        output, inputs = self.connect(registry().algorithm(self.kind, self.role))
        self.output = self.step_publisher(output)
        self.inputs(inputs, self.on_step)
        self.pending: list[tuple[int, dict[str, bytes]]] = []
        """Complete steps that arrived before the node could publish."""
        self.publishing = False
        self.settling = Settling(self.steady)
        self.start_guard = self.create_timer(START_CHECK_PERIOD, self.check_start, clock=self.steady)

    def connect(self, algorithm: Algorithm) -> tuple[str, tuple[str, ...]]:
        """Build the core of `algorithm` (the wiring's node of this role) and the readers of its
        inputs: (the output topic, the input topics), named as the node resolves them."""
        self.node = self.wiring.node(self.role)
        scenario = self.scenario
        self.axle = contract.axle_of_namespace(self.get_namespace())
        self.speed_per_motor_speed = scenario.locomotive.speed_per_motor_speed
        self.use_core(lambda: build_core(scenario, algorithm), cold_start=algorithm.cold_start)
        self.parameters = step_parameters(self.core, self.node)
        self.readers = tuple((contract.signal_topic(signal.name), signal.quantities,
                              cdr.SignalReader(signal.name, self.axle, len(signal.quantities)))
                             for signal in self.node.inputs)
        """(topic, quantity names, reader) of each input signal."""
        self.derive_creep_speed = "creep_speed" in self.parameters
        return contract.signal_topic(algorithm.output), tuple(topic for topic, _, _ in self.readers)

    @classmethod
    def for_role(cls, role: str, default_kind: str = "") -> type[AlgorithmNode]:
        """The node class of `role` (its kinds from the registry)."""
        return type(f"{role.capitalize()}Node", (cls,), {
            "role": role, "default_kind": default_kind, "node_name": role,
            "example_arguments": () if default_kind else ("-p", f"kind:={registry().kinds(role)[0]}")})

    def output_held(self) -> bool:
        """The first output has not gone out yet, and the plant says the run has not begun: a
        node respawned into a running graph drops the steps it missed and needs no reader to
        have seen its first output, so it forgets no one (HhelNode.on_fault_report)."""
        return not self.publishing and self.status_heard and self.run_status.get("state") == "waiting"

    def readers_missing(self) -> list[str]:
        """Why the first output cannot go out yet ([] once it can)."""
        states, seen = self.publisher_states([self.output])
        settled = self.settling.settled(seen)
        return describe(states) + ([] if settled else ["the graph is still changing"])

    def check_start(self) -> None:
        """Start guard (steady-clock timer): once the output can go out, take the steps kept;
        meanwhile, once steps are kept (the run has begun and waits for this node), say what it
        waits for (log_waiting). Before, the plant says what the graph waits for."""
        if self.publishing:
            return
        missing = self.readers_missing()
        if missing:
            if self.pending:
                self.log_waiting("first output waits: " + "; ".join(missing))
            return
        self.destroy_timer(self.start_guard)
        self.publishing = True
        kept, self.pending = self.pending, []
        if kept and kept[0][0] != 0:
            self.get_logger().warn(f"joined a running graph: steps {kept[0][0]}..{kept[-1][0]} dropped")
            kept = []
        for step, messages in kept:
            self.on_step(step, messages)

    def on_step(self, step: int, messages: dict[str, bytes]) -> None:
        """Every input of step k is in: step the core, publish its output stamped k (or keep the
        step until the output can go out)."""
        if not self.publishing:
            self.pending.append((step, messages))
            return
        self.follow_step(step)
        self.publish(self.output, self.answer(step, messages))

    def answer(self, step: int, messages: dict[str, bytes]) -> bytes:
        """The output message of step k: the core stepped on the quantities of `messages` (input
        topic -> serialized message) and the run's constants."""
        values = dict(self.node.constants)
        for topic, quantities, read in self.readers:
            values.update(zip(quantities, read(messages[topic])))
        if self.derive_creep_speed:
            values["creep_speed"] = measured_creep_speed(values["motor_speed"], values["vehicle_speed"],
                                                         self.speed_per_motor_speed)
        result = self.core.step(**{name: values[name] for name in self.parameters})
        output = self.node.output
        return signal_message(self.messages, output.name, self.axle, step, self.control_rate,
                              quantities_of(output, result))


def role_main(role: str, default_kind: str = "") -> Callable[[], None]:
    """The console-script / `python -m` entry of the node of `role` (`python -m hhel_observer`, ...)."""
    return node_main(AlgorithmNode.for_role(role, default_kind))


def main(argv: list[str] | None = None) -> int:
    """`python -m hhel_msgs_py.algorithm ROLE --ros-args ...`: the node of any role (--help: its help)."""
    argv = sys.argv if argv is None else argv
    given = read_command_line(argv).plain[1:]
    plain = [argument for argument in given if argument not in HELP]
    roles = [role for role in registry().roles() if role != SANDER]  # the sander's node: hhel_msgs_py.sander
    if len(plain) != 1 or plain[0] not in roles:
        usage = f"usage: python -m hhel_msgs_py.algorithm ROLE [-h] --ros-args ...; ROLE one of {', '.join(roles)}"
        asked = not plain and bool(given)  # only -h / --help
        print(usage, file=sys.stdout if asked else sys.stderr)
        return 0 if asked else 2
    return run_node(AlgorithmNode.for_role(plain[0]), argv)


if __name__ == "__main__":
    sys.exit(main())
