"""`python -m hhel_analysis report|compare|info` on short reference bags, and on bags that are not
readable hhel runs (a one-line error and exit code 1, never a traceback)."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from graph_helpers import shortened_paper
from rosbags.rosbag2 import StoragePlugin, Writer

from hhel_analysis.__main__ import main
from hhel_analysis.bag import TYPESTORE
from hhel_analysis.bag_reader import read_run
from hhel_analysis.figures import FIGURE_FILES
from hhel_analysis.metrics import compute_metrics
from hhel_analysis.reference_bag import run_reference_bag
from hhel_analysis.timing import main as timing_main
from hhel_analysis.timing import time_analysis
from hhel_spec.runner import RunResult
from hhel_spec.scenario import load_scenario

DURATION = 1.0
"""Simulated seconds of the test bags."""
TOPIC_LINE = re.compile(r"Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| Serialization Format: (\w+)")


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, tuple[Path, RunResult]]:
    """stack -> (bag folder, reference run) of the shortened paper scenario, smes-ablf and dac."""
    folder = tmp_path_factory.mktemp("bags")
    scenario = load_scenario(str(shortened_paper(folder / "short.yaml", DURATION)))
    runs = {}
    for stack in ("smes-ablf", "dac"):
        bag = folder / stack
        runs[stack] = bag, run_reference_bag(scenario, stack, "ntsmo", bag)
    return runs


@pytest.fixture(scope="module")
def broken(reference, tmp_path_factory) -> dict[str, Path]:
    """Folders that are not readable hhel runs, by what is wrong with them."""
    folder = tmp_path_factory.mktemp("broken")
    good = reference["smes-ablf"][0]

    def copy(name: str) -> tuple[Path, Path]:
        bag = folder / name
        shutil.copytree(good, bag)
        return bag, next(bag.glob("*.mcap"))

    (folder / "no_metadata").mkdir()
    shutil.copy(next(good.glob("*.mcap")), folder / "no_metadata")
    bag, _ = copy("garbage_metadata")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [: not yaml\n\x00")
    bag, mcap = copy("truncated")
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    bag, mcap = copy("overwritten")
    data = bytearray(mcap.read_bytes())
    middle = len(data) // 2
    data[middle: middle + 65536] = b"\xff" * 65536
    mcap.write_bytes(bytes(data))
    other = folder / "no_hhel_topics"
    string = TYPESTORE.types["std_msgs/msg/String"]
    with Writer(other, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=TYPESTORE)
        for i in range(3):
            writer.write(connection, i * 1_000_000,
                         TYPESTORE.serialize_cdr(string(data=f"hi {i}"), "std_msgs/msg/String"))
    return {"missing": folder / "does_not_exist", "no_metadata": folder / "no_metadata",
            "garbage_metadata": folder / "garbage_metadata", "truncated": folder / "truncated",
            "overwritten": folder / "overwritten", "no_hhel_topics": other}


def assert_close(found, expected, path="metrics"):
    """Nested metrics equal: numbers to 1e-9 (NaN equals NaN), everything else exactly."""
    if isinstance(expected, dict):
        assert found.keys() == expected.keys(), path
        for key in expected:
            assert_close(found[key], expected[key], f"{path}.{key}")
    elif isinstance(expected, list | tuple):
        assert len(found) == len(expected), path
        for i, (a, b) in enumerate(zip(found, expected)):
            assert_close(a, b, f"{path}[{i}]")
    elif isinstance(expected, float):
        assert math.isclose(found, expected, rel_tol=1e-9, abs_tol=1e-9) or (
            math.isnan(found) and math.isnan(expected)), f"{path}: {found} != {expected}"
    else:
        assert found == expected, path


def assert_outputs(out: Path) -> None:
    """metrics.json, report.md and the six figures, each embedded in the report."""
    report = (out / "report.md").read_text()
    for name in FIGURE_FILES.values():
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in report
    assert json.loads((out / "metrics.json").read_text())


def test_report_metrics_equal_the_reference_runs(reference, paper, tmp_path, capsys):
    bag, result = reference["smes-ablf"]
    assert main(["report", str(bag), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert re.search(r"read \d+ messages in \d+\.\d+ s", printed) and re.search(r"analysed in \d+\.\d+ s", printed)
    assert "smes-ablf/ntsmo" in printed and "t95 [s]" in printed
    assert_outputs(tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    config = metrics.pop("config")
    assert config["stack"] == "smes-ablf" and config["outcome"] == "finished" and config["bag"] == str(bag)
    expected = json.loads(json.dumps(compute_metrics(result.record, paper.gains["ablf"].kb)))
    assert_close(metrics, expected)
    assert (tmp_path / "report.md").read_text().startswith("# paper: smes-ablf/ntsmo")


def test_report_of_all_axles_next_to_the_bag(reference):
    bag, _ = reference["dac"]
    assert main(["report", str(bag), "--axle", "all"]) == 0
    assert_outputs(bag.parent / "dac_report")


def test_compare_side_by_side(reference, tmp_path, capsys):
    bags = [str(reference[stack][0]) for stack in ("smes-ablf", "dac")]
    assert main(["compare", *bags, "--out", str(tmp_path), "--title", "SMES-ABLF vs DAC"]) == 0
    printed = capsys.readouterr().out
    header = next(line for line in printed.splitlines() if "smes-ablf/ntsmo" in line and "dac/ntsmo" in line)
    assert header.index("smes-ablf/ntsmo") < header.index("dac/ntsmo")
    assert_outputs(tmp_path)
    assert set(json.loads((tmp_path / "metrics.json").read_text())) == {"smes-ablf/ntsmo", "dac/ntsmo"}
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("# SMES-ABLF vs DAC")
    assert "| | smes-ablf/ntsmo | dac/ntsmo |" in report


def test_the_parts_of_an_analysis_are_timed(reference, broken, tmp_path, capsys):
    """hhel_analysis.timing: what the benchmark reports (figures printed, nothing asserted on them)."""
    bag, _ = reference["smes-ablf"]
    timing = time_analysis(bag, out=tmp_path)
    assert timing.bulk and timing.messages == read_run(bag).messages_read
    assert min(timing.read, timing.record, timing.metrics, timing.report, timing.timeseries) > 0
    assert timing.analysis == timing.read + timing.record + timing.metrics
    assert_outputs(tmp_path)
    assert (tmp_path / "timeseries.csv").exists()
    assert timing_main([str(bag), "--rosbags"]) == 0
    printed = capsys.readouterr().out
    assert "deserialized by rosbags" in printed and re.search(r"read \d+\.\d+ s, record \d+\.\d+ s", printed)
    assert timing_main([str(broken["truncated"])]) == 1
    assert capsys.readouterr().err.startswith(f"error: {broken['truncated']}: ")


def test_info_lists_the_metadata(reference, capsys):
    bag, _ = reference["smes-ablf"]
    assert main(["info", str(bag)]) == 0
    printed = capsys.readouterr().out
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    expected = {e["topic_metadata"]["name"]: (e["topic_metadata"]["type"], str(e["message_count"]), "cdr")
                for e in metadata["topics_with_message_count"]}
    listed = {topic: (kind, count, form) for topic, kind, count, form in TOPIC_LINE.findall(printed)}
    assert listed == expected
    assert f"Messages:          {metadata['message_count']}\n" in printed
    assert f"Duration:          {DURATION:.9f}s\n" in printed
    assert "Storage id:        mcap\n" in printed
    assert f"published = recorded on all {len(expected)} topics" in printed
    assert re.search(r"Stack: +smes-ablf\n", printed)


def test_info_names_the_topics_not_all_recorded(reference, tmp_path, capsys):
    bag = tmp_path / "lossy"
    shutil.copytree(reference["dac"][0], bag)
    path = bag / "metadata.yaml"
    document = yaml.safe_load(path.read_text())
    info = document["rosbag2_bagfile_information"]["custom_data"]
    published = yaml.safe_load(info["hhel.published"])
    published["/axle3/mu_hat"] += 2
    info["hhel.published"] = yaml.safe_dump(published)
    path.write_text(yaml.safe_dump(document))
    assert main(["info", str(bag)]) == 0
    printed = capsys.readouterr().out
    recorded = published["/axle3/mu_hat"] - 2
    assert f"published != recorded on 1 of {len(published)} topics" in printed
    assert f"/axle3/mu_hat: published {recorded + 2}, recorded {recorded}" in printed


@pytest.mark.parametrize("problem", ["missing", "no_metadata", "garbage_metadata", "truncated", "overwritten",
                                     "no_hhel_topics"])
def test_unreadable_bags_get_a_one_line_error(broken, problem, tmp_path, capsys):
    bag = broken[problem]
    assert main(["report", str(bag), "--out", str(tmp_path / "out")]) == 1
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {bag}: "), captured.err
    assert not (tmp_path / "out").exists()


def test_info_of_a_bag_without_hhel_topics(broken, capsys):
    assert main(["info", str(broken["no_hhel_topics"])]) == 0
    printed = capsys.readouterr().out
    assert TOPIC_LINE.findall(printed) == [("/chatter", "std_msgs/msg/String", "3", "cdr")]
    assert "not an hhel run" in printed


@pytest.mark.parametrize("problem", ["missing", "garbage_metadata", "truncated"])
def test_info_of_unreadable_bags(broken, problem, capsys):
    assert main(["info", str(broken[problem])]) == 1
    assert capsys.readouterr().err.startswith(f"error: {broken[problem]}: ")


def test_a_truncated_bag_as_a_user_runs_it(broken):
    run = subprocess.run([sys.executable, "-m", "hhel_analysis", "report", str(broken["truncated"])],
                         check=False, capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    assert run.stderr.startswith(f"error: {broken['truncated']}: ") and run.stderr.count("\n") == 1
    assert "Traceback" not in run.stderr


@pytest.mark.parametrize("argv", [["compare", "a"], ["compare", "a", "a"], ["report", "a", "--axle", "0"],
                                  ["report", "a", "--axle", "x"], ["report"], ["plot", "a"]])
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    assert "usage:" in capsys.readouterr().err


def test_axle_beyond_the_bags_axles(reference, tmp_path, capsys):
    assert main(["report", str(reference["dac"][0]), "--axle", "9", "--out", str(tmp_path)]) == 2
    assert "--axle 9: the bags have 8 axles" in capsys.readouterr().err


def test_unwritable_output(reference, tmp_path, capsys):
    occupied = tmp_path / "a_file"
    occupied.write_text("")
    assert main(["report", str(reference["dac"][0]), "--out", str(occupied)]) == 6
    assert capsys.readouterr().err.startswith(f"error: cannot write the analysis into {occupied}: File exists")


def test_no_rclpy_on_import():
    code = "import sys, hhel_analysis.__main__; assert 'rclpy' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
