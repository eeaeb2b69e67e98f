"""`python -m hhel_bringup`: run a scenario with a chosen control stack, record it, analyse the bag.

    python -m hhel_bringup --scenario paper --stack smes-ablf --observer ntsmo --out runs/paper

--mode composed (default) runs the ROS 2 graph with every node in this process, --mode
processes one OS process per node, --mode containers the nodes grouped into a few processes
(component containers, each one executor; --containers N, or --container FQN... per
container), --mode reference the same cores in-process without ROS; --alone FQN... puts nodes of
the composed or containers mode in a process each.
Each records OUT/bag (rosbag2, MCAP; --no-record: no recorder, no bag), checks that every
published message is in it and analyses it (unless --no-analysis) as `python -m hhel_analysis
report` would: OUT/timeseries.csv (one row per axle per control step), OUT/metrics.json, the
paper's figures 10-15 (PNG) and OUT/report.md, and prints the per-surface summary (worst axle).
OUT/run.json holds how the run went: wall time, wall time per step (p50, p99), error, axle
faults (fail-safe periods, refused commands).
Faults (graph modes): an axle whose node process dies or leaves the ROS graph, or whose command
topic gets a foreign publisher, runs on the fail-safe torque law while the others go on
(--on-fault stop ends the run instead); --respawn restarts a dead node process or container
(processes and containers modes) and hands the axles back to it. In lock-step a late command
is no fault (the sim waits; a step nobody answers for --hang-timeout ends the run as hung);
in real time (--realtime) an axle without a command for --command-timeout faults. --nodes
starts only part of the graph (the rest runs elsewhere: another host with the same --domain-id
and --peers, or your own node).
Exit codes: 0 a clean run; 1 the run stopped on an error or lost a message (what was recorded
up to then is still analysed); 2 bad arguments, scenario or output folder; 4 the run ended but
was degraded (an axle in fail-safe, commands refused or replaced; 0 with --expect-faults);
5 a node hung; 6 the output could not be written: the bag (no space, a read-only file system, an
I/O error, the folder removed: the run stops at the step it reached and the summary says what
of the bag was kept, recovering it here if there is room, else printing the `python -m
hhel_analysis recover` command), run.json or the analysis (the bag is kept); 130 / 143
interrupted by SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

from hhel_analysis.analysis import AnalysedRun, analyse_bag, analysis_write_error, write_analysis
from hhel_analysis.bag_reader import BagError, bag_summary
from hhel_analysis.recover import recover_bag
from hhel_analysis.reference_bag import run_reference_bag
from hhel_bringup.graph import EXIT_DEGRADED, EXIT_WRITE, GraphOptions, configure, run_graph
from hhel_bringup.isolation import ENV_DOMAIN_ID
from hhel_bringup.live_port import DEFAULT_PORT, port_in_use
from hhel_bringup.progress import ProgressBar
from hhel_msgs_py import contract
from hhel_plant.node import FAULT_POLICIES
from hhel_spec.registry import registry
from hhel_spec.runner import run_reference
from hhel_spec.scenario import Scenario

MODES = ("composed", "processes", "containers", "reference")


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(
        prog="python -m hhel_bringup", description=__doc__.split("\n\n")[0],
        epilog="exit codes: 0 clean; 1 stopped on an error or lost a message; 2 bad arguments, scenario, parameters "
               "file or output folder; 4 degraded (0 with --expect-faults); 5 hung; 6 the output could not be "
               "written (the bag: the run stops and the summary says what was kept and how to recover it; run.json; "
               "the analysis: the bag is kept); 130 / 143 SIGINT / SIGTERM")
    parser.add_argument("--mode", choices=MODES, default="composed", help="how to run (default: %(default)s)")
    parser.add_argument("--scenario", default="paper",
                        help="built-in scenario name or YAML path (default: %(default)s)")
    parser.add_argument("--stack", choices=tuple(registry().stacks), default="smes-ablf",
                        help="control stack (default: %(default)s)")
    parser.add_argument("--observer", choices=registry().kinds("observer"),
                        help="observer kind, replacing the stack's (default: the stack's own)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--params-file", type=Path, help="ROS 2 parameters file overriding the scenario's constants "
                        "(checked before any node starts, then given to every node)")
    parser.add_argument("--no-record", action="store_true", help="run without the recorder (no bag, no analysis)")
    parser.add_argument("--force", action="store_true", help="replace a bag already in OUT/bag")
    parser.add_argument("--realtime", action="store_true",
                        help="graph modes: the plant steps on the wall clock; late commands are held and counted")
    parser.add_argument("--foxglove", type=int, nargs="?", const=DEFAULT_PORT, metavar="PORT",
                        help="graph modes: serve the run live to the Foxglove app on ws://127.0.0.1:PORT "
                             f"(default {DEFAULT_PORT}; docs/ros2.md#foxglove)")
    parser.add_argument("--no-analysis", action="store_true",
                        help="record the bag only (analyse it later with hhel_analysis)")
    grouping = parser.add_argument_group("containers mode")
    grouping.add_argument("--containers", type=int, default=2, metavar="N",
                          help="split the axles over N containers, the plant, sanders and recorder in the first "
                               "(default: %(default)s)")
    grouping.add_argument("--container", nargs="+", action="append", default=[], metavar="FQN",
                          help="one container's nodes (patterns, e.g. /plant /recorder '/axle[1-4]/*'); once per "
                               "container, every node in exactly one (replaces --containers)")
    grouping.add_argument("--alone", nargs="+", default=[], metavar="FQN",
                          help="composed or containers mode: nodes (patterns) each in a process of its own "
                               "beside the rest, as in processes mode: one node to debug, profile or kill")
    faults = parser.add_argument_group("faults and distribution (graph modes)")
    faults.add_argument("--on-fault", choices=FAULT_POLICIES, default="fail-safe",
                        help="an axle that loses its controller: fail-safe torque on it, or stop the run "
                             "(default: %(default)s)")
    faults.add_argument("--hang-timeout", type=float, default=10.0, metavar="SECONDS",
                        help="lock-step: a step nobody answers for this long ends the run as hung, naming the "
                             "nodes (0: no limit, e.g. with a debugger attached; default: %(default)s)")
    faults.add_argument("--expect-faults", action="store_true",
                        help="a degraded run (fail-safe, refused or late commands) exits 0: a fault-injection run")
    faults.add_argument("--command-timeout", type=float, default=2.0, metavar="SECONDS",
                        help="real time only: wall-clock time an axle may go without a command before it faults "
                             "(in lock-step the sim waits for the command; default: %(default)s)")
    faults.add_argument("--respawn", action="store_true",
                        help="processes and containers modes: restart a node process (or container) that dies")
    faults.add_argument("--nodes", nargs="+", default=(), metavar="FQN",
                        help="start only these nodes (patterns, e.g. /plant /recorder or '/axle*'); "
                             "the rest run elsewhere")
    faults.add_argument("--peers", nargs="+", default=(), metavar="HOST",
                        help="discover these hosts too (ROS_STATIC_PEERS); default: this machine only")
    faults.add_argument("--domain-id", type=int, metavar="ID",
                        help="use exactly this ROS_DOMAIN_ID (the same on every host of a run); default: a free one")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.command_timeout) and args.command_timeout > 0):
        parser.error(f"--command-timeout must be a positive number of seconds, got {args.command_timeout}")
    if not (math.isfinite(args.hang_timeout) and args.hang_timeout >= 0):
        parser.error(f"--hang-timeout must be a number of seconds >= 0, got {args.hang_timeout}")
    if args.respawn and args.mode not in ("processes", "containers"):
        parser.error("--respawn needs --mode processes or containers (composed nodes share the orchestrator's "
                     "process)")
    if args.containers < 1:
        parser.error(f"--containers must be at least 1, got {args.containers}")
    if args.container and args.mode != "containers":
        parser.error("--container needs --mode containers")
    if args.alone and args.mode not in ("composed", "containers"):
        parser.error("--alone needs --mode composed or containers")
    if args.mode == "reference" and (args.nodes or args.peers or args.domain_id is not None):
        parser.error("--nodes, --peers and --domain-id need a graph mode (composed, processes or containers)")
    return args


BAG_BYTES_PER_STEP = (700, 800)
"""Measured bag size per control step [bytes]: shared topics, and each axle's (MCAP, uncompressed)."""
ANALYSIS_BYTES_PER_AXLE_STEP = 250
"""timeseries.csv per axle and step [bytes], figures and report included."""


