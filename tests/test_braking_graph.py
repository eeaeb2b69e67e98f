"""Electric braking through the ROS 2 graph: equal to the reference bit for bit on each braking
scenario (bags included, /locomotive/demand among their topics), and the fail-safe law in
braking: a controller killed mid-brake leaves its axle a brake torque that ramps down, without
wheel lock. Short runs on two axles (the brake envelope scaled to them)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from graph_helpers import assert_same_messages, run_with_kill, scenario_document, start_run
from test_graph import assert_equals_reference

from hhel_analysis.bag_reader import bag_summary, read_run
from hhel_analysis.braking import LOCK_RATIO
from hhel_analysis.reference_bag import run_reference_bag
from hhel_msgs_py import contract
from hhel_plant.failsafe import FailSafeSettings
from hhel_spec.scenario import load_scenario

BRAKE_AT = 0.3
"""[s] the brake demand of the short runs."""


def short_braking(path: Path, name: str, duration: float, **changes) -> Path:
    """Built-in scenario `name` on two axles (the brake's force and power a quarter of the
    locomotive's, as each axle's share), braking from BRAKE_AT, for `duration` s, with `changes`."""
    document = scenario_document(name)
    document["locomotive"]["axle_count"] = 2
    document["electric_brake"].update(max_force=document["electric_brake"]["max_force"] / 4,
                                      max_power=document["electric_brake"]["max_power"] / 4)
    document.update(duration=duration, demand=[{"start": 0.0, "demand": 1.0}, {"start": BRAKE_AT, "demand": -1.0}],
                    **changes)
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize("name,stack,changes", [
    ("braking", "smes-ablf", {"schedule": [{"start": 0.0, "surface": "dry"}, {"start": 0.9, "surface": "wet"}]}),
    ("braking_low_adhesion", "dac", {"patches": [{"start": 5.0, "length": 3.0, "surface": "low"}]}),
])
def test_braking_graph_equals_the_reference(tmp_path, name, stack, changes):
    scenario = short_braking(tmp_path / f"{name}.yaml", name, 1.5, **changes)
    run = start_run(tmp_path / "run", "--scenario", str(scenario), "--stack", stack)
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    assert_equals_reference(tmp_path / "run", stack, scenario)
    reference_bag = tmp_path / "reference"
    run_reference_bag(load_scenario(str(scenario)), stack, "ntsmo", reference_bag)
    assert contract.DEMAND in assert_same_messages(tmp_path / "run" / "bag", reference_bag)


def test_a_controller_killed_mid_brake_leaves_a_ramped_down_brake_without_wheel_lock(tmp_path):
    scenario = short_braking(tmp_path / "braking.yaml", "braking", 2.0,
                             schedule=[{"start": 0.0, "surface": "dry"}, {"start": 0.6, "surface": "wet"}])
    code, out, err = run_with_kill(tmp_path / "run", scenario, [("controller", "/axle1")], 0.8)
    assert code == 0, err
    [fault] = json.loads((tmp_path / "run" / "run.json").read_text())["faults"]
    assert fault["axle"] == 1 and "/axle1/controller exited with code -9" in fault["reason"]
    assert bag_summary(tmp_path / "run" / "bag").count_differences() == {}
    record = read_run(tmp_path / "run" / "bag").record
    loaded = load_scenario(str(scenario))
    k0 = fault["step"]
    assert k0 > BRAKE_AT * loaded.control_rate
    applied = record.torque[k0:, 0]
    assert applied[0] < 0.0  # it was braking
    steps = np.diff(np.abs(applied))
    fastest = FailSafeSettings().slip_ramp_rate * loaded.control_period
    assert np.all(steps <= 1e-9) and np.all(steps >= -fastest - 1e-9) and applied[-1] == 0.0
    assert np.all(applied <= 0.0)  # the sign of the brake is kept
    rim = record.omega_m * loaded.locomotive.speed_per_motor_speed
    assert np.all(rim > LOCK_RATIO * record.v_t[:, None])
    assert np.all(record.torque[k0:, 1] < 0.0)  # the other axle brakes on under its controller
