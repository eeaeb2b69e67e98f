"""`python -m hhel_bringup.bench`: what a run costs, measured, and the middleware floor under it.

    python -m hhel_bringup.bench [--scenario paper] [--duration S] [--json FILE] [--markdown] [--scaling] [--foxglove]

Runs the scenario (default: the paper's, 15 s, 8 axles, 1 kHz) once per configuration, each as
its own `python -m hhel_bringup --no-analysis` process, and prints per configuration: wall time
of the whole command, real-time factor (simulated s / wall s), CPU seconds (every process of the
run), peak RSS (all its processes together, sampled every 50 ms, the processes found every
second, a PID reused in between not counted), steps per second of the lock-step and its mean
cycle (the plant's lockstep_wall over its steps: from publishing step k to publishing k + 1, the
plant's integration included) and wall time per step p50 / p99 (from publishing step k to its
last command). Configurations: reference, composed, processes and containers (the default
grouping, hhel_bringup.graph), each with and without the recorder. Per graph configuration the
cross-process hops of a step (hhel_bringup.hops: deliveries to readers in another process, sends
to other processes, hops one after the other on the lock-step's path) and the time it costs
beyond composed's per delivery (its mean cycle minus composed's, with the same recording, over
its deliveries: a net figure, in which a second core's work counts against it). Then the floor
(hhel_bringup.floor: the same topics, hops and message sizes, no algorithm), in the composed
layout and, when a containers configuration ran, in the containers' grouping (the same
processes, so the same cross-process hops), each graph configuration's mean cycle over its
floor's and the fastest a cycle with the recorder can be: composed, the floor's with the
recorder plus the reference's step (the messages and the computation, one after the other on one
thread); containers, the containers' floor with the recorder plus half the reference's step (its
computation shared perfectly by the two processes, which no grouping does: the plant's part of
it is on one); then the real-time mode (--realtime) of the three graph modes at 1 kHz and 500
Hz: the share of commands that missed their period, how often the plant itself was late, the
answer time per step and the machine's load average when the run began (the others' load counts
in real time), beside the real-time floor (the floor's graph with its plant on the wall clock,
with and without the recording subscriber) at the same rates; and what the analysis of a
recorded run's bag costs (hhel_analysis.timing: reading, record, metrics, wall and CPU seconds;
the composed + recorder run's bag when it ran); and the batch runner of campaigns
(hhel_spec.batch.measure_batch: --batch-runs copies of the scenario, each with its own sensor
seed, stepped together, per stack), as aggregate real-time factor.
--scaling adds the cost per simulated second against the number of axles (1, 2, 4, 8, 16) and
the control rate (250 Hz ... 4 kHz), composed and reference, on short runs; --foxglove the live
view's cost (hhel_bringup.foxglove_client.foxglove_overhead: composed, without and with
--foxglove and a client subscribed to one axle's or every axle's plots).
Every row of a run also carries the host's pace just before and just after it (host_pace: a
fixed pure-Python loop's median time), so that a slower host is told from a slower graph.
No timing is asserted anywhere: this prints figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from hhel_analysis.timing import time_analysis
from hhel_bringup.floor import measure_floor, measure_realtime_floor
from hhel_bringup.foxglove_client import foxglove_overhead
from hhel_bringup.graph import GraphOptions, configure
from hhel_bringup.hops import count_hops, process_of
from hhel_bringup.isolation import apply_isolation, reserve_domain_id
from hhel_msgs_py import contract
from hhel_spec.batch import measure_batch
from hhel_spec.documents import resolve_document, scenario_path
from hhel_spec.registry import Wiring
from hhel_spec.scenario import Scenario, load_scenario

CONFIGURATIONS = {
    "reference": ("reference", False),
    "reference+bag": ("reference", True),
    "composed": ("composed", False),
    "composed+recorder": ("composed", True),
    "processes": ("processes", False),
    "processes+recorder": ("processes", True),
    "containers": ("containers", False),
    "containers+recorder": ("containers", True),
}
"""Name -> (mode, recorded)."""
SCALING_AXLES = (1, 2, 4, 8, 16)
SCALING_RATES = (250.0, 500.0, 1000.0, 2000.0, 4000.0)
PAGE = os.sysconf("SC_PAGE_SIZE")
HOST_PACE_ITERATIONS = 100_000
"""Iterations of host_pace's loop: 2.5-4 ms on this machine when its host is quiet."""
RSS_SAMPLE_PERIOD = 0.05
"""[s] between two samples of a run's resident memory."""
TREE_SCAN_PERIOD = 1.0
"""[s] between two scans of all of /proc for the run's processes. A scan at every sample takes
the benchmark about 4 % of a core, taken from the run it measures (docs/performance.md)."""


