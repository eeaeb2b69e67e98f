"""Topics of the hhel graph: name, standard message type, field meanings, units, QoS, who talks.

This module is pure Python (no rclpy import): the analysis side reads it without ROS.
Every per-step message carries the sim-time stamp t_k = k T_s of its control step in its
header (stamp_of_step / step_of_stamp), so the lock-step and the bags are exact.

| topic | type | fields [unit] | publisher |
|---|---|---|---|
| /clock | rosgraph_msgs/msg/Clock | clock = t_k | plant |
| /locomotive/velocity | geometry_msgs/msg/TwistStamped | twist.linear.x = v_t, radar [m/s] | plant |
| /locomotive/acceleration | geometry_msgs/msg/AccelStamped | accel.linear.x = dv_t/dt [m/s^2] | plant |
| /locomotive/demand | geometry_msgs/msg/Vector3Stamped | vector.x = d, the driver's demand over [t_k, t_{k+1}]: +1 full traction, -1 full electric brake [-] | plant |
| /locomotive/odometry | nav_msgs/msg/Odometry | true pose.pose.position.x = distance [m], twist.twist.linear.x = v_t [m/s] | plant |
| /locomotive/truth | diagnostic_msgs/msg/DiagnosticArray | one status per axle, in axle order, named axleN/truth (hardware_id axleN_motor, message the surface), values: mu [-], creep_speed [m/s], load_torque [N m], omega_m [rad/s], mu_max [-], v_opt [m/s], surface | plant |
| /axleN/motor_state | sensor_msgs/msg/JointState | name [axleN_motor], velocity = omega_m [rad/s], effort = T_m applied over [t_{k-1}, t_k] [N m] | plant |
| /axleN/mu_hat | geometry_msgs/msg/Vector3Stamped | vector.x = mu_hat [-], vector.y = T_L hat [N m] | observer |
| /axleN/creep_ref | geometry_msgs/msg/Vector3Stamped | vector.x = v_s* [m/s], vector.y = dv_s*/dt [m/s^2] | seeker |
| /axleN/torque_cmd | sensor_msgs/msg/JointState | name [axleN_motor], effort = T_m* [N m] | controller |
| /locomotive/sand_cmd | sensor_msgs/msg/JointState | name [bogie1_sander, ...], position = u_b, the valve of bogie b's sander over [t_k, t_{k+1}]: 1 sand, 0 not [-] | sander (scenarios with sanders) |
| /axleN/<signal> | geometry_msgs/msg/Vector3Stamped | vector.x, .y, .z = a plug-in signal's quantities | its algorithm |
| /diagnostics | diagnostic_msgs/msg/DiagnosticArray | per axle OK / WARN / ERROR, named '/plant: axleN drive' (drive_status_name) | plant |
| /hhel/scenario | std_msgs/msg/String | the run's scenario YAML (transient local) | plant |
| /hhel/status | std_msgs/msg/String | YAML {state: waiting / running / finished / error, step, message, faults (only if any): [{axle, step, reason, resumed_step}; a lost sander's {sander, step, reason, resumed_step}], cause (of an error: CAUSES)} (transient local) | plant |
| /hhel/faults | std_msgs/msg/String | YAML {node, event: exited / respawned / write-failed, code, reason}: a supervised node process died or was restarted; the recorder cannot write the bag (code: errno) (transient local) | orchestrator; recorder (write-failed) |
| /hhel/timing | std_msgs/msg/String | YAML step_seconds {p50, p99, max, mean} of the plant's lock-step, lockstep_wall (s from step 0 to the end), the refused commands per axle, with sanders sand_commands {rejected_commands, ignored_commands, late_commands}, once at the end (transient local) | plant |
| /hhel/published | std_msgs/msg/String | YAML {node, topics: {topic: messages published}}, once at shutdown (transient local) | every node |

/locomotive/truth is for analysis and recording only: no controller or observer subscribes to it.
It is one message per step for the whole locomotive, not one per axle, because only the recorder
reads it: eight per-axle messages cost the plant eight publishes and the recorder eight
deliveries a step (measured: about 6 % of a composed + recorder step, docs/performance.md).
The per-axle signals between nodes (hhel_core.signals) map to these topics (SIGNAL_TOPICS); who
publishes and who subscribes each follows from the stack's wiring (topology). /locomotive/demand
is in the graph only when the scenario has a demand schedule: otherwise d = +1 throughout, a
constant of the wiring (Scenario.constant_signals) that no topic carries.

/locomotive/sand_cmd and its publisher, the sander node /locomotive/sander, exist only in a
scenario with sanders (section `sanding`); the sander reads /axleN/motor_state of every axle and
/locomotive/velocity (what its kind reads of the plant's signals). Its type is a
sensor_msgs/JointState because that is the standard stamped message of per-actuator commands
(its header carries t_k, which the lock-step and the bags need, as /axleN/torque_cmd's does; a
std_msgs/Float64MultiArray has no header): one joint per bogie's sander, `position` the valve's
opening, 0 or 1 (the plant gives any other value no sand and counts it rejected).

A consist (several locomotives in one train, hhel_plant.train) runs one plant per locomotive
(/locoN/plant) and the train node /train, which publishes /clock and owns /hhel/status. Every
topic of a locomotive above (/locomotive/*, /axleN/*, /diagnostics) and its plant's own
/hhel/status and /hhel/timing are then under /locoN (in_locomotive), and two topics join them:

| topic | type | fields [unit] | publisher |
|---|---|---|---|
| /train/odometry | nav_msgs/msg/Odometry | pose.pose.position.x = x of the head of the train [m], twist.twist.linear.x = v_t [m/s] at t_k | train |
| /train/acceleration | geometry_msgs/msg/AccelStamped | accel.linear.x = a_k, dv_t/dt held over [t_k, t_{k+1}] [m/s^2] | train |
| /locoN/locomotive/traction | geometry_msgs/msg/WrenchStamped | wrench.force.x = mean tractive force of the locomotive over [t_k, t_{k+1}] [N] | /locoN/plant |

/hhel/status faults then carry the locomotive too: [{locomotive, axle, step, reason, resumed_step}].

Bags: every message is logged at the sim time of its step (the stamp at CDR offset 4 of every
per-step type, see log_time); latched topics at the latest /clock seen.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import yaml

from hhel_spec.registry import PLANT as PLANT_ROLE
from hhel_spec.registry import SanderWiring, Wiring, registry
from hhel_spec.scenario import locomotive_numbers as locomotives

STEP_QOS_DEPTH = 1000
"""History of every per-step topic: reliable, volatile, keep last 1000 (one second at 1 kHz)."""
REALTIME_READER_DEPTH = 1
"""History of the plant's and the algorithm nodes' readers of the per-step topics in real time:
keep last 1, so a node that fell behind takes the newest step, not a backlog of stale ones (its
writers and the recorder's readers keep STEP_QOS_DEPTH)."""
LATCHED_QOS_DEPTH = 100
"""History of the transient-local topics /hhel/scenario, /hhel/status, /hhel/published, /hhel/timing and /hhel/faults."""

CLOCK = "/clock"
VELOCITY = "/locomotive/velocity"
ACCELERATION = "/locomotive/acceleration"
DEMAND = "/locomotive/demand"
ODOMETRY = "/locomotive/odometry"
TRUTH = "/locomotive/truth"
DIAGNOSTICS = "/diagnostics"
SCENARIO = "/hhel/scenario"
STATUS = "/hhel/status"
PUBLISHED = "/hhel/published"
TIMING = "/hhel/timing"
FAULTS = "/hhel/faults"
TRAIN_ODOMETRY = "/train/odometry"
TRAIN_ACCELERATION = "/train/acceleration"
TRACTION = "/locomotive/traction"
TRAIN_STATE = (TRAIN_ODOMETRY, TRAIN_ACCELERATION)
"""What a consist's plant takes each step on: the train's state at t_k."""
SAND_CMD = "/locomotive/sand_cmd"
"""The sander's command (scenarios with sanders only)."""

MOTOR_STATE = "motor_state"
MU_HAT = "mu_hat"
CREEP_REF = "creep_ref"
TORQUE_CMD = "torque_cmd"

MESSAGE_TYPES = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    VELOCITY: "geometry_msgs/msg/TwistStamped",
    ACCELERATION: "geometry_msgs/msg/AccelStamped",
    DEMAND: "geometry_msgs/msg/Vector3Stamped",
    ODOMETRY: "nav_msgs/msg/Odometry",
    TRUTH: "diagnostic_msgs/msg/DiagnosticArray",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    SCENARIO: "std_msgs/msg/String",
    STATUS: "std_msgs/msg/String",
    PUBLISHED: "std_msgs/msg/String",
    TIMING: "std_msgs/msg/String",
    FAULTS: "std_msgs/msg/String",
    TRAIN_ODOMETRY: "nav_msgs/msg/Odometry",
    TRAIN_ACCELERATION: "geometry_msgs/msg/AccelStamped",
    TRACTION: "geometry_msgs/msg/WrenchStamped",
    MOTOR_STATE: "sensor_msgs/msg/JointState",
    MU_HAT: "geometry_msgs/msg/Vector3Stamped",
    CREEP_REF: "geometry_msgs/msg/Vector3Stamped",
    TORQUE_CMD: "sensor_msgs/msg/JointState",
    SAND_CMD: "sensor_msgs/msg/JointState",
}
"""Topic (absolute, or relative to an axle namespace) -> ROS type name."""

