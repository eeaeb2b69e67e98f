"""A consist: two locomotives in one train, one plant each, coupled through the train's mass.

The coupled model against the single-plant one (two locomotives hauling twice the train move as
one hauls its own), the position-based rail under each locomotive, the graph (train node, one
plant and one set of axle nodes per locomotive) against the reference runner bit for bit, on
one host and split over two, and a fault on one locomotive.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml
from bag_helpers import assert_same_run
from conftest import reference_run, scenario_run
from graph_helpers import (
    assert_same_messages,
    communicate_all,
    run_with_kill,
    scenario_document,
    shortened_scenario,
    start_run,
)
from netns import namespaces_unavailable, two_hosts
from scipy.integrate import solve_ivp

from hhel_analysis.bag_reader import bag_summary, read_messages
from hhel_analysis.metrics import compute_metrics
from hhel_analysis.reference_bag import run_reference_bag
from hhel_bringup.isolation import ENV_LOCK_DIR, reserve_domain_id
from hhel_msgs_py import contract
from hhel_plant.train import Train
from hhel_spec.build import build_plant
from hhel_spec.documents import ScenarioError
from hhel_spec.record import RunRecord
from hhel_spec.runner import run_reference
from hhel_spec.scenario import load_scenario, parse_scenario

AXLES = 8


def consist_document() -> dict:
    return scenario_document("consist")


@pytest.mark.parametrize("change,field", [
    ({"consist": {"locomotives": 1}}, "consist"),
    ({"consist": {"locomotives": 2, "spacing": 20.0}}, "consist.spacing"),
    ({"consist": {"locomotives": 2, "gap": 1.0}}, "consist"),
    ({"consist": {"locomotives": 9}}, "consist"),
    ({"consist": {"locomotives": 2.5}}, "consist.locomotives"),
])
def test_a_bad_consist_section_is_named(change, field):
    document = consist_document() | change
    with pytest.raises(ScenarioError) as error:
        parse_scenario(document, "consist.yaml")
    assert error.value.field == field, error.value


def test_the_train_mass_must_carry_every_locomotive():
    document = consist_document()
    document["locomotive"]["total_mass"] = 3.0e5  # less than two locomotives' 2 x 8 x 30 t
    with pytest.raises(ScenarioError, match="locomotive.total_mass"):
        parse_scenario(document, "consist.yaml")


def test_the_train_integrates_its_momentum_balance():
    """v_t, x of Train.step under held tractive forces against scipy's Radau at tight tolerance."""
    scenario = load_scenario("consist")
    train = Train(scenario.locomotive, scenario.control_period, scenario.plant_substeps, initial_vehicle_speed=2.0)
    forces = [(3.0e5, 4.0e5), (6.0e5, 1.0e5), (0.0, 0.0)]  # N per locomotive, each held 0.5 s
    p = scenario.locomotive
    state = np.array([2.0, 0.0])
    for force in forces:
        total = sum(force)
        exact = solve_ivp(lambda t, y, total=total: [(total - p.running_resistance(y[0])) / p.total_mass, y[0]],
                          (0.0, 0.5), state, method="Radau", rtol=1e-12, atol=1e-12)
        state = exact.y[:, -1]
        for _ in range(500):
            train.step(force)
    assert abs(train.vehicle_speed - state[0]) < 1e-9 and abs(train.distance - state[1]) < 1e-8
    assert train.traction == 0.0 and train.acceleration == pytest.approx(-p.running_resistance(state[0]) / p.total_mass)


def test_two_locomotives_move_twice_the_train_as_one_moves_its_own():
    """consist.yaml (two paper locomotives, 12 000 t) against the paper (one, 6000 t): the explicit
    coupling leaves the train speed within 1e-6 m/s and each axle's creep within 2e-4 m/s, and
    every surface's utilisation to 1e-4."""
    single = reference_run("smes-ablf", "ntsmo").record
    consist = scenario_run("consist", "smes-ablf")
    assert consist.error is None
    record = consist.record
    assert record.omega_m.shape == (15000, 2 * AXLES)
    np.testing.assert_array_equal(record.creep_speed[:, :AXLES], record.creep_speed[:, AXLES:])  # the same rail
    assert np.max(np.abs(record.v_t - single.v_t)) < 1e-6
    assert np.max(np.abs(record.creep_speed[:, :AXLES] - single.creep_speed)) < 2e-4
    kb = load_scenario("paper").gains["ablf"].kb
    for ours, theirs in zip(compute_metrics(record, kb)["segments"], compute_metrics(single, kb)["segments"]):
        assert ours["surface"] == theirs["surface"]
        assert ours["worst"]["mean_adhesion_ratio"] == pytest.approx(theirs["worst"]["mean_adhesion_ratio"], abs=1e-4)


