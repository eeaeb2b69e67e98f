"""What the plant publishes at t_k, as (topic, message) pairs: one list for the plant node and the
reference runner's bag, so both carry the same messages. The plant node publishes the step's
inputs (what the axles' nodes read) first and its truth once the step's commands are in."""

from __future__ import annotations

from typing import Any

from hhel_msgs_py import contract
from hhel_msgs_py.convert import MessageBuilder
from hhel_plant.locomotive import Locomotive, Measurement, Truth


def plant_messages(builder: MessageBuilder, step: int, control_rate: float, plant: Locomotive,
                   measurement: Measurement, truth: Truth, *, demand: bool,
                   clock: bool = True) -> list[tuple[str, Any]]:
    """Every message of step k: step_inputs, then /locomotive/truth."""
    return (step_inputs(builder, step, control_rate, plant, measurement, demand=demand, clock=clock)
            + [(contract.TRUTH, truth_message(builder, step, control_rate, plant, truth))])


def step_inputs(builder: MessageBuilder, step: int, control_rate: float, plant: Locomotive,
                measurement: Measurement, *, demand: bool, clock: bool = True) -> list[tuple[str, Any]]:
    """/clock (unless not `clock`: a consist's plant, whose train publishes it) and the
    measurements (/locomotive/demand only with `demand`: the run's wiring carries the signal, i.e.
    the scenario has a demand schedule) of step k (t_k = k / control_rate [s]), named as for a
    single locomotive."""
    messages = [(contract.CLOCK, builder.clock(step, control_rate))] if clock else []
    messages += [
        (contract.VELOCITY, builder.velocity(step, control_rate, measurement.vehicle_speed)),
        (contract.ACCELERATION, builder.acceleration(step, control_rate, measurement.vehicle_acceleration)),
    ]
    if demand:
        messages.append((contract.DEMAND, builder.vector(step, control_rate, measurement.demand, 0.0)))
    messages.append((contract.ODOMETRY, builder.odometry(step, control_rate, plant.distance, plant.vehicle_speed)))
    for i in range(plant.parameters.axle_count):
        axle = i + 1
        messages.append((contract.axle_topic(axle, contract.MOTOR_STATE), builder.motor_state(
            axle, step, control_rate, float(measurement.motor_speed[i]), float(measurement.applied_torque[i]))))
    return messages


def truth_message(builder: MessageBuilder, step: int, control_rate: float, plant: Locomotive, truth: Truth) -> Any:
    """/locomotive/truth of step k (read by the recorder only)."""
    values = {"mu": truth.adhesion, "creep_speed": truth.creep_speed, "load_torque": truth.load_torque,
              "omega_m": plant.motor_speed, "mu_max": truth.max_adhesion, "v_opt": truth.optimal_creep_speed}
    return builder.truth(step, control_rate, values, truth.surface)
