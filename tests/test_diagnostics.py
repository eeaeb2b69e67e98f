"""/diagnostics as ROS tools expect it: each status named as diagnostic_updater names a node's
task, with a hardware_id, a level of diagnostic_msgs/DiagnosticStatus and key-values; and the
analyzers we ship for diagnostic_aggregator (config/diagnostics_analyzers.yaml) put every status
the plants publish under exactly one locomotive and axle.

The aggregator is emulated from its source (ros/diagnostics, diagnostic_aggregator:
GenericAnalyzer::match and removeLeadingNameChaff; an AnalyzerGroup offers a status to each of
its analyzers), on the statuses of short reference runs, which equal the graph's (test_bags.py).
A node follows its own axle's fail-safe in the serialized array."""

from __future__ import annotations

import re
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from graph_helpers import CONFIG, short_reference_bag

from hhel_analysis.bag_reader import read_messages
from hhel_msgs_py import contract
from hhel_msgs_py.cdr import CDR_MESSAGES
from hhel_msgs_py.convert import DIAGNOSTIC_ERROR, DIAGNOSTIC_OK, DIAGNOSTIC_WARN, AxleDiagnostic
from hhel_msgs_py.node import HhelNode
from hhel_plant.health import DIAGNOSTICS_PERIOD, SKID_MARGIN, HealthMonitor, diagnostics_steps

ANALYZERS = CONFIG / "diagnostics_analyzers.yaml"
LEVELS = {0, 1, 2, 3}
"""OK, WARN, ERROR, STALE."""


@dataclass(frozen=True)
class GenericAnalyzer:
    """The matching rules of one diagnostic_aggregator/GenericAnalyzer."""

    path: tuple[str, ...]
    """Its group's paths and its own."""
    startswith: tuple[str, ...] = ()
    contains: tuple[str, ...] = ()
    expected: tuple[str, ...] = ()
    regex: tuple[str, ...] = ()
    chaff: tuple[str, ...] = ()
    """remove_prefix, or find_and_remove_prefix (which is also startswith)."""

    def match(self, name: str) -> bool:
        """GenericAnalyzer::match: a regex matching the whole name, an expected name, a prefix or a part."""
        return (any(re.fullmatch(r, name) for r in self.regex) or name in self.expected
                or any(name.startswith(s) for s in self.startswith) or any(c in name for c in self.contains))

    def item_name(self, name: str) -> str:
        """What the aggregator shows under the analyzer's path: the name with '/' as ' '
        (getOutputName), each chaff removed from its start, then a leading ':' and spaces."""
        shown = name.replace("/", " ")
        for chaff in self.chaff:
            chaff = chaff.replace("/", " ")
            if shown.startswith(chaff):
                shown = shown[len(chaff):]
            shown = shown[1:] if shown.startswith(":") else shown
            shown = shown.lstrip(" ")
        return shown


def analyzers(parameters: dict, path: tuple[str, ...] = ()) -> list[GenericAnalyzer]:
    """Every GenericAnalyzer of an analyzer group's parameters, recursively."""
    found = []
    for value in parameters.values():
        if not isinstance(value, dict):
            continue
        kind, own = value["type"], (*path, value["path"])
        if kind == "diagnostic_aggregator/AnalyzerGroup":
            found += analyzers(value["analyzers"], own)
        else:
            assert kind == "diagnostic_aggregator/GenericAnalyzer", kind
            prefixes = tuple(value.get("find_and_remove_prefix", ()))
            found.append(GenericAnalyzer(own, tuple(value.get("startswith", ())) + prefixes,
                                         tuple(value.get("contains", ())), tuple(value.get("expected", ())),
                                         tuple(value.get("regex", ())),
                                         tuple(value.get("remove_prefix", ())) + prefixes))
    return found


@pytest.fixture(scope="module")
def statuses(tmp_path_factory) -> list[tuple[int | None, object]]:
    """(locomotive or None, status) of every /diagnostics status of a short single-locomotive
    run and a short consist run."""
    found = []
    for name, locomotives in (("paper", (None,)), ("consist", (1, 2))):
        bag = short_reference_bag(tmp_path_factory.mktemp(name), name, 0.1)
        topics = {contract.in_locomotive(contract.DIAGNOSTICS, n): n for n in locomotives}
        for topic, messages in read_messages(bag, set(topics)).items():
            found += [(topics[topic], status) for message in messages for status in message.status]
    assert {n for n, _ in found} == {None, 1, 2}
    return found


