"""The output folder fails mid-run: a full disk (composed and processes mode at once), a file
system gone read-only, the folder removed; the reference runner's bag and the analysis outputs
on a full disk too. Each run stops cleanly (exit code 6), names the cause and the folder, prints
no traceback and leaves no process behind; its bag reads, after the printed recover command
once there is room again where it is needed, as a contiguous run of steps from 0.

Root is needed to mount the small file systems: a tmpfs, or for a file system gone read-only a
loop-mounted ext4 with errors=remount-ro whose error the test triggers (a tmpfs cannot be
remounted read-only while the recorder holds its bag open for writing: "mount point is busy").
Skipped, with the reason, where they cannot be mounted.
"""

from __future__ import annotations

import errno
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from graph_helpers import (
    mounted,
    processes_of_domain,
    read_domain,
    shortened_paper,
    shortened_scenario,
    start_run,
    wait_for_sim_time,
)
from mcap.exceptions import EndOfFile
from mcap.stream_reader import StreamReader
from test_recover import STEP_TOPICS, written

from hhel_analysis.__main__ import main as analysis_main
from hhel_analysis.bag import BagWriter
from hhel_analysis.bag_reader import bag_summary, read_messages
from hhel_analysis.reference_bag import run_reference_bag
from hhel_bringup import __main__ as bringup
from hhel_msgs_py import contract
from hhel_spec.scenario import load_scenario

DURATION = 2.0
"""Sim time [s] of the graph runs (their start-up check wants about 18 MB for bag and analysis)."""
FAIL_AT = 0.5
"""Sim time [s] at which the output folder fails (many 64 KiB chunks of the bag are on disk)."""
DISK = "size=20m"
"""A tmpfs with room for the start-up check of a DURATION run."""
PROCESSES_AXLES = 4
"""Axles of a processes-mode run (three interpreters each; the composed runs have the paper's eight)."""
RECOVER = re.compile(r"run: (python -m hhel_analysis recover (\S+))$", re.MULTILINE)


class FullDisk:
    """A file system something else keeps full: fill() takes every free byte with one file, and
    until stop() a thread takes every byte freed later (a failed bag close cuts its pending
    chunk, which would leave room for run.json)."""

    def __init__(self, disk: Path) -> None:
        self.filler = disk / "filler"
        self.stopped = threading.Event()
        self.thread: threading.Thread | None = None

    def fill(self) -> None:
        """Take every free byte now, and keep taking what is freed."""
        file = open(self.filler, "wb", buffering=0)
        self.take(file)
        self.thread = threading.Thread(target=self.keep, args=(file,), daemon=True)
        self.thread.start()

    @staticmethod
    def take(file) -> None:
        """Write 1 MiB blocks to `file` until the file system has no byte left."""
        try:
            while True:
                file.write(bytes(2**20))  # a partial write takes the last bytes, the next one fails
        except OSError as error:
            assert error.errno == errno.ENOSPC

    def keep(self, file) -> None:
        """Take what is freed, every millisecond, until stopped; then close `file`."""
        with file:
            while not self.stopped.wait(0.001):
                self.take(file)

    def stop(self) -> None:
        """Stop keeping the disk full and free it."""
        self.stopped.set()
        if self.thread is not None:
            self.thread.join()
        self.filler.unlink(missing_ok=True)


def unmount(path: Path) -> None:
    """Unmount `path` (lazily: a failed test may leave a file open there)."""
    subprocess.run(["umount", "-l", str(path)], check=True)


def graph_run(tmp_path: Path, out: Path, mode: str, breaking: Callable[[], None]) -> tuple[int, str, str, int]:
    """A DURATION paper run into `out` in `mode` (PROCESSES_AXLES axles in processes mode);
    `breaking()` once it reached FAIL_AT; (exit code, stdout, stderr, domain) once it ended."""
    axles = {"axle_count": PROCESSES_AXLES} if mode == "processes" else None
    scenario = shortened_scenario("paper", tmp_path / f"{mode}.yaml", DURATION, axles)
    run = start_run(out, "--mode", mode, "--scenario", str(scenario))
    try:
        domain = read_domain(run)
        wait_for_sim_time(domain, FAIL_AT)
        breaking()
        stdout, stderr = run.communicate(timeout=300)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
            run.wait()
    return run.returncode, stdout, stderr, domain


