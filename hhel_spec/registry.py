"""The one registry of hhel's algorithms, signals and control stacks, and the wiring of a stack.

What exists is declared once, as data (hhel_core.plugin): hhel's own algorithms in their
packages (BUILTIN), a user's through the entry point group `hhel.plugins` of any installed
package, with no edit to hhel. From a stack's declaration follow, by signal names, everything
that runs it: the order in which the reference runner steps an axle's cores, the nodes of the
graph and the topics between them (hhel_msgs_py.contract.topology), what the plant waits for,
the parameters of each node and the parameters file. A scenario with sanders adds one node per
locomotive, its sander (role `sander`, the kind its `sanding.kind` names; Registry.with_sander),
which reads the plant's signals of every axle and writes the bogies' sand_cmd. A run's wiring
also holds the plant's signals that its scenario keeps constant (Scenario.constant_signals: the
demand without a schedule) as constants: no node reads them as signals, each step gets their
values.

An unknown kind, role or stack, a stack whose signals do not connect, or two plug-ins declaring
the same name raise RegistryError naming what is known, before anything runs.
"""

from __future__ import annotations

import dataclasses
import functools
import graphlib
import importlib
import inspect
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points

from hhel_core.plugin import ENTRY_POINT_GROUP, Algorithm, Stack
from hhel_core.signals import BUILTIN_SIGNALS, COMMAND, DERIVED, PLANT_SIGNALS, SAND_COMMAND, SANDER, Signal

BUILTIN = ("hhel_observer.algorithms", "hhel_smes.algorithms", "hhel_ablf.algorithms", "hhel_dac.algorithms",
           "hhel_sander.algorithms", "hhel_spec.stacks")
"""Modules whose PLUGINS are hhel's own algorithms and stacks."""
PLANT = "plant"
"""The producer of the plant's signals in a Wiring."""
MAX_PLUGIN_QUANTITIES = 3
"""A plug-in's own signal travels as a geometry_msgs/Vector3Stamped: x, y, z."""


class RegistryError(ValueError):
    """An algorithm, signal or stack that is unknown, declared twice or does not fit."""


@dataclass(frozen=True)
class WiredNode:
    """One node of every axle: its role (node name) and algorithm, and what it reads."""

    role: str
    algorithm: Algorithm
    inputs: tuple[Signal, ...]
    """The signals it joins each step: what its algorithm reads, but the run's constants."""
    output: Signal
    constants: dict[str, float] = field(default_factory=dict)
    """Quantity -> value of each signal its algorithm reads that the run holds constant (not an
    input: no topic carries it)."""


@dataclass(frozen=True)
class SanderWiring:
    """The locomotive's sander node (scenario section `sanding`): its algorithm and signals, and
    the axles whose plant signals it reads (every axle of the locomotive)."""

    node: WiredNode
    axles: tuple[int, ...]


@dataclass(frozen=True)
class Wiring:
    """A stack resolved against the registry: an axle's nodes in step order (each after the
    nodes whose signals it reads) and, for each signal, who writes and who reads it."""

    stack: str
    nodes: tuple[WiredNode, ...]
    producers: dict[str, str]
    """signal -> role writing it (PLANT for the plant's signals)."""
    consumers: dict[str, tuple[str, ...]]
    """signal -> roles reading it."""
    signals: dict[str, Signal]
    """Every signal of the wiring by name (the run's constants not among them)."""
    constants: dict[str, tuple[float, ...]] = field(default_factory=dict)
    """Plant signal -> its quantities' values, for each signal the run holds constant."""
    sander: SanderWiring | None = None
    """The locomotive's sander (Registry.with_sander), None in a scenario without sanders."""

    @property
    def roles(self) -> tuple[str, ...]:
        """The node names of an axle, in step order."""
        return tuple(node.role for node in self.nodes)

    @property
    def commander(self) -> str:
        """The role whose node writes the axle's torque command."""
        return self.producers[COMMAND]

    def kinds(self) -> dict[str, str]:
        """role -> algorithm kind."""
        return {node.role: node.algorithm.kind for node in self.nodes}

    def node(self, role: str) -> WiredNode:
        """The node of `role`."""
        for node in self.nodes:
            if node.role == role:
                return node
        raise RegistryError(f"stack {self.stack} has no role {role!r} (roles: {', '.join(self.roles)})")


