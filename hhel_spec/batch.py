"""The batch reference runner: B scenarios that share the locomotive, the timing, the gains and
the stack, stepped together as arrays (B runs, A axles), for Monte-Carlo campaigns.

`run_batch(scenarios, stack)` gives one RunResult per scenario, the same as
hhel_spec.runner.run_reference gives for it alone, to the last bit (tests/test_batch.py): the
plant (hhel_spec.batch_plant) and the cores (hhel_spec.batch_cores, the array twins of the scalar
cores) compute the same arithmetic in the same order, and each run's sensors draw from its own
generator, seeded as the scalar plant's, in the same order. The runs may differ in what a
campaign varies: the schedule (any exponential surfaces, per-axle switches) and the sensors.

What the batch does not support is refused with BatchError, before anything runs: a consist,
patches, rail cleaning, load transfer, Polach surfaces, a stack with a core that has no array
twin (a plug-in's), runs that differ in anything else. Those go to the per-run runner.

A run that fails stops where the per-run runner stops: a non-finite torque command gives the
plant's error message and the record up to that step; where a core or the plant would raise
(DAC on non-finite inputs, math.sin of an infinity, an overflowing `**`), the run stops with an
error saying so and the record before that step (the per-run runner raises the exception itself).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence

import numpy as np

from hhel_plant.adhesion import AdhesionCurve
from hhel_spec import batch_plant as plant
from hhel_spec.batch_cores import NO_SEEKER, OUTPUT_ROWS, Twin, twin
from hhel_spec.build import build_core
from hhel_spec.record import AXLE_COLUMNS, RUN_COLUMNS, RunRecord
from hhel_spec.registry import Wiring
from hhel_spec.runner import RunResult, stack_wiring
from hhel_spec.scenario import Scenario

SHARED = ("locomotive", "control_rate", "plant_substeps", "step_count", "initial_vehicle_speed")
"""What the scenarios of a batch must have in common, besides the gains of the stack's kinds."""
UNSUPPORTED = {"consist": "a consist", "patches": "patches", "rail_cleaning": "rail cleaning",
               "load_transfer": "load transfer", "demand": "a demand schedule (braking)",
               "electric_brake": "an electric brake", "sanding": "sanders",
               "true_axles": "true drive parameters", "drive": "a traction drive"}
"""Scenario fields the batch leaves to the per-run runner -> what they are called in errors."""
CURVE_ROWS = slice(plant.NEG_A, plant.MU_MAX + 1)
"""The axle array's rows of a surface: -a, -b, c, v_opt, mu_max."""


class BatchError(ValueError):
    """Scenarios or a stack the batch runner cannot run together; the message names the file
    and the reason."""


def unsupported(scenario: Scenario) -> str | None:
    """Why the batch runner cannot run `scenario` (None if it can)."""
    for field, name in UNSUPPORTED.items():
        if getattr(scenario, field):
            return f"{name} (section {field})"
    for change in scenario.schedule:
        if not isinstance(scenario.surfaces[change.surface], AdhesionCurve):
            return f"surface {change.surface!r} of another model than exponential"
    return None


def stack_twins(scenario: Scenario, wiring: Wiring, count: int) -> tuple[Twin, Twin | None, Twin]:
    """The twins of the stack's observer, seeker (None without one) and controller for `count`
    axles, each built from the scalar core the scenario gives; BatchError for another wiring or a
    core without a twin."""
    roles = wiring.roles
    if roles not in (("observer", "seeker", "controller"), ("observer", "controller")):
        raise BatchError(f"stack {wiring.stack}: the batch runner steps observer, seeker and controller, "
                         f"got roles {', '.join(roles)}")
    twins = {}
    for node in wiring.nodes:
        try:
            twins[node.role] = twin(build_core(scenario, node.algorithm), count)
        except TypeError:
            raise BatchError(f"stack {wiring.stack}: no array twin of kind {node.algorithm.kind} "
                             f"(role {node.role}); run it with the per-run runner") from None
    return twins["observer"], twins.get("seeker"), twins["controller"]


def batch_wiring(scenarios: Sequence[Scenario], stack: str, observer: str | None = None,
                 overrides: Mapping[str, str] | None = None) -> Wiring:
    """The wiring of `stack` in a batch of `scenarios` (the first one's constant signals; they
    share them, check_batch); BatchError if there is no scenario."""
    if not scenarios:
        raise BatchError("a batch needs at least one scenario")
    return stack_wiring(scenarios[0], stack, observer, overrides)


