"""Shared fixtures: the paper scenario and one reference run of it per stack (cached per session)."""

from __future__ import annotations

import dataclasses
import fcntl
import functools
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest
from graph_helpers import shortened_scenario, start_run
from hypothesis import settings

from hhel_spec.build import build_core
from hhel_spec.registry import registry
from hhel_spec.runner import RunResult, run_reference
from hhel_spec.scenario import Scenario, load_scenario

settings.register_profile("hhel", deadline=None)
settings.load_profile("hhel")
"""Property tests assert behaviour, never how long an example took (a busy machine is slow)."""


@pytest.fixture(scope="session")
def paper() -> Scenario:
    """The paper scenario as shipped."""
    return load_scenario("paper")


SHARED_RUNS = "HHEL_TEST_SHARED_RUNS"
"""Environment variable: the folder in which the test workers of one session share reference runs."""


def pytest_configure(config) -> None:
    """The session's controller (or a plain pytest) makes the folder of shared runs; the xdist
    workers it starts inherit it."""
    if not hasattr(config, "workerinput"):
        os.environ[SHARED_RUNS] = tempfile.mkdtemp(prefix="hhel-shared-runs-")


def pytest_unconfigure(config) -> None:
    """The controller removes the folder of shared runs."""
    if not hasattr(config, "workerinput"):
        shutil.rmtree(os.environ.pop(SHARED_RUNS), ignore_errors=True)


@functools.cache
def scenario_run(name: str, stack: str, observer: str = "ntsmo", duration: float | None = None) -> RunResult:
    """One in-process run of built-in scenario `name` (over its first `duration` seconds if
    given) per (stack, observer), shared by all tests of all workers: the first to ask runs it
    and pickles it into SHARED_RUNS, the others wait for it (a file lock) and read it."""
    path = Path(os.environ[SHARED_RUNS]) / f"{name}-{stack}-{observer}-{duration}.pickle"
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.exists():
            return pickle.loads(path.read_bytes())
        scenario = load_scenario(name)
        if duration is not None:
            scenario = dataclasses.replace(scenario, duration=duration)
        result = run_reference(scenario, stack, observer)
        path.write_bytes(pickle.dumps(result))
    return result


def core(scenario: Scenario, kind: str):
    """A fresh core of algorithm `kind` with the scenario's gains."""
    return build_core(scenario, registry().algorithm(kind))


def reference_run(stack: str, observer: str) -> RunResult:
    """The paper scenario's run of (stack, observer), shared by all tests."""
    return scenario_run("paper", stack, observer)


@dataclass(frozen=True)
class LoadedRuns:
    """The graph runs made at once on a loaded machine (loaded_runs): output folder by (mode, stack)."""

    outputs: dict[tuple[str, str], Path]
    composed_scenario: Path
    """The shortened scenario of the composed runs (the paper's three rails, 2 s each)."""
    processes_scenario: Path
    """The shortened scenario of the processes-mode runs."""
    results: dict[tuple[str, str], tuple[int, str, str]]
    """(exit code, stdout, stderr) by (mode, stack)."""


STRESS = "import os\nos.nice(10)\nwhile True:\n    pass\n"
"""A busy loop at low priority: one of them per core keeps the machine loaded throughout."""


