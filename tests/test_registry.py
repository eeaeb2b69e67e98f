"""The registry: what exists is declared once, wired by signal names, and every mistake is an
error naming what is known, before anything runs."""

from __future__ import annotations

import dataclasses

import pytest

from hhel_core.plugin import Algorithm, Stack
from hhel_core.signals import MU_HAT, Signal, TorqueCommand
from hhel_msgs_py import contract
from hhel_spec.axle import AxleStack
from hhel_spec.registry import BUILTIN, Registry, RegistryError, registry, step_parameters
from hhel_spec.scenario import load_scenario
from hhel_spec.stacks import PLUGINS as STACKS


@dataclasses.dataclass(frozen=True)
class NoGains:
    """A gains dataclass without fields."""


class Constant:
    """A core that always commands the same torque."""

    def __init__(self, gains, axle) -> None:
        self.gains = gains

    def step(self, creep_speed: float) -> TorqueCommand:
        return TorqueCommand(1000.0)


def fresh(*extra) -> Registry:
    """hhel's declarations plus `extra`."""
    found = Registry()
    found.add(registry().signals.values(), "signals")
    for module in BUILTIN:
        found.add(__import__(module, fromlist=["PLUGINS"]).PLUGINS, module)
    found.add(extra, "test")
    return found


def test_the_paper_stacks_are_wired_by_their_signals():
    wiring = registry().wiring("smes-ablf")
    assert wiring.roles == ("observer", "seeker", "controller") and wiring.commander == "controller"
    assert wiring.producers["mu_hat"] == "observer" and wiring.producers["motor_state"] == "plant"
    assert set(wiring.consumers["mu_hat"]) == {"seeker", "controller"}
    dac = registry().wiring("dac", {"observer": "fdso"})
    assert dac.kinds() == {"observer": "fdso", "controller": "dac"} and "creep_ref" not in dac.producers
    assert {stack.name for stack in STACKS} <= set(registry().stacks)


@pytest.mark.parametrize("call,message", [
    (lambda r: r.stack("smes-abl"), "unknown stack 'smes-abl'; known: smes-ablf, smes-smc, dac"),
    (lambda r: r.algorithm("ablff"), "unknown algorithm 'ablff'; known: ntsmo, fdso, smes, ablf, smc, dac"),
    (lambda r: r.algorithm("ntsmo", "controller"), "unknown algorithm 'ntsmo' for role controller; known: ablf, smc"),
    (lambda r: r.wiring("smes-ablf", {"estimator": "x"}), "stack smes-ablf has no role 'estimator'"),
    (lambda r: r.wiring("smes-ablf", {"observer": "ablf"}), "unknown algorithm 'ablf' for role observer"),
])
def test_unknown_names_are_errors_naming_what_is_known(call, message):
    with pytest.raises(RegistryError, match=message.replace("(", r"\(").replace(")", r"\)")):
        call(registry())


def test_a_stack_whose_signals_do_not_connect_is_refused():
    orphan = Algorithm("orphan", "controller", NoGains, Constant, inputs=("estimate",), output="torque_cmd")
    mute = Algorithm("mute", "controller", NoGains, Constant, inputs=("mu_hat",), output="creep_ref")
    loop = Algorithm("loop", "seeker", NoGains, Constant, inputs=("torque_cmd",), output="creep_ref")
    found = fresh(Signal("estimate", ("x",), ("-",)), orphan, mute, loop,
                  Stack("orphaned", {"observer": "ntsmo", "controller": "orphan"}),
                  Stack("silent", {"observer": "ntsmo", "controller": "mute"}),
                  Stack("looped", {"observer": "ntsmo", "seeker": "loop", "controller": "ablf"}),
                  Stack("doubled", {"observer": "ntsmo", "seeker": "smes", "controller": "mute"}))
    with pytest.raises(RegistryError, match="orphaned: controller \\(orphan\\) reads estimate, which no node"):
        found.wiring("orphaned")
    with pytest.raises(RegistryError, match="silent: no node writes torque_cmd"):
        found.wiring("silent")
    with pytest.raises(RegistryError, match="looped: its nodes wait on each other within a step"):
        found.wiring("looped")
    with pytest.raises(RegistryError, match="doubled: creep_ref is written by both seeker and controller"):
        found.wiring("doubled")


def test_a_name_declared_twice_is_refused_naming_both_origins():
    with pytest.raises(RegistryError, match="algorithm 'ablf' is declared twice: in hhel_ablf.algorithms and in test"):
        fresh(dataclasses.replace(registry().algorithm("ablf")))
    with pytest.raises(RegistryError, match="test: a plug-in is an Algorithm, a Stack, a Signal or a sequence"):
        fresh("ablf")


def test_a_step_must_name_quantities_its_signals_carry():
    node = registry().wiring("smes-ablf").node("controller")

    class Wrong:
        def step(self, creep_speed: float, wheel_temperature: float) -> float:
            return 0.0

    class Vague:
        def step(self, **quantities: float) -> float:
            return 0.0

    assert step_parameters(Constant(None, None), node) == ("creep_speed",)
    with pytest.raises(RegistryError, match="step takes 'wheel_temperature', which none of the signals it reads"):
        step_parameters(Wrong(), node)
    with pytest.raises(RegistryError, match="step must name its quantities"):
        step_parameters(Vague(), node)
    with pytest.raises(ValueError, match="needs an identifier name"):
        Signal("bad name", ("x",), ("-",))


def test_a_signal_the_scenario_holds_constant_is_no_part_of_the_graph():
    paper, braking = load_scenario("paper"), load_scenario("braking")
    assert paper.constant_signals == {"demand": (1.0,)} and braking.constant_signals == {}
    held = registry().wiring("smes-ablf", constants=paper.constant_signals)
    carried = registry().wiring("smes-ablf", constants=braking.constant_signals)
    assert "demand" not in held.producers and "demand" not in held.consumers
    assert set(carried.consumers["demand"]) == {"seeker", "controller"}
    seeker = held.node("seeker")
    assert seeker.inputs == (MU_HAT,) and seeker.constants == {"demand": 1.0}
    assert "demand" not in {signal.name for signal in held.node("controller").inputs}
    assert step_parameters(AxleStack(paper, held).cores["seeker"], seeker) == ("adhesion_hat", "demand")
    assert AxleStack(paper, held).constants == {"demand": 1.0} and AxleStack(braking, carried).constants == {}

    def readers(wiring):
        return {edge.topic: set(edge.subscribers) for edge in contract.topology(wiring, (1, 2), record=True)}

    assert set(readers(carried)) - set(readers(held)) == {contract.DEMAND}
    assert readers(carried)[contract.DEMAND] == {"/axle1/seeker", "/axle1/controller", "/axle2/seeker",
                                                 "/axle2/controller", contract.RECORDER}
    assert {topic: nodes for topic, nodes in readers(carried).items() if topic != contract.DEMAND} == readers(held)


@pytest.mark.parametrize("constants,message", [
    ({"mu_hat": (0.3, 0.0)}, "constant signal 'mu_hat': only the plant's signals can be held constant"),
    ({"demand": (1.0, 0.0)}, "constant signal demand: 2 values for its quantities demand"),
])
def test_a_constant_that_is_no_plant_signal_or_has_the_wrong_values_is_refused(constants, message):
    with pytest.raises(RegistryError, match=message):
        registry().wiring("smes-ablf", constants=constants)
