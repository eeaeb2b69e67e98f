"""A RunRecord from the messages a graph published (live from the recorder, or read from a bag).

Messages may be rclpy's or rosbags' deserialized ones: only their fields are read
(hhel_msgs_py.contract readers). Row k of the record holds step k's messages; the torque
applied over [t_k, t_{k+1}) is the effort of motor_state k + 1, as in the reference runner.
A consist's record has one column per driven axle of the train, locomotive by locomotive
(locomotive n's axle m in column (n - 1) A + m - 1), as the reference runner's.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Collection

from hhel_core.drive import measured_creep_speed
from hhel_msgs_py import contract
from hhel_spec.record import RunRecord
from hhel_spec.scenario import Scenario

PER_AXLE = (contract.MOTOR_STATE, contract.MU_HAT, contract.CREEP_REF, contract.TORQUE_CMD)
AXLE_TRUTH = "truth"
"""/axleN/truth: each axle's truth in a message of its own (one status, as in /locomotive/truth),
as hhel recorded it before /locomotive/truth (2026-12-24); such bags are read as they are."""


def truth_topics(topics: Collection[str], axles: int, locomotive: int | None) -> dict[int, str]:
    """The topic that holds each axle's truth (axle N -> topic) among `topics`: /locomotive/truth,
    or in an older bag that has none, /axleN/truth."""
    single = contract.in_locomotive(contract.TRUTH, locomotive)
    if single not in topics and contract.axle_topic(1, AXLE_TRUTH, locomotive) in topics:
        return {axle: contract.axle_topic(axle, AXLE_TRUTH, locomotive) for axle in range(1, axles + 1)}
    return dict.fromkeys(range(1, axles + 1), single)


def record_topics(axles: int, locomotive_count: int = 1) -> list[str]:
    """The topics a RunRecord is made of (and the scenario's), for a run of `axles` axles per
    locomotive (the truth in either layout: truth_topics)."""
    topics = [contract.SCENARIO]
    for number in contract.locomotives(locomotive_count):
        topics += [contract.in_locomotive(t, number) for t in (contract.ODOMETRY, contract.VELOCITY, contract.TRUTH)]
        topics += [contract.axle_topic(a, t, number) for a in range(1, axles + 1) for t in (*PER_AXLE, AXLE_TRUTH)]
    return topics


def by_step(messages: list, control_rate: float) -> dict[int, object]:
    """Messages of one topic keyed by the step of their stamp. A step with more than one message
    is left out: its one publisher publishes once per step, so a second message there came from
    another publisher (hhel.foreign in the bag) and neither can be told to be the real one."""
    counts = Counter(contract.step_of(m, control_rate) for m in messages)
    return {step: m for m in messages if counts[step := contract.step_of(m, control_rate)] == 1}


def contiguous_steps(by_step_messages: dict[int, object]) -> int:
    """How many steps 0, 1, 2, ... have a message, up to the first that has none."""
    steps = 0
    while steps in by_step_messages:
        steps += 1
    return steps


def record_from_messages(messages: dict[str, list], scenario: Scenario) -> RunRecord:
    """Rows for the steps up to the first whose truth is missing on some locomotive (or, in an
    older bag, on some axle: truth_topics) (a message lost, as a recorder on a starved real-time
    run loses them), at most the scenario's step count.
    ValueError if a truth lacks the status of one of the scenario's axles."""
    rate = scenario.control_rate
    per_locomotive = scenario.locomotive.axle_count
    numbers = contract.locomotives(scenario.locomotive_count)
    columns = [(n, a) for n in numbers for a in range(1, per_locomotive + 1)]
    speed_ratio = scenario.locomotive.speed_per_motor_speed
    get = {topic: by_step(found, rate) for topic, found in messages.items() if not contract.is_latched(topic)}
    empty: dict = {}
    truth = {(n, axle): topic for n in numbers for axle, topic in truth_topics(get, per_locomotive, n).items()}
    steps = min(scenario.step_count, min(contiguous_steps(get.get(topic, empty)) for topic in truth.values()))
    truth_read = {topic: [contract.read_truth(get[topic][k]) for k in range(steps)] for topic in set(truth.values())}
    record = RunRecord.empty(steps, len(columns))
    odometry = get.get(contract.in_locomotive(contract.ODOMETRY, numbers[0]), empty)
    for i, (number, axle) in enumerate(columns):
        velocity = get.get(contract.in_locomotive(contract.VELOCITY, number), empty)
        motor = get.get(contract.axle_topic(axle, contract.MOTOR_STATE, number), empty)
        mu_hat = get.get(contract.axle_topic(axle, contract.MU_HAT, number), empty)
        creep_ref = get.get(contract.axle_topic(axle, contract.CREEP_REF, number), empty)
        command = get.get(contract.axle_topic(axle, contract.TORQUE_CMD, number), empty)
        for k in range(steps):
            values, surface = contract.axle_truth(truth_read[truth[number, axle]][k], axle)
            record.surface[k, i] = surface
            for name in ("omega_m", "mu", "creep_speed", "load_torque", "mu_max", "v_opt"):
                getattr(record, name)[k, i] = values[name]
            if k + 1 in motor:
                record.torque[k, i] = contract.read_motor_state(motor[k + 1])[1]
            if k in command:
                record.torque_command[k, i] = contract.read_torque_command(command[k])
            if k in mu_hat:
                record.mu_hat[k, i], record.load_torque_hat[k, i] = contract.read_vector(mu_hat[k])
            if k in creep_ref and k in motor and k in velocity:
                ref = contract.read_vector(creep_ref[k])[0]
                creep = measured_creep_speed(
                    contract.read_motor_state(motor[k])[0], velocity[k].twist.linear.x, speed_ratio
                )
                record.creep_ref[k, i], record.creep_error[k, i] = ref, creep - ref
    for k in range(steps):
        record.time[k] = k * scenario.control_period
        if k in odometry:
            record.distance[k] = odometry[k].pose.pose.position.x
            record.v_t[k] = odometry[k].twist.twist.linear.x
    return record

