"""In-process reference runner: the plant and every axle's cores in one loop, no ROS.

Per control step k: the plant is measured at t_k, each axle's stack (hhel_spec.axle) computes its
command from those measurements, and so does the locomotive's sander (hhel_spec.sander, in a
scenario with sanders) from those of every axle; the plant applies the commands (the torques
after the motor limits, the sand per bogie) over [t_k, t_{k+1}]. The ROS graph runs the same
cores in the same order, so its numbers must equal these. A `publication`
(hhel_analysis.reference_bag writes a bag) sees every message the graph would publish,
including those of the final state t_N and its commands.

A consist (scenario section `consist`) runs one plant per locomotive and the train
(hhel_plant.train): per step, each plant takes the train's state at t_k, its axles step as
above, and the train advances on the plants' period-mean tractive forces. The record then has
one column per driven axle of the train: locomotive n's axle m is column (n - 1) A + m - 1.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from hhel_plant.locomotive import Locomotive, Measurement, Truth
from hhel_plant.train import Train
from hhel_spec.axle import AxleOutput, AxleStack
from hhel_spec.build import build_plant, build_train
from hhel_spec.record import RunRecord
from hhel_spec.registry import Wiring, registry
from hhel_spec.sander import LocomotiveSander, with_sanders
from hhel_spec.scenario import Scenario, locomotive_numbers


@dataclass
class RunResult:
    """The record (truncated at the failing step if any) and the error that stopped the run."""

    record: RunRecord
    error: str | None
    saturated_steps: np.ndarray
    """(A,) number of control periods in which each axle's command was clipped."""
    barrier_steps: np.ndarray
    """(A,) number of control periods with e_2 outside (-k_a, k_b)."""
    step_seconds: list[float]
    """Wall time of each control step [s] (measure, stacks, plant, and publication if any)."""
    publication_failure: str = ""
    """Why the publication could not keep what it was given (the bag could not be written, or
    closed), or "". A failure mid-run stops the run there (`error`)."""


class Publication(Protocol):
    """What the graph would publish, step by step (the plant's, the train's and the axles' topics)."""

    def train_step(self, step: int, train: Train) -> None:
        """A consist's train state at t_k."""

    def plant_step(self, step: int, plant: Locomotive, measurement: Measurement, locomotive: int | None) -> None:
        """A plant's measurements and truth at t_k."""

    def axle_outputs(self, outputs: list[AxleOutput], locomotive: int | None) -> None:
        """Every axle's output signals at t_k."""

    def sand_command(self, sand: tuple[float, ...], locomotive: int | None) -> None:
        """The sander's command at t_k: one 0 or 1 per bogie."""

    def saturation(self, saturated: np.ndarray, locomotive: int | None) -> None:
        """(A,) bool: the commands the motor limits clipped over the last period."""

    def traction(self, step: int, plant: Locomotive, locomotive: int) -> None:
        """A consist plant's mean tractive force over period k."""

    def close(self, state: str, message: str, info: dict[str, str]) -> None:
        """The run ended (state finished or error)."""

    def failure(self) -> str:
        """Why what is published cannot be kept (the bag cannot be written), or ""; the run then
        stops at the step it reached."""


def axle_outputs(axles: list[AxleStack], measurement: Measurement) -> list[AxleOutput]:
    """Every axle's stack stepped on the measurements of t_k."""
    return [
        axle.step(
            float(measurement.motor_speed[i]),
            float(measurement.applied_torque[i]),
            measurement.vehicle_speed,
            measurement.vehicle_acceleration,
            measurement.demand,
        )
        for i, axle in enumerate(axles)
    ]


def sander_quantities(measurement: Measurement) -> dict[str, Any]:
    """The plant's quantities at t_k as a sander reads them: an axle's as arrays over the axles."""
    return {"motor_speed": measurement.motor_speed, "applied_torque": measurement.applied_torque,
            "vehicle_speed": measurement.vehicle_speed, "vehicle_acceleration": measurement.vehicle_acceleration,
            "demand": measurement.demand}


def _column(outputs: list[AxleOutput], signal: str, index: int) -> list[float]:
    """Quantity `index` of `signal` per axle (NaN where the stack has no such signal)."""
    return [o.signals[signal][index] if signal in o.signals else np.nan for o in outputs]


def record_step(record: RunRecord, k: int, plant: Locomotive, truth: Truth, outputs: list[AxleOutput],
                columns: slice = slice(None)) -> np.ndarray:
    """Row k of `record` (its `columns`: this locomotive's axles) from the plant's state and truth
    at t_k and the axles' outputs; returns the step's torque commands T_m* [N m] (the applied
    torque is filled in after the step)."""
    commands = np.array(_column(outputs, "torque_cmd", 0))
    record.time[k] = truth.time
    record.surface[k, columns] = truth.surface
    record.omega_m[k, columns] = plant.motor_speed
    record.creep_speed[k, columns] = truth.creep_speed
    record.mu[k, columns] = truth.adhesion
    record.load_torque[k, columns] = truth.load_torque
    record.mu_max[k, columns] = truth.max_adhesion
    record.v_opt[k, columns] = truth.optimal_creep_speed
    record.v_t[k] = plant.vehicle_speed
    record.distance[k] = plant.distance
    record.mu_hat[k, columns] = _column(outputs, "mu_hat", 0)
    record.load_torque_hat[k, columns] = _column(outputs, "mu_hat", 1)
    record.creep_ref[k, columns] = _column(outputs, "creep_ref", 0)
    record.creep_error[k, columns] = [getattr(o.command, "creep_error", np.nan) for o in outputs]
    record.torque_command[k, columns] = commands
    return commands


