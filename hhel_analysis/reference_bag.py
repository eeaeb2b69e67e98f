"""The reference runner's bag: what the graph's nodes publish, step for step, serialized with rosbags.

Same topics, types, stamps and log times as a recorded graph run (hhel_analysis.bag), so one
analysis path serves both and the two can be compared bag to bag (with sanders, the sander's
/locomotive/sand_cmd too). Graph bags have topics more,
about the graph itself: /hhel/published and /hhel/timing. A consist's bag has the
train's topics and every locomotive's under /locoN, as the graph's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from hhel_analysis.bag import BagWriter, RosbagsMessageFactory
from hhel_core.signals import DEMAND
from hhel_msgs_py import contract
from hhel_msgs_py.convert import MessageBuilder, signal_message
from hhel_plant.health import DIAGNOSTICS_PERIOD, SKID_MARGIN, HealthMonitor, diagnostics_steps
from hhel_plant.locomotive import Locomotive, Measurement
from hhel_plant.outputs import plant_messages
from hhel_plant.train import Train
from hhel_spec.axle import AxleOutput
from hhel_spec.registry import Wiring
from hhel_spec.runner import RunResult, run_reference, stack_wiring
from hhel_spec.scenario import Scenario

ROSBAGS_MESSAGES = MessageBuilder(RosbagsMessageFactory())


class ReferenceBag:
    """Writes one reference run into `bag`, as the plant and every axle's nodes would publish it
    in a graph running `wiring`."""

    def __init__(self, bag: BagWriter, scenario: Scenario, wiring: Wiring) -> None:
        self.bag = bag
        self.demand = DEMAND.name in wiring.producers
        """The graph carries /locomotive/demand (the scenario has a demand schedule)."""
        self.rate = scenario.control_rate
        self.numbers = contract.locomotives(scenario.locomotive_count)
        axles, kb = scenario.locomotive.axle_count, scenario.creep_barrier
        period = diagnostics_steps(DIAGNOSTICS_PERIOD, self.rate)
        self.health = {n: HealthMonitor(axles, kb, SKID_MARGIN, period) for n in self.numbers}
        self.step = 0
        self.log_time_ns = 0
        """t_k of the current step [ns]: every message of the step is logged at it."""
        self.write(contract.SCENARIO, ROSBAGS_MESSAGES.text(scenario.text))
        self.status("waiting")
        self.status("running")

    def write(self, topic: str, message) -> None:
        """One message at the current step's sim time."""
        self.bag.write_message(topic, self.log_time_ns, message)

    def status(self, state: str, message: str = "") -> None:
        """/hhel/status as the plant (in a consist: the train, and each plant on its own) reports it."""
        for topic in [contract.STATUS] + [contract.in_locomotive(contract.STATUS, n) for n in self.numbers if n]:
            self.write(topic, ROSBAGS_MESSAGES.text(contract.status_text(state, self.step, message)))

    def at_step(self, step: int) -> None:
        """Log the coming messages at t_k."""
        self.step = step
        sec, nanosec = contract.stamp_of_step(step, self.rate)
        self.log_time_ns = sec * 1_000_000_000 + nanosec

    def train_step(self, step: int, train: Train) -> None:
        """The train's messages of step k: clock, its odometry and acceleration."""
        self.at_step(step)
        self.write(contract.CLOCK, ROSBAGS_MESSAGES.clock(step, self.rate))
        self.write(contract.TRAIN_ODOMETRY,
                   ROSBAGS_MESSAGES.odometry(step, self.rate, train.distance, train.vehicle_speed))
        self.write(contract.TRAIN_ACCELERATION, ROSBAGS_MESSAGES.acceleration(step, self.rate, train.acceleration))

    def plant_step(self, step: int, plant: Locomotive, measurement: Measurement, locomotive: int | None = None) -> None:
        """A plant's messages of step k: clock (a single locomotive's), measurements, truth and,
        when due, /diagnostics."""
        self.at_step(step)
        truth = plant.truth()
        for topic, message in plant_messages(ROSBAGS_MESSAGES, step, self.rate, plant, measurement, truth,
                                             demand=self.demand, clock=locomotive is None):
            self.write(contract.in_locomotive(topic, locomotive), message)
        entries = self.health[locomotive].update(step, truth)
        if entries is not None:
            self.write(contract.in_locomotive(contract.DIAGNOSTICS, locomotive),
                       ROSBAGS_MESSAGES.diagnostics(step, self.rate, entries, locomotive))

    def axle_outputs(self, outputs: list[AxleOutput], locomotive: int | None = None) -> None:
        """Each axle's output signals of the current step (mu_hat, creep_ref, torque_cmd, ...)."""
        for axle, output in enumerate(outputs, start=1):
            for signal, values in output.signals.items():
                self.write(contract.signal_topic_of(signal, axle, locomotive),
                           signal_message(ROSBAGS_MESSAGES, signal, axle, self.step, self.rate, values))

    def sand_command(self, sand: tuple[float, ...], locomotive: int | None = None) -> None:
        """The sander's command of the current step: one 0 or 1 per bogie."""
        self.write(contract.in_locomotive(contract.SAND_CMD, locomotive),
                   ROSBAGS_MESSAGES.sand_command(self.step, self.rate, sand))

    def traction(self, step: int, plant: Locomotive, locomotive: int) -> None:
        """A consist plant's mean tractive force over period k (logged at t_k)."""
        self.write(contract.in_locomotive(contract.TRACTION, locomotive),
                   ROSBAGS_MESSAGES.traction(step, self.rate, plant.mean_traction))

    def saturation(self, saturated: np.ndarray, locomotive: int | None = None) -> None:
        """(A,) bool: which commands the motor limits clipped over the last period."""
        self.health[locomotive].record_saturation(saturated)

    def close(self, state: str, message: str, info: dict[str, str]) -> None:
        """Final /hhel/status, custom_data (`info` plus what was written as hhel.published), close
        (after a write failure: the one attempt to close the bag with what it has)."""
        self.status(state, message)
        published = self.bag.counts()
        self.bag.set_info({**info, "hhel.published": yaml.safe_dump(published)})
        self.bag.close()

    def failure(self) -> str:
        """Why the bag cannot be written, or "" (hhel_analysis.bag.BagWriter.failure_text)."""
        return self.bag.failure_text()


def run_reference_bag(scenario: Scenario, stack: str, observer: str | None, bag: Path,
                      overrides: dict[str, str] | None = None) -> RunResult:
    """run_reference writing the run's bag into the new folder `bag`."""
    publication = ReferenceBag(BagWriter(bag), scenario, stack_wiring(scenario, stack, observer, overrides))
    return run_reference(scenario, stack, observer, publication=publication, overrides=overrides)