SIGNAL_TOPICS = {"motor_state": MOTOR_STATE, "velocity": VELOCITY, "acceleration": ACCELERATION, "demand": DEMAND,
                 "mu_hat": MU_HAT, "creep_ref": CREEP_REF, "torque_cmd": TORQUE_CMD, "sand_cmd": SAND_CMD}
"""Signal (hhel_core.signals) -> its topic: absolute for the locomotive's, relative to the axle
namespace for an axle's. A plug-in's own signal is the relative topic of its name."""
PLUGIN_SIGNAL_TYPE = "geometry_msgs/msg/Vector3Stamped"
"""The message of a plug-in's own signal: its quantities in vector.x, .y, .z."""


def signal_topic(signal: str) -> str:
    """The topic of a signal, as a node of an axle names it (absolute or relative)."""
    return SIGNAL_TOPICS.get(signal, signal)


def signal_topic_of(signal: str, axle: int, locomotive: int | None = None) -> str:
    """The absolute topic of `signal` for axle N (of locomotive L in a consist)."""
    topic = signal_topic(signal)
    return in_locomotive(topic, locomotive) if topic.startswith("/") else axle_topic(axle, topic, locomotive)

LATCHED_TOPICS = (SCENARIO, STATUS, PUBLISHED, TIMING, FAULTS)