def stopped_at(code: int, stdout: str, stderr: str, domain: int, cause: str, folder: Path) -> float:
    """Check a run that stopped on a write failure: exit code 6, `cause` and `folder` named, no
    traceback, no process of its domain left; the sim time [s] it reached."""
    assert code == 6, stderr
    assert "Traceback" not in stdout + stderr
    found = re.search(r"^error: run stopped at t = ([\d.]+) s: (.*)$", stderr, re.MULTILINE)
    assert found and cause in found.group(2) and str(folder) in found.group(2), stderr
    assert processes_of_domain(domain) == []
    return float(found.group(1))


def recover(stderr: str, bag: Path) -> None:
    """Run the recover command the orchestrator printed for `bag`."""
    command, named = RECOVER.search(stderr).groups()
    assert Path(named) == bag
    subprocess.run([sys.executable, *command.split()[1:]], check=True, capture_output=True, timeout=120)


def clock_steps(bag: Path) -> list[int]:
    """The steps of /clock in `bag`, in the bag's order."""
    return [contract.step_of(message, 1000.0) for message in read_messages(bag, {contract.CLOCK})[contract.CLOCK]]


def check_contiguous(bag: Path, reached: float) -> None:
    """`bag` reads as steps 0, 1, ... up to about FAIL_AT and no further than `reached` [s]."""
    steps = clock_steps(bag)
    assert steps == list(range(len(steps))), bag
    assert (FAIL_AT - 0.3) * 1000 < len(steps) <= reached * 1000 + 1


def test_a_full_disk_mid_run_stops_the_graph_and_the_bag_is_recovered_once_there_is_room(tmp_path):
    disks = {mode: tmp_path / mode for mode in ("composed", "processes")}
    reasons = [mounted(disk, DISK) for disk in disks.values()]
    if any(reasons):
        pytest.skip(next(filter(None, reasons)))
    full = {mode: FullDisk(disk) for mode, disk in disks.items()}
    try:
        with ThreadPoolExecutor(len(disks)) as pool:  # both at once: the suite's time
            results = dict(zip(disks, pool.map(
                lambda mode: graph_run(tmp_path, disks[mode] / "run", mode, full[mode].fill), disks)))
        for mode, disk in disks.items():
            code, stdout, stderr, domain = results[mode]
            bag = disk / "run" / "bag"
            reached = stopped_at(code, stdout, stderr, domain, "No space left on device", bag)
            assert f"cannot write {disk / 'run' / 'run.json'}: No space left on device" in stderr
            assert not (disk / "run" / "run.json").exists()  # nothing half-written left
            assert f"kept: {bag}, unfinished (no metadata.yaml)" in stderr
            full[mode].stop()
            recover(stderr, bag)
            check_contiguous(bag, reached)
    finally:
        for mode, disk in disks.items():
            full[mode].stop()
            if disk.is_mount():
                unmount(disk)


def ext4_read_only_on_error(image: Path, path: Path) -> str | None:
    """Mount a new 80 MB ext4 file system (image file `image`) at `path`, remounted read-only by
    the kernel on its first error; None, or why not."""
    path.mkdir()
    with open(image, "wb") as file:
        file.truncate(80 * 2**20)
    for command in (["mkfs.ext4", "-q", "-F", str(image)], ["mount", "-o", "loop,errors=remount-ro", str(image),
                                                            str(path)]):
        try:
            result = subprocess.run(command, capture_output=True, text=True)
        except FileNotFoundError:
            return f"no {command[0]} here"
        if result.returncode:
            return f"cannot {command[0]} a loop-mounted ext4 here: {result.stderr.strip() or result.returncode}"
    return None