class Registry:
    """Signals, algorithms and stacks by name, each with the module or entry point it came from."""

    def __init__(self) -> None:
        self.signals: dict[str, Signal] = {}
        self.algorithms: dict[str, Algorithm] = {}
        self.stacks: dict[str, Stack] = {}
        self.origins: dict[tuple[str, str], str] = {}

    def add(self, item: object, origin: str) -> None:
        """Register a Signal, Algorithm or Stack (or an iterable of them) declared in `origin`."""
        if isinstance(item, (Signal, Algorithm, Stack)):
            table, what, name = {Signal: (self.signals, "signal", "name"),
                                 Algorithm: (self.algorithms, "algorithm", "kind"),
                                 Stack: (self.stacks, "stack", "name")}[type(item)]
            key = getattr(item, name)
            if key in table:
                raise RegistryError(f"{what} {key!r} is declared twice: in {self.origins[(what, key)]} and in {origin}")
            table[key] = item
            self.origins[(what, key)] = origin
        elif isinstance(item, Iterable) and not isinstance(item, (str, bytes)):
            for element in item:
                self.add(element, origin)
        else:
            raise RegistryError(f"{origin}: a plug-in is an Algorithm, a Stack, a Signal or a sequence of them, "
                                f"got {type(item).__name__}")

    def algorithm(self, kind: str, role: str | None = None) -> Algorithm:
        """The algorithm `kind` (of `role`, if given)."""
        found = self.algorithms.get(kind)
        if found is None or (role is not None and found.role != role):
            known = self.kinds(role) if role is not None else tuple(self.algorithms)
            where = f" for role {role}" if role is not None else ""
            raise RegistryError(f"unknown algorithm {kind!r}{where}; known: {', '.join(known) or 'none'}")
        return found

    def kinds(self, role: str) -> tuple[str, ...]:
        """The algorithms of `role`, by kind."""
        return tuple(kind for kind, algorithm in self.algorithms.items() if algorithm.role == role)

    def roles(self) -> tuple[str, ...]:
        """Every role some algorithm has."""
        return tuple(dict.fromkeys(algorithm.role for algorithm in self.algorithms.values()))

    def stack(self, name: str) -> Stack:
        """The stack `name`."""
        if name not in self.stacks:
            raise RegistryError(f"unknown stack {name!r}; known: {', '.join(self.stacks)}")
        return self.stacks[name]

    def signal(self, name: str, used_by: str) -> Signal:
        """The signal `name`, which `used_by` reads or writes."""
        if name not in self.signals:
            raise RegistryError(f"{used_by}: unknown signal {name!r}; known: {', '.join(self.signals)}")
        return self.signals[name]

    def wiring(self, stack: str, overrides: Mapping[str, str] | None = None,
               constants: Mapping[str, tuple[float, ...]] | None = None) -> Wiring:
        """Stack `stack` with the kinds of some roles replaced (`overrides`: role -> kind, e.g.
        {'observer': 'fdso'}) in a run whose scenario holds the plant's signals `constants`
        constant (signal -> its quantities' values, Scenario.constant_signals; none: every
        plant signal is in the graph), checked: every kind exists in its role, every signal
        read is written by the plant or exactly one node, one node writes the torque command,
        and no node waits on itself."""
        declared = self.stack(stack)
        unknown = sorted(set(overrides or {}) - set(declared.roles))
        if unknown:
            raise RegistryError(f"stack {stack} has no role {unknown[0]!r} (roles: {', '.join(declared.roles)})")
        held = self._constants(constants or {})
        roles = {**declared.roles, **(overrides or {})}
        if SANDER in roles:
            raise RegistryError(f"stack {stack}: role {SANDER} is the locomotive's, not an axle's (one node per "
                                "locomotive, its kind named by the scenario's sanding.kind)")
        nodes = {}
        for role, kind in roles.items():
            algorithm = self.algorithm(kind, role)
            where = f"algorithm {kind} (stack {stack})"
            if algorithm.output == SAND_COMMAND:
                raise RegistryError(f"{where}: writes {SAND_COMMAND}, which only a {SANDER} writes")
            nodes[role] = self._wired(role, algorithm, where, held)
        producers = dict.fromkeys((s for s in PLANT_SIGNALS if s not in held), PLANT)
        for role, node in nodes.items():
            if node.output.name in producers:
                raise RegistryError(f"stack {stack}: {node.output.name} is written by both "
                                    f"{producers[node.output.name]} and {role}")
            producers[node.output.name] = role
        if COMMAND not in producers:
            raise RegistryError(f"stack {stack}: no node writes {COMMAND} (roles: {', '.join(roles)})")
        order = graphlib.TopologicalSorter()
        consumers: dict[str, list[str]] = {}
        for role, node in nodes.items():
            for signal in node.inputs:
                if signal.name not in producers:
                    raise RegistryError(f"stack {stack}: {role} ({node.algorithm.kind}) reads {signal.name}, "
                                        "which no node of the stack writes")
                consumers.setdefault(signal.name, []).append(role)
            order.add(role, *(producers[s.name] for s in node.inputs if producers[s.name] != PLANT))
        try:
            ordered = tuple(order.static_order())
        except graphlib.CycleError as error:
            raise RegistryError(f"stack {stack}: its nodes wait on each other within a step: {error.args[1]}") from None
        signals = {name: self.signals[name] for name in producers}
        return Wiring(stack, tuple(nodes[role] for role in ordered), producers,
                      {s: tuple(r) for s, r in consumers.items()}, signals, held)

    def _wired(self, role: str, algorithm: Algorithm, where: str,
               held: Mapping[str, tuple[float, ...]]) -> WiredNode:
        """The node of `role` running `algorithm`: the signals it reads split into its inputs and
        the run's constants (`held`)."""
        reads = tuple(self.signal(s, where) for s in algorithm.inputs)
        return WiredNode(role, algorithm, tuple(s for s in reads if s.name not in held),
                         self.signal(algorithm.output, where),
                         {q: v for s in reads if s.name in held for q, v in zip(s.quantities, held[s.name])})

    def _constants(self, constants: Mapping[str, tuple[float, ...]]) -> dict[str, tuple[float, ...]]:
        """`constants` checked: each a plant signal, with one value per quantity."""
        held = {}
        for name, values in constants.items():
            if name not in PLANT_SIGNALS:
                raise RegistryError(f"constant signal {name!r}: only the plant's signals can be held constant "
                                    f"({', '.join(PLANT_SIGNALS)})")
            signal = self.signals[name]
            if len(values) != len(signal.quantities):
                raise RegistryError(f"constant signal {name}: {len(values)} values for its quantities "
                                    f"{', '.join(signal.quantities)}")
            held[name] = tuple(float(v) for v in values)
        return held

    def with_sander(self, wiring: Wiring, kind: str, axle_count: int) -> Wiring:
        """`wiring` with the locomotive's sander of `kind` reading the plant's signals of axles
        1..axle_count; checked: `kind` is a sander's, it writes sand_cmd and reads only what the
        plant measures (as a traction control unit does)."""
        algorithm = self.algorithm(kind, SANDER)
        where = f"sander {kind}"
        if algorithm.output != SAND_COMMAND:
            raise RegistryError(f"{where}: a sander writes {SAND_COMMAND}, not {algorithm.output}")
        foreign = [name for name in algorithm.inputs if name not in PLANT_SIGNALS]
        if foreign:
            raise RegistryError(f"{where}: reads {foreign[0]}; a sander reads only what the plant measures "
                                f"({', '.join(PLANT_SIGNALS)})")
        node = self._wired(SANDER, algorithm, where, wiring.constants)
        return dataclasses.replace(wiring, sander=SanderWiring(node, tuple(range(1, axle_count + 1))))