def test_each_locomotive_meets_the_leaf_patch_at_its_own_place():
    """consist_leaf.yaml for 10 s: locomotive 2's axle m meets the patch once the train has run
    exactly the spacing further than when locomotive 1's axle m met it; while only locomotive 1
    is on leaves, locomotive 2 keeps its dry-rail pull and both see the train's lower acceleration."""
    scenario = dataclasses.replace(load_scenario("consist_leaf"), duration=10.0)
    record = run_reference(scenario, "smes-ablf", "ntsmo").record
    on_leaves = record.surface == "leaf"
    first = on_leaves.argmax(axis=0)
    assert on_leaves[:, :AXLES].any(axis=0).all() and on_leaves[:, AXLES].any()
    spacing = scenario.consist.spacing
    step_distance = np.max(np.diff(record.distance))
    for axle in range(AXLES):
        if on_leaves[:, AXLES + axle].any():
            travelled = record.distance[first[AXLES + axle]] - record.distance[first[axle]]
            assert abs(travelled - spacing) <= step_distance, (axle, travelled)
    k = first[AXLES] - 1  # the last step before locomotive 2 reaches the patch: locomotive 1 is on it
    weight = scenario.locomotive.axle_load * scenario.locomotive.gravity
    lead, second = (record.mu[k, :AXLES] * weight).sum(), (record.mu[k, AXLES:] * weight).sum()
    assert lead < 0.5 * second
    assert np.all(record.mu[k, AXLES:] / record.mu_max[k, AXLES:] > 0.99)
    acceleration = np.diff(record.v_t) / scenario.control_period
    assert acceleration[k] < 0.8 * acceleration[first[0] - 10]  # both pulled the train before the patch


def test_a_locomotive_starts_behind_the_head_of_the_train():
    scenario = load_scenario("consist")
    lead, second = build_plant(scenario, 1), build_plant(scenario, 2)
    np.testing.assert_allclose(second.axle_positions - lead.axle_positions, -scenario.consist.spacing)
    with pytest.raises(ValueError, match="locomotive must be 1..2"):
        build_plant(scenario, None)


def assert_equals_consist_reference(out, scenario_path, reference: RunRecord | None = None):
    """The run in `out` equals the reference run of its scenario (`reference` if made already) bit for bit."""
    reference = reference or run_reference(load_scenario(str(scenario_path)), "smes-ablf", "ntsmo").record
    graph = RunRecord.read_csv(out / "timeseries.csv")
    for name, array in reference.numeric_arrays().items():
        np.testing.assert_array_equal(getattr(graph, name), array, err_msg=f"{name} differs from the reference")
    np.testing.assert_array_equal(graph.surface, reference.surface)


def test_the_consist_graph_equals_the_reference(tmp_path):
    """Train, two plants and 48 axle nodes, composed, for 1 s: equal to the reference bit for bit;
    the bag has the train's topics and each locomotive's under /locoN, nothing lost, and the same
    messages as the reference runner's bag."""
    scenario = shortened_scenario("consist", tmp_path / "consist.yaml", 1.0)
    run = start_run(tmp_path / "run", "--scenario", str(scenario))
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    assert "every published message is in the bag" in out
    reference_bag = tmp_path / "reference"
    reference = run_reference_bag(load_scenario(str(scenario)), "smes-ablf", "ntsmo", reference_bag).record
    assert_equals_consist_reference(tmp_path / "run", scenario, reference)
    summary = bag_summary(tmp_path / "run" / "bag")
    for topic in ("/clock", "/train/odometry", "/train/acceleration", "/loco1/locomotive/traction",
                  "/loco2/locomotive/velocity", "/loco2/axle8/torque_cmd", "/loco1/diagnostics"):
        assert topic in summary.topics, topic
    assert summary.topics["/loco2/locomotive/traction"].count == 1000 and summary.topics["/clock"].count == 1001
    assert summary.info["hhel.outcome"] == "finished"
    assert_same_run(tmp_path / "run" / "bag")
    statuses = read_messages(tmp_path / "run" / "bag", {"/hhel/status", "/loco2/hhel/status"})
    assert yaml.safe_load(statuses["/loco2/hhel/status"][-1].data)["state"] == "finished"
    assert [yaml.safe_load(m.data)["state"] for m in statuses["/hhel/status"]] == ["waiting", "running", "finished"]
    run_json = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run_json["locomotives"] == 2 and sorted(run_json["plants"]) == ["1", "2"]
    assert_same_messages(tmp_path / "run" / "bag", reference_bag, locomotive_count=2)


