"""Start the ROS 2 graph of a run, run the scenario to its end, stop every node, collect the record.

Modes:
- composed: every node in this process on one EventsExecutor (as a component container would),
  the recorder too (in a process of its own, the sends of every message to it cost the lock-step
  about what its work here does);
- processes: one OS process per node (`python -m hhel_plant ...`, as `ros2 launch` would);
- containers: the nodes grouped into a few OS processes, component containers
  (`python -m hhel_bringup.container`), each running its nodes on one executor: by default two,
  the plant, the recorder and the first half of the axles in one, the other half in the other
  (`containers`: the axles split over N; `container_nodes`: the groups by FQN pattern; `alone`:
  nodes each in a process of its own beside the containers).
`alone` also puts nodes of the composed mode in processes of their own: the recorder so, as
`ros2 bag record` runs, halved the late commands in real time on a slow host but raised them
on a quiet one (docs/performance.md, real time), so it is not the default.
The recorder (hhel_bringup.recorder) is one of the nodes unless recording is turned off; a
monitor node in this process follows /hhel/status and /clock. Logs of the node processes go
to out_dir/logs. Every run reserves its own ROS_DOMAIN_ID (hhel_bringup.isolation) with
localhost-only discovery, or, with `peers`, discovery of those hosts only.

Supervision (processes and containers modes): a node process that dies is reported on
/hhel/faults, a container's as the death of each of its nodes; the plant puts their axles into
fail-safe (or stops the run, by its fault policy). With `respawn` the process is started again
(at most MAX_RESPAWNS times) and its axles are handed back once they command again. A dead
plant, train or recorder (or a container holding one) ends the run.

Consist (scenario section `consist`): the train node /train, one plant per locomotive
(/locoN/plant) and each locomotive's axle nodes (/locoN/axleM/...); `nodes` can put each
locomotive on its own host ("/train" "/recorder" "/loco1/*" here, "/loco2/*" there).

Part of a graph: `nodes` (FQN patterns, e.g. "/plant" "/recorder" or "/axle*") starts only
those nodes here; the others are another orchestrator's (another host's, with the same
domain id and `peers`) or a user's own node of the same name. Every orchestrator of the run
follows the plant's (a consist's train's) /hhel/status and ends with it.

Live view (`foxglove`, a port): hhel_bringup.foxglove in its own process on 127.0.0.1, beside
the graph and no part of it (measured: in this process its callbacks would take the lock-step's
thread; in its own it costs the lock-step only the delivery to one more reader), stopped at the end.

The end, whatever ended the run (last step, error, SIGINT / SIGTERM, a dead node): every node
but the recorder stops and publishes what it published on /hhel/published; the recorder
writes until every reported message is in the bag (or its drain timeout), then closes the bag.
A recorder that cannot write the bag (write-failed on /hhel/faults) has the plant end the run
(cause write, EXIT_WRITE); GraphResult.write_failure says why.
"""

from __future__ import annotations

import ctypes
import fnmatch
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from hhel_bringup.isolation import (
    apply_isolation,
    isolated_environment,
    reserve_domain_id,
)
from hhel_bringup.monitor import MonitorNode
from hhel_bringup.recorder import RecorderNode
from hhel_core.signals import SANDER
from hhel_msgs_py import contract
from hhel_msgs_py.algorithm import AlgorithmNode
from hhel_msgs_py.node import REPORT_ACK_TIMEOUT, kinds_text
from hhel_msgs_py.sander import SanderNode
from hhel_plant.node import PlantNode
from hhel_plant.train_node import TrainNode
from hhel_spec.axle import AxleStack
from hhel_spec.params import load_parameters_file
from hhel_spec.registry import Wiring
from hhel_spec.runner import scenario_wiring
from hhel_spec.sander import LocomotiveSander
from hhel_spec.scenario import Scenario, load_scenario