def is_latched(topic: str) -> bool:
    """A transient-local topic: LATCHED_TOPICS, or a consist plant's own /locoN/hhel/status, /locoN/hhel/timing."""
    return topic in LATCHED_TOPICS or split_locomotive(topic)[1] in (STATUS, TIMING)


LOCOMOTIVE_TOPICS = (VELOCITY, ACCELERATION, DEMAND, ODOMETRY, TRUTH, TRACTION, DIAGNOSTICS, SAND_CMD)
"""A locomotive's own absolute topics besides its axles': under /locoN in a consist."""


def message_type(topic: str) -> str:
    """ROS type name of a topic: absolute (/axle3/mu_hat, /loco2/axle3/mu_hat, /loco2/diagnostics)
    or relative to an axle (mu_hat)."""
    if topic in MESSAGE_TYPES:
        return MESSAGE_TYPES[topic]
    locomotive, rest = split_locomotive(topic)
    if locomotive is not None and rest in MESSAGE_TYPES:
        return MESSAGE_TYPES[rest]
    last = topic.rsplit("/", 1)[-1]
    if last not in MESSAGE_TYPES and last in registry().signals:
        return PLUGIN_SIGNAL_TYPE
    return MESSAGE_TYPES[last]


FAIL_SAFE = "fail-safe torque ramp-down"
"""Start of an axle's /diagnostics message (level ERROR) while the plant applies the fail-safe
torque law to it: the axle's seeker and controller keep their algorithms at the initial state
meanwhile, so control resumes from a cold start."""

TRUTH_FIELDS = ("mu", "creep_speed", "load_torque", "omega_m", "mu_max", "v_opt")
"""Numeric values of an axle's status in /locomotive/truth, in order, each written with repr() (exact round trip)."""

PLANT = "/plant"
RECORDER = "/recorder"
MONITOR = "/monitor"
"""The orchestrator's monitor: it follows /hhel/status (a plant started by it waits for it)."""
TRAIN = "/train"
SANDER = "/locomotive/sander"


