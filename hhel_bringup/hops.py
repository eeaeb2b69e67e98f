"""Cross-process hops of a graph run, from the topology (contract.topology) and the mode's grouping
of the nodes into OS processes (hhel_bringup.graph): what a control step costs in deliveries
between processes.

- deliveries: the step's (message, reader) pairs whose reader runs in another process than the
  publisher (each is a take and a callback in the reader's process);
- sends: the step's (message, other process) pairs, what the publisher hands to the
  middleware once per process that reads it;
- lockstep: the cross-process hops one after the other on the lock-step's longest path, from
  a plant's publications of step k to the last command it waits for (the recorder, which
  nothing waits for, is off that path; in a consist, the train's hops to the plants are not
  counted): each adds a wake-up of another process to the step.

The orchestrator's monitor (its best-effort /clock, outside the topology) is not counted.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

from hhel_bringup.graph import GraphOptions, graph_specs, process_specs, processes
from hhel_msgs_py import contract
from hhel_spec.registry import Wiring
from hhel_spec.scenario import Scenario


@dataclass(frozen=True)
class Hops:
    """Per control step: deliveries to readers in another process, sends to other processes,
    cross-process hops on the lock-step's path."""

    deliveries: int
    sends: int
    lockstep: int


def process_of(scenario: Scenario, wiring: Wiring, options: GraphOptions) -> dict[str, int]:
    """Node FQN -> index of the OS process it runs in, as `options` (mode, grouping, recording,
    alone) start the graph (composed: process 0 but the nodes alone)."""
    axles = tuple(range(1, scenario.locomotive.axle_count + 1))
    specs = graph_specs(scenario, wiring, axles, options, Path("bag") if options.record else None)
    first = int(options.mode == "composed")  # the orchestrator's process holds the composed nodes
    apart = {spec.fqn: index for index, process in enumerate(processes(specs, options), first)
             for spec in process_specs(process)}
    return {spec.fqn: apart.get(spec.fqn, 0) for spec in specs}


def count_hops(scenario: Scenario, wiring: Wiring, options: GraphOptions) -> Hops:
    """The cross-process hops of one control step of the graph `options` start."""
    where = process_of(scenario, wiring, options)
    edges = contract.topology(wiring, tuple(range(1, scenario.locomotive.axle_count + 1)), options.record,
                              scenario.locomotive_count)
    deliveries = sum(where[reader] != where[edge.publisher] for edge in edges for reader in edge.subscribers)
    sends = sum(len({where[reader] for reader in edge.subscribers} - {where[edge.publisher]}) for edge in edges)
    stepping = {contract.plant_name(number) for number in contract.locomotives(scenario.locomotive_count)}
    following: dict[str, list[str]] = {}
    for edge in edges:
        following.setdefault(edge.publisher, []).extend(r for r in edge.subscribers if r != contract.RECORDER)

    @cache
    def longest(node: str) -> int:
        """Most cross-process hops from `node` on to a plant."""
        return max((int(where[node] != where[reader]) + (0 if reader in stepping else longest(reader))
                    for reader in following.get(node, ())), default=0)

    return Hops(deliveries, sends, max(longest(node) for node in stepping))
