"""Sanders: the slip-triggered policy on the measured creep (its triggers, its hold, its bogies),
the plant's reservoir against its closed form and the factor applied only behind a sanding
bogie's sander, on the named surfaces and below the speed limit, with the command of the step;
the sander's declaration checked; short sanded runs through the graph equal to the reference bit
for bit, bags included; and a killed sander handled as any dead node."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rogue_nodes
import yaml
from graph_helpers import assert_same_messages, read_domain, run_with_kill, scenario_document, start_run
from test_graph import assert_equals_reference

from hhel_analysis.bag_reader import read_messages, read_run
from hhel_analysis.reference_bag import run_reference_bag
from hhel_bringup.isolation import isolated_environment
from hhel_core.plugin import Algorithm
from hhel_core.signals import BUILTIN_SIGNALS
from hhel_msgs_py import contract
from hhel_plant.sanding import Sanders, SandingSettings
from hhel_sander.slip_triggered import SlipTriggeredGains, SlipTriggeredSander
from hhel_spec.build import build_plant
from hhel_spec.documents import ScenarioError
from hhel_spec.registry import Registry, RegistryError, registry
from hhel_spec.runner import run_reference
from hhel_spec.scenario import SurfaceChange, load_scenario, parse_scenario

SETTINGS = SandingSettings(kind="slip_triggered", factor=2.0, surfaces=("leaf",), max_speed=16.7, capacity=8.0,
                           flow_rate=0.5)
GAINS = SlipTriggeredGains(slip_creep=0.25, slide_creep=0.1, hold_time=2.0)
PERIOD = 1e-3


def test_a_reservoir_is_empty_after_capacity_over_flow_rate_seconds_of_sanding():
    sanders = Sanders(SETTINGS, 4, PERIOD)
    periods = 0
    while sanders.open(np.array([True, False]))[0]:  # bogie 1 commanded throughout, bogie 2 never
        periods += 1
    assert periods == round(SETTINGS.capacity / SETTINGS.flow_rate / PERIOD)  # 16 s
    assert sanders.sand_left.tolist() == [0.0, SETTINGS.capacity] and not sanders.open(np.array([True, True]))[0]
    with pytest.raises(ValueError, match="must have 2 entries"):
        sanders.open(np.ones(3, dtype=bool))


def test_a_slip_or_a_slide_sands_its_bogie_for_the_hold_time():
    sander = SlipTriggeredSander(GAINS, 4, PERIOD)
    assert sander.step(np.array([0.0, 0.0, 0.26, 0.0])).tolist() == [0.0, 1.0]  # axle 3 slips: bogie 2
    sanding = [sander.step(np.zeros(4)) for _ in range(3000)]
    assert sum(s[1] for s in sanding) == round(GAINS.hold_time / PERIOD) - 1 and not any(s[1] for s in sanding[2000:])
    assert SlipTriggeredSander(GAINS, 4, PERIOD).step(np.array([-0.11, 0.0, 0.0, 0.0])).tolist() == [1.0, 0.0]
    quiet = SlipTriggeredSander(GAINS, 4, PERIOD).step(np.array([0.24, -0.09, 0.2, -0.07]))  # dry traction, brake
    assert quiet.tolist() == [0.0, 0.0]
    assert SlipTriggeredSander(GAINS, 3, PERIOD).step(np.array([0.0, 0.0, 0.3])).tolist() == [0.0, 1.0]  # odd


def test_sand_scales_only_the_named_surfaces_of_a_sanding_bogie_below_the_speed_limit():
    scenario = load_scenario("leaf_patch_sand")
    leaf, dry = scenario.surfaces["leaf"], scenario.surfaces["dry"]
    sanders = Sanders(SETTINGS, 4, PERIOD)
    sanders.open(np.array([True, False]))
    curves = sanders.apply([leaf, dry, leaf, leaf], vehicle_speed=5.0)
    assert curves[0].max_adhesion == pytest.approx(2.0 * leaf.max_adhesion)
    assert curves[0].optimal_creep_speed == pytest.approx(leaf.optimal_creep_speed)
    assert curves[1:] == [dry, leaf, leaf]
    assert sanders.apply([leaf, dry, leaf, leaf], vehicle_speed=17.0) == [leaf, dry, leaf, leaf]
    assert sanders.apply([leaf, dry, leaf, leaf], 5.0)[0] is curves[0]  # one sanded copy, reused


def test_the_plant_applies_the_sand_command_of_the_step_behind_its_sander():
    scenario = dataclasses.replace(load_scenario("leaf_patch_sand"), schedule=(SurfaceChange(0.0, "leaf", tuple(
        range(1, 9))),), patches=(), rail_cleaning=None)
    plant = build_plant(scenario)
    leaf = scenario.surfaces["leaf"]
    plant.step(np.zeros(8), np.array([False, True, False, False]))  # bogie 2 (axles 3, 4) sands over period 0
    truth = plant.truth()  # t_1, before the command of step 1: the sand of period 0 on the rail
    expected = [leaf.coefficient(c) * (2.0 if axle in (2, 3) else 1.0) for axle, c in enumerate(truth.creep_speed)]
    np.testing.assert_allclose(truth.adhesion, expected, rtol=1e-9)
    plant.step(np.zeros(8))  # no command: no sand
    truth = plant.truth()
    np.testing.assert_allclose(truth.adhesion, [leaf.coefficient(c) for c in truth.creep_speed], rtol=1e-9)
    assert plant.sanders.sand_left.tolist() == [8.0, 8.0 - 0.5 * scenario.control_period, 8.0, 8.0]
    with pytest.raises(ValueError, match="without sanders"):
        build_plant(load_scenario("leaf_patch")).step(np.zeros(8), np.zeros(4, dtype=bool))


def test_a_sander_reads_what_the_plant_measures_and_is_named_by_the_scenario():
    found = Registry()
    found.add(BUILTIN_SIGNALS, "hhel_core.signals")
    found.add(Algorithm("estimating", "sander", type(GAINS), lambda gains, setup: None, ("mu_hat",), "sand_cmd"),
              "test")
    wiring = registry().wiring("smes-ablf")
    with pytest.raises(RegistryError, match="reads mu_hat; a sander reads only what the plant measures"):
        found.with_sander(wiring, "estimating", 8)
    with pytest.raises(RegistryError, match="unknown algorithm 'ablf' for role sander; known: slip_triggered"):
        registry().with_sander(wiring, "ablf", 8)
    document = scenario_document("leaf_patch_sand")
    document["sanding"]["kind"] = "manual"
    with pytest.raises(ScenarioError, match="sanding.kind: unknown sander 'manual'; known: slip_triggered"):
        parse_scenario(document, "sand.yaml")


def short_sanded(path, name: str, duration: float, **changes):
    """Built-in scenario `name` on two axles for `duration` s, with `changes`."""
    document = scenario_document(name)
    document["locomotive"]["axle_count"] = 2
    if "electric_brake" in document:  # the brake envelope scaled to two axles, as each axle's share
        document["electric_brake"].update(max_force=document["electric_brake"]["max_force"] / 4,
                                          max_power=document["electric_brake"]["max_power"] / 4)
    document.update(duration=duration, **changes)
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize("name,stack,surface,changes", [
    ("leaf_patch_sand", "smes-ablf", "leaf", {"patches": [{"start": 1.0, "length": 3.0, "surface": "leaf"}]}),
    ("braking_sand", "dac", "low", {"patches": [{"start": 5.0, "length": 3.0, "surface": "low"}],
                                    "demand": [{"start": 0.0, "demand": 1.0}, {"start": 0.3, "demand": -1.0}]}),
])
def test_a_sanded_graph_equals_the_reference(tmp_path, name, stack, surface, changes):
    scenario = short_sanded(tmp_path / f"{name}.yaml", name, 1.5, **changes)
    reference = run_reference(load_scenario(str(scenario)), stack).record
    on = reference.surface == surface
    assert np.max(reference.mu_max[on]) > np.min(reference.mu_max[on])  # the sand raised it on the patch
    run = start_run(tmp_path / "run", "--scenario", str(scenario), "--stack", stack)
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    assert_equals_reference(tmp_path / "run", stack, scenario)
    reference_bag = tmp_path / "reference"
    run_reference_bag(load_scenario(str(scenario)), stack, "ntsmo", reference_bag)
    counts = assert_same_messages(tmp_path / "run" / "bag", reference_bag)
    assert counts[contract.SAND_CMD] == len(reference.time) + 1  # every step's command, t_N's too


KILL_AT = 0.8
"""[s of sim time] after the sanders' first trigger (0.763 s) in the run below."""


