"""Sensor imperfections against the three stacks: what reaches each controller and what it costs.

The paper's claim (Section 1): DAC's differentiation amplifies disturbances. The stacks use the
same measurements (omega_m from the encoder, v_t from the radar, dv_t/dt from the accelerometer)
differently:

- SMES-ABLF and SMES-SMC: e_2 = v_s - v_s* on the measured creep v_s = omega_m r / R_g - v_t, no
  derivative; mu_hat into the seeker; T_L hat and dv_t/dt as feed-forward of the torque;
- DAC: the differential acceleration a_s = dv_d/dt - dv_t/dt and the adhesion rate r = d mu_hat/dt,
  each a difference quotient after one low-pass of time constant tau (hhel_dac/dac.py); the sign
  of r / a_s ramps the torque (held while |a_s| <= a_min or |r| <= r_min), a_s > a_skid cuts it.

(The NTSMO differences e_1 = omega_m - omega_hat in every stack, so mu_hat carries speed noise in all.)

`probed_run` runs one stack exactly as hhel_spec.runner.run_reference does (same cores, same
order, the same record bit for bit) and also keeps the measurements, the true dv_t/dt, and DAC's own
a_s and slope sign sigma. `summarise` reduces a run to the figures of `NoiseSummary`; `main`
prints, as Markdown, clean against noisy per stack and a sweep over the noise level:

    python -m hhel_analysis.noise [--scenario paper_sensors] [--factors 0 0.5 1 2 4]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hhel_analysis.metrics import compute_metrics
from hhel_plant.locomotive import SensorSettings
from hhel_spec.axle import AxleStack
from hhel_spec.build import build_plant
from hhel_spec.record import RunRecord
from hhel_spec.registry import registry
from hhel_spec.runner import axle_outputs, record_step, stack_wiring
from hhel_spec.scenario import Scenario, load_scenario

IMPERFECTIONS = ("encoder_resolution", "motor_speed_noise", "radar_noise", "radar_bias", "acceleration_noise")
"""The SensorSettings fields a noise level scales (all but the seed)."""

SLOPE_MARGIN = 0.02
"""[m/s]: sigma is judged only where |v_s - v_opt| exceeds this, so the true slope sign is unambiguous."""


def scaled_sensors(sensors: SensorSettings, factor: float) -> SensorSettings:
    """`sensors` with every imperfection (quantum [rad/s], noise std, radar bias) times `factor` [-]; same seed."""
    return dataclasses.replace(sensors, **{name: getattr(sensors, name) * factor for name in IMPERFECTIONS})


def with_sensors(scenario: Scenario, sensors: SensorSettings) -> Scenario:
    """`scenario` with its `sensors` section replaced."""
    return dataclasses.replace(scenario, sensors=sensors)


@dataclass(frozen=True)
class ProbedRun:
    """A reference run plus what the controllers saw; (N,) or (N, A) arrays, one row per control step."""

    stack: str
    record: RunRecord
    """As run_reference records it (true states, estimates, commands)."""
    measured_motor_speed: np.ndarray
    """omega_m read by the encoder [rad/s], (N, A)."""
    measured_vehicle_speed: np.ndarray
    """v_t read by the radar [m/s], (N,)."""
    measured_acceleration: np.ndarray
    """dv_t/dt read by the accelerometer [m/s^2], (N,)."""
    true_acceleration: np.ndarray
    """True dv_t/dt [m/s^2], (N,)."""
    creep_acceleration: np.ndarray
    """DAC's a_s [m/s^2], (N, A); NaN for the SMES stacks."""
    slope_sign: np.ndarray
    """DAC's sigma after the step [-], (N, A); NaN for the SMES stacks."""


def probed_run(scenario: Scenario, stack: str, observer: str = "ntsmo") -> ProbedRun:
    """Run `scenario` with `stack` and `observer` on every axle, as run_reference does, keeping the measurements."""
    plant = build_plant(scenario)
    count, steps = scenario.locomotive.axle_count, scenario.step_count
    wiring = stack_wiring(scenario, stack, observer)
    axles = [AxleStack(scenario, wiring) for _ in range(count)]
    dac = wiring.kinds().get("controller") == "dac"
    record = RunRecord.empty(steps, count)
    motor_speed, creep_acceleration, slope_sign = (np.full((steps, count), np.nan) for _ in range(3))
    vehicle_speed, acceleration, true_acceleration = (np.full(steps, np.nan) for _ in range(3))
    for k in range(steps):
        measurement, truth = plant.measure(), plant.truth()
        true_acceleration[k] = plant.derivatives(plant.motor_speed, plant.vehicle_speed, plant.applied_torque)[1]
        outputs = axle_outputs(axles, measurement)
        motor_speed[k] = measurement.motor_speed
        vehicle_speed[k], acceleration[k] = measurement.vehicle_speed, measurement.vehicle_acceleration
        if dac:
            creep_acceleration[k] = [axle.cores["controller"].creep_acceleration for axle in axles]
            slope_sign[k] = [axle.cores["controller"].slope_sign for axle in axles]
        record.torque[k] = plant.step(record_step(record, k, plant, truth, outputs)).applied_torque
    return ProbedRun(stack, record, motor_speed, vehicle_speed, acceleration, true_acceleration,
                     creep_acceleration, slope_sign)


