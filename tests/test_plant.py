"""The plant: force balance, motor limits, and integration error against scipy's Radau."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hhel_spec.build import build_plant


def test_force_balance_matches_equations_1_to_3(paper):
    plant = build_plant(paper)
    p = paper.locomotive
    creep = np.linspace(0.0, 0.35, p.axle_count)
    vehicle_speed = 2.0
    motor_speed = (vehicle_speed + creep) / p.speed_per_motor_speed
    torque = np.full(p.axle_count, 5000.0)
    motor_acceleration, vehicle_acceleration, velocity = plant.derivatives(motor_speed, vehicle_speed, torque)
    mu = paper.surfaces["dry"].coefficient(creep)
    np.testing.assert_allclose(motor_acceleration, (torque - mu * 30e3 * 9.81 * 0.625 / 6.294) / 11.0, rtol=1e-12)
    # Davis resistance in N/kN at 7.2 km/h, times M g in kN
    resistance = (0.5 + 0.041 * 7.2 + 0.0022 * 7.2**2) * 6e6 * 9.81 / 1000 * np.tanh(2.0 / 0.01)
    assert vehicle_acceleration == pytest.approx((mu.sum() * 30e3 * 9.81 - resistance) / 6e6, rel=1e-12)
    assert velocity == vehicle_speed


def test_train_at_rest_without_traction_stays_at_rest(paper):
    plant = build_plant(paper)
    for _ in range(100):
        plant.step(np.zeros(paper.locomotive.axle_count))
    assert plant.vehicle_speed == 0.0 and plant.distance == 0.0


def test_commands_beyond_motor_limits_are_clipped_and_reported(paper):
    plant = build_plant(paper)
    p = paper.locomotive
    command = np.full(p.axle_count, 1000.0)
    command[2] = 2 * p.peak_motor_torque
    command[5] = -3 * p.peak_motor_torque
    report = plant.step(command)
    assert report.saturated.tolist() == [False, False, True, False, False, True, False, False]
    assert report.applied_torque[2] == p.peak_motor_torque and report.applied_torque[5] == -p.peak_motor_torque
    # at speed, the power limit P / omega_m is below the peak torque
    plant.motor_speed = np.full(p.axle_count, 200.0)
    assert plant.limit_torque(np.full(p.axle_count, p.peak_motor_torque)).applied_torque[0] == pytest.approx(6000.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_command_is_rejected_naming_the_axle(paper, bad):
    plant = build_plant(paper)
    command = np.zeros(paper.locomotive.axle_count)
    command[3] = bad
    with pytest.raises(ValueError, match="axle 4"):
        plant.step(command)
    assert plant.step_index == 0


def test_rk4_matches_radau_on_the_paper_scenario(paper):
    """15 s, dry/wet/snow, 8 axles, from rest; torque held per 50 ms block, near each surface's peak."""
    plant, exact = build_plant(paper), build_plant(paper)
    p, ts, n = paper.locomotive, paper.control_period, paper.locomotive.axle_count
    block = 50
    phase = 0.5 + 0.1 * np.arange(n)

    def torque(t: float) -> np.ndarray:
        mu_max = np.array([c.max_adhesion for c in paper.surfaces_at(round(t / ts))])
        ripple = 0.9 + 0.1 * np.sin(2 * np.pi * phase * t)
        return 0.95 * p.load_torque_per_adhesion * mu_max * (1 - np.exp(-t / 0.3)) * ripple

    def rhs(t, y, held):
        motor, vehicle, velocity = exact.derivatives(y[:n], y[n], held)
        return np.concatenate([motor, [vehicle, velocity]])

    y = np.concatenate([exact.motor_speed, [exact.vehicle_speed, exact.distance]])
    worst_motor = worst_creep = 0.0
    for k in range(0, paper.step_count, block):
        held = torque(k * ts)
        exact._curves = exact._curve_arrays(k)
        y = solve_ivp(rhs, (k * ts, (k + block) * ts), y, method="Radau", rtol=1e-10, atol=1e-12, args=(held,)).y[:, -1]
        for _ in range(block):
            plant.step(held)
        worst_motor = max(worst_motor, np.abs(plant.motor_speed - y[:n]).max())
        creep = plant.motor_speed * p.speed_per_motor_speed - plant.vehicle_speed
        worst_creep = max(worst_creep, np.abs(creep - (y[:n] * p.speed_per_motor_speed - y[n])).max())
    assert plant.vehicle_speed > 0.5  # the run really moved the train
    assert worst_motor < 1e-6  # rad/s
    assert worst_creep < 1e-7  # m/s
    assert abs(plant.vehicle_speed - y[n]) < 1e-9
    assert abs(plant.distance - y[n + 1]) < 1e-8


def test_surface_switch_takes_effect_at_its_control_step(paper):
    assert [c.name for c in paper.surfaces_at(4999)] == ["dry"] * 8
    assert [c.name for c in paper.surfaces_at(5000)] == ["wet"] * 8
    assert [c.name for c in paper.surfaces_at(10000)] == ["snow"] * 8


def test_seeded_sensor_noise_is_reproducible(paper):
    noisy = dataclasses.replace(paper, sensors=dataclasses.replace(paper.sensors, motor_speed_noise=0.1, seed=7))
    readings = [build_plant(noisy).measure().motor_speed for _ in range(2)]
    np.testing.assert_array_equal(readings[0], readings[1])
    assert np.any(readings[0] != 0.0)
