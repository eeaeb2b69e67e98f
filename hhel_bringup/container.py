"""`python -m hhel_bringup.container`: a component container, several hhel nodes in one process.

    python -m hhel_bringup.container NAME --ros-args ARGS... [-- NAME --ros-args ARGS...]...

Each NAME is a node of the graph (plant, train, sander, recorder, or an algorithm's role:
observer, seeker, controller, ...) with its own --ros-args (namespace, parameters, parameters
file), as `python -m hhel_plant --ros-args ...` or `python -m hhel_msgs_py.algorithm ROLE
--ros-args ...` would take them; `--` ends one node's arguments. Every node is the same rclpy
node class as in its own process; all of them run on one EventsExecutor in this process, as in
the orchestrator's composed mode (in real time, a plant on a thread and executor of its own, as
there: its wall-clock ticks must not queue behind the axles' callbacks). The orchestrator's
containers mode (`python -m hhel_bringup --mode containers`) starts these processes; it builds
the command line from the graph's specs (hhel_bringup.graph.Container).

The container spins until every node's work is done (the run ended on /hhel/status) or SIGINT /
SIGTERM arrives, then its nodes report what they published as the composed graph's do
(hhel_bringup.graph.stop_composed): with the recorder here, it drains the graph's reports and
closes the bag; without it, the nodes first let every subscriber acknowledge their messages.
SIGINT and SIGTERM stay caught until the process exits (the orchestrator's may come while the
nodes are being torn down). Exit code 0 when stopped, 2 for bad arguments (a node name hhel has
not, a bad parameter).
"""

from __future__ import annotations

import os
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from hhel_bringup.graph import NODES, PlantThread, node_class, stop_composed
from hhel_bringup.recorder import RecorderNode
from hhel_msgs_py.middleware import use_profile
from hhel_msgs_py.node import catch_stop_signals
from hhel_plant.node import PlantNode
from hhel_spec.registry import registry

SEPARATOR = "--"
"""Ends one node's arguments on the command line."""


def parse_nodes(argv: list[str]) -> list[tuple[type, list[str]]]:
    """(node class, its --ros-args ...) of each node on the command line (`argv` without the
    program); ValueError naming a node name hhel has not, or a node without --ros-args."""
    nodes, current = [], []
    for arg in [*argv, SEPARATOR]:
        if arg != SEPARATOR:
            current.append(arg)
            continue
        if current:
            name, *rest = current
            if rest and rest[0] != "--ros-args":
                raise ValueError(f"node {name}: its arguments must start with --ros-args, got {rest[0]!r}")
            known = tuple(dict.fromkeys((*NODES, *registry().roles())))
            if name not in known:
                raise ValueError(f"node {name!r}: no such node (one of {', '.join(known)})")
            nodes.append((node_class(name), rest))
        current = []
    if not nodes:
        raise ValueError("no node given: python -m hhel_bringup.container NAME --ros-args ... [-- NAME ...]")
    return nodes


def main(argv: list[str] | None = None) -> int:
    """Entry point: start the nodes, spin them on one executor until done or signalled, report;
    the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    try:
        classes = parse_nodes(argv)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    stop = catch_stop_signals()  # the orchestrator's SIGINT may come while the nodes are torn down
    use_profile()
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # no global arguments: each node has its own
    executor = EventsExecutor()
    nodes = []
    plant_threads: list[PlantThread] = []
    try:
        for cls, arguments in classes:
            nodes.append(cls(arguments))
            if isinstance(nodes[-1], PlantNode) and nodes[-1].realtime:
                plant_threads.append(PlantThread(nodes[-1], nodes[-1].context))  # its clock must not queue
            else:
                executor.add_node(nodes[-1])
        discovery = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET").lower()
        nodes[0].get_logger().info(f"container of {', '.join(n.get_fully_qualified_name() for n in nodes)} started "
                                   f"in ROS_DOMAIN_ID={nodes[0].context.get_domain_id()} (discovery: {discovery})")
        finished = Future()

        def one_done(_) -> None:
            """A node's work is done: the container's once every node's is."""
            if all(node.done.done() for node in nodes) and not finished.done():
                finished.set_result(0)

        for node in nodes:
            node.done.add_done_callback(one_done)
        while not finished.done() and not stop:  # rclpy 7.1's EventsExecutor never returns without a timeout
            executor.spin_until_future_complete(finished, timeout_sec=0.1)
        return next((node.done.result() for node in nodes if node.done.done() and node.done.result()), 0)
    except ExternalShutdownException:
        return 0
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        for thread in plant_threads:
            thread.stop()
        for node in nodes:  # done, as a node's own process is: no more steps (a recorder here drains the rest)
            if node in executor.get_nodes() and not isinstance(node, RecorderNode):
                executor.remove_node(node)
        if nodes:
            stop_composed(executor, nodes)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
