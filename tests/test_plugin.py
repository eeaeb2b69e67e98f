"""A user's controller as a plug-in, exactly as docs/writing-a-controller.md tells a user to do it:
examples/pi_creep is pip-installed (into a folder of its own, not the project's venv), and the
stack smes-pi it declares then runs like hhel's own: in the reference runner, through the graph
composed and one process per node (each equal to the reference bit for bit), recorded and
analysed, and compared with smes-ablf and dac in one report. Nothing of hhel names it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from graph_helpers import shortened_scenario

from hhel_spec.record import RunRecord

REPOSITORY = Path(__file__).resolve().parents[1]
EXAMPLE = REPOSITORY / "examples" / "pi_creep"


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict[str, str]:
    """The environment of a user who ran `pip install examples/pi_creep` (here into a target folder)."""
    target = tmp_path_factory.mktemp("site")
    source = tmp_path_factory.mktemp("source")  # built from a copy: no build/ left in the working tree
    for name in ("pyproject.toml", "hhel_pi_creep.py"):
        (source / name).write_bytes((EXAMPLE / name).read_bytes())
    result = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target),
                             str(source)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (str(target), os.environ.get("PYTHONPATH"))))}


def run(environment: dict[str, str], *arguments: str, module: str = "hhel_bringup") -> subprocess.CompletedProcess:
    """`python -m module arguments...` as the user types it."""
    return subprocess.run([sys.executable, "-m", module, *arguments], env=environment, capture_output=True, text=True,
                          timeout=900)


def test_nothing_of_hhel_names_the_plugin():
    for package in REPOSITORY.glob("hhel_*"):
        for path in package.rglob("*.py"):
            text = path.read_text()
            assert "smes-pi" not in text and "pi_creep" not in text, path


def test_the_plugin_runs_compares_and_equals_the_reference(installed, tmp_path):
    scenario = shortened_scenario("paper", tmp_path / "two.yaml", 2.0, {"axle_count": 2}, {0.0: "dry", 1.0: "wet"})
    reference = run(installed, "--stack", "smes-pi", "--mode", "reference", "--scenario", str(scenario),
                    "--out", str(tmp_path / "reference"))
    assert reference.returncode == 0, reference.stderr
    # the plugin's controller of axle 1 in a process of its own, axle 2's in a container
    split = subprocess.Popen([sys.executable, "-m", "hhel_bringup", "--stack", "smes-pi", "--mode", "containers",
                              "--alone", "/axle1/controller", "--scenario", str(scenario),
                              "--out", str(tmp_path / "split")],
                             env=installed, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    compared = run(installed, "--scenario", str(scenario), "--stacks", "smes-ablf", "dac", "smes-pi",
                   "--out", str(tmp_path / "compare"), module="hhel_bringup.compare")
    _, split_err = split.communicate(timeout=900)
    assert compared.returncode == 0, compared.stdout + compared.stderr
    assert split.returncode == 0, split_err
    expected = RunRecord.read_csv(tmp_path / "reference" / "timeseries.csv")
    for graph in (tmp_path / "compare" / "smes-pi", tmp_path / "split"):
        record = RunRecord.read_csv(graph / "timeseries.csv")
        for name, array in expected.numeric_arrays().items():
            np.testing.assert_array_equal(getattr(record, name), array, err_msg=f"{graph.name}: {name}")
        metrics = json.loads((graph / "metrics.json").read_text())
        assert metrics["config"]["stack"] == "smes-pi" and metrics["config"]["lost"] == {}
    report = (tmp_path / "compare" / "report.md").read_text()
    assert "smes-pi/ntsmo" in report and "smes-ablf/ntsmo" in report and "dac/ntsmo" in report
    assert set(json.loads((tmp_path / "compare" / "metrics.json").read_text())) == {
        "smes-ablf/ntsmo", "dac/ntsmo", "smes-pi/ntsmo"}


def test_the_plugins_gains_are_parameters_and_an_unknown_stack_is_named(installed, tmp_path):
    described = run(installed, "--stack", "smes-pi", "--params-file", str(tmp_path / "none.yaml"), "--out",
                    str(tmp_path / "x"))
    assert described.returncode == 2 and "none.yaml" in described.stderr
    params = run(installed, "paper", module="hhel_spec.params")
    assert "pi:\n      proportional_gain: 40.0\n      integral_gain: 400.0" in params.stdout
    unknown = run(installed, "--stack", "smes-pid", "--out", str(tmp_path / "y"))
    assert unknown.returncode == 2 and "smes-pi" in unknown.stderr and "invalid choice: 'smes-pid'" in unknown.stderr