def file_system_error(path: Path) -> None:
    """Make the ext4 file system mounted at `path` fail as a failing disk would (the kernel then
    remounts it read-only)."""
    device = subprocess.run(["findmnt", "-n", "-o", "SOURCE", str(path)], capture_output=True, text=True,
                            check=True).stdout.strip()
    Path(f"/sys/fs/ext4/{Path(device).name}/trigger_fs_error").write_text("hhel test: a failing disk\n")


def test_a_file_system_gone_read_only_mid_run(tmp_path):
    disk = tmp_path / "disk"
    reason = ext4_read_only_on_error(tmp_path / "ext4.img", disk)
    if reason:
        pytest.skip(reason)
    try:
        code, stdout, stderr, domain = graph_run(tmp_path, disk / "run", "composed", lambda: file_system_error(disk))
        bag = disk / "run" / "bag"
        reached = stopped_at(code, stdout, stderr, domain, "Read-only file system", bag)
        assert f"kept: {bag}, unfinished (no metadata.yaml): cannot recover it here (Read-only file system)" in stderr
        copy = shutil.copytree(bag, tmp_path / "copy" / "bag")  # the disk stays read-only: recover a copy
    finally:
        unmount(disk)
    recover(stderr.replace(str(bag), str(copy)), copy)
    check_contiguous(copy, reached)


def test_a_removed_output_folder_mid_run(tmp_path):
    out = tmp_path / "run"
    code, stdout, stderr, domain = graph_run(tmp_path, out, "composed", lambda: shutil.rmtree(out))
    reached = stopped_at(code, stdout, stderr, domain, "the bag folder was removed", out / "bag")
    summary = bag_summary(out / "bag")  # closed in the removed file, put back into the folder made anew
    assert f"kept: {out / 'bag'}, closed with {summary.message_count} messages" in stderr
    assert summary.info["hhel.outcome"].startswith("the recorder could not write the bag after t = ")
    check_contiguous(out / "bag", reached)
    assert (out / "run.json").exists() and (out / "timeseries.csv").exists()  # and analysed


def clean_end(path: Path) -> bool:
    """The MCAP file `path` ends with a complete record (cut cleanly, not inside one)."""
    with open(path, "rb") as stream:
        end = 0
        try:
            for _record in StreamReader(stream, emit_chunks=True).records:
                end = stream.tell()
        except EndOfFile:
            pass
        return end == path.stat().st_size


def test_a_bag_on_a_full_disk_stops_writing_without_an_exception_and_is_recovered_once_there_is_room(tmp_path):
    disk = tmp_path / "disk"
    reason = mounted(disk, "size=3m")
    if reason:
        pytest.skip(reason)
    try:
        bag = BagWriter(disk / "bag")
        messages = written(6000)  # ~9 MB
        for topic, log_time, cdr in messages:
            bag.add_topic(topic, contract.message_type(topic))
            bag.write(topic, log_time, cdr)
        assert bag.failure_text() == f"No space left on device ({disk / 'bag' / 'bag.mcap'})"
        assert not bag.close() and not (disk / "bag" / "metadata.yaml").exists()
        assert clean_end(disk / "bag" / "bag.mcap")  # cut back after its last complete chunk
        kept, line = bringup.keep_bag(disk / "bag", "a write failure")  # what the orchestrator says, full
        assert kept is None and line.endswith(f"run: python -m hhel_analysis recover {disk / 'bag'}")
        subprocess.run(["mount", "-o", "remount,size=30m", str(disk)], check=True)
        kept, line = bringup.keep_bag(disk / "bag", "a write failure")  # and with room: recovered there
        assert kept == disk / "bag" and line.startswith(f"kept: {disk / 'bag'}, unfinished, recovered here: ")
        assert bag_summary(kept).info["hhel.outcome"].startswith("recovered after a write failure: ")
        clock = clock_steps(disk / "bag")
        assert clock == list(range(len(clock))) and 1000 < len(clock) < 6000
    finally:
        unmount(disk)


