"""What the ROS graph shows of a run: which endpoints exist on which topic, what a publisher
has matched, and, where discovery has delivered them, the names of the nodes behind them.
Readiness is read from this alone, so any ROS node can take the place of one of ours (rclpy,
rclcpp, a Simulink block, a micro-ROS board) without a handshake of hhel's.

Endpoints and matches come from DDS discovery itself and are reliable. Node names come from a
separate topic (ros_discovery_info) whose samples can be overwritten under load, so a node may
show its endpoints long before, or without, its name: readiness never waits for a name, it
counts subscriptions. A reader the stack's topology names is waited for unless the graph shows
it by name as a node of someone else's (`foreign`) that does not subscribe: a node of ours
publishes /hhel/published (its loss report at shutdown) before any other topic of its own and
subscribes to everything its algorithm reads (each per-step topic once its graph shows the
publisher, HhelNode.step_subscription); of any other node only what it has is waited for, once
the graph has stopped changing (Settling). A node is judged by its own publishers only, those
beyond the /rosout and /parameter_events that every node has: a participant's endpoints are
discovered in the order they were made, so a node of ours that shows one of its own topics shows
/hhel/published too. A node whose name has come with none of them (its name and its endpoints
travel apart, and rclpy makes a node's parameter services between its /parameter_events and
our /hhel/published) is not judged yet: it is waited for as one of ours.
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Hashable, Iterable
from dataclasses import dataclass

from rclpy.node import Node, NodeNameNonExistentError
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from hhel_msgs_py import contract

UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"
"""What rmw reports as the node of an endpoint whose node's name has not been discovered."""
EVERY_NODES_TOPICS = frozenset({"/rosout", "/parameter_events"})
"""What every rclpy or rclcpp node publishes from its creation on (rcl's log, the parameter events)."""
SETTLE_TIME = 0.5
"""[s of wall-clock time] the graph must stay unchanged before a run starts (or an algorithm node
publishes its first output): endpoints of a newly discovered node arrive over discovery one by
one, and a subscription still on its way would miss the first message."""
OURS_SHARED_FOR = 0.01
"""[s of wall-clock time] one look at the nodes of ours serves every node of the same context
(a composed graph's 26) this long: rclpy builds a Python endpoint record with its QoS for each of
/hhel/published's 27 publishers, 2.4 ms a look, and each algorithm node looks every 20 ms until
its first output (0.48 s of CPU per composed start-up); discovery's own delays are far longer."""
_ours_seen: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Context -> (time.monotonic() of the look [s], the nodes of ours it showed)."""


def servable(offered: QoSProfile, requested: QoSProfile) -> bool:
    """A subscription requesting `requested` can match a publisher offering `offered`: reliability
    and durability (deadline, liveliness and lifespan are left at their defaults throughout)."""
    unreliable = offered.reliability == ReliabilityPolicy.BEST_EFFORT and \
        requested.reliability == ReliabilityPolicy.RELIABLE
    forgetful = offered.durability == DurabilityPolicy.VOLATILE and \
        requested.durability == DurabilityPolicy.TRANSIENT_LOCAL
    return not (unreliable or forgetful)


def fqn(name: str, namespace: str) -> str:
    """Fully qualified node name."""
    return f"{namespace.rstrip('/')}/{name}"


class GraphView:
    """The graph as `node` sees it (rclpy's graph cache; every call is a fresh query)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.stale: dict[tuple[int, ...], float] = {}
        """Endpoint GID -> until when (time.monotonic() [s]) it is not counted (`forget`)."""
        self.looked_at: set[tuple[int, ...]] = set()
        """GIDs of the subscriptions `unready` has seen."""

    def forget(self, gids: Iterable[tuple[int, ...]], seconds: float) -> None:
        """Count these endpoints for `seconds` of wall-clock time no more: a dead process's, which
        DDS keeps in the graph (and its writers matched to them) until its lease runs out."""
        until = time.monotonic() + seconds
        self.stale.update(dict.fromkeys(gids, until))

    def counted(self, infos: list) -> list:
        """The endpoints of `infos` not forgotten."""
        now = time.monotonic()
        return [i for i in infos if self.stale.get(tuple(i.endpoint_gid), now) <= now]

    def ours(self) -> frozenset[str]:
        """The nodes that are hhel's own (they publish /hhel/published), as the graph showed them
        at most OURS_SHARED_FOR ago."""
        now = time.monotonic()
        seen_at, names = _ours_seen.get(self.node.context, (-OURS_SHARED_FOR, frozenset()))
        if now - seen_at >= OURS_SHARED_FOR:
            names = frozenset(fqn(i.node_name, i.node_namespace)
                              for i in self.node.get_publishers_info_by_topic(contract.PUBLISHED))
            _ours_seen[self.node.context] = (now, names)
        return names

    def foreign(self, name: str) -> bool:
        """The graph shows node `name` (FQN) as someone else's: publishing a topic of its own
        (beyond EVERY_NODES_TOPICS) and not /hhel/published, both read in one query (a node of
        ours whose endpoints were still arriving showed /rosout and /parameter_events without
        /hhel/published, on a loaded machine: the plant took it for a foreign node, and its bag
        had no step 0)."""
        namespace, _, node_name = name.rpartition("/")
        try:
            shown = {topic for topic, _ in self.node.get_publisher_names_and_types_by_node(node_name, namespace or "/")}
        except NodeNameNonExistentError:
            return False
        return bool(shown - EVERY_NODES_TOPICS) and contract.PUBLISHED not in shown

    def subscribers(self, topic: str) -> list:
        """TopicEndpointInfo of every subscription on `topic`."""
        return self.node.get_subscriptions_info_by_topic(topic)

    def publishers(self, topic: str) -> list[str]:
        """FQNs of the publishers of `topic` (discovery may not have delivered every name yet)."""
        return [fqn(i.node_name, i.node_namespace) for i in self.node.get_publishers_info_by_topic(topic)]

    def unready(self, publisher, readers: tuple[str, ...]) -> tuple[Unready, tuple]:
        """Why `publisher` may not publish yet without a reader missing its message, and what the
        graph showed on its topic (for Settling). Every reader of the topology (`readers`, node
        FQNs) must have a subscription there, but one the graph shows as `foreign` and not
        subscribed; a subscription whose node's name is unknown counts for any reader. Every
        subscription the publisher can serve must be matched. Forgotten subscriptions (`forget`)
        count for no reader, and neither among the publisher's matches."""
        topic = publisher.topic_name
        infos = self.subscribers(topic)
        self.looked_at.update(tuple(i.endpoint_gid) for i in infos)
        servable_infos = [i for i in infos if servable(publisher.qos_profile, i.qos_profile)]
        compatible = self.counted(servable_infos)
        names = [fqn(i.node_name, i.node_namespace) for i in compatible]
        anonymous = sum(UNKNOWN_NAME in name for name in names)
        required = [r for r in readers if r in names or not self.foreign(r)]
        unsubscribed = [r for r in required if r not in names]
        matched = publisher.get_subscription_count() - (len(servable_infos) - len(compatible))
        state = Unready(topic, tuple(unsubscribed) if len(unsubscribed) > anonymous else (),
                        max(0, len(compatible) - matched))
        return state, (topic, frozenset(tuple(i.endpoint_gid) for i in infos), matched)

    def publishes(self, topic: str) -> bool:
        """Some node publishes `topic` (its name known or not)."""
        return self.node.count_publishers(topic) > 0


@dataclass(frozen=True)
class Unready:
    """What keeps a publisher from publishing yet: readers not subscribed, subscriptions not matched."""

    topic: str
    unsubscribed: tuple[str, ...]
    unmatched: int

    def __bool__(self) -> bool:
        return bool(self.unsubscribed or self.unmatched)


def describe(states: Iterable[Unready], absent: Iterable[str] = ()) -> list[str]:
    """One line per reader not subscribed yet (with its topics), but those said to be `absent`,
    and one for unmatched subscriptions."""
    topics_of: dict[str, list[str]] = {}
    unmatched = []
    for state in states:
        for reader in state.unsubscribed:
            if reader not in absent:
                topics_of.setdefault(reader, []).append(state.topic)
        if state.unmatched:
            unmatched.append(f"{state.topic} ({state.unmatched})")
    lines = [f"{reader} not subscribed yet to " + (", ".join(topics) if len(topics) <= 2 else
                                                    f"{len(topics)} topics ({topics[0]}, ...)")
             for reader, topics in topics_of.items()]
    return lines + ([f"subscriptions not matched yet: {', '.join(unmatched)}"] if unmatched else [])


class Settling:
    """Whether a view of the graph (any hashable signature of it) has stayed the same for
    SETTLE_TIME of wall-clock time."""

    def __init__(self, clock, period: float = SETTLE_TIME) -> None:
        self.clock, self.period = clock, period
        self.signature: Hashable = None
        self.since = clock.now()

    def settled(self, signature: Hashable) -> bool:
        """Record the current view; True once it has not changed for the period."""
        now = self.clock.now()
        if signature != self.signature:
            self.signature, self.since = signature, now
        return (now - self.since).nanoseconds * 1e-9 >= self.period


def group_names(names: Iterable[str]) -> str:
    """Node FQNs grouped for a log line: /axle1..8/{observer,seeker,controller}, /recorder."""
    axles: dict[tuple[int | None, str], set[int]] = {}
    others = []
    for name in sorted(names):
        namespace, _, role = name.rpartition("/")
        try:
            axle = contract.axle_of_namespace(namespace)
        except ValueError:
            others.append(name)
            continue
        locomotive = contract.split_locomotive(namespace)[0]
        axles.setdefault((locomotive, role), set()).add(axle)
    by_axles: dict[tuple[int | None, tuple[int, ...]], list[str]] = {}
    for (locomotive, role), numbers in axles.items():
        by_axles.setdefault((locomotive, tuple(sorted(numbers))), []).append(role)
    parts = []
    for (locomotive, numbers), roles in sorted(by_axles.items(), key=lambda item: (item[0][0] or 0, item[0][1])):
        span = _span(numbers)
        roles_text = roles[0] if len(roles) == 1 else "{" + ",".join(roles) + "}"
        parts.append(f"{contract.locomotive_namespace(locomotive)}/axle{span}/{roles_text}")
    return ", ".join(parts + others)


def _span(numbers: tuple[int, ...]) -> str:
    """'1..8' for a contiguous run, '1,3,5' otherwise."""
    if len(numbers) > 2 and numbers == tuple(range(numbers[0], numbers[-1] + 1)):
        return f"{numbers[0]}..{numbers[-1]}"
    return ",".join(map(str, numbers)) if len(numbers) > 1 else str(numbers[0])