def check_batch(scenarios: Sequence[Scenario], wiring: Wiring) -> None:
    """BatchError unless the batch runner can run `scenarios` (at least one: batch_wiring) together
    with `wiring`."""
    first = scenarios[0]
    for scenario in scenarios:
        reason = unsupported(scenario)
        if reason is not None:
            raise BatchError(f"{scenario.source}: the batch runner does not support {reason}; "
                             "run it with the per-run runner")
        for field in SHARED:
            if getattr(scenario, field) != getattr(first, field):
                raise BatchError(f"{scenario.source}: {field} differs from that of {first.source}; "
                                 "the runs of a batch share it")
        for node in wiring.nodes:
            kind = node.algorithm.kind
            if scenario.gains_of(kind) != first.gains_of(kind):
                raise BatchError(f"{scenario.source}: the {kind} gains differ from those of {first.source}; "
                                 "the runs of a batch share them")


def refusal(scenarios: Sequence[Scenario], stack: str, observer: str | None = None) -> str | None:
    """Why the batch runner cannot run `scenarios` together with `stack` (its observer replaced
    by `observer`), the BatchError's message; None if it can."""
    try:
        wiring = batch_wiring(scenarios, stack, observer)
        check_batch(scenarios, wiring)
        stack_twins(scenarios[0], wiring, 1)
    except BatchError as error:
        return str(error)
    return None


def plant_constants(scenario: Scenario) -> np.ndarray:
    """The plant's constants as hhel_spec.batch_plant reads them (its *_STEP ... entries), from the
    same expressions as hhel_plant.locomotive.Locomotive."""
    p, period, substeps = scenario.locomotive, scenario.control_period, scenario.plant_substeps
    step = period / substeps
    values = {
        plant.SPEED_RATIO: p.speed_per_motor_speed, plant.LOAD_PER_ADHESION: p.load_torque_per_adhesion,
        plant.INERTIA: p.motor_inertia, plant.AXLE_LOAD: p.axle_load, plant.GRAVITY: p.gravity,
        plant.TOTAL_MASS: p.total_mass, plant.RESISTANCE_L: p.resistance_l, plant.RESISTANCE_P: p.resistance_p,
        plant.RESISTANCE_Q: p.resistance_q, plant.BREAKAWAY_SPEED: p.resistance_breakaway_speed,
        plant.SQUARE: 2.0, plant.PEAK_TORQUE: p.peak_motor_torque, plant.AXLE_POWER: p.axle_power,
        plant.STEP: step, plant.HALF_STEP: 0.5 * step, plant.SIXTH_STEP: step / 6.0,
        plant.SUBSTEPS: float(substeps), plant.KMH_PER_MS: 3.6,
    }
    constants = np.empty(len(values))
    for index, value in values.items():
        constants[index] = value
    return constants


def surface_rows(scenario: Scenario, step: int) -> np.ndarray:
    """(5, A) -a, -b [s/m], c [-], v_opt [m/s], mu_max [-] of each axle's surface in period `step`."""
    curves = scenario.surfaces_at(step)
    a = np.array([curve.a for curve in curves])
    b = np.array([curve.b for curve in curves])
    optima = [curve.optimum(0.0) for curve in curves]
    return np.array([-a, -b, [curve.c for curve in curves], [o[0] for o in optima], [o[1] for o in optima]])