NODES = {
    "plant": ("hhel_plant", PlantNode),
    "train": ("hhel_plant.train_node", TrainNode),
    "recorder": ("hhel_bringup.recorder", RecorderNode),
    "sander": ("hhel_msgs_py.sander", SanderNode),
}
"""Node name -> (module run with `python -m`, node class); every other node is an algorithm's,
named after its role (ALGORITHM_MODULE ROLE)."""
ALGORITHM_MODULE = "hhel_msgs_py.algorithm"
EXECUTABLES = {"hhel_plant": "plant", "hhel_plant.train_node": "train", "hhel_bringup.recorder": "recorder",
               "hhel_msgs_py.sander": "sander", ALGORITHM_MODULE: "algorithm"}
"""Module run with `python -m` -> the same entry point as a ROS 2 executable of the module's
package, `ros2 run PACKAGE EXECUTABLE` (ros/PACKAGE/setup.cfg)."""
ParameterValue = bool | int | float | str | tuple[int, ...]
"""A node parameter's value as the orchestrator sets it (a tuple: an integer array)."""

EXIT_FAILED = 1
"""The run stopped on an error (a dead plant or recorder, a node dead before step 0, a fault with
policy stop) or lost a message."""
EXIT_BAD_INPUT = 2
"""Bad arguments, scenario, parameters file or output folder: nothing ran."""
EXIT_DEGRADED = 4
"""The run ended, but not cleanly: an axle in fail-safe, or commands refused or replaced
(--expect-faults accepts such a run)."""
EXIT_HUNG = 5
"""A step nobody answered within --hang-timeout, the nodes still alive (stopped, deadlocked)."""
EXIT_WRITE = 6
"""The output could not be written: the recorder's bag (no space, a read-only file system, an I/O
error, the folder removed), run.json or the analysis."""
EXIT_INTERRUPTED = {signal.SIGINT: 130, signal.SIGTERM: 143}
LOG_TAIL = 8
"""Lines of a dead node's log shown when it died before step 0."""
MAX_RESPAWNS = 3
"""Restarts of one node process at most (a node that keeps dying stays dead)."""
CLEAN_EXIT_GRACE = 2 * REPORT_ACK_TIMEOUT
"""[s] A node process that exits with code 0 has seen the run end on /hhel/status; the
orchestrator's monitor, which nothing waits for, may learn of it later (a short run can end
before the monitor has even discovered the plant). Clean exits are judged only once none has
come for this time, twice the longest a process waits for its last messages to be acknowledged
(the recorder's process ends last and closes the bag, which then explains them)."""


@dataclass(frozen=True)
class GraphOptions:
    """How a graph run is made, beyond scenario and stack."""

    mode: str = "composed"
    record: bool = True
    realtime: bool = False
    respawn: bool = False
    """Restart a dead node process (processes and containers modes)."""
    containers: int = 2
    """Containers mode: the number of containers the axles are split over (the plant, train,
    sanders and recorder in the first)."""
    container_nodes: tuple[tuple[str, ...], ...] = ()
    """Containers mode: each container's nodes as FQN patterns (replacing `containers`); every
    node of the graph in exactly one."""
    alone: tuple[str, ...] = ()
    """Composed and containers modes: FQN patterns of nodes each run in an OS process of its own,
    as in processes mode (to debug, profile or kill one node); the others composed or grouped as
    above."""
    fault_policy: str = "fail-safe"
    """Plant parameter fault_policy: fail-safe or stop."""
    command_timeout: float = 2.0
    """Plant parameter command_timeout [s of wall-clock time]: real time only."""
    hang_timeout: float = 10.0
    """Plant and train parameter hang_timeout [s of wall-clock time]: lock-step (0: no limit)."""
    startup_timeout: float = 60.0
    """Plant and train parameter startup_timeout [s of wall-clock time without progress] (0: no limit)."""
    nodes: tuple[str, ...] = ()
    """FQN patterns of the nodes started here (empty: all)."""
    peers: tuple[str, ...] = ()
    """Hosts to discover besides this one (ROS_STATIC_PEERS); empty: this machine only."""
    params_file: Path | None = None
    """ROS 2 parameters file given to every node (checked by hhel_spec.params beforehand)."""
    foxglove: int | None = None
    """Port of the live view (hhel_bringup.foxglove, its own process, 127.0.0.1); None: no live view."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: its name, namespace and parameters, in the order given to it."""

    name: str
    namespace: str
    parameters: tuple[tuple[str, ParameterValue], ...]
    params_file: Path | None = None
    """ROS 2 parameters file given before the parameters (which override it)."""

    @property
    def fqn(self) -> str:
        """Fully qualified node name."""
        return f"{self.namespace.rstrip('/')}/{self.name}"

    @property
    def module(self) -> str:
        """The module its process runs with `python -m`."""
        return NODES[self.name][0] if self.name in NODES else ALGORITHM_MODULE

    @property
    def arguments(self) -> tuple[str, ...]:
        """Its program's arguments before --ros-args: an algorithm node's role."""
        return () if self.name in NODES else (self.name,)

    @property
    def package(self) -> str:
        """The ROS 2 package of its executable."""
        return self.module.split(".")[0]

    @property
    def executable(self) -> str:
        """Its ROS 2 executable (`ros2 run PACKAGE EXECUTABLE ARGUMENTS`)."""
        return EXECUTABLES[self.module]

    @property
    def ros_args(self) -> tuple[str, ...]:
        """Its --ros-args: the namespace, the parameters file, each parameter as `-p name:=value`."""
        remap = ("-r", f"__ns:={self.namespace}") if self.namespace != "/" else ()
        file = ("--params-file", str(self.params_file)) if self.params_file else ()
        return remap + file + tuple(arg for name, value in self.parameters
                                    for arg in ("-p", f"{name}:={parameter_text(value)}"))

    def command(self) -> list[str]:
        """The shell command that runs this node in its own process."""
        return [sys.executable, "-m", self.module, *self.arguments, "--ros-args", *self.ros_args]

    def node_class(self) -> type:
        """The node class, to run this node in the orchestrator's (or a container's) process."""
        return node_class(self.name)