@pytest.fixture(scope="session")
def loaded_runs(tmp_path_factory) -> LoadedRuns:
    """A busy machine, as a user running several studies at once has: the paper's locomotive
    through the composed graph with smes-ablf and with dac over its three rails brought forward
    (dry, wet at 2 s, snow at 4 s, 6 s in all: every switch of the paper's 15 s and a third of
    its 660 k messages, which the bag tests read), the same two stacks one process per node over
    2 s on 2 axles (dry, and the switch to wet brought forward to 1 s; eight processes each),
    all four at once, each in its own domain, beside a busy loop per core (and whatever the other
    test worker runs). In lock-step none of this may change a number (tests/test_graph.py checks
    each run against the reference bit for bit)."""
    out = tmp_path_factory.mktemp("loaded")
    rails = shortened_scenario("paper", out / "rails.yaml", 6.0, None, {0.0: "dry", 2.0: "wet", 4.0: "snow"})
    short = shortened_scenario("paper", out / "two.yaml", 2.0, {"axle_count": 2}, {0.0: "dry", 1.0: "wet"})
    stress = [subprocess.Popen([sys.executable, "-c", STRESS]) for _ in range(os.cpu_count() or 2)]
    runs = {(mode, stack): start_run(out / f"{mode}-{stack}", "--mode", mode, "--stack", stack,
                                     "--scenario", str(short if mode == "processes" else rails))
            for mode in ("composed", "processes") for stack in ("smes-ablf", "dac")}
    try:
        with ThreadPoolExecutor(len(runs)) as pool:  # every pipe read at once: none fills and blocks its run
            outputs = list(pool.map(lambda process: process.communicate(timeout=1800), runs.values()))
        results = dict(zip(runs, outputs))
    finally:
        for process in stress:
            process.kill()
        for process in runs.values():
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
    return LoadedRuns({key: out / f"{key[0]}-{key[1]}" for key in runs}, rails, short,
                      {key: (runs[key].returncode, *results[key]) for key in runs})


@pytest.fixture(scope="session")
def rails(loaded_runs) -> Scenario:
    """The scenario of the composed runs of loaded_runs (the paper's three rails in 6 s)."""
    return load_scenario(str(loaded_runs.composed_scenario))


@pytest.fixture(scope="session")
def rails_reference(rails):
    """stack -> the reference run of the composed runs' scenario (with NTSMO), each made once."""
    return functools.cache(lambda stack: run_reference(rails, stack, "ntsmo"))


@pytest.fixture(scope="session")
def composed_runs(loaded_runs) -> dict[str, Path]:
    """The paper's three rails through the composed graph (loaded_runs): stack -> output folder
    (bag/, timeseries.csv, metrics.json, ...), each run checked to have succeeded."""
    for stack in ("smes-ablf", "dac"):
        code, _, err = loaded_runs.results[("composed", stack)]
        assert code == 0, err
    return {stack: loaded_runs.outputs[("composed", stack)] for stack in ("smes-ablf", "dac")}


FIRST = ("loaded_runs", "test_endurance.py")
"""The longest groups of tests, handed to a worker first so the others fill the rest of the time."""


def pytest_collection_modifyitems(config, items) -> None:
    """`make test` runs the suite but its `wall_clock` tests on two pytest-xdist workers (--dist
    loadgroup), then those alone. A test of the loaded runs goes with the others of them (one
    worker makes loaded_runs), one with a module-scoped fixture with the rest of its file (the
    fixture is made once), any other on its own; the longest groups first."""
    for item in items:
        scopes = {definition.scope for definitions in item._fixtureinfo.name2fixturedefs.values()
                  for definition in definitions}
        if "loaded_runs" in item.fixturenames:
            item.add_marker(pytest.mark.xdist_group("loaded_runs"))
        elif "module" in scopes:
            item.add_marker(pytest.mark.xdist_group(item.path.name))
    order = {group: index for index, group in enumerate(FIRST)}
    items.sort(key=lambda item: order.get(group_of(item), len(order)))


def group_of(item) -> str:
    """The xdist group of a collected test (its file, if it has none)."""
    marker = item.get_closest_marker("xdist_group")
    return marker.args[0] if marker else item.path.name


class Figures(list):
    """Lines a test measured, each also a property of its report, which reaches the session's
    controller from an xdist worker."""

    def __init__(self, node) -> None:
        super().__init__()
        self.node = node

    def append(self, line: str) -> None:
        """Keep `line` and put it in the test's report."""
        super().append(line)
        self.node.user_properties.append(("figure", line))


@pytest.fixture
def figures(request) -> list[str]:
    """Lines a test measured (e.g. memory growth), printed at the end of the test session."""
    return Figures(request.node)


MEASURED: list[str] = []
"""The figures of the finished tests, in the process that prints the summary."""


def pytest_runtest_logreport(report) -> None:
    """Keep a finished test's figures (in the controller, with or without xdist workers)."""
    if report.when == "teardown":
        MEASURED.extend(value for name, value in report.user_properties if name == "figure")


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    """Print the figures the tests measured."""
    for line in MEASURED:
        terminalreporter.write_line(line)