def test_a_killed_sander_leaves_the_run_without_sand_until_its_respawn(tmp_path):
    """A dead sander is a dead node as any other (docs/faults.md): the plant stops waiting for it,
    no bogie sands meanwhile, the respawned node commands again; the run is degraded."""
    scenario = short_sanded(tmp_path / "sand.yaml", "leaf_patch_sand", 3.0,
                            patches=[{"start": 1.0, "length": 10.0, "surface": "leaf"}])
    code, out, err = run_with_kill(tmp_path / "run", scenario, [("hhel_msgs_py.sander", "/locomotive")], KILL_AT,
                                   "--respawn")
    assert code == 0, err
    [fault] = json.loads((tmp_path / "run" / "run.json").read_text())["faults"]
    assert fault["sander"] == contract.SANDER and "exited with code -9" in fault["reason"]
    assert fault["resumed_step"] > fault["step"] >= KILL_AT * 1000
    assert "no sand from step" in out
    steps = sorted(contract.step_of(m, 1000.0) for m in read_messages(tmp_path / "run" / "bag",
                                                                     {contract.SAND_CMD})[contract.SAND_CMD])
    gaps = [(a, b) for a, b in zip(steps, steps[1:]) if b > a + 1]
    assert len(gaps) == 1 and gaps[0][0] >= fault["step"] - 10 and gaps[0][1] <= fault["resumed_step"]
    record = read_run(tmp_path / "run" / "bag").record
    loaded = load_scenario(str(scenario))
    unsanded = np.vectorize(lambda name: loaded.surfaces[name].max_adhesion)(record.surface)
    unsanded[:, 1] *= np.where(record.surface[:, 1] == "leaf", loaded.rail_cleaning.factor, 1.0)  # trailing axle
    during = slice(fault["step"] + 1, fault["resumed_step"])  # t_k's truth shows the sand of period k - 1
    np.testing.assert_allclose(record.mu_max[during], unsanded[during], rtol=1e-9)
    before = slice(0, fault["step"])  # the run up to the kill is the reference's: a slip at 0.763 s sanded
    assert np.any(record.mu_max[before] > 1.5 * unsanded[before])