def node_class(name: str) -> type:
    """The class of the node named `name` (plant, recorder, ... or an algorithm's role)."""
    return NODES[name][1] if name in NODES else AlgorithmNode.for_role(name)


CONTAINER_MODULE = "hhel_bringup.container"
"""The module a container process runs with `python -m`."""


@dataclass(frozen=True)
class Container:
    """A component container: one OS process running the nodes `specs` on one executor."""

    name: str
    """Its name, for its log (container1.log) and the messages about it."""
    specs: tuple[NodeSpec, ...]

    def command(self) -> list[str]:
        """The shell command of its process: each node as NAME --ros-args ..., separated by --."""
        nodes = [[spec.name, "--ros-args", *spec.ros_args] for spec in self.specs]
        return [sys.executable, "-m", CONTAINER_MODULE, *[arg for node in nodes for arg in (*node, "--")][:-1]]


Process = NodeSpec | Container
"""What one supervised OS process runs: a node alone (processes mode) or a container."""


def process_specs(process: Process) -> tuple[NodeSpec, ...]:
    """The nodes a process runs."""
    return process.specs if isinstance(process, Container) else (process,)


def process_label(process: Process) -> str:
    """How a process is named in messages and its log file: a node's FQN, a container's name."""
    return process.name if isinstance(process, Container) else process.fqn


SHARED_NODES = ("train", "plant", "sander", "recorder")
"""Nodes of no axle: in a default grouping, all in the first container."""