def locomotive_namespace(locomotive: int | None) -> str:
    """'' for the single locomotive of a run, /locoN for locomotive N of a consist."""
    return "" if locomotive is None else f"/loco{locomotive}"


def in_locomotive(topic: str, locomotive: int | None) -> str:
    """A locomotive's absolute topic (as a single locomotive names it: /axle3/mu_hat,
    /locomotive/velocity, /diagnostics, its plant's /hhel/status) in locomotive N of a consist."""
    return locomotive_namespace(locomotive) + topic


def split_locomotive(name: str) -> tuple[int | None, str]:
    """(N, rest) of /locoN/rest; (None, name) for a name outside any /locoN."""
    head, _, rest = name.lstrip("/").partition("/")
    if head.startswith("loco") and head[4:].isdigit() and int(head[4:]) >= 1 and head[4:] == str(int(head[4:])):
        return int(head[4:]), "/" + rest
    return None, name


def plant_name(locomotive: int | None) -> str:
    """FQN of a locomotive's plant node: /plant, or /locoN/plant in a consist."""
    return in_locomotive(PLANT, locomotive)


def sander_namespace(locomotive: int | None) -> str:
    """Namespace of a locomotive's sander node: /locomotive, or /locoN/locomotive in a consist."""
    return in_locomotive(SANDER.rpartition("/")[0], locomotive)


def sander_name(locomotive: int | None) -> str:
    """FQN of a locomotive's sander node: /locomotive/sander, or /locoN/locomotive/sander in a consist."""
    return in_locomotive(SANDER, locomotive)


def axle_namespace(axle: int, locomotive: int | None = None) -> str:
    """/axleN for axle N (1-based), /locoL/axleN in locomotive L of a consist."""
    return f"{locomotive_namespace(locomotive)}/axle{axle}"


def axle_topic(axle: int, topic: str, locomotive: int | None = None) -> str:
    """Absolute name of a per-axle topic, e.g. /axle3/mu_hat (/loco2/axle3/mu_hat)."""
    return f"{axle_namespace(axle, locomotive)}/{topic}"


def joint_name(axle: int) -> str:
    """JointState name of axle N's traction motor."""
    return f"axle{axle}_motor"


def sander_joint_name(bogie: int) -> str:
    """JointState name of bogie b's sander (1-based)."""
    return f"bogie{bogie}_sander"


def drive_status_name(axle: int, locomotive: int | None = None) -> str:
    """Name of axle N's /diagnostics status, as diagnostic_updater names a task of the plant
    (fully qualified node name, ': ', task): '/plant: axle3 drive', '/loco2/plant: axle3 drive'."""
    return f"{plant_name(locomotive)}: axle{axle} drive"


def drive_hardware_id(axle: int, locomotive: int | None = None) -> str:
    """hardware_id of axle N's /diagnostics status: 'locomotive1/axle3' (a single locomotive is number 1)."""
    return f"locomotive{locomotive or 1}/axle{axle}"


def axle_of_namespace(namespace: str) -> int:
    """N from /axleN or /locoL/axleN; ValueError otherwise."""
    rest = split_locomotive(namespace)[1]
    if not rest.startswith("/axle") or not rest[5:].isdigit() or int(rest[5:]) < 1:
        raise ValueError(f"per-axle nodes run in namespace /axleN or /locoL/axleN (N, L >= 1), got {namespace!r}")
    return int(rest[5:])


def period_ns(control_rate: float) -> float:
    """Control period [ns]."""
    return 1e9 / control_rate


def stamp_of_step(step: int, control_rate: float) -> tuple[int, int]:
    """(sec, nanosec) of t_k = k T_s, rounded to the nanosecond."""
    total = round(step * period_ns(control_rate))
    return total // 1_000_000_000, total % 1_000_000_000


def step_of_stamp(sec: int, nanosec: int, control_rate: float) -> int:
    """k of a stamp written by stamp_of_step."""
    return round((sec * 1_000_000_000 + nanosec) / period_ns(control_rate))


_STAMPS = (struct.Struct(">iI"), struct.Struct("<iI"))
"""builtin_interfaces/Time in big- and little-endian CDR, by the encapsulation's endianness bit."""


def log_time(cdr: bytes | memoryview) -> int:
    """Sim time [ns] of a serialized per-step message: its header stamp (or Clock's clock), the
    first field of every per-step type, right after the 4-byte CDR encapsulation header."""
    sec, nanosec = _STAMPS[cdr[1] & 1].unpack_from(cdr, 4)
    return sec * 1_000_000_000 + nanosec