def descendants(root: int) -> dict[int, int]:
    """Process `root` and all its descendants, now, each with its start time [clock ticks since
    boot]: one scan of all of /proc (about 2 ms of CPU with 70 processes on this machine)."""
    children: dict[int, list[int]] = {}
    started: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            parent, start = process_stat(int(entry.name))
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(parent, []).append(int(entry.name))
        started[int(entry.name)] = start
    found, stack = {}, [root]
    while stack:
        pid = stack.pop()
        if pid in started:
            found[pid] = started[pid]
        stack.extend(children.get(pid, []))
    return found


def process_stat(pid: int) -> tuple[int, int]:
    """(parent PID, start time [clock ticks since boot]) of process `pid`, from /proc/PID/stat
    (OSError if it has exited)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()  # fields 3, 4, ... of proc(5)
    return int(fields[1]), int(fields[19])


def resident_memory(processes: dict[int, int]) -> int:
    """Resident memory [bytes] of `processes` (PID -> start time, as descendants gives them)
    together, now: 0 for one that has exited, and for a PID now another process's (reused
    between two scans of the tree)."""
    total = 0
    for pid, start in processes.items():
        try:
            resident = int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * PAGE
            if process_stat(pid)[1] == start:  # after statm: a PID reused in between is not counted
                total += resident
        except (OSError, IndexError, ValueError):
            continue
    return total


def host_pace(bursts: int = 5, iterations: int = HOST_PACE_ITERATIONS) -> float:
    """How fast the host runs Python now: the median wall time [ms] of `bursts` runs of the same
    pure-Python loop. A shared host's pace changes by the minute (this machine's by 2x within an
    hour), so every run's row carries it, measured just before and just after the run."""
    times = []
    for _ in range(bursts):
        started, total = time.perf_counter(), 0
        for i in range(iterations):
            total += i * i
        times.append(time.perf_counter() - started)
    return statistics.median(times) * 1e3


def paced(measure: Callable[..., dict], *args: Any) -> dict:
    """`measure(*args)`'s figures, with the host's pace [ms] just before and just after it (host_pace)."""
    before = host_pace()
    figures = measure(*args)
    return {**figures, "host_pace_ms": [before, host_pace()]}


def scenario_variant(base: Path, folder: Path, name: str, **changes) -> Path:
    """A copy of the scenario file `base` with top-level or locomotive fields changed."""
    document = resolve_document(base)[0]
    for key, value in changes.items():
        if key == "axle_count":
            document["locomotive"]["axle_count"] = value
        elif key == "duration":
            document["duration"] = value
            document["schedule"] = [c for c in document["schedule"] if c["start"] < value] or document["schedule"][:1]
        else:
            document[key] = value
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def measure_run(scenario: Path, mode: str, recorded: bool, out: Path, realtime: bool = False) -> dict:
    """Run `python -m hhel_bringup` once; its run.json plus CPU seconds and peak RSS of the run's processes."""
    command = ([sys.executable, "-m", "hhel_bringup", "--scenario", str(scenario), "--mode", mode, "--out", str(out),
                "--no-analysis", "--force"]
               + ([] if recorded else ["--no-record"])
               + (["--realtime", "--expect-faults"] if realtime else []))  # late commands are the figure measured
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak, tree, scanned = 0, {}, -TREE_SCAN_PERIOD
    while process.poll() is None:
        if time.perf_counter() - scanned >= TREE_SCAN_PERIOD:
            tree, scanned = descendants(process.pid), time.perf_counter()
        peak = max(peak, resident_memory(tree))
        time.sleep(RSS_SAMPLE_PERIOD)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if process.returncode != 0:
        raise RuntimeError(f"{mode} run failed ({process.returncode}): {process.stderr.read()[-2000:]}")
    run = json.loads((out / "run.json").read_text())
    steps = run["step_seconds"]
    loop = run.get("lockstep_wall", steps["mean"] * steps["steps"])  # the reference: its steps' sum
    return {
        "mode": mode, "recorded": recorded, "load_1min": load, "wall_s": wall, "simulated_s": run["simulated_time"],
        "real_time_factor": run["simulated_time"] / wall,
        "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
        "peak_rss_mb": peak / 2**20,
        "loop_s": loop, "steps_per_s": steps["steps"] / loop if loop > 0 else 0.0,
        "cycle_mean_ms": loop / steps["steps"] * 1e3 if steps["steps"] else 0.0,
        "step_p50_ms": steps["p50"] * 1e3, "step_p99_ms": steps["p99"] * 1e3, "step_mean_ms": steps["mean"] * 1e3,
        "step_max_ms": steps["max"] * 1e3,
        **{key: run[key] for key in ("deadline_miss_rate", "late_commands", "plant_overruns") if key in run},
    }