def test_statuses_are_named_as_diagnostic_updater_names_them(statuses):
    """'<plant FQN>: axleN drive' (diagnostic_updater with use_fqn), hardware_id
    'locomotiveL/axleN', a DiagnosticStatus level, a message and the counters as key-values."""
    for locomotive, status in statuses:
        node, _, task = status.name.partition(": ")
        assert node == contract.plant_name(locomotive)
        axle = int(re.fullmatch(r"axle(\d+) drive", task).group(1))
        assert status.hardware_id == f"locomotive{locomotive or 1}/axle{axle}"
        assert status.level in LEVELS and status.message
        assert {kv.key for kv in status.values} >= {"creep_speed", "mu", "fail_safe_periods"}


def test_every_status_falls_under_exactly_one_locomotive_and_axle(statuses):
    """Each status the plants publish matches one GenericAnalyzer of the shipped YAML: its
    locomotive's group (Locomotive, or Locomotive N of a consist), its axle's analyzer, shown as 'drive'."""
    document = yaml.safe_load(ANALYZERS.read_text())
    parameters = document["analyzers"]["ros__parameters"]
    assert parameters["path"] == "hhel"
    shipped = analyzers(parameters)
    for locomotive, status in statuses:
        matched = [a for a in shipped if a.match(status.name)]
        axle = status.hardware_id.rsplit("axle", 1)[1]
        group = f"Locomotive {locomotive}" if locomotive else "Locomotive"
        assert [a.path for a in matched] == [(group, f"Axle {axle}")], status.name
        assert matched[0].item_name(status.name) == "drive"


def test_a_late_command_holds_its_axle_at_warn_until_the_periodic_report():
    """In real time an axle late every other period would flip OK/WARN at every step, and each
    flip is a /diagnostics message; the late flag holds WARN until the next periodic report."""
    health = HealthMonitor(axle_count=2, warn_margin=0.05, skid_margin=SKID_MARGIN, period_steps=100)
    truth = SimpleNamespace(creep_speed=np.zeros(2), optimal_creep_speed=np.ones(2), adhesion=np.zeros(2))
    published = {}
    for step in range(1, 301):
        health.record_late(np.array([step % 2 == 0 and step < 150, False]))
        entries = health.update(step, truth)
        if entries is not None:
            published[step] = [entry.level for entry in entries]
    warn, ok = [DIAGNOSTIC_WARN, DIAGNOSTIC_OK], [DIAGNOSTIC_OK, DIAGNOSTIC_OK]
    assert published == {2: warn, 100: warn, 101: ok, 102: warn, 200: warn, 201: ok, 300: ok}  # at most 3 a period
    assert list(health.late_commands) == [74, 0]


@pytest.mark.parametrize("faulted", [(), (3,), (5,), (3, 5)])
def test_a_node_follows_its_axles_fail_safe_in_the_serialized_array(faulted):
    """HhelNode._on_diagnostics: axle 3's node is in fail-safe exactly while axle 3's status says
    so (another axle's fail-safe is not its own), also when the array has no fail-safe at all
    and is not read (its fast path)."""
    follower = SimpleNamespace(fail_safe=False)
    name = contract.drive_status_name(3)
    for step, axles in enumerate((faulted, (), faulted)):
        entries = [AxleDiagnostic(a, DIAGNOSTIC_ERROR if a in axles else DIAGNOSTIC_OK,
                                  f"{contract.FAIL_SAFE}: controller died" if a in axles else "ok", ())
                   for a in range(1, 9)]
        HhelNode._on_diagnostics(follower, CDR_MESSAGES.diagnostics(step, 1000.0, entries), name)
        assert follower.fail_safe == (3 in axles)


def test_the_periodic_report_comes_every_diagnostics_period_of_sim_time_and_a_shorter_one_than_a_step_is_named():
    """diagnostic_updater's period, 1 s, whatever the control rate: 500 steps at 500 Hz, 1000 at 1 kHz."""
    assert [diagnostics_steps(DIAGNOSTICS_PERIOD, rate) for rate in (500.0, 1000.0)] == [500, 1000]
    assert diagnostics_steps(0.002, 500.0) == 1
    for period in (0.0, 0.0009, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"parameter diagnostics_period: must be at least one control period"):
            diagnostics_steps(period, 500.0)
