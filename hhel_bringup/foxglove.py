"""Live view: a bridge node serving the running graph over the Foxglove WebSocket protocol
(foxglove-sdk), so the Foxglove app shows a run as it happens.

    python -m hhel_bringup.foxglove [--port 8765] [--host 127.0.0.1]   # in the run's ROS_DOMAIN_ID
    python -m hhel_bringup --scenario paper --out runs/x --foxglove [PORT]

- Every topic of the graph (looked for every DISCOVERY_PERIOD; hidden topics, /rosout and
  /parameter_events left out) is a channel with encoding `cdr` and a `ros2msg` schema: the text
  the bag's schema has (rosbags' Jazzy definitions), so the app decodes what it decodes in a bag.
- The server listens only once the graph's topics are channels: from the first /clock on (the
  plant takes step 0 once the graph is complete and settled) and once this node's own view of
  the topics has not changed for SETTLE_TIME (discovery brings a process's endpoints one by one).
  foxglove-sdk (0.30.3) sends a connected client a new channel's advertisement before it
  registers the channel for that client: a client that subscribes the moment the advertisement
  arrives can have the subscription refused ("Unknown channel ID") and get nothing on that
  topic. The channels that exist when a client connects are registered before its first message
  is read. A topic that only appears later (a node started by hand mid-run) is still advertised
  live, as the SDK does.
- A topic is subscribed (raw: the CDR is forwarded as it came off the wire) only while a client
  is subscribed to its channel, and /clock while any is: with no client the bridge costs the
  graph nothing but discovery. Per-step topics best effort, volatile (a slow client never holds
  the lock-step back); the latched /hhel/* topics reliable, transient local.
- Each message is logged at its sim time (contract.log_time; the latest /clock for the
  latched topics) and /clock is broadcast as the server's time (capability Time).
- It never publishes on the graph and is no part of the topology: nothing waits for it.
- It runs at a lower CPU priority (NICENESS): where the lock-step needs every core, the view
  gets what is left and, best effort, drops messages rather than slow the run.
- The server binds 127.0.0.1 unless told otherwise (`--host 0.0.0.0` exposes the run to the
  network, without authentication).
"""

from __future__ import annotations

import argparse
import os
import sys
import threading

import foxglove
import rclpy
from foxglove.websocket import Capability, ChannelView, Client, WebSocketServer
from rclpy.clock import Clock, ClockType
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from hhel_analysis.bag import TYPESTORE
from hhel_bringup.live_port import DEFAULT_PORT, port_in_use
from hhel_msgs_py import contract
from hhel_msgs_py.echo import message_class
from hhel_msgs_py.graph import Settling
from hhel_msgs_py.middleware import use_profile
from hhel_msgs_py.node import catch_stop_signals

DISCOVERY_PERIOD = 0.5
"""Wall-clock period [s] of the search for new topics and of applying the clients' subscriptions."""
EXCLUDED = ("/rosout", "/parameter_events")
NICENESS = 10
"""Added to the bridge process's nice value at start (os.nice): the run's own processes come first."""
LIVE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=contract.STEP_QOS_DEPTH,
                      reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
LATCHED_LIVE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=contract.LATCHED_QOS_DEPTH,
                              reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def schema(type_name: str) -> foxglove.Schema:
    """The ros2msg schema of a message type, as the bag writer stores it (rosbags' generate_msgdef)."""
    text, _ = TYPESTORE.generate_msgdef(type_name, ros_version=2)
    return foxglove.Schema(name=type_name, encoding="ros2msg", data=text.encode())