def hop_costs(runs: dict[str, dict]) -> dict[str, float]:
    """Per graph configuration with cross-process deliveries: its mean lock-step cycle beyond the
    composed one's with the same recording, per delivery of a step [us] (when composed ran)."""
    costs = {}
    for name, run in runs.items():
        composed = runs.get("composed+recorder" if run["recorded"] else "composed")
        if composed is not None and run.get("hops", {}).get("deliveries"):
            costs[name] = (run["cycle_mean_ms"] - composed["cycle_mean_ms"]) * 1e3 / run["hops"]["deliveries"]
    return costs


def in_own_domain(measure: Callable[..., Any], *args: Any) -> Any:
    """`measure(domain_id, *args)` in this process, in a ROS domain reserved for it, localhost only."""
    reservation = reserve_domain_id()
    try:
        apply_isolation(reservation.domain_id)
        return measure(reservation.domain_id, *args)
    finally:
        reservation.release()


def measure_floor_run(axles: int, control_rate: float, steps: int, record: bool,
                      groups: list[set[str]] | None = None) -> dict:
    """The floor (its own domain, localhost only), with or without the recording subscriber, in
    this process or grouped into processes by `groups` (floor.measure_floor): per-step figures."""
    result = in_own_domain(measure_floor, axles, control_rate, steps, record, groups)
    stats = contract.step_statistics(result.step_seconds.tolist())
    return {"steps": stats["steps"], "wall_s": result.wall, "steps_per_s": stats["steps"] / result.wall,
            "cycle_mean_ms": result.wall / max(1, stats["steps"]) * 1e3,
            "step_p50_ms": stats["p50"] * 1e3, "step_p99_ms": stats["p99"] * 1e3, "step_mean_ms": stats["mean"] * 1e3}


def measure_realtime_floor_run(axles: int, control_rate: float, steps: int, record: bool) -> dict:
    """The real-time floor in this process (its own domain, localhost only) for `steps` periods at
    `control_rate` [Hz]: the real-time mode's figures (late share, plant overruns, answer times [ms])."""
    load = os.getloadavg()[0]
    result = in_own_domain(measure_realtime_floor, axles, control_rate, steps, record)
    answers = contract.step_statistics(result.answer_seconds.tolist())
    return {"load_1min": load, "ticks": result.ticks, "wall_s": result.wall, "late_commands": result.late_commands,
            "deadline_miss_rate": result.deadline_miss_rate, "plant_overruns": result.overruns,
            "answered_steps": answers["steps"], "step_p50_ms": answers["p50"] * 1e3,
            "step_p99_ms": answers["p99"] * 1e3, "step_max_ms": answers["max"] * 1e3}


def table(rows: dict[str, dict], columns: tuple[tuple[str, str, str], ...], markdown: bool = False) -> str:
    """Plain-text (or Markdown) table: one row per entry, columns (key, heading, format)."""
    headings = ["", *(heading for _, heading, _ in columns)]
    cells = [[name, *(cell(row[key], fmt) for key, _, fmt in columns)] for name, row in rows.items()]
    if markdown:
        rule = ["---", *["---:"] * len(columns)]
        return "\n".join("| " + " | ".join(line) + " |" for line in [headings, rule, *cells])
    widths = [max(len(str(r[i])) for r in [headings, *cells]) for i in range(len(headings))]
    lines = ["  ".join(str(c).rjust(w) if i else str(c).ljust(w) for i, (c, w) in enumerate(zip(line, widths)))
             for line in [headings, *cells]]
    return "\n".join([lines[0], "-" * len(lines[0]), *lines[1:]])