def sensor_draws(scenario: Scenario, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The normal draws of the run's sensors per control step, in the scalar plant's order
    (SensorModel.read: omega_m per axle, radar, accelerometer, each only if its noise is on):
    (steps, A), (steps,), (steps,), zero where off."""
    s, axles = scenario.sensors, scenario.locomotive.axle_count
    widths = [axles if s.motor_speed_noise > 0 else 0, int(s.radar_noise > 0), int(s.acceleration_noise > 0)]
    draws = np.random.default_rng(s.seed).standard_normal((steps, sum(widths)))
    motor, radar, acceleration = np.zeros((steps, axles)), np.zeros(steps), np.zeros(steps)
    motor[:, :widths[0]] = draws[:, :widths[0]]
    if widths[1]:
        radar[:] = draws[:, widths[0]]
    if widths[2]:
        acceleration[:] = draws[:, widths[0] + widths[1]]
    return motor, radar, acceleration


def surface_names(scenario: Scenario, steps: int) -> np.ndarray:
    """(steps, A) object array: the name of the surface under each axle per control step."""
    names = np.full((steps, scenario.locomotive.axle_count), "", dtype=object)
    for step in scenario.switch_steps():
        if step < steps:
            names[step:] = [curve.name for curve in scenario.surfaces_at(step)]
    return names


@dataclasses.dataclass
class Batch:
    """Every array of a batch: the plant's state and constants, the twins, the records."""

    scenarios: Sequence[Scenario]
    constants: np.ndarray
    axle: np.ndarray
    run: np.ndarray
    sensors: np.ndarray
    noise: tuple[np.ndarray, np.ndarray, np.ndarray]
    twins: tuple[Twin, Twin | None, Twin]
    switches: dict[int, list[tuple[int, np.ndarray]]]
    axle_record: np.ndarray
    run_record: np.ndarray
    exponentials: np.ndarray = dataclasses.field(init=False)
    alive: np.ndarray = dataclasses.field(init=False)
    active: np.ndarray = dataclasses.field(init=False)
    outputs: np.ndarray = dataclasses.field(init=False)
    raised: np.ndarray = dataclasses.field(init=False)
    saturated: np.ndarray = dataclasses.field(init=False)
    outside: np.ndarray = dataclasses.field(init=False)
    failure: np.ndarray = dataclasses.field(init=False)

    def __post_init__(self) -> None:
        runs, axles = self.axle.shape[1:]
        self.exponentials = np.zeros((2, runs, axles))
        self.alive = np.ones(runs, dtype=bool)
        self.active = np.zeros((runs, axles), dtype=bool)
        self.outputs = np.full((OUTPUT_ROWS, runs * axles), np.nan)
        self.raised = np.zeros(runs * axles, dtype=bool)
        self.saturated = np.zeros((runs, axles), dtype=np.int64)
        self.outside = np.zeros((runs, axles), dtype=np.int64)
        self.failure = np.zeros((3, runs), dtype=np.int64)


def build_batch(scenarios: Sequence[Scenario], wiring: Wiring) -> Batch:
    """The batch of `scenarios` at t = 0 (check_batch first)."""
    first = scenarios[0]
    runs, axles, steps = len(scenarios), first.locomotive.axle_count, first.step_count
    axle = np.zeros((plant.AXLE_ROWS, runs, axles))
    axle[plant.OMEGA] = first.initial_vehicle_speed / first.locomotive.speed_per_motor_speed
    run = np.zeros((plant.RUN_ROWS, runs))
    run[plant.SPEED] = float(first.initial_vehicle_speed)
    switches: dict[int, list[tuple[int, np.ndarray]]] = {}
    for index, scenario in enumerate(scenarios):
        for step in scenario.switch_steps():
            switches.setdefault(step, []).append((index, surface_rows(scenario, step)))
    sensors = np.array([[s.sensors.encoder_resolution, s.sensors.motor_speed_noise, s.sensors.radar_noise,
                         s.sensors.radar_bias, s.sensors.acceleration_noise] for s in scenarios]).T
    draws = [sensor_draws(scenario, steps) for scenario in scenarios]
    noise = tuple(np.ascontiguousarray(np.stack([d[i] for d in draws])) for i in range(3))
    return Batch(scenarios, plant_constants(first), axle, run, np.ascontiguousarray(sensors), noise,
                 stack_twins(first, wiring, runs * axles), switches,
                 np.full((runs, steps, len(AXLE_COLUMNS), axles), np.nan),
                 np.full((runs, steps, len(RUN_COLUMNS)), np.nan))


def step_batch(batch: Batch, k: int) -> None:
    """Control step k of every run alive: from t_k to t_{k+1}."""
    for index, rows in batch.switches.get(k, ()):
        batch.axle[CURVE_ROWS, index] = rows
    observer, seeker, controller = batch.twins
    seeker_kind, seeker_parameters, seeker_state = ((seeker.kind, seeker.parameters, seeker.state) if seeker
                                                    else (NO_SEEKER, np.zeros(0), np.zeros((0, 0))))
    plant.start(batch.constants, batch.axle, batch.run, batch.alive, batch.exponentials)
    np.exp(batch.exponentials, out=batch.exponentials)
    plant.measure(k, batch.constants, batch.axle, batch.run, batch.alive, batch.exponentials, batch.sensors,
                  *batch.noise, batch.active, observer.kind, observer.parameters, observer.state, seeker_kind,
                  seeker_parameters, seeker_state, controller.kind, controller.parameters, controller.state,
                  batch.outputs, batch.raised, batch.axle_record, batch.run_record, batch.saturated, batch.outside,
                  batch.failure)
    for stage in range(1, 4 * batch.scenarios[0].plant_substeps):
        np.exp(batch.exponentials, out=batch.exponentials)
        plant.advance(k, stage, batch.constants, batch.axle, batch.run, batch.alive, batch.exponentials,
                      batch.failure)


def result(batch: Batch, index: int, step_seconds: list[float]) -> RunResult:
    """Run `index`'s RunResult, its record cut where it failed, as run_reference gives it."""
    scenario = batch.scenarios[index]
    steps, period = scenario.step_count, scenario.control_period
    arrays = {name: np.ascontiguousarray(batch.axle_record[index, :, row]) for row, name in enumerate(AXLE_COLUMNS)}
    arrays.update({name: np.ascontiguousarray(batch.run_record[index, :, row]) for row, name in enumerate(RUN_COLUMNS)})
    record = RunRecord(time=np.arange(steps) * period, surface=surface_names(scenario, steps), **arrays)
    code, step, axle = batch.failure[:, index]
    error = None
    if code == plant.TORQUE_NOT_FINITE:
        command = batch.axle_record[index, step, plant.RECORD_COMMAND, axle]
        error = f"t = {step * period:.3f} s: non-finite torque command on axle {axle + 1}: {command}"
        steps = step + 1
    elif code == plant.RAISED:
        error = (f"t = {step * period:.3f} s: a core or the plant raises here in the per-run runner "
                 "(run alone, it gives the exception)")
        steps = step
    if error is not None:
        arrays = {name: array[:steps] for name, array in record.numeric_arrays().items()}
        record = RunRecord(surface=record.surface[:steps], **arrays)
    return RunResult(record, error, batch.saturated[index].copy(), batch.outside[index].copy(), step_seconds)


def run_batch(scenarios: Sequence[Scenario], stack: str, observer: str | None = None,
              overrides: Mapping[str, str] | None = None) -> list[RunResult]:
    """Run every scenario with `stack` on every axle (its observer replaced by `observer`, other
    roles by `overrides`), all together; one RunResult per scenario, in order, as run_reference
    would give it (step_seconds: each run's share of the batch's step [s]). BatchError if the
    batch runner cannot run them together (check_batch)."""
    wiring = batch_wiring(scenarios, stack, observer, overrides)
    check_batch(scenarios, wiring)
    batch = build_batch(scenarios, wiring)
    step_seconds = []
    for k in range(scenarios[0].step_count):
        started = time.perf_counter()
        step_batch(batch, k)
        step_seconds.append((time.perf_counter() - started) / len(scenarios))
        if not batch.alive.any():
            break
    return [result(batch, index, step_seconds) for index in range(len(scenarios))]


def measure_batch(scenario: Scenario, runs: int, stack: str, observer: str | None = None) -> dict[str, float | int]:
    """Figures of one batch of `runs` copies of `scenario`, their sensors seeded seed, seed + 1,
    ...: compile_s, the wall time of a first one-step batch (numba compiling the kernels, or
    loading them from its cache); then for the whole batch wall_s and cpu_s [s], simulated_s
    (runs x duration), real_time_factor (simulated_s / wall_s), step_us (one control step of the
    whole batch) and run_step_us (of one run) [us]. Prints nothing, asserts nothing."""
    copies = [dataclasses.replace(scenario, sensors=dataclasses.replace(scenario.sensors,
                                                                       seed=scenario.sensors.seed + i))
              for i in range(runs)]
    started = time.perf_counter()
    run_batch([dataclasses.replace(scenario, duration=scenario.control_period)], stack, observer)
    compile_seconds = time.perf_counter() - started
    started, cpu = time.perf_counter(), time.process_time()
    run_batch(copies, stack, observer)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    steps, simulated = scenario.step_count, runs * scenario.duration
    return {"runs": runs, "stack": stack, "compile_s": compile_seconds, "wall_s": wall, "cpu_s": cpu,
            "simulated_s": simulated, "real_time_factor": simulated / wall, "step_us": wall / steps * 1e6,
            "run_step_us": wall / steps / runs * 1e6}