def test_bad_sand_commands_give_no_sand_and_are_counted(tmp_path):
    """A stand-in /locomotive/sander (tests/rogue_nodes.py) opens every valve, but sends a valve
    of 0.5, a command of two bogies for one, and stale, future and repeated stamps."""
    scenario = short_sanded(tmp_path / "sand.yaml", "leaf_patch_sand", 0.4, patches=[],
                            schedule=[{"start": 0.0, "surface": "leaf"}])
    run = start_run(tmp_path / "run", "--scenario", str(scenario), "--nodes", "/plant", "/recorder", "/axle*",
                    "--expect-faults")
    rogue = subprocess.Popen([sys.executable, str(Path(__file__).with_name("rogue_nodes.py")), "sander", "1",
                              "--ros-args", "-r", "__ns:=/locomotive"], env=isolated_environment(read_domain(run)))
    try:
        out, err = run.communicate(timeout=600)
    finally:
        rogue.kill()
        rogue.wait()
    assert run.returncode == 0, err
    assert "2 sand commands rejected (not one 0 or 1 per bogie: no sand); 3 sand commands ignored" in err
    facts = json.loads((tmp_path / "run" / "run.json").read_text())["sand_commands"]
    assert facts == {"rejected_commands": 2, "ignored_commands": 3, "late_commands": 0}
    leading = read_run(tmp_path / "run" / "bag").record.mu_max[:, 0]  # t_k shows the sand of period k - 1
    leaf = load_scenario(str(scenario)).surfaces["leaf"].max_adhesion
    unsanded = [0, *(step + 1 for step in rogue_nodes.BAD_SAND)]
    np.testing.assert_allclose(leading[unsanded], leaf, rtol=1e-9)
    np.testing.assert_allclose(np.delete(leading, unsanded), 2.0 * leaf, rtol=1e-9)