def step_of_cdr(cdr: bytes | memoryview, control_rate: float) -> int:
    """k of a serialized per-step message (its stamp, see log_time)."""
    return round(log_time(cdr) / period_ns(control_rate))


def status_text(state: str, step: int, message: str = "", faults: list[dict] | None = None, cause: str = "") -> str:
    """/hhel/status YAML; `faults` (axles put into fail-safe: axle, step, reason, resumed_step) only
    if any; `cause` of an error only if given (CAUSES)."""
    document = {"state": state, "step": step, "message": message}
    document |= ({"faults": faults} if faults else {}) | ({"cause": cause} if cause else {})
    return yaml.safe_dump(document, sort_keys=False)


CAUSES = {"error": "the plant failed (a non-finite state, a fault with policy stop, a start-up limit)",
          "hang": "a step nobody answered within hang_timeout, its nodes still in the graph",
          "write": "the recorder cannot write the bag (no space, a read-only file system, an I/O error, the folder "
                   "removed)"}
"""What an error on /hhel/status was (key `cause`)."""
WRITE_FAILED = "write-failed"
"""/hhel/faults event of the recorder: it cannot write the bag (code: the errno), and has stopped writing."""


def fault_text(node: str, event: str, code: int | None = None, reason: str = "") -> str:
    """/hhel/faults YAML: node process `node` (FQN) `exited` (with its exit code; negative: the
    signal that killed it) or was `respawned`; or the recorder `write-failed` (code: the errno,
    `reason`: what failed where)."""
    document = {"node": node, "event": event, "code": code} | ({"reason": reason} if reason else {})
    return yaml.safe_dump(document, sort_keys=False)


def degraded_reasons(status: dict, timings: list[dict]) -> list[str]:
    """Why a run was not clean, from its last /hhel/status and its plants' /hhel/timing: axles put
    into fail-safe, a sander lost, commands (torque or sand) rejected, ignored or (real time)
    late; [] for a clean run."""
    reasons = [fault_summary(status["faults"])] if status.get("faults") else []
    totals: dict[str, int] = {}
    sand: dict[str, int] = {}
    for timing in timings:
        for name, per_axle in (timing.get("commands") or {}).items():
            totals[name] = totals.get(name, 0) + sum(per_axle)
        totals["late_commands"] = totals.get("late_commands", 0) + sum(timing.get("late_commands") or [])
        for name, count in (timing.get("sand_commands") or {}).items():
            sand[name] = sand.get(name, 0) + count
    words = {"rejected_commands": "commands rejected (not finite)",
             "ignored_commands": "commands ignored (stale, future, repeated or foreign)",
             "late_commands": "commands late (the last one held)"}
    sand_words = {"rejected_commands": "sand commands rejected (not one 0 or 1 per bogie: no sand)",
                  "ignored_commands": "sand commands ignored (stale, future or repeated)",
                  "late_commands": "sand commands late (no sand for the period)"}
    return reasons + [f"{totals[name]} {text}" for name, text in words.items() if totals.get(name)] + \
        [f"{sand[name]} {text}" for name, text in sand_words.items() if sand.get(name)]


def fault_summary(faults: list[dict]) -> str:
    """One line per fault of a /hhel/status `faults` list: an axle's (fail-safe) or a sander's (no sand)."""
    lines = []
    for fault in faults:
        resumed = fault.get("resumed_step")
        where = f"locomotive {fault['locomotive']} " if fault.get("locomotive") is not None else ""
        if "sander" in fault:
            after = f", sanding again from step {resumed}" if resumed is not None else ", to the end"
            lines.append(f"{where}no sand from step {fault['step']}: {fault['reason']}{after}")
            continue
        after = f", back under control from step {resumed}" if resumed is not None else ", fail-safe to the end"
        lines.append(f"{where}axle {fault['axle']} fail-safe from step {fault['step']}: {fault['reason']}{after}")
    return "; ".join(lines)