def needed_space(scenario: Scenario, record: bool) -> int:
    """Disk space [bytes] a run's output takes, about: the bag and its analysis."""
    if not record:
        return 0
    axles, steps = scenario.locomotive.axle_count * scenario.locomotive_count, scenario.step_count + 1
    shared, per_axle = BAG_BYTES_PER_STEP
    return steps * (shared + axles * (per_axle + ANALYSIS_BYTES_PER_AXLE_STEP))


def prepare_output(out: Path, force: bool, needed: int = 0) -> str | None:
    """Create `out` and check it is writable, has `needed` bytes free and holds no bag (unless
    `force`); the problem or None. Checked before any node starts, so no run fails half-way."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
        free = shutil.disk_usage(out).free
    except OSError as error:
        return f"output folder {out} is not writable: {error.strerror or error}"
    if free < needed:
        return (f"output folder {out} has {free / 1e6:.1f} MB free; this run's bag and analysis need about "
                f"{needed / 1e6:.0f} MB")
    bag = out / "bag"
    if bag.exists():
        if not force:
            return f"{bag} exists already (use --force to replace it, or another --out)"
        if not (bag / "metadata.yaml").exists() and not any(bag.glob("*.mcap")):
            return f"{bag} exists and is not a bag; not replacing it"
        shutil.rmtree(bag)
    return None


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    args = parse_arguments(argv)
    try:
        scenario, wiring = configure(args.scenario, args.stack, args.observer, args.params_file)
    except ValueError as error:  # ScenarioError, RegistryError
        print(f"error: {error}", file=sys.stderr)
        return 2
    observer = wiring.kinds().get("observer", "-")
    for option, given in (("--realtime", args.realtime), ("--foxglove", args.foxglove is not None)):
        if given and args.mode == "reference":
            print(f"error: {option} needs a graph mode (composed, processes or containers)", file=sys.stderr)
            return 2
    if args.foxglove is not None and port_in_use("127.0.0.1", args.foxglove):
        print(f"error: --foxglove {args.foxglove}: 127.0.0.1:{args.foxglove} is in use", file=sys.stderr)
        return 2
    problem = prepare_output(args.out, args.force, needed_space(scenario, not args.no_record))
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    progress = ProgressBar(scenario.control_period)
    extra: dict = {}
    stepped = True
    """The run took step 0 (a graph run can stop before, e.g. when a node dies at start-up)."""
    if args.mode == "reference":
        bag = None if args.no_record else args.out / "bag"
        try:
            result = (run_reference_bag(scenario, args.stack, args.observer, bag) if bag
                      else run_reference(scenario, args.stack, args.observer))
        except OSError as failure:  # the bag folder cannot be made (the output folder was checked just now)
            print(f"error: cannot create the bag {bag}: {failure.strerror or failure}", file=sys.stderr)
            return EXIT_WRITE
        write_failure, recorder_died = result.publication_failure, False
        error, exit_code = result.error, EXIT_WRITE if write_failure else 1 if result.error else 0
        extra = {"saturated_steps": result.saturated_steps.tolist(),
                 "outside_barrier_steps": result.barrier_steps.tolist()}
        step_seconds = contract.step_statistics(result.step_seconds)
    else:
        if args.domain_id is not None:
            os.environ[ENV_DOMAIN_ID] = str(args.domain_id)
        options = GraphOptions(mode=args.mode, record=not args.no_record, realtime=args.realtime, respawn=args.respawn,
                               fault_policy=args.on_fault, command_timeout=args.command_timeout,
                               hang_timeout=args.hang_timeout,
                               nodes=tuple(args.nodes), peers=tuple(args.peers), params_file=args.params_file,
                               foxglove=args.foxglove, containers=args.containers,
                               container_nodes=tuple(tuple(group) for group in args.container),
                               alone=tuple(args.alone))
        try:
            graph = run_graph(scenario, wiring, args.out, options, progress)
        except (ValueError, RuntimeError) as problem:  # --nodes or --container matching nothing, no free domain id
            print(f"error: {problem}", file=sys.stderr)
            return 2
        bag, error, exit_code = graph.bag, graph.error, graph.exit_code
        stepped = graph.status.get("state") != "waiting"
        extra = {"domain_id": graph.domain_id, **{k: v for k, v in graph.timing.items() if k != "step_seconds"}}
        if graph.status.get("faults"):
            extra["faults"] = graph.status["faults"]
        step_seconds = graph.timing.get("step_seconds", contract.step_statistics([]))
        timings = [graph.timing, *graph.timing.get("plants", {}).values()]
        extra["degraded"] = contract.degraded_reasons(graph.status, timings)
        write_failure, recorder_died = graph.write_failure, graph.recorder_died
        exit_code = exit_code or (EXIT_WRITE if write_failure else 0)  # a bag not closed at the end
    kept = ""
    if bag is not None and (write_failure or recorder_died):
        bag, kept = keep_bag(bag, "a write failure" if write_failure else "the recorder died")
    progress.close()
    wall = time.perf_counter() - started
    print(f"{scenario.name}: {args.stack} with {observer}, {args.mode} mode, run in {wall:.2f} s wall"
          + (f"; stopped: {error}" if error else ""))
    print(f"{step_seconds['steps']} steps, wall time per step p50 {step_seconds['p50'] * 1e3:.3f} ms, "
          f"p99 {step_seconds['p99'] * 1e3:.3f} ms")
    if extra.get("faults"):
        print(f"faults: {contract.fault_summary(extra['faults'])}")
    refused = {k: v for k, v in extra.get("commands", {}).items() if any(v)}
    if refused:
        print("commands refused or replaced, per axle: " + ", ".join(f"{k} {v}" for k, v in refused.items()))
    if "deadline_miss_rate" in extra:
        print(f"real time: {extra['deadline_miss_rate']:.2%} of the commands missed their period "
              f"(held the last one; per axle {extra['late_commands']}), plant late {extra['plant_overruns']} times")
    simulated = extra.pop("sim_steps", step_seconds["steps"]) * scenario.control_period
    run = {"scenario": scenario.name, "stack": args.stack, "observer": observer, "mode": args.mode,
           "recorded": bag is not None, "wall_time": wall, "simulated_time": simulated,
           "step_seconds": step_seconds, "error": error, **extra}
    if not write_run_json(args.out / "run.json", run):
        exit_code = exit_code or EXIT_WRITE
    if bag is None:
        print("not analysed: the bag is unfinished" if kept else "not recorded: nothing to analyse")
    elif not stepped:
        print(f"stopped before step 0: nothing to analyse in {bag}")
    else:
        exit_code = check_bag(bag, exit_code)
    if bag is not None and stepped and not args.no_analysis:
        try:
            _, table = report_run(bag, args.out, {"wall_time": wall, **extra})
            print(table)
            print(f"wrote {args.out}/: bag/, timeseries.csv, metrics.json, report.md and the figures")
        except BagError as failure:
            print(f"error: {failure}", file=sys.stderr)
            exit_code = exit_code or 1
        except OSError as failure:
            print(f"error: {analysis_write_error(args.out, failure, [bag])}", file=sys.stderr)
            exit_code = exit_code or EXIT_WRITE
    for key, text in (("saturated_steps", "periods with the torque command clipped"),
                      ("outside_barrier_steps", "periods with e_2 outside (-k_a, k_b)")):
        if key in extra:
            print(f"{text}, per axle: {extra[key]}")
    if error:
        where = f" at t = {simulated:.3f} s" if write_failure else ""
        print(f"error: run stopped{where}: {error}", file=sys.stderr)
    elif write_failure:
        print(f"error: the bag could not be closed: {write_failure}", file=sys.stderr)
    if kept:
        print(kept, file=sys.stderr)
    if not error and extra.get("degraded"):
        accepted = "expected (--expect-faults)" if args.expect_faults else "exit code 4"
        print(f"degraded run ({accepted}): {'; '.join(extra['degraded'])}", file=sys.stderr)
        exit_code = exit_code or (0 if args.expect_faults else EXIT_DEGRADED)
    return exit_code


def write_run_json(path: Path, run: dict) -> bool:
    """Write `run` to `path` (run.json); False, having said so and removed what was written, if
    the file system refuses."""
    try:
        path.write_text(json.dumps(run, indent=2) + "\n")
    except OSError as failure:
        print(f"error: cannot write {path}: {failure.strerror or failure}; the run's facts are above",
              file=sys.stderr)
        with contextlib.suppress(OSError):
            path.unlink(missing_ok=True)
        return False
    return True


RECOVERY_MARGIN = 2**20
"""Free space [bytes] a recovery needs beyond a second copy of the .mcap file (summary, metadata.yaml)."""


def keep_bag(bag: Path, cause: str) -> tuple[Path | None, str]:
    """After the recorder died or could not write (`cause`, for the recovered bag's hhel.outcome):
    the bag if it is readable now (else None) and a line saying what was kept. A bag without
    metadata.yaml is recovered here (as `python -m hhel_analysis recover` does) when its file
    system has room for a second copy; else the line gives the command that recovers it later."""
    command = f"python -m hhel_analysis recover {bag}"
    try:
        summary = bag_summary(bag)
        end = (summary.start_ns + summary.duration_ns) / 1e9
        return bag, f"kept: {bag}, closed with {summary.message_count} messages up to t = {end:.3f} s"
    except BagError:
        pass
    files = [f for f in bag.glob("*.mcap*") if f.is_file()] if bag.is_dir() else []
    if not files:
        return None, f"kept: nothing, {bag} holds no .mcap file"
    size = sum(f.stat().st_size for f in files) + RECOVERY_MARGIN
    free = shutil.disk_usage(bag).free
    if free < size:
        return None, (f"kept: {bag}, unfinished (no metadata.yaml): {free / 1e6:.1f} MB free there, recovering it "
                      f"needs about {size / 1e6:.1f} MB; once there is room, run: {command}")
    try:
        report = recover_bag(bag, cause)
    except OSError as failure:
        return None, (f"kept: {bag}, unfinished (no metadata.yaml): cannot recover it here "
                      f"({failure.strerror or failure}); once the folder can be written, run: {command}")
    except BagError as failure:
        return None, f"kept: nothing readable: {failure}"
    print(f"{cause}: {report.text()}")
    return bag, (f"kept: {bag}, unfinished, recovered here: {report.message_count} messages up to "
                 f"t = {report.end_ns / 1e9:.3f} s")


def check_bag(bag: Path, exit_code: int) -> int:
    """Print what the bag holds and whether every published message is in it; the exit code."""
    try:
        summary = bag_summary(bag)
    except BagError as failure:
        print(f"error: {failure}", file=sys.stderr)
        return exit_code or 1
    print(f"bag {bag}: {summary.message_count} messages on {len(summary.topics)} topics, "
          f"{summary.duration_ns * 1e-9:g} s of sim time")
    lost = summary.count_differences()
    if lost:
        print(f"error: messages lost (topic: [published, recorded]): {lost}", file=sys.stderr)
        return exit_code or 1
    if summary.published():
        print(f"every published message is in the bag ({len(summary.published())} topics checked)")
    return exit_code


def report_run(bag: Path, out: Path, config: dict) -> tuple[AnalysedRun, str]:
    """Analyse one run's bag into `out` (timeseries.csv, metrics.json with `config` and the loss
    check added, figures, report.md); the analysed run and its metrics table. BagError if unreadable."""
    analysed = analyse_bag(bag)
    analysed.metrics["config"].update(config, lost=analysed.run.summary.count_differences())
    analysed.run.record.write_csv(out / "timeseries.csv")
    mode = analysed.metrics["config"].get("mode", "")
    table = write_analysis([analysed], out, axle=1,
                           title=f"{analysed.run.scenario.name}: {analysed.label} ({mode} mode)")
    return analysed, table


if __name__ == "__main__":
    sys.exit(main())