def dac_rates(wheel_speed: np.ndarray, vehicle_acceleration: np.ndarray, adhesion: np.ndarray,
              filter_time_constant: float, control_period: float) -> tuple[np.ndarray, np.ndarray]:
    """(a_s [m/s^2], r [1/s]) per step, formed as DAC forms them, from v_d [m/s] (N, A), dv_t/dt [m/s^2] (N,)
    and mu [-] (N, A): each input low-passed with time constant tau [s] (the first sample taken as the
    filter's state), then a_s = difference of filtered v_d / T_s [s] - filtered dv_t/dt, r = difference
    of filtered mu / T_s (both differences are zero at the first step)."""
    smoothing = control_period / (filter_time_constant + control_period)
    inputs = (wheel_speed, np.broadcast_to(vehicle_acceleration[:, None], wheel_speed.shape), adhesion)
    filtered = [np.empty_like(wheel_speed) for _ in inputs]
    for signal, out in zip(inputs, filtered):
        out[0] = signal[0]
        for k in range(1, len(signal)):
            out[k] = out[k - 1] + smoothing * (signal[k] - out[k - 1])
    speed, acceleration, mu = filtered
    creep_acceleration, adhesion_rate = -acceleration, np.zeros_like(mu)
    creep_acceleration[1:] += (speed[1:] - speed[:-1]) / control_period
    adhesion_rate[1:] = (mu[1:] - mu[:-1]) / control_period
    return creep_acceleration, adhesion_rate


def _rms(values: np.ndarray) -> float:
    """Root mean square of the finite entries of `values`."""
    finite = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan


@dataclass(frozen=True)
class NoiseSummary:
    """One run's figures; per-surface tuples are the worst axle of each segment (dry, wet, snow)."""

    stack: str
    adhesion_ratio: tuple[float, ...]
    """Mean mu / mu_max from 1 s into the segment [-] (the metrics' mean_adhesion_ratio)."""
    creep_error: tuple[float, ...]
    """Mean creep over the last 3 s / v_opt - 1 [-] (creep_mean_error)."""
    torque_ripple: tuple[float, ...]
    """Std of the torque about its linear trend, last 3 s [N m] (torque_ripple)."""
    wheel_speed_noise: float
    """RMS of measured minus true v_d = omega_m r / R_g [m/s]: the encoder's part."""
    creep_noise: float
    """RMS of measured minus true creep speed [m/s] (encoder and radar): what reaches e_2 of ABLF and SMC."""
    adhesion_noise: float
    """RMS of mu_hat - mu [-]: what reaches the seeker (and DAC's r)."""
    creep_acceleration_noise: float
    """RMS of a_s from the measurements minus a_s from the true signals [m/s^2], DAC's operator."""
    adhesion_rate_noise: float
    """RMS of r from mu_hat minus r from the true mu [1/s], DAC's operator."""
    readhesion_rate: float
    """DAC only: onsets of a_s > a_skid (skid detections, each cutting the torque) per axle and second
    [1/s]; NaN otherwise."""
    false_readhesion_share: float
    """DAC only: share of those onsets at which a_s from the true signals stayed <= a_skid (noise made them) [-]."""
    wrong_slope_share: float
    """DAC only: share of steps with |v_s - v_opt| > SLOPE_MARGIN where sigma != sgn(v_opt - v_s) [-]."""
    final_speed: float
    """v_t at the end [m/s]."""