def step_statistics(step_seconds: list[float]) -> dict[str, float | int]:
    """{steps, p50, p99, max, mean} of per-step wall times [s] (the median and 99th percentile
    by nearest rank); all 0 for no step."""
    ordered = sorted(step_seconds)
    if not ordered:
        return {"steps": 0, "p50": 0.0, "p99": 0.0, "max": 0.0, "mean": 0.0}

    def rank(q: float) -> float:
        return ordered[min(len(ordered) - 1, max(0, round(q * len(ordered)) - 1))]

    return {"steps": len(ordered), "p50": rank(0.5), "p99": rank(0.99), "max": ordered[-1],
            "mean": sum(ordered) / len(ordered)}


def timing_text(step_seconds: list[float], extra: dict | None = None) -> str:
    """/hhel/timing YAML: step_seconds statistics [s] and `extra` facts."""
    return yaml.safe_dump({"step_seconds": step_statistics(step_seconds), **(extra or {})}, sort_keys=False)


def published_text(node: str, counts: dict[str, int]) -> str:
    """/hhel/published YAML: what node `node` (FQN) published, per topic."""
    return yaml.safe_dump({"node": node, "topics": dict(sorted(counts.items()))}, sort_keys=False)


def read_published(text: str) -> tuple[str, dict[str, int]]:
    """(node FQN, {topic: count}) of a /hhel/published message."""
    document = yaml.safe_load(text)
    return str(document["node"]), {str(t): int(n) for t, n in (document.get("topics") or {}).items()}


@dataclass(frozen=True)
class Edge:
    """One topic with its single publisher and the nodes that subscribe to it (node FQNs)."""

    topic: str
    publisher: str
    subscribers: tuple[str, ...]


def topology(wiring: Wiring, axles: tuple[int, ...], record: bool, locomotive_count: int = 1) -> list[Edge]:
    """Every per-step topic of a graph running `wiring` on `axles` (those of each locomotive),
    with its publisher and subscribers, as the stack's signals connect them."""
    recorder = (RECORDER,) if record else ()
    numbers = locomotives(locomotive_count)
    edges = []
    if locomotive_count > 1:
        plants = tuple(plant_name(n) for n in numbers)
        edges += [Edge(CLOCK, TRAIN, recorder), Edge(TRAIN_ODOMETRY, TRAIN, plants + recorder),
                  Edge(TRAIN_ACCELERATION, TRAIN, plants + recorder)]
        edges += [Edge(in_locomotive(TRACTION, n), plant_name(n), (TRAIN,) + recorder) for n in numbers]
    else:
        edges.append(Edge(CLOCK, PLANT, recorder))
    for locomotive in numbers:
        edges += _locomotive_topology(wiring, axles, recorder, locomotive)
    return edges


def _locomotive_topology(wiring: Wiring, axles: tuple[int, ...], recorder: tuple[str, ...],
                         locomotive: int | None) -> list[Edge]:
    """The edges of one locomotive's plant and axles."""
    plant = plant_name(locomotive)

    def node(axle: int, role: str) -> str:
        return plant if role == PLANT_ROLE else f"{axle_namespace(axle, locomotive)}/{role}"

    def readers(signal: str, axles_reading: tuple[int, ...]) -> tuple[str, ...]:
        return tuple(node(a, role) for a in axles_reading for role in wiring.consumers.get(signal, ()))

    edges = [Edge(in_locomotive(ODOMETRY, locomotive), plant, recorder),
             Edge(in_locomotive(TRUTH, locomotive), plant, recorder),
             Edge(in_locomotive(DIAGNOSTICS, locomotive), plant, recorder)]
    for signal in locomotive_signals(wiring):
        edges.append(Edge(in_locomotive(signal_topic(signal), locomotive), plant, readers(signal, axles) + recorder))
    for axle in axles:
        for signal, producer in wiring.producers.items():
            if signal_topic(signal).startswith("/"):
                continue
            plant_reads = (plant,) if signal == "torque_cmd" else ()
            edges.append(Edge(signal_topic_of(signal, axle, locomotive), node(axle, producer),
                              readers(signal, (axle,)) + plant_reads + recorder))
    return edges if wiring.sander is None else _with_sander(edges, wiring.sander, recorder, locomotive)