def cell(value: Any, fmt: str) -> str:
    """One table cell: `value` formatted, a list's items joined by " / "."""
    if isinstance(value, list):
        return " / ".join(format(item, fmt) for item in value)
    return format(value, fmt)


RUN_COLUMNS = (("wall_s", "wall [s]", ".1f"), ("real_time_factor", "RTF", ".3f"), ("cpu_s", "CPU [s]", ".1f"),
               ("peak_rss_mb", "peak RSS [MB]", ".0f"), ("steps_per_s", "steps/s", ".0f"),
               ("cycle_mean_ms", "cycle [ms]", ".3f"), ("step_p50_ms", "step p50 [ms]", ".3f"),
               ("step_p99_ms", "step p99 [ms]", ".3f"), ("host_pace_ms", "host pace [ms]", ".1f"))
REALTIME_COLUMNS = (("deadline_miss_rate", "commands late", ".2%"), ("plant_overruns", "plant late [periods]", "d"),
                    ("step_p50_ms", "answer p50 [ms]", ".3f"), ("step_p99_ms", "answer p99 [ms]", ".3f"),
                    ("step_max_ms", "answer max [ms]", ".3f"), ("load_1min", "load (1 min)", ".1f"),
                    ("host_pace_ms", "host pace [ms]", ".1f"))
BATCH_COLUMNS = (("real_time_factor", "RTF (aggregate)", ".1f"), ("wall_s", "wall [s]", ".2f"),
                 ("cpu_s", "CPU [s]", ".2f"), ("run_step_us", "per run-step [us]", ".2f"),
                 ("compile_s", "first call [s]", ".1f"))
HOP_COLUMNS = (("deliveries", "deliveries", "d"), ("sends", "sends", "d"), ("lockstep", "on the lock-step's path", "d"),
               ("cost_us", "per delivery beyond composed [us]", ".1f"))