def containers(specs: list[NodeSpec], count: int) -> list[Container]:
    """The default grouping: the axles (of every locomotive, in order) split into `count`
    contiguous shares as even as possible, the first share's container also holding the nodes of
    no axle (plant, train, sanders, recorder); empty containers are left out."""
    if count < 1:
        raise ValueError(f"--containers must be at least 1, got {count}")
    axles = list(dict.fromkeys(spec.namespace for spec in specs if spec.name not in SHARED_NODES))
    shares = [axles[len(axles) * i // count:len(axles) * (i + 1) // count] for i in range(count)]
    groups = [[spec for spec in specs if spec.name not in SHARED_NODES and spec.namespace in share]
              for share in shares]
    groups[0] = [spec for spec in specs if spec.name in SHARED_NODES] + groups[0]
    return [Container(f"container{i + 1}", tuple(g)) for i, g in enumerate(filter(None, groups))]


def grouped(specs: list[NodeSpec], groups: tuple[tuple[str, ...], ...]) -> list[Container]:
    """Containers by FQN patterns, one group of patterns each; ValueError if a pattern matches no
    node or a node is in no group or in two."""
    members = [selected(specs, patterns, "--container") for patterns in groups]
    for spec in specs:
        holding = [i + 1 for i, member in enumerate(members) if spec in member]
        if len(holding) != 1:
            where = f"in containers {holding}" if holding else "in no container"
            raise ValueError(f"--container: node {spec.fqn} is {where}; each node must be in exactly one")
    return [Container(f"container{i + 1}", tuple(member)) for i, member in enumerate(members)]


def parameter_text(value: ParameterValue) -> str:
    """A parameter value as `-p name:=value` writes it (read back as YAML: true, 10.0, [1,2])."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return "[" + ",".join(str(item) for item in value) + "]"
    return str(value)


@dataclass
class GraphResult:
    """What a graph run left: its bag (None if not recorded), why it ended, the exit code."""

    bag: Path | None
    error: str | None
    exit_code: int
    domain_id: int
    timing: dict
    """The plant's /hhel/timing ({} if it sent none); a consist's: the train's, with `plants`:
    {locomotive: that plant's /locoN/hhel/timing}."""
    status: dict
    """The plant's (a consist's train's) last /hhel/status (state, step, message, faults)."""
    recorder_died: bool
    """The recorder process died: its bag is unfinished (hhel_analysis recover)."""
    write_failure: str = ""
    """Why the recorder could not write (or close) the bag, e.g. "No space left on device (OUT/bag/bag.mcap)";
    "" if it could."""


def configure(scenario: str, stack: str, observer: str | None = None,
              params_file: Path | None = None) -> tuple[Scenario, Wiring]:
    """The scenario of a run (a built-in name or a YAML path; the parameters file's values applied)
    and the wiring of `stack` (its observer replaced by `observer`), checked before any node
    starts: every core builds from the scenario's gains and its step fits its signals. Raises
    ValueError (ScenarioError, RegistryError) with a one-line message naming the file and field."""
    loaded = load_scenario(scenario)
    if params_file is not None:
        loaded = load_parameters_file(params_file, loaded)
    wiring = scenario_wiring(loaded, stack, observer)
    AxleStack(loaded, wiring)
    if wiring.sander is not None:
        LocomotiveSander(loaded, wiring.sander)
    return loaded, wiring


def graph_specs(scenario: Scenario, wiring: Wiring, axles: tuple[int, ...], options: GraphOptions,
                bag: Path | None, monitored: bool = False) -> list[NodeSpec]:
    """The plant (a consist's train and plants), every axle's nodes of the stack's `wiring`, the
    sander of each locomotive (with sanders) and (with a `bag` path) the recorder, with their
    parameters; `axles` are each locomotive's; `monitored`: the orchestrator's monitor follows
    the run (the owner of /hhel/status does not exit before the monitor has matched it)."""
    kinds = wiring.kinds()
    common = (("scenario", scenario.source), ("stack", wiring.stack), ("kinds", kinds_text(kinds)),
              ("record", bag is not None))
    axle_list = (("axles", tuple(axles)),)
    stepping = axle_list + (("hang_timeout", float(options.hang_timeout)),
                            ("startup_timeout", float(options.startup_timeout)))
    stepping += (("monitored", True),) if monitored else ()
    numbers = contract.locomotives(scenario.locomotive_count)

    def spec(name: str, namespace: str, parameters: tuple[tuple[str, ParameterValue], ...]) -> NodeSpec:
        """A node with the common parameters, then its own."""
        return NodeSpec(name, namespace, common + parameters, options.params_file)

    specs = [spec("train", "/", stepping)] if scenario.consist is not None else []
    for number in numbers:
        specs.append(spec("plant", contract.locomotive_namespace(number) or "/", stepping + (
            ("realtime", options.realtime), ("fault_policy", options.fault_policy),
            ("command_timeout", float(options.command_timeout)))))
    if bag is not None:
        specs.append(spec("recorder", "/", axle_list + (("bag", str(bag)), ("mode", options.mode))))
    for number in numbers:
        for axle in axles:
            for role, kind in kinds.items():
                specs.append(spec(role, contract.axle_namespace(axle, number),
                                  (("kind", kind), ("realtime", options.realtime))))
    if wiring.sander is not None:
        sander = (("kind", wiring.sander.node.algorithm.kind), ("realtime", options.realtime))
        specs += [spec(SANDER, contract.sander_namespace(number), sander) for number in numbers]
    return specs


class Interrupt:
    """SIGINT / SIGTERM turn into a flag the run loop checks (and an exit code)."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self.previous = {s: signal.signal(s, self.handle) for s in EXIT_INTERRUPTED}

    def handle(self, signum, frame) -> None:
        """Remember the first signal."""
        self.signal = self.signal or signum

    def restore(self) -> None:
        """Put the previous handlers back."""
        for s, handler in self.previous.items():
            signal.signal(s, handler)


def _die_with_parent() -> None:
    """In a child: get SIGTERM when the orchestrator dies, so no node outlives it."""
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def selected(specs: list[NodeSpec], patterns: tuple[str, ...], option: str = "--nodes") -> list[NodeSpec]:
    """The specs whose FQN matches one of `patterns` (all if none); ValueError, naming the command
    line's `option`, if a pattern matches nothing."""
    if not patterns:
        return specs
    for pattern in patterns:
        if not any(fnmatch.fnmatchcase(spec.fqn, pattern) for spec in specs):
            raise ValueError(f"{option} {pattern}: no node of the graph matches ({', '.join(s.fqn for s in specs)})")
    return [spec for spec in specs if any(fnmatch.fnmatchcase(spec.fqn, p) for p in patterns)]


def run_graph(
    scenario: Scenario,
    wiring: Wiring,
    out_dir: Path,
    options: GraphOptions = GraphOptions(),
    progress: Callable[[int, int, float], None] | None = None,
    wall_limit: float = 3600.0,
) -> GraphResult:
    """Run the scenario with the stack's `wiring` through the ROS graph as `options` say (composed |
    processes | containers, lock-step or real time, all nodes or some); the bag is out_dir/bag, the
    node processes' (containers') logs out_dir/logs."""
    axles = tuple(range(1, scenario.locomotive.axle_count + 1))
    specs = graph_specs(scenario, wiring, axles, options, out_dir / "bag" if options.record else None, monitored=True)
    specs = selected(specs, options.nodes)
    bag = out_dir / "bag" if any(spec.name == "recorder" for spec in specs) else None
    separate = processes(specs, options)
    reservation = reserve_domain_id()
    interrupt = Interrupt()
    supervisor = bridge = None
    context = rclpy.Context()
    nodes = []
    try:
        apply_isolation(reservation.domain_id, options.peers)
        reach = f"peers {', '.join(options.peers)}" if options.peers else "localhost only"
        grouping = (f" ({len(separate)} containers)" if options.mode == "containers"
                    else f" ({', '.join(s.fqn for s in separate)} in a process of its own)" if separate else "")
        print(f"graph: {len(specs)} nodes in {options.mode} mode{grouping} on ROS_DOMAIN_ID={reservation.domain_id} "
              f"({reach})", flush=True)
        rclpy.init(context=context, domain_id=reservation.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        executor = EventsExecutor(context=context)
        if options.realtime and scenario.consist is not None:
            raise ValueError("--realtime: a consist steps in lock-step with its train node only")
        monitor = MonitorNode(["--ros-args", "-p", f"scenario:={scenario.source}"], context)
        executor.add_node(monitor)
        composed = [spec for spec in specs if spec not in separate] if options.mode == "composed" else []
        nodes = [spec.node_class()(["--ros-args", *spec.ros_args], context) for spec in composed]
        plant_thread = None
        for node in nodes:
            if options.realtime and isinstance(node, PlantNode):
                plant_thread = PlantThread(node, context)  # the plant's clock must not queue behind the axles
            else:
                executor.add_node(node)
        environment = isolated_environment(reservation.domain_id, peers=options.peers)
        if options.foxglove is not None:
            bridge = start_bridge(options.foxglove, out_dir / "logs", environment)
        supervisor = Supervisor(separate, out_dir / "logs", environment, monitor, options.respawn, bag)
        error, exit_code = watch(executor, monitor, scenario, supervisor, interrupt, progress, wall_limit)
        if plant_thread is not None:
            plant_thread.stop()
        stop_composed(executor, nodes)
        stop_processes(executor, supervisor)
        timing = monitor.run_timing()
        write_failure = next((n.write_failure for n in nodes if isinstance(n, RecorderNode) and n.write_failure),
                             monitor.write_failure)  # a composed recorder's last word may not have reached the monitor
    finally:
        if bridge is not None:
            stop_children([bridge])
        if supervisor is not None:
            stop_children(supervisor.children)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        interrupt.restore()
        reservation.release()
    if not write_failure and not supervisor.recorder_died and unclosed(bag):  # every process has ended
        write_failure = f"the recorder did not close the bag (no metadata.yaml in {bag})"
    return GraphResult(bag, error, exit_code, reservation.domain_id, timing, monitor.status,
                       supervisor.recorder_died, write_failure)


def processes(specs: list[NodeSpec], options: GraphOptions) -> list[Process]:
    """The OS processes of a graph run outside the orchestrator: one per node (processes mode),
    or the containers (by `container_nodes`, else the default grouping into `containers`; none in
    composed mode, whose nodes run in the orchestrator's), then a process of its own for each
    node of `alone`."""
    if options.mode == "processes":
        return list(specs)
    alone = selected(specs, options.alone, "--alone") if options.alone else []
    if options.mode == "composed":
        return alone
    rest = [spec for spec in specs if spec not in alone]
    grouping = (grouped(rest, options.container_nodes) if options.container_nodes
                else containers(rest, options.containers))
    return [*grouping, *alone]


def unclosed(bag: Path | None) -> bool:
    """The recorder made the bag folder `bag` but left it without metadata.yaml (its close failed,
    and a recorder process's write-failed on /hhel/faults can be lost as it exits)."""
    return bag is not None and bag.is_dir() and not (bag / "metadata.yaml").exists()


def start_bridge(port: int, log_dir: Path, environment: dict[str, str]) -> subprocess.Popen:
    """The live view's process (python -m hhel_bringup.foxglove on 127.0.0.1:port), its output in log_dir."""
    log_dir.mkdir(parents=True, exist_ok=True)
    with open(log_dir / "foxglove_bridge.log", "a") as log:
        return subprocess.Popen([sys.executable, "-m", "hhel_bringup.foxglove", "--port", str(port)], env=environment,
                                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                preexec_fn=_die_with_parent)


class Supervisor:
    """The node processes of this orchestrator (each a node or a container of nodes): started,
    watched, reported on /hhel/faults when they die (a container as each of its nodes), restarted
    if asked."""

    def __init__(self, specs: list[Process], log_dir: Path, environment: dict[str, str], monitor: MonitorNode,
                 respawn: bool, bag: Path | None = None) -> None:
        self.specs, self.log_dir, self.environment = specs, log_dir, environment
        self.monitor, self.respawn, self.bag = monitor, respawn, bag
        self.respawns: dict[str, int] = {}
        self.recorder_died = False
        if specs:
            log_dir.mkdir(parents=True, exist_ok=True)
        self.children = [self.start(spec) for spec in specs]
        self.handled: set[int] = set()
        self.clean_exits: dict[int, float] = {}  # pid -> when its exit with code 0 was seen

    def start(self, spec: Process) -> subprocess.Popen:
        """Start one node process (its output appended to its log)."""
        with open(self.log_path(spec), "a") as log:  # the child keeps it
            return subprocess.Popen(spec.command(), env=self.environment, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)

    def log_path(self, spec: Process) -> Path:
        """The log file of a node process (a node's FQN, a container's name)."""
        return self.log_dir / f"{process_label(spec).strip('/').replace('/', '_')}.log"

    def log_tail(self, spec: Process, lines: int = LOG_TAIL) -> str:
        """The last `lines` lines of a node process's log."""
        try:
            return "\n".join(self.log_path(spec).read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""

    def stopped(self) -> list[str]:
        """The node processes that are stopped (SIGSTOP, a debugger) rather than running."""
        names = []
        for spec, child in zip(self.specs, self.children):
            try:
                state = Path(f"/proc/{child.pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except (OSError, IndexError):
                continue
            if state in ("T", "t"):
                names.append(process_label(spec))
        return names

    def check(self, started: bool = True) -> str | None:
        """Handle every node process that died: the error that ends the run (the plant or the
        recorder died, or any node before step 0 unless respawned), or None (axle nodes are
        reported, and respawned if asked). A clean exit (code 0) counts only once the latest clean
        exit is CLEAN_EXIT_GRACE old (the processes of a graph end together, the recorder's last),
        and is no death if the bag, closed, records the run's end."""
        for index, (spec, child) in enumerate(zip(self.specs, self.children)):
            code = child.poll()
            if code is None or child.pid in self.handled:
                continue
            if code == 0:
                self.clean_exits.setdefault(child.pid, time.monotonic())
                if time.monotonic() - max(self.clean_exits.values()) < CLEAN_EXIT_GRACE:
                    continue  # most likely the run ended and the monitor has not heard yet
            self.handled.add(child.pid)
            nodes = process_specs(spec)
            if code == 0 and self.heard_from_bag():
                return None  # the run's end, known now
            label = process_label(spec)
            held = f" (holding {', '.join(node.fqn for node in nodes)})" if isinstance(spec, Container) else ""
            died = f"{label}{held} exited with code {code}" + (f" ({signal.Signals(-code).name})" if code < 0 else "")
            if any(node.name == "recorder" for node in nodes):
                self.recorder_died = True
                return f"{died}: the bag is unfinished"
            if any(node.name in ("plant", "train") for node in nodes):
                return died
            for node in nodes:
                self.monitor.report_fault(node.fqn, "exited", code)  # the recorder then waits for no report of it
            if not started and not self.respawn:  # no run to go on with: say why at once
                tail = self.log_tail(spec)
                return f"{died} before step 0; " + (f"the end of its log ({self.log_path(spec)}):\n{tail}" if tail
                                                    else f"its log ({self.log_path(spec)}) is empty")
            if self.respawn and self.respawns.get(label, 0) < MAX_RESPAWNS:
                self.respawns[label] = self.respawns.get(label, 0) + 1
                self.children[index] = self.start(spec)
                for node in nodes:
                    self.monitor.report_fault(node.fqn, "respawned")
        return None

    def heard_from_bag(self) -> bool:
        """A clean exit the monitor could not explain (a short run can end before the monitor
        discovered the plant): the bag, if the recorder closed it, tells the monitor how the run
        ended. True if it records the end."""
        return self.bag is not None and (self.bag / "metadata.yaml").exists() and self.monitor.hear_from_bag(self.bag)


SWITCH_INTERVAL = 1e-4
"""[s] How long a thread may hold the GIL before another is let in (Python's default is 5 ms,
longer than a control period): in real-time mode the plant's thread must get in on time."""


class PlantThread:
    """Real-time mode in one process: the plant on its own executor and thread, so that its
    wall-clock ticks are not queued behind the axles' callbacks (as on a HIL rig, where the
    plant simulator and the controllers are separate machines)."""

    def __init__(self, plant: PlantNode, context: rclpy.Context) -> None:
        sys.setswitchinterval(SWITCH_INTERVAL)
        self.executor = EventsExecutor(context=context)
        self.executor.add_node(plant)
        self.running = True
        self.thread = threading.Thread(target=self.spin, name="plant", daemon=True)
        self.thread.start()

    def spin(self) -> None:
        """Spin the plant until stopped."""
        while self.running:
            self.executor.spin_once(timeout_sec=0.1)

    def stop(self) -> None:
        """Stop spinning and wait for the thread."""
        self.running = False
        self.thread.join()


def watch(executor, monitor: MonitorNode, scenario: Scenario, supervisor: Supervisor, interrupt: Interrupt,
          progress: Callable[[int, int, float], None] | None, wall_limit: float) -> tuple[str | None, int]:
    """Spin until the run ends: (error or None, exit code)."""
    started = time.monotonic()
    outcome = Future()

    def check() -> None:
        """Steady-clock watch over the run: progress, end, failure, dead nodes, signals."""
        if outcome.done():  # an expiry queued before the timer was cancelled
            return
        state = monitor.state
        if progress is not None:
            progress(monitor.step, scenario.step_count, time.monotonic() - started)
        ended = state in ("finished", "error")  # the nodes end with the run
        dead = supervisor.check(started=state != "waiting") if not ended else None
        if interrupt.signal is not None:
            name = signal.Signals(interrupt.signal).name
            outcome.set_result((f"interrupted by {name}", EXIT_INTERRUPTED[interrupt.signal]))
        elif state == "error" and monitor.status.get("cause") == "hang":
            stopped = supervisor.stopped()
            where = f"; stopped process: {', '.join(stopped)}" if stopped else ""
            outcome.set_result((monitor.status.get("message") + where, EXIT_HUNG))
        elif state == "error" and monitor.status.get("cause") == "write":
            outcome.set_result((monitor.status.get("message"), EXIT_WRITE))
        elif state == "error":
            outcome.set_result((monitor.status.get("message"), EXIT_FAILED))
        elif state == "finished":
            outcome.set_result((None, 0))
        elif dead:
            outcome.set_result((dead, EXIT_FAILED))
        elif time.monotonic() - started > wall_limit:
            outcome.set_result((f"no end after {wall_limit} s of wall-clock time", EXIT_FAILED))
        if outcome.done():
            timer.cancel()

    timer = monitor.create_timer(0.2, check, clock=monitor.steady)
    while not outcome.done():  # rclpy 7.1's EventsExecutor never returns without a timeout
        executor.spin_until_future_complete(outcome, timeout_sec=0.5)
    return outcome.result()


def stop_composed(executor, nodes: list) -> None:
    """Every node of this process stops (`on_shutdown`, as in a process of its own) and reports
    what it published; a recorder among them waits for the reports of every node of the graph
    (drain_timeout at most) and closes its bag (the node processes do so when they get SIGINT).
    The nodes first let every subscriber acknowledge what they published, all within one
    REPORT_ACK_TIMEOUT, a recorder here or not: the process's exit would take the messages still
    being repaired with it, among them the plant's last /hhel/status and /hhel/timing, which the
    orchestrator's monitor (another process in containers mode) reads."""
    recorders = [node for node in nodes if isinstance(node, RecorderNode)]
    others = [node for node in nodes if not isinstance(node, RecorderNode)]
    for node in others:
        node.on_shutdown(executor)
    deadline = time.monotonic() + REPORT_ACK_TIMEOUT
    for node in others:
        if node.run_status["state"] != "waiting":
            node.flush(max(0.0, deadline - time.monotonic()))
    for node in others:
        node.report(log=False, wait=False)
    for node in others:
        node.report_acknowledged()
    for recorder in recorders:
        recorder.drain(executor, recorder.reporters(), recorder.drain_timeout)  # nodes of other hosts too
        recorder.close_bag()


def stop_processes(executor, supervisor: Supervisor, grace: float = 10.0) -> None:
    """SIGINT every node process but the recorder's (or its container's), wait for them, then the
    recorder's (which drains and closes its bag), spinning meanwhile."""
    recording = [any(node.name == "recorder" for node in process_specs(spec)) for spec in supervisor.specs]
    pairs = list(zip(recording, supervisor.children))
    for stage in ([c for r, c in pairs if not r], [c for r, c in pairs if r]):
        for child in stage:
            if child.poll() is None:
                child.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        while any(c.poll() is None for c in stage) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)


def stop_children(children: list[subprocess.Popen], grace: float = 5.0) -> None:
    """SIGINT every child, wait up to `grace` seconds, SIGKILL what is left."""
    for child in children:
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    for child in children:
        try:
            child.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