def summarise(run: ProbedRun, scenario: Scenario) -> NoiseSummary:
    """The figures of NoiseSummary for `run` of `scenario`."""
    record, dac = run.record, scenario.gains["dac"]
    worst = [segment["worst"] for segment in compute_metrics(record, scenario.creep_barrier)["segments"]]
    ratio = scenario.locomotive.speed_per_motor_speed
    measured_creep = run.measured_motor_speed * ratio - run.measured_vehicle_speed[:, None]
    rates = [dac_rates(speed * ratio, acceleration, mu, dac.filter_time_constant, scenario.control_period)
             for speed, acceleration, mu in ((run.measured_motor_speed, run.measured_acceleration, record.mu_hat),
                                             (record.omega_m, run.true_acceleration, record.mu))]
    (measured_as, measured_r), (true_as, true_r) = rates
    readhesion, false_share, wrong_share = math.nan, math.nan, math.nan
    if run.stack == "dac":
        skid = run.creep_acceleration > dac.skid_acceleration
        onsets = skid[1:] & ~skid[:-1]
        readhesion = float(np.count_nonzero(onsets)) / (record.axle_count * scenario.duration)
        noise_made = (true_as <= dac.skid_acceleration)[1:][onsets]
        false_share = float(np.mean(noise_made)) if noise_made.size else math.nan
        offset = record.v_opt - record.creep_speed
        judged = np.abs(offset) > SLOPE_MARGIN
        wrong_share = float(np.mean(run.slope_sign[judged] != np.sign(offset[judged])))
    return NoiseSummary(
        stack=run.stack,
        adhesion_ratio=tuple(w["mean_adhesion_ratio"] for w in worst),
        creep_error=tuple(w["creep_mean_error"] for w in worst),
        torque_ripple=tuple(w["torque_ripple"] for w in worst),
        wheel_speed_noise=_rms((run.measured_motor_speed - record.omega_m) * ratio),
        creep_noise=_rms(measured_creep - record.creep_speed),
        adhesion_noise=_rms(record.mu_hat - record.mu),
        creep_acceleration_noise=_rms(measured_as - true_as),
        adhesion_rate_noise=_rms(measured_r - true_r),
        readhesion_rate=readhesion,
        false_readhesion_share=false_share,
        wrong_slope_share=wrong_share,
        final_speed=float(record.v_t[-1]),
    )


def sweep(scenario: Scenario, stacks: Sequence[str], factors: Sequence[float],
          observer: str = "ntsmo") -> dict[float, dict[str, NoiseSummary]]:
    """factor [-] -> stack -> summary of `scenario` with its sensor imperfections times factor."""
    return {
        factor: {stack: summarise(probed_run(with_sensors(scenario, scaled_sensors(scenario.sensors, factor)),
                                             stack, observer), scenario) for stack in stacks}
        for factor in factors
    }


COMPARISON_HEADER = (
    "| stack | run | mean μ/μ_max (dry / wet / snow) | creep error [%] | torque ripple [N·m] "
    "| v_d noise [mm/s] | creep noise [mm/s] | a_s noise [m/s²] (/ a_min) | r noise [1/s] "
    "| DAC skid detections [1/s] (by noise) | DAC wrong slope | final v_t [m/s] |"
)
SWEEP_HEADER = (
    "| factor | stack | mean μ/μ_max (dry / wet / snow) | loss vs clean | torque ripple [N·m] "
    "| ripple vs clean | a_s noise / a_min | DAC wrong slope | final v_t [m/s] |"
)


def _ratio(noisy: float, clean: float) -> str:
    """noisy / clean to two decimals, '-' if undefined."""
    if not (math.isfinite(noisy) and math.isfinite(clean)) or clean == 0:
        return "-"
    return f"{noisy / clean:.2f}"


def _per_surface(values: Sequence[str]) -> str:
    """'dry / wet / snow' cell."""
    return " / ".join(values)


def _dac_cells(s: NoiseSummary) -> list[str]:
    """Skid detections per axle and second (share made by noise) and wrong slope share; '-' for SMES stacks."""
    if s.stack != "dac":
        return ["-", "-"]
    share = "-" if math.isnan(s.false_readhesion_share) else f"{100 * s.false_readhesion_share:.0f} %"
    return [f"{s.readhesion_rate:.1f} ({share})", f"{100 * s.wrong_slope_share:.1f} %"]


def _cells(s: NoiseSummary, dac_deadband: float) -> list[str]:
    """The comparison table's cells of one summary; a_s noise also in units of a_min [m/s^2]."""
    return [
        _per_surface([f"{v:.4f}" for v in s.adhesion_ratio]),
        _per_surface([f"{100 * v:+.1f}" for v in s.creep_error]),
        _per_surface([f"{v:.0f}" for v in s.torque_ripple]),
        f"{1e3 * s.wheel_speed_noise:.2f}", f"{1e3 * s.creep_noise:.2f}",
        f"{s.creep_acceleration_noise:.3f} ({s.creep_acceleration_noise / dac_deadband:.1f})",
        f"{s.adhesion_rate_noise:.2f}", *_dac_cells(s), f"{s.final_speed:.4f}",
    ]