def test_a_bag_whose_write_failed_closes_with_every_message_it_was_given_once_there_is_room(tmp_path):
    disk = tmp_path / "disk"
    reason = mounted(disk, "size=3m")
    if reason:
        pytest.skip(reason)
    try:
        bag, given = BagWriter(disk / "bag"), []
        for index, (topic, _step_time, cdr) in enumerate(written(6000)):
            bag.add_topic(topic, contract.message_type(topic))
            bag.write(topic, index, cdr)  # each at its own log time [ns]: the last one given is seen in the summary
            given.append(index)
            if bag.failure is not None:
                break
        subprocess.run(["mount", "-o", "remount,size=30m", str(disk)], check=True)
        assert bag.close()  # the one attempt, with the chunk that did not make it
        summary = bag_summary(disk / "bag")
        assert summary.message_count == len(given) and summary.start_ns + summary.duration_ns == max(given)
    finally:
        unmount(disk)


def test_a_bag_whose_folder_is_removed_is_closed_and_put_back(tmp_path):
    bag = BagWriter(tmp_path / "run" / "bag")
    messages = written(2000)
    for index, (topic, log_time, cdr) in enumerate(messages):
        bag.add_topic(topic, contract.message_type(topic))
        bag.write(topic, log_time, cdr)
        if index == len(messages) // 2:
            shutil.rmtree(tmp_path / "run")
            assert not bag.check() and bag.failure_text() == f"the bag folder was removed ({tmp_path / 'run' / 'bag'})"
    assert bag.close()
    summary = bag_summary(tmp_path / "run" / "bag")
    assert summary.message_count == len(messages) // 2 + 1  # all it was given before it saw the removal
    assert set(summary.topics) == {contract.SCENARIO, contract.STATUS, *STEP_TOPICS}


def test_the_reference_runner_on_a_full_disk(tmp_path, monkeypatch, capsys):
    disk = tmp_path / "disk"
    reason = mounted(disk, "size=3m")
    if reason:
        pytest.skip(reason)
    monkeypatch.setattr(bringup, "needed_space", lambda scenario, record: 0)  # past the start-up check
    scenario = shortened_paper(tmp_path / "one.yaml", 1.0)
    try:
        code = bringup.main(["--mode", "reference", "--scenario", str(scenario), "--out", str(disk / "run")])
        out, err = capsys.readouterr()
        assert code == 6 and "Traceback" not in out + err
        assert re.search(r"^error: run stopped at t = 0\.\d+ s: the bag cannot be written: No space left on device "
                         f"\\({re.escape(str(disk / 'run' / 'bag' / 'bag.mcap'))}\\)$", err, re.MULTILINE), err
        subprocess.run(["mount", "-o", "remount,size=30m", str(disk)], check=True)
        recover(err, disk / "run" / "bag")
        clock = clock_steps(disk / "run" / "bag")
        assert clock == list(range(len(clock))) and len(clock) > 100
    finally:
        unmount(disk)


def test_an_analysis_that_cannot_be_written_keeps_the_bag(tmp_path, monkeypatch, capsys):
    scenario = shortened_paper(tmp_path / "one.yaml", 1.0)
    run_reference_bag(load_scenario(str(scenario)), "smes-ablf", None, tmp_path / "sized")
    size = sum(f.stat().st_size for f in (tmp_path / "sized").iterdir())
    disk = tmp_path / "disk"
    reason = mounted(disk, f"size={size + 2**18}")  # the bag and run.json, not the analysis
    if reason:
        pytest.skip(reason)
    monkeypatch.setattr(bringup, "needed_space", lambda scenario, record: 0)
    try:
        run = disk / "run"
        assert bringup.main(["--mode", "reference", "--scenario", str(scenario), "--out", str(run)]) == 6
        err = capsys.readouterr().err
        assert (f"error: cannot write the analysis into {run}: No space left on device; the bag is kept at "
                f"{run / 'bag'}; analyse it later with python -m hhel_analysis report {run / 'bag'} --out DIR") in err
        assert bag_summary(run / "bag").info["hhel.outcome"] == "finished"
        full = disk / "report"
        assert analysis_main(["report", str(run / "bag"), "--out", str(full)]) == 6  # the analysis CLI: the same
        assert capsys.readouterr().err.startswith(f"error: cannot write the analysis into {full}: No space left on ")
    finally:
        unmount(disk)