COST_COLUMNS = (("cost_s_per_sim_s", "wall s per sim s", ".3f"), ("step_mean_ms", "step mean [ms]", ".3f"))


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(prog="python -m hhel_bringup.bench", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="paper",
                        help="built-in scenario name or YAML path (default: %(default)s)")
    parser.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    parser.add_argument("--configurations", nargs="*", choices=CONFIGURATIONS, default=list(CONFIGURATIONS),
                        help="configurations of the lock-step runs (default: all; none: only the other parts)")
    parser.add_argument("--realtime-modes", nargs="*", choices=("composed", "processes", "containers"),
                        default=["composed", "processes", "containers"],
                        help="graph modes run in real time, with the recorder (default: all three)")
    parser.add_argument("--realtime-rates", nargs="*", type=float, default=[1000.0, 500.0],
                        help="control rates of the real-time runs [Hz] (default: 1000 500)")
    parser.add_argument("--scaling", action="store_true", help="also cost vs axles and vs control rate")
    parser.add_argument("--scaling-duration", type=float, default=2.0, help="simulated seconds of a scaling run")
    parser.add_argument("--scaling-axles", nargs="+", type=int, default=list(SCALING_AXLES),
                        help="axle counts to scale over")
    parser.add_argument("--scaling-rates", nargs="+", type=float, default=list(SCALING_RATES),
                        help="control rates [Hz]")
    parser.add_argument("--batch-runs", type=int, default=32,
                        help="runs of the batch runner's measurement per stack, 0 for none (default: %(default)s)")
    parser.add_argument("--batch-stacks", nargs="+", default=["smes-ablf", "dac"],
                        help="stacks of the batch runner's measurement (default: smes-ablf dac)")
    parser.add_argument("--foxglove", action="store_true",
                        help="also the live view's cost: composed runs without and with --foxglove and a client")
    parser.add_argument("--json", type=Path, help="write every figure to this JSON file")
    parser.add_argument("--markdown", action="store_true", help="print the tables as Markdown (for the docs)")
    args = parser.parse_args(argv)
    if any(not rate > 0 for rate in args.realtime_rates):
        parser.error(f"--realtime-rates: every rate must be positive [Hz], got {args.realtime_rates}")
    return args


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = parse_arguments(argv)
    base = scenario_path(args.scenario)
    scenario = load_scenario(str(base))
    duration = args.duration or scenario.duration
    machine = {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
               "python": platform.python_version(), "system": platform.platform()}
    results: dict = {"machine": machine, "scenario": scenario.name, "duration_s": duration, "runs": {}}
    print(f"{scenario.name}: {duration:g} s, {scenario.locomotive.axle_count} axles, {scenario.control_rate:g} Hz "
          f"on {machine['cpus']} CPUs ({machine['system']})", flush=True)
    with tempfile.TemporaryDirectory(prefix="hhel-bench-") as folder:
        work = Path(folder)
        path = scenario_variant(base, work, "bench", duration=duration)
        graph_scenario, wiring = configure(str(path), "smes-ablf")
        for name in args.configurations:
            mode, recorded = CONFIGURATIONS[name]
            results["runs"][name] = paced(measure_run, path, mode, recorded, work / name)
            if mode != "reference":
                hops = count_hops(graph_scenario, wiring, GraphOptions(mode=mode, record=recorded))
                results["runs"][name]["hops"] = dataclasses.asdict(hops)
            print(f"  {name}: {results['runs'][name]['wall_s']:.1f} s", flush=True)
        results["hop_cost_us"] = hop_costs(results["runs"])
        recorded = sorted((name for name in results["runs"] if CONFIGURATIONS[name][1]),
                          key=lambda name: name != "composed+recorder")
        if recorded:
            results["analysis"] = {"run": recorded[0], **dataclasses.asdict(time_analysis(work / recorded[0] / "bag"))}
        steps = round(duration * scenario.control_rate)
        layouts = ["composed"] + (["containers"] if any(CONFIGURATIONS[n][0] == "containers"
                                                        for n in args.configurations) else [])
        groups = {(layout, record): grouping(graph_scenario, wiring, layout, record)
                  for layout in layouts for record in (False, True)}
        results["floor"] = {
            floor_name(layout, record): paced(measure_floor_run, scenario.locomotive.axle_count,
                                              scenario.control_rate, steps, record, grouped)
            for (layout, record), grouped in groups.items()
        }
        for name, run in results["runs"].items():
            floor = results["floor"].get(floor_name(run["mode"], run["recorded"]))
            if floor is not None:
                results[f"{name}_over_floor"] = run["cycle_mean_ms"] / floor["cycle_mean_ms"]
        if "reference" in results["runs"]:
            for layout in layouts:
                results[f"{layout}+recorder_bound"] = lower_bound(
                    results["runs"]["reference"], results["floor"][floor_name(layout, True)], scenario.control_rate,
                    shared_by=len(groups[layout, True] or [None]))
        results["realtime"] = {}
        for mode in args.realtime_modes:
            for rate in args.realtime_rates:
                variant = scenario_variant(base, work, "realtime", duration=duration, control_rate=rate)
                results["realtime"][f"{mode} {rate:g} Hz"] = paced(measure_run, variant, mode, True,
                                                                   work / "realtime", True)
                print(f"  {mode} in real time at {rate:g} Hz: done", flush=True)
        results["realtime_floor"] = {
            f"{rate:g} Hz {name}": paced(measure_realtime_floor_run, scenario.locomotive.axle_count, rate,
                                         round(duration * rate), record)
            for rate in args.realtime_rates for name, record in (("without recorder", False), ("with recorder", True))
        }
        if args.batch_runs > 0:
            batch_scenario = load_scenario(str(path))
            results["batch"] = {stack: measure_batch(batch_scenario, args.batch_runs, stack)
                                for stack in args.batch_stacks}
            print("  batch runner: done", flush=True)
        if args.scaling:
            results["scaling"] = scaling(base, work, args.scaling_duration, args.scaling_axles, args.scaling_rates)
        if args.foxglove:
            results["foxglove"] = foxglove_overhead(path, work / "foxglove")
    print(table(results["runs"], RUN_COLUMNS, args.markdown))
    hopping = {name: {**run["hops"], "cost_us": results["hop_cost_us"].get(name, float("nan"))}
               for name, run in results["runs"].items() if "hops" in run}
    if hopping:
        print("cross-process hops per step (deliveries to readers in another process, sends, hops on the "
              "lock-step's path) and the mean cycle beyond composed's per delivery:")
        print(table(hopping, HOP_COLUMNS, args.markdown))
    print("floor (no algorithm; same process layout, hops and messages; the recorder only receives):")
    print(table(results["floor"], RUN_COLUMNS[4:], args.markdown))
    for name, run in results["runs"].items():
        if f"{name}_over_floor" in results:
            print(f"{name}: mean cycle / floor {floor_name(run['mode'], run['recorded'])}'s = "
                  f"{results[f'{name}_over_floor']:.2f}")
    for layout, how in (("composed", "the floor with recorder + the reference's step"),
                        ("containers", "the containers' floor with recorder + half the reference's step")):
        if f"{layout}+recorder_bound" in results:
            bound = results[f"{layout}+recorder_bound"]
            print(f"{layout}+recorder at best ({how}): {bound['cycle_mean_ms']:.3f} ms per step, "
                  f"{bound['real_time_factor']:.3f}x real time")
    if "analysis" in results:
        timing = results["analysis"]
        print(f"analysis of the {timing['run']} run's bag ({timing['messages']} messages): "
              f"read {timing['read']:.2f} s, record {timing['record']:.2f} s, metrics {timing['metrics']:.2f} s "
              f"({timing['cpu']:.2f} s of CPU)")
    if results["realtime"]:
        print("real time (plant on the wall clock, recorder on; a late command is replaced by the last one):")
        print(table(results["realtime"], REALTIME_COLUMNS, args.markdown))
    if results["realtime_floor"]:
        print("real-time floor (no algorithm; the floor's graph with the plant on the wall clock):")
        print(table(results["realtime_floor"], REALTIME_COLUMNS, args.markdown))
    if "batch" in results:
        print(f"batch runner ({args.batch_runs} runs stepped together, one process; first call compiles or loads "
              "the kernels):")
        print(table(results["batch"], BATCH_COLUMNS, args.markdown))
    for kind, rows in results.get("scaling", {}).items():
        print(f"cost vs {kind}:")
        print(table(rows, COST_COLUMNS, args.markdown))
    for name, view in results.get("foxglove", {}).items():
        print(f"live view {name}: median step mean {view['step_mean_ms']:.3f} ms ({view['overhead']:+.1%}), "
              f"CPU {view['cpu_s']:.1f} s ({view['cpu_overhead']:+.1%})")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def floor_name(layout: str, record: bool) -> str:
    """The floor's row of a process layout (composed, containers) with or without the recorder."""
    recorder = "with recorder" if record else "without recorder"
    return recorder if layout == "composed" else f"{layout} {recorder}"


