"""The locomotive's sander node: between the plant's measurements of every axle and the sand command of every bogie.

    python -m hhel_msgs_py.sander --ros-args -r __ns:=/locomotive -p scenario:=leaf_patch_sand [-p kind:=KIND]

One node per locomotive, /locomotive/sander (in a consist /locoN/locomotive/sander), and only in
a scenario with sanders (section `sanding`). Each control step it joins one message of each
topic its algorithm reads by the step of their stamps (for slip_triggered: /axleN/motor_state
of every axle and /locomotive/velocity), steps the core with each axle's quantities as arrays
(hhel_spec.sander, as the reference runner does) and publishes /locomotive/sand_cmd stamped
with the same step: one joint per bogie, position 1 (sand) or 0 over [t_k, t_{k+1}], which the
plant applies. Its algorithm is the scenario's `sanding.kind` unless `kind` names another sander
(a plug-in's, by its entry point); its gains are the parameters `KIND.FIELD`. As every
algorithm node it publishes its first output once its readers (the plant, the recorder) are
matched, and restarts its core when its inputs resume after a gap.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from hhel_core.plugin import Algorithm
from hhel_core.signals import SANDER
from hhel_msgs_py import cdr, contract
from hhel_msgs_py.algorithm import AlgorithmNode
from hhel_msgs_py.graph import fqn
from hhel_msgs_py.node import node_main
from hhel_msgs_py.parameters import Parameter
from hhel_spec.registry import Wiring, registry
from hhel_spec.sander import LocomotiveSander, with_sanders
from hhel_spec.scenario import Scenario

DEFAULT_SCENARIO = "leaf_patch_sand"
"""The scenario of a sander started without `-p scenario:=` (the paper's has no sanders)."""


class SanderNode(AlgorithmNode):
    """The sanders' command of one locomotive: its axles' inputs of step k -> core.step -> sand_cmd of step k."""

    role = SANDER
    node_name = SANDER
    namespaces = "/locomotive (in a consist, locomotive N's: /locoN/locomotive), -r __ns:=/locomotive"
    example_namespace = "/locomotive"

    @classmethod
    def leading_parameters(cls) -> list[Parameter]:
        """Every node's (a scenario with sanders by default), and `kind`: the scenario's unless given."""
        common = [dataclasses.replace(p, default=DEFAULT_SCENARIO) if p.name == "scenario" else p
                  for p in super(AlgorithmNode, cls).leading_parameters()]
        known = ", ".join(registry().kinds(SANDER))
        return common + [Parameter("kind", "", f"sander algorithm ('': the scenario's sanding.kind; known: {known})")]

    @classmethod
    def leading_in(cls, leading: dict[str, Any], scenario: Scenario) -> dict[str, Any]:
        """`kind` resolved (the scenario's sanding.kind if not given) and checked."""
        if scenario.sanding is None:
            raise ValueError(f"scenario {scenario.name} has no sanders (section sanding): a sander node runs only "
                             f"in a scenario with them, e.g. {DEFAULT_SCENARIO}")
        kind = leading["kind"] or scenario.sanding.kind
        registry().algorithm(kind, SANDER)
        return {**leading, "kind": kind}

    @classmethod
    def kind_overrides(cls, values: dict) -> dict[str, str]:
        """The graph's kinds of the axles' roles (parameter `kinds`): the sander is not one."""
        return super(AlgorithmNode, cls).kind_overrides(values)

    @classmethod
    def graph_wiring(cls, values: dict[str, Any], scenario: Scenario) -> Wiring:
        """The graph's stack with this node's sander kind."""
        return with_sanders(scenario, registry().wiring(values["stack"], cls.kind_overrides(values),
                                                        scenario.constant_signals), values["kind"])

    @classmethod
    def topics(cls, namespace: str, values: dict, scenario: Scenario) -> tuple[list[str], list[str]]:
        """The topology's (a sander follows no axle's /diagnostics)."""
        return super(AlgorithmNode, cls).topics(namespace, values, scenario)

    @classmethod
    def axles_of(cls, namespace: str, values: dict[str, Any], scenario: Scenario) -> tuple[int, ...]:
        """Every axle of the locomotive of `namespace` (/locomotive, or /locoN/locomotive in a consist)."""
        locomotive = contract.split_locomotive(namespace)[0]
        if fqn(SANDER, namespace) != contract.sander_name(locomotive) or (locomotive is None) != (
                scenario.locomotive_count == 1):
            where = "/locoN/locomotive" if scenario.locomotive_count > 1 else "/locomotive"
            raise ValueError(f"scenario {scenario.name}: the sander runs in namespace {where}, got {namespace!r}")
        return tuple(range(1, scenario.locomotive.axle_count + 1))

    def connect(self, algorithm: Algorithm) -> tuple[str, tuple[str, ...]]:
        """The core (a LocomotiveSander of the wiring's sander) and a reader per input topic: each
        axle's of a per-axle signal, one of a locomotive's."""
        self.axles()  # the namespace checked
        scenario, sander = self.scenario, self.wiring.sander
        self.node = sander.node
        self.use_core(lambda: LocomotiveSander(scenario, sander))
        self.readers = []
        """(topic, quantity names, reader, axle or None for a locomotive's topic) of each input."""
        for signal in sander.node.inputs:
            topic = contract.signal_topic(signal.name)
            axles = (None,) if topic.startswith("/") else sander.axles
            self.readers += [(topic if axle is None else contract.axle_topic(axle, topic), signal.quantities,
                              cdr.SignalReader(signal.name, axle or 1, len(signal.quantities)), axle)
                             for axle in axles]
        return contract.SAND_CMD, tuple(topic for topic, _, _, _ in self.readers)

    def answer(self, step: int, messages: dict[str, bytes]) -> bytes:
        """/locomotive/sand_cmd of step k from the core stepped on the inputs' quantities (an
        axle's as arrays over the axles, axle 1 first)."""
        values: dict[str, Any] = {}
        per_axle: dict[str, list[float]] = {}
        for topic, quantities, read, axle in self.readers:
            if axle is None:
                values.update(zip(quantities, read(messages[topic])))
            else:
                for quantity, value in zip(quantities, read(messages[topic])):
                    per_axle.setdefault(quantity, []).append(value)
        values.update({quantity: np.array(series) for quantity, series in per_axle.items()})
        return self.messages.sand_command(step, self.control_rate, self.core.step(values))


main = node_main(SanderNode)

if __name__ == "__main__":
    main()
