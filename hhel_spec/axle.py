"""One axle's cores, wired as the graph wires their nodes (hhel_spec.registry.Wiring).

Each control step the plant's measurements go in as quantities (hhel_core.signals), those of
the signals the run holds constant (WiredNode.constants, the demand without a schedule) replaced by
their constant values, as the graph's nodes step with them; every node, in step order, is
stepped with the quantities it names and adds those of its output signal, as its node would
publish them. The graph runs the same cores on the same numbers (float64 in the
messages), so both give the same results to the last bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hhel_core.drive import measured_creep_speed
from hhel_core.signals import quantities_of
from hhel_spec.build import build_core
from hhel_spec.registry import Wiring, step_parameters
from hhel_spec.scenario import Scenario


@dataclass(frozen=True)
class AxleOutput:
    """What one axle's nodes produced at t_k."""

    signals: dict[str, tuple[float, ...]]
    """Output signal -> its quantities, as published."""
    results: dict[str, Any]
    """Role -> what its core's step returned (the commanding node's TorqueCommand among them)."""
    command: Any
    """The commanding node's result: torque, and for the record creep_error and outside_barrier
    where it has them."""


class AxleStack:
    """One axle's cores in step order."""

    def __init__(self, scenario: Scenario, wiring: Wiring) -> None:
        self.wiring = wiring
        self.speed_per_motor_speed = scenario.locomotive.speed_per_motor_speed
        self.cores = {node.role: build_core(scenario, node.algorithm) for node in wiring.nodes}
        self.parameters = {node.role: step_parameters(self.cores[node.role], node) for node in wiring.nodes}
        self.constants = {q: v for node in wiring.nodes for q, v in node.constants.items()}
        """Quantity -> value of the signals the run holds constant, as every node steps with them."""
        self._steps = tuple((node.role, self.cores[node.role].step, self.parameters[node.role], node.output)
                            for node in wiring.nodes)
        """(role, its core's step, the quantities it takes, its output signal) per node, in step order."""

    def step(self, motor_speed: float, applied_torque: float, vehicle_speed: float,
             vehicle_acceleration: float, demand: float = 1.0) -> AxleOutput:
        """omega_m [rad/s], T_m over the last period [N m], v_t [m/s], dv_t/dt [m/s^2], the driver's
        demand d [-] -> outputs."""
        values = {"motor_speed": motor_speed, "applied_torque": applied_torque, "vehicle_speed": vehicle_speed,
                  "vehicle_acceleration": vehicle_acceleration, "demand": demand,
                  "creep_speed": measured_creep_speed(motor_speed, vehicle_speed, self.speed_per_motor_speed),
                  **self.constants}
        signals, results = {}, {}
        for role, step, parameters, output in self._steps:
            result = step(**{name: values[name] for name in parameters})
            published = quantities_of(output, result)
            values.update(zip(output.quantities, published))
            signals[output.name], results[role] = published, result
        return AxleOutput(signals, results, results[self.wiring.commander])