def grouping(scenario: Scenario, wiring: Wiring, layout: str, record: bool) -> list[set[str]] | None:
    """The node FQNs of each process of `layout` (the plant's first), as the graph groups them
    (hhel_bringup.hops.process_of); None for one process."""
    if layout == "composed":
        return None
    where = process_of(scenario, wiring, GraphOptions(mode=layout, record=record))
    return [{node for node, index in where.items() if index == process} for process in sorted(set(where.values()))]


def lower_bound(reference: dict, floor: dict, control_rate: float, shared_by: int = 1) -> dict:
    """The fastest a lock-step cycle with the recorder can be: the floor's with the recorder (the
    graph's messages, nothing computed) plus the reference's step (the same computation, no ROS)
    shared by `shared_by` processes (1: one after the other on the one executor thread); the
    cycle [ms] and the real-time factor it allows."""
    cycle_mean_ms = floor["cycle_mean_ms"] + reference["cycle_mean_ms"] / shared_by
    return {"cycle_mean_ms": cycle_mean_ms, "real_time_factor": 1e3 / (control_rate * cycle_mean_ms)}


def scaling(base: Path, work: Path, duration: float, axle_counts: list[int], rates: list[float]) -> dict[str, dict]:
    """Wall seconds of the lock-step per simulated second, composed and reference, against the
    number of axles and the control rate."""
    rows: dict[str, dict] = {"axles": {}, "rate": {}}
    variants = [("axles", f"{n} axles", {"axle_count": n}) for n in axle_counts]
    variants += [("rate", f"{r:g} Hz", {"control_rate": r}) for r in rates]
    for kind, label, change in variants:
        path = scenario_variant(base, work, "scaling", duration=duration, **change)
        for mode in ("composed", "reference"):
            run = measure_run(path, mode, False, work / "scaling")
            rows[kind][f"{label}, {mode}"] = {"cost_s_per_sim_s": run["loop_s"] / run["simulated_s"],
                                              "step_mean_ms": run["step_mean_ms"], "wall_s": run["wall_s"]}
            print(f"  scaling {label}, {mode}: {run['wall_s']:.1f} s", flush=True)
    return rows


if __name__ == "__main__":
    sys.exit(main())