class FoxgloveBridge(Node):
    """Serves the graph of this node's domain on ws://host:port (port 0: any free port, see `port`)
    once it is under way and its topics are channels (see the module's docstring)."""

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, context=None) -> None:
        super().__init__("foxglove_bridge", context=context, start_parameter_services=False)
        self.host, self.requested_port = host, port
        self.sdk = foxglove.Context()
        self.server: WebSocketServer | None = None
        """The WebSocket server, once the graph is under way and its topics are channels (`serve`)."""
        self.failure: str | None = None
        """Why the server could not start (the port taken meanwhile, the host unknown)."""
        self.channels: dict[str, foxglove.Channel] = {}
        self.types: dict[str, str] = {}
        self.subscriptions_by_topic: dict[str, object] = {}
        self.wanted: dict[str, set[int]] = {}
        """Topic -> the clients subscribed to its channel (the server's thread writes it)."""
        self.lock = threading.Lock()
        self.latest_clock = 0
        self.first_clock = self.create_subscription(message_class(contract.message_type(contract.CLOCK)),
                                                    contract.CLOCK, self.on_first_clock, LIVE_QOS, raw=True)
        """Until a /clock comes, the graph complete (the plant took step 0); None after (best
        effort: the run never waits for it)."""
        self.settling = Settling(Clock(clock_type=ClockType.STEADY_TIME))
        self.timer = self.create_timer(DISCOVERY_PERIOD, self.update)
        self.update()

    @property
    def port(self) -> int | None:
        """The port the server listens on (None before it does)."""
        return None if self.server is None else self.server.port

    def on_first_clock(self, _data: bytes) -> None:
        """The lock-step is under way: serve once this node's view of the topics has settled."""
        if self.first_clock is None:  # a message already queued when the subscription went
            return
        self.destroy_subscription(self.first_clock)
        self.first_clock = None
        self.update()

    def serve(self) -> None:
        """Listen (the graph's topics are channels now)."""
        try:
            self.server = foxglove.start_server(name="hhel", host=self.host, port=self.requested_port,
                                                capabilities=[Capability.Time], server_listener=self,
                                                context=self.sdk)
        except RuntimeError as error:
            self.failure = f"cannot serve on {self.host}:{self.requested_port}: {error}"
            return
        print(f"foxglove: ws://{self.host}:{self.port} (ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')})",
              flush=True)

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        """A client subscribed to a channel (server thread): subscribe its topic at the next update."""
        with self.lock:
            self.wanted.setdefault(channel.topic, set()).add(client.id)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        """A client unsubscribed or left (server thread)."""
        with self.lock:
            self.wanted.get(channel.topic, set()).discard(client.id)

    def update(self) -> None:
        """Advertise new topics (listen once they have settled, under way); subscribe to the topics
        clients want (and /clock), drop the others."""
        names_and_types = self.get_topic_names_and_types()
        for topic, types in names_and_types:
            if topic not in self.channels and topic not in EXCLUDED and not topic_or_service_is_hidden(topic) \
                    and types[0] in TYPESTORE.types:
                self.types[topic] = types[0]
                self.channels[topic] = foxglove.Channel(topic, schema=schema(types[0]), message_encoding="cdr",
                                                        context=self.sdk)
        if self.server is None:
            settled = self.settling.settled(tuple(sorted(topic for topic, _ in names_and_types)))
            if settled and self.first_clock is None:
                self.serve()
        with self.lock:
            wanted = {topic for topic, clients in self.wanted.items() if clients and topic in self.types}
        if wanted and contract.CLOCK in self.types:
            wanted.add(contract.CLOCK)
        for topic in set(self.subscriptions_by_topic) - wanted:
            self.destroy_subscription(self.subscriptions_by_topic.pop(topic))
        for topic in wanted - set(self.subscriptions_by_topic):
            self.subscriptions_by_topic[topic] = self.create_subscription(
                message_class(self.types[topic]), topic, lambda data, t=topic: self.forward(t, data),
                LATCHED_LIVE_QOS if contract.is_latched(topic) else LIVE_QOS, raw=True)

    def forward(self, topic: str, data: bytes) -> None:
        """Log one serialized message on its channel at its sim time [ns]; /clock also sets the server's time."""
        if contract.is_latched(topic):
            log_time = self.latest_clock
        else:
            log_time = contract.log_time(data)
        if topic == contract.CLOCK:
            self.latest_clock = log_time
            self.server.broadcast_time(log_time)
        self.channels[topic].log(data, log_time=log_time)

    def stop(self) -> None:
        """Stop the server (clients are disconnected) and leave the graph."""
        if self.server is not None:
            self.server.stop()
        self.destroy_node()


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """The command line of `python -m hhel_bringup.foxglove`."""
    parser = argparse.ArgumentParser(
        prog="python -m hhel_bringup.foxglove",
        description="Serve the running graph (this environment's ROS_DOMAIN_ID) to the Foxglove app over "
                    "its WebSocket protocol: every topic a channel (cdr, ros2msg), /clock as time.")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="port to listen on (default: %(default)s)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default: %(default)s, this machine only)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Serve until SIGINT / SIGTERM; returns the exit code."""
    args = parse_arguments(argv)
    os.nice(NICENESS)
    if port_in_use(args.host, args.port):  # told now, not at the first /clock
        print(f"foxglove: cannot serve on {args.host}:{args.port}: in use, or not an address of this machine",
              file=sys.stderr)
        return 2
    stop = catch_stop_signals()  # the orchestrator's SIGINT must not land in a callback
    use_profile()
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    try:
        bridge = FoxgloveBridge(args.host, args.port)
        print(f"foxglove: ws://{args.host}:{args.port} once the graph is under way "
              f"(ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')})", flush=True)
        executor = EventsExecutor()
        executor.add_node(bridge)
        try:
            while rclpy.ok() and bridge.failure is None and not stop:
                executor.spin_once(timeout_sec=0.5)
        finally:
            bridge.stop()
        if bridge.failure is not None:
            print(f"foxglove: {bridge.failure}", file=sys.stderr)
            return 2
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