def _with_sander(edges: list[Edge], sander: SanderWiring, recorder: tuple[str, ...],
                 locomotive: int | None) -> list[Edge]:
    """One locomotive's `edges` with its sander: a reader of the plant's topics its kind reads (of
    every axle: an axle without a controller gets the edge of its own), the writer of the sand
    command the plant reads."""
    name, plant = sander_name(locomotive), plant_name(locomotive)
    reads = dict.fromkeys(signal_topic_of(signal.name, axle, locomotive)
                          for signal in sander.node.inputs for axle in sander.axles)
    known = {edge.topic for edge in edges}
    edges = [Edge(e.topic, e.publisher, e.subscribers + (name,)) if e.topic in reads else e for e in edges]
    edges += [Edge(topic, plant, (name,) + recorder) for topic in reads if topic not in known]
    return edges + [Edge(in_locomotive(SAND_CMD, locomotive), name, (plant,) + recorder)]


def locomotive_signals(wiring: Wiring) -> tuple[str, ...]:
    """The plant's signals of the whole locomotive that `wiring` carries, one topic per locomotive
    read by every axle's nodes: velocity, acceleration and, unless the run holds it constant (a
    scenario without a demand schedule, Scenario.constant_signals), demand."""
    return tuple(signal for signal, producer in wiring.producers.items()
                 if producer == PLANT_ROLE and signal_topic(signal).startswith("/"))


def axle_nodes(wiring: Wiring, axles: tuple[int, ...], locomotive: int | None = None) -> list[str]:
    """FQNs of the axles' nodes of one locomotive, axle by axle in step order."""
    return [f"{axle_namespace(a, locomotive)}/{role}" for a in axles for role in wiring.roles]


def graph_nodes(wiring: Wiring, axles: tuple[int, ...], record: bool, locomotive_count: int = 1) -> list[str]:
    """FQNs of every node of a graph (the train and the plants first, the sanders after the axles')."""
    numbers = locomotives(locomotive_count)
    names = ([TRAIN] if locomotive_count > 1 else []) + [plant_name(n) for n in numbers]
    names += [name for n in numbers for name in axle_nodes(wiring, axles, n)]
    names += [sander_name(n) for n in numbers] if wiring.sander is not None else []
    return names + ([RECORDER] if record else [])


def latched_topics(locomotive_count: int = 1) -> tuple[str, ...]:
    """Every transient-local topic of a graph: LATCHED_TOPICS, and in a consist each plant's
    own /locoN/hhel/status and /locoN/hhel/timing."""
    own = tuple(in_locomotive(t, n) for n in locomotives(locomotive_count) if n is not None for t in (STATUS, TIMING))
    return LATCHED_TOPICS + own


# Readers: duck-typed, so they serve rclpy messages and rosbags' deserialized ones alike.


def step_of(message, control_rate: float) -> int:
    """k of a message's header stamp (or of a Clock's clock)."""
    time = message.clock if hasattr(message, "clock") else message.header.stamp
    return step_of_stamp(time.sec, time.nanosec, control_rate)


def read_motor_state(message) -> tuple[float, float]:
    """/axleN/motor_state -> (omega_m [rad/s], T_m applied over the last period [N m])."""
    return float(message.velocity[0]), float(message.effort[0])


def read_torque_command(message) -> float:
    """/axleN/torque_cmd -> T_m* [N m]."""
    return float(message.effort[0])


def read_vector(message) -> tuple[float, float]:
    """/axleN/mu_hat -> (mu_hat, T_L hat); /axleN/creep_ref -> (v_s*, dv_s*/dt)."""
    return float(message.vector.x), float(message.vector.y)


def truth_status_name(axle: int) -> str:
    """Name of axle N's status in /locomotive/truth."""
    return f"axle{axle}/truth"


def read_truth(message) -> dict[int, tuple[dict[str, float], str]]:
    """/locomotive/truth -> {axle N: (TRUTH_FIELDS values, surface name)}, for each status named
    truth_status_name(N) (another status is not an axle's truth and is left out)."""
    axles = {}
    for status in message.status:
        name = status.name
        if name.startswith("axle") and name.endswith("/truth") and name[4:-6].isdigit():
            values = {kv.key: kv.value for kv in status.values}
            axles[int(name[4:-6])] = {key: float(values[key]) for key in TRUTH_FIELDS}, values["surface"]
    return axles


def axle_truth(axles: dict[int, tuple[dict[str, float], str]], axle: int) -> tuple[dict[str, float], str]:
    """Axle N's entry of read_truth; ValueError naming the status if the message has none."""
    if axle not in axles:
        raise ValueError(f"a truth message has no status {truth_status_name(axle)}")
    return axles[axle]