def test_realtime_is_refused_for_a_consist(tmp_path):
    run = start_run(tmp_path / "run", "--scenario", "consist", "--realtime")
    _, err = run.communicate(timeout=120)
    assert run.returncode == 2 and "consist" in err


def test_each_locomotive_on_its_own_host(tmp_path):
    """The train, the recorder and locomotive 1 on one host, locomotive 2 on another: in two
    network namespaces joined by a veth where they can be made (root), else as two orchestrators
    of one domain on this machine. The run equals the reference."""
    scenario = shortened_scenario("consist", tmp_path / "consist.yaml", 0.5)
    parts = (("first", ("/train", "/recorder", "/loco1/*")), ("second", ("/loco2/*",)))
    reservation = reserve_domain_id()
    try:
        def argv(out: str, nodes: tuple[str, ...], peer: str | None) -> list[str]:
            command = [sys.executable, "-m", "hhel_bringup", "--out", str(tmp_path / out), "--scenario", str(scenario),
                       "--domain-id", str(reservation.domain_id), "--nodes", *nodes]
            return command + (["--peers", peer] if peer else []) + (["--no-record"] if out == "second" else [])

        def environment(out: str) -> dict[str, str]:
            return dict(os.environ, **{ENV_LOCK_DIR: str(tmp_path / f"locks-{out}")})  # each host its own locks

        pipes = dict(stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if namespaces_unavailable() is None:
            with two_hosts() as hosts:
                runs = [host.popen(argv(out, nodes, host.peer_address), env=environment(out), **pipes)
                        for host, (out, nodes) in zip(hosts.hosts, parts)]
                results = communicate_all(runs)
        else:
            runs = [subprocess.Popen(argv(out, nodes, None), env=environment(out), **pipes) for out, nodes in parts]
            results = communicate_all(runs)
    finally:
        reservation.release()
    for run, (_out, err) in zip(runs, results):
        assert run.returncode == 0, err
    assert "every published message is in the bag" in results[0][0]
    assert_equals_consist_reference(tmp_path / "first", scenario)


def test_a_dead_controller_faults_its_own_locomotive_only(tmp_path):
    """Two 2-axle locomotives; /loco2/axle1/controller (alone in its process) SIGKILLed at 0.8 s:
    that axle of locomotive 2 goes to the fail-safe ramp, the train's status names locomotive 2,
    locomotive 1 runs on untouched by any fault, and the run ends normally."""
    scenario = shortened_scenario("consist", tmp_path / "small.yaml", 2.0, {"axle_count": 2})
    code, out, err = run_with_kill(tmp_path / "run", scenario, [("controller", "/loco2/axle1")], 0.8, analysed=True)
    assert code == 0, err
    faults = json.loads((tmp_path / "run" / "run.json").read_text())["faults"]
    assert [(f["locomotive"], f["axle"]) for f in faults] == [(2, 1)]
    assert "/loco2/axle1/controller" in faults[0]["reason"]
    assert "locomotive 2 axle 1 fail-safe" in out
    record = RunRecord.read_csv(tmp_path / "run" / "timeseries.csv")
    killed = int(0.8 / 1e-3)
    assert record.torque[-1, 2] == 0.0 and record.torque[-1, 3] > 1000.0  # locomotive 2: axle 1 down, axle 2 pulls
    assert np.all(record.torque[killed:, :2] > 1000.0)
    diagnostics = read_messages(tmp_path / "run" / "bag", {"/loco2/diagnostics"})["/loco2/diagnostics"]
    assert any(s.name == contract.drive_status_name(1, 2) and s.message.startswith(contract.FAIL_SAFE)
               for m in diagnostics for s in m.status)