def step_parameters(core: object, node: WiredNode) -> tuple[str, ...]:
    """The quantities `core.step` takes by name, each checked to come from what `node` reads
    (its input signals' quantities, the run's constants, or a derived quantity whose sources
    they carry)."""
    available = {q for signal in node.inputs for q in signal.quantities} | set(node.constants)
    available |= {name for name, sources in DERIVED.items() if set(sources) <= available}
    names = []
    for name, parameter in inspect.signature(core.step).parameters.items():
        if parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD):
            raise RegistryError(f"algorithm {node.algorithm.kind}: step must name its quantities, not take *{name}")
        if name not in available:
            raise RegistryError(f"algorithm {node.algorithm.kind}: step takes {name!r}, which none of the signals it "
                                f"reads ({', '.join(s.name for s in node.inputs)}) carries; available: "
                                f"{', '.join(sorted(available))}")
        names.append(name)
    return tuple(names)


def _check_signal(signal: Signal, origin: str) -> None:
    """A plug-in's own signal must fit the message that carries it."""
    if len(signal.quantities) > MAX_PLUGIN_QUANTITIES:
        raise RegistryError(f"{origin}: signal {signal.name} has {len(signal.quantities)} quantities; a plug-in "
                            f"signal carries at most {MAX_PLUGIN_QUANTITIES} (a Vector3Stamped)")


@functools.cache
def registry() -> Registry:
    """hhel's own declarations and every installed plug-in's (entry point group hhel.plugins)."""
    found = Registry()
    found.add(BUILTIN_SIGNALS, "hhel_core.signals")
    for module in BUILTIN:
        found.add(importlib.import_module(module).PLUGINS, module)
    for entry in entry_points(group=ENTRY_POINT_GROUP):
        origin = f"entry point {entry.name} = {entry.value}" + (f" of {entry.dist.name}" if entry.dist else "")
        try:
            item = entry.load()
        except Exception as error:  # a broken plug-in must say which one it is
            raise RegistryError(f"{origin}: cannot load it: {type(error).__name__}: {error}") from error
        before = set(found.signals)
        found.add(item, origin)
        for name in set(found.signals) - before:
            _check_signal(found.signals[name], origin)
    return found