def stack_wiring(scenario: Scenario, stack: str, observer: str | None = None,
                 overrides: Mapping[str, str] | None = None) -> Wiring:
    """The wiring of `stack` in a run of `scenario` (its constant signals held), its observer
    replaced by `observer` and other roles by `overrides`."""
    changes = {**({"observer": observer} if observer else {}), **(overrides or {})}
    return registry().wiring(stack, changes, scenario.constant_signals)


def scenario_wiring(scenario: Scenario, stack: str, observer: str | None = None,
                    overrides: Mapping[str, str] | None = None) -> Wiring:
    """stack_wiring with the scenario's sander, if it has sanders."""
    return with_sanders(scenario, stack_wiring(scenario, stack, observer, overrides))


def run_reference(
    scenario: Scenario, stack: str, observer: str | None = None, progress: Callable[[int, int], None] | None = None,
    publication: Publication | None = None, overrides: Mapping[str, str] | None = None,
) -> RunResult:
    """Run the whole scenario in-process with `stack` on every axle (its observer replaced by
    `observer`, other roles by `overrides`: role -> kind), telling `publication` what the graph
    would publish (it is closed at the end)."""
    wiring = scenario_wiring(scenario, stack, observer, overrides)
    numbers = locomotive_numbers(scenario.locomotive_count)
    plants = [build_plant(scenario, n) for n in numbers]
    train = build_train(scenario)
    per_locomotive = scenario.locomotive.axle_count
    axles = [[AxleStack(scenario, wiring) for _ in range(per_locomotive)] for _ in plants]
    sanders = [None if wiring.sander is None else LocomotiveSander(scenario, wiring.sander) for _ in plants]
    columns = [slice(i * per_locomotive, (i + 1) * per_locomotive) for i in range(len(plants))]
    steps, count = scenario.step_count, per_locomotive * len(plants)
    record = RunRecord.empty(steps, count)
    saturated = np.zeros(count, dtype=int)
    outside = np.zeros(count, dtype=int)
    error = None
    step_seconds = []

    def measure_all(k: int) -> list[tuple[list[AxleOutput], tuple[float, ...] | None]]:
        """Every plant at t_k (on the train's state), its axles' outputs and its sander's command
        (None without sanders), published if asked."""
        if publication is not None and train is not None:
            publication.train_step(k, train)
        measured = []
        for number, plant, stacks, sander in zip(numbers, plants, axles, sanders):
            if train is not None:
                plant.couple(train.vehicle_speed, train.distance, train.acceleration)
            measurement = plant.measure()
            outputs = axle_outputs(stacks, measurement)
            sand = None if sander is None else sander.step(sander_quantities(measurement))
            if publication is not None:
                publication.plant_step(k, plant, measurement, number)
                publication.axle_outputs(outputs, number)
                if sand is not None:
                    publication.sand_command(sand, number)
            measured.append((outputs, sand))
        return measured

    for k in range(steps):
        started = time.perf_counter()
        for i, (plant, (outputs, sand)) in enumerate(zip(plants, measure_all(k))):
            truth = plant.truth()
            commands = record_step(record, k, plant, truth, outputs, columns[i])
            outside[columns[i]] += [getattr(o.command, "outside_barrier", False) for o in outputs]
            try:
                report = plant.step(commands, sand)
            except ValueError as failure:
                error = f"t = {truth.time:.3f} s: {failure}" if train is None else \
                    f"locomotive {numbers[i]}: t = {truth.time:.3f} s: {failure}"
                break
            record.torque[k, columns[i]] = report.applied_torque
            saturated[columns[i]] += report.saturated
            if publication is not None:
                publication.saturation(report.saturated, numbers[i])
                if train is not None:
                    publication.traction(k, plant, numbers[i])
        if error is None and publication is not None and publication.failure():
            error = f"the bag cannot be written: {publication.failure()}"
        if error is not None:
            record = truncate(record, k + 1)
            break
        if train is not None:
            train.step([plant.mean_traction for plant in plants])
        step_seconds.append(time.perf_counter() - started)
        if progress is not None:
            progress(k + 1, steps)
    if publication is not None:
        if error is None:
            measure_all(steps)
        kinds = wiring.kinds()
        info = {"hhel.scenario": scenario.name, "hhel.stack": stack, "hhel.observer": kinds.get("observer", "-"),
                "hhel.mode": "reference", "hhel.outcome": error or "finished"}
        publication.close("error" if error else "finished", error or "", info)
    failure = publication.failure() if publication is not None else ""
    return RunResult(record, error, saturated, outside, step_seconds, failure)


def truncate(record: RunRecord, steps: int) -> RunRecord:
    """The first `steps` rows of `record`."""
    arrays = {name: array[:steps] for name, array in record.numeric_arrays().items()}
    return RunRecord(surface=record.surface[:steps], **arrays)
