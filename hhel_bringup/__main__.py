"""`python -m hhel_bringup`: run a scenario with a chosen control stack, record it, analyse the bag.

    python -m hhel_bringup --scenario paper --stack smes-ablf --observer ntsmo --out runs/paper

--mode composed (default) runs the ROS 2 graph with every node in this process, --mode
processes one OS process per node, --mode reference the same cores in-process without ROS.
Each records OUT/bag (rosbag2, MCAP; --no-record: no recorder, no bag), checks that every
published message is in it and analyses it (unless --no-analysis) as `python -m hhel_analysis
report` would: OUT/timeseries.csv (one row per axle per control step), OUT/metrics.json, the
paper's figures 10-15 (PNG) and OUT/report.md, and prints the per-surface summary (worst axle).
OUT/run.json holds how the run went: wall time, wall time per step (p50, p99), error.
Exit code 0 on success, 1 if the run stopped on an error or lost a message (what was
recorded up to then is still analysed), 2 for bad arguments, scenario or output folder,
130 / 143 when interrupted by SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from hhel_analysis.analysis import AnalysedRun, analyse_bag, write_analysis
from hhel_analysis.bag import BagWriter
from hhel_analysis.bag_reader import BagError, bag_summary
from hhel_bringup.graph import run_graph
from hhel_bringup.progress import ProgressBar
from hhel_bringup.reference import run_reference
from hhel_bringup.scenario import ScenarioError, load_scenario
from hhel_bringup.stacks import OBSERVERS, STACKS
from hhel_msgs_py import contract

MODES = ("composed", "processes", "reference")


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(prog="python -m hhel_bringup", description=__doc__.split("\n\n")[0])
    parser.add_argument("--mode", choices=MODES, default="composed", help="how to run (default: %(default)s)")
    parser.add_argument("--scenario", default="paper", help="built-in scenario name or YAML path (default: %(default)s)")
    parser.add_argument("--stack", choices=STACKS, default="smes-ablf", help="control stack (default: %(default)s)")
    parser.add_argument("--observer", choices=OBSERVERS, default="ntsmo", help="observer (default: %(default)s)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--no-record", action="store_true", help="run without the recorder (no bag, no analysis)")
    parser.add_argument("--force", action="store_true", help="replace a bag already in OUT/bag")
    parser.add_argument("--realtime", action="store_true",
                        help="graph modes: the plant steps on the wall clock; late commands are held and counted")
    parser.add_argument("--no-analysis", action="store_true", help="record the bag only (analyse it later with hhel_analysis)")
    return parser.parse_args(argv)


def prepare_output(out: Path, force: bool) -> str | None:
    """Create `out` and check it is writable and holds no bag (unless `force`); the problem or None."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        return f"output folder {out} is not writable: {error.strerror or error}"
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
        scenario = load_scenario(args.scenario)
    except ScenarioError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.realtime and args.mode == "reference":
        print("error: --realtime needs a graph mode (composed or processes)", file=sys.stderr)
        return 2
    problem = prepare_output(args.out, args.force)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    progress = ProgressBar(scenario.control_period)
    extra: dict = {}
    if args.mode == "reference":
        bag = None if args.no_record else args.out / "bag"
        result = run_reference(scenario, args.stack, args.observer, bag=BagWriter(bag) if bag else None)
        error, exit_code = result.error, 1 if result.error else 0
        extra = {"saturated_steps": result.saturated_steps.tolist(), "outside_barrier_steps": result.barrier_steps.tolist()}
        step_seconds = contract.step_statistics(result.step_seconds)
    else:
        graph = run_graph(scenario, args.stack, args.observer, args.mode, args.out, progress,
                          record=not args.no_record, realtime=args.realtime)
        bag, error, exit_code = graph.bag, graph.error, graph.exit_code
        extra = {"domain_id": graph.domain_id, **{k: v for k, v in graph.timing.items() if k != "step_seconds"}}
        step_seconds = graph.timing.get("step_seconds", contract.step_statistics([]))
    progress.close()
    wall = time.perf_counter() - started
    print(f"{scenario.name}: {args.stack} with {args.observer}, {args.mode} mode, run in {wall:.2f} s wall"
          + (f"; stopped: {error}" if error else ""))
    print(f"{step_seconds['steps']} steps, wall time per step p50 {step_seconds['p50'] * 1e3:.3f} ms, "
          f"p99 {step_seconds['p99'] * 1e3:.3f} ms")
    if "deadline_miss_rate" in extra:
        print(f"real time: {extra['deadline_miss_rate']:.2%} of the commands missed their period "
              f"(held the last one; per axle {extra['late_commands']}), plant late {extra['plant_overruns']} times")
    simulated = extra.pop("sim_steps", step_seconds["steps"]) * scenario.control_period
    run = {"scenario": scenario.name, "stack": args.stack, "observer": args.observer, "mode": args.mode,
           "recorded": bag is not None, "wall_time": wall, "simulated_time": simulated,
           "step_seconds": step_seconds, "error": error, **extra}
    (args.out / "run.json").write_text(json.dumps(run, indent=2) + "\n")
    if bag is None:
        print("not recorded: nothing to analyse")
    else:
        exit_code = check_bag(bag, exit_code)
    if bag is not None and not args.no_analysis:
        try:
            _, table = report_run(bag, args.out, {"wall_time": wall, **extra})
            print(table)
            print(f"wrote {args.out}/: bag/, timeseries.csv, metrics.json, report.md and the figures")
        except BagError as failure:
            print(f"error: {failure}", file=sys.stderr)
            exit_code = exit_code or 1
    for key, text in (("saturated_steps", "periods with the torque command clipped"),
                      ("outside_barrier_steps", "periods with e_2 outside (-k_a, k_b)")):
        if key in extra:
            print(f"{text}, per axle: {extra[key]}")
    if error:
        print(f"error: run stopped: {error}", file=sys.stderr)
    return exit_code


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
    table = write_analysis([analysed], out, axle=1, title=f"{analysed.run.scenario.name}: {analysed.label} ({mode} mode)")
    return analysed, table


if __name__ == "__main__":
    sys.exit(main())