def comparison_table(clean: dict[str, NoiseSummary], noisy: dict[str, NoiseSummary], scenario: Scenario) -> str:
    """Markdown: per stack the clean run, the noisy run and noisy/clean (for mu/mu_max the ratio of the
    losses 1 - mu/mu_max, for the creep error the change in percentage points)."""
    deadband = scenario.gains["dac"].acceleration_deadband
    lines = [COMPARISON_HEADER, "|---" * COMPARISON_HEADER.count(" | ") + "|---|"]
    for stack, c in clean.items():
        n = noisy[stack]
        lines += [f"| {stack} | {name} | " + " | ".join(_cells(s, deadband)) + " |"
                  for name, s in (("clean", c), ("noisy", n))]
        ratio = [
            _per_surface([_ratio(1 - a, 1 - b) for a, b in zip(n.adhesion_ratio, c.adhesion_ratio)]),
            _per_surface([f"{100 * (a - b):+.1f} pp" for a, b in zip(n.creep_error, c.creep_error)]),
            _per_surface([_ratio(a, b) for a, b in zip(n.torque_ripple, c.torque_ripple)]),
            "-", "-", "-", _ratio(n.adhesion_rate_noise, c.adhesion_rate_noise),
            _ratio(n.readhesion_rate, c.readhesion_rate), _ratio(n.wrong_slope_share, c.wrong_slope_share),
            _ratio(n.final_speed, c.final_speed),
        ]
        lines.append(f"| {stack} | noisy/clean | " + " | ".join(ratio) + " |")
    return "\n".join(lines)


def mean_loss(summary: NoiseSummary) -> float:
    """1 - mu/mu_max averaged over the surfaces [-]: the adhesion a run leaves unused."""
    return float(1.0 - np.mean(summary.adhesion_ratio))


def sweep_table(results: dict[float, dict[str, NoiseSummary]], scenario: Scenario) -> str:
    """Markdown: per noise factor and stack, mean mu/mu_max, the loss 1 - mu/mu_max and the torque ripple
    (means over the surfaces) against factor 0, a_s noise / a_min, DAC's wrong slope share, final v_t."""
    base, deadband = results[min(results)], scenario.gains["dac"].acceleration_deadband
    lines = [SWEEP_HEADER, "|---" * SWEEP_HEADER.count(" | ") + "|---|"]
    for factor, summaries in results.items():
        for stack, s in summaries.items():
            ripple, clean_ripple = (float(np.mean(x.torque_ripple)) for x in (s, base[stack]))
            cells = [f"{factor:g}", stack, _per_surface([f"{v:.4f}" for v in s.adhesion_ratio]),
                     _ratio(mean_loss(s), mean_loss(base[stack])), f"{ripple:.0f}", _ratio(ripple, clean_ripple),
                     f"{s.creep_acceleration_noise / deadband:.2f}", _dac_cells(s)[1], f"{s.final_speed:.4f}"]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    """Print the clean-vs-noisy table (factors 0 and 1) and the sweep for a scenario with a `sensors` section."""
    parser = argparse.ArgumentParser(prog="python -m hhel_analysis.noise", description=main.__doc__)
    parser.add_argument("--scenario", default="paper_sensors", help="built-in name or YAML path")
    parser.add_argument("--stacks", nargs="+", default=["smes-ablf", "smes-smc", "dac"],
                        choices=tuple(registry().stacks))
    parser.add_argument("--observer", default="ntsmo", choices=("ntsmo", "fdso"))
    parser.add_argument("--factors", nargs="+", type=float, default=[0.0, 0.5, 1.0, 2.0, 4.0],
                        help="noise levels as multiples of the scenario's (0 and 1 are always run)")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    if scenario.consist is not None:
        parser.error(f"--scenario {args.scenario}: the noise study runs a single locomotive, not a consist")
    results = sweep(scenario, args.stacks, sorted({0.0, 1.0, *args.factors}), args.observer)
    print(f"{scenario.source}: {scenario.sensors}, observer {args.observer}\n")
    print(comparison_table(results[0.0], results[1.0], scenario), "\n")
    print(sweep_table(results, scenario))


if __name__ == "__main__":
    main()
