"""The per-step signals between the plant and an axle's nodes, and the values algorithms return.

A signal is a named set of quantities, published once per control step k and stamped t_k. An
algorithm reads some signals and writes one (hhel_core.plugin.Algorithm); its `step` takes the
quantities of what it reads as keyword arguments, by name, and returns the quantities of what it
writes (an object with those attributes, or a tuple in their order). hhel_msgs_py.contract maps
each signal to its ROS topic, message type and fields.

| signal | quantities [unit] | written by |
|---|---|---|
| motor_state | motor_speed omega_m [rad/s], applied_torque T_m over the last period [N m] | plant |
| velocity | vehicle_speed v_t, radar [m/s] | plant |
| acceleration | vehicle_acceleration dv_t/dt [m/s^2] | plant |
| demand | demand d [-]: +1 full traction, -1 full electric brake (the driver's, for period k) | plant |
| mu_hat | adhesion_hat mu hat [-], load_torque_hat T_L hat [N m] | observer |
| creep_ref | creep_ref v_s* [m/s], creep_ref_rate dv_s*/dt [m/s^2] | seeker |
| torque_cmd | torque T_m* [N m] | the axle's commanding node |
| sand_cmd | sand u_b [-] per bogie: 1 sand over the coming period, 0 not | the locomotive's sander |

sand_cmd is the one signal of a locomotive rather than of an axle: the sander (role SANDER, one
node per locomotive, only with the scenario section `sanding`) reads the plant's signals of every
axle, its `step` getting each per-axle quantity as an array over the locomotive's axles (axle 1
first), and returns one value per bogie (axles 2b - 1 and 2b on bogie b).

Derived: `creep_speed` v_s = omega_m r / R_g - v_t [m/s], for a step that reads motor_state and
velocity. A plug-in may declare a signal of its own (up to three quantities, carried as a
geometry_msgs/Vector3Stamped on /axleN/<name>).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass


@dataclass(frozen=True)
class Signal:
    """A per-step signal: its name (also its topic's last name) and the quantities it carries."""

    name: str
    quantities: tuple[str, ...]
    """Names of the quantities, in message order; each is a `step` keyword of its readers."""
    units: tuple[str, ...]
    """SI unit of each quantity ('-' for none)."""
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or not self.quantities or len(self.units) != len(self.quantities):
            raise ValueError(f"signal {self.name!r}: needs an identifier name and one unit per quantity")
        object.__setattr__(self, "_attributes", operator.attrgetter(*self.quantities))

    def attributes(self, value: object) -> tuple:
        """The attributes of `value` named after this signal's quantities, in their order."""
        attributes = self._attributes(value)
        return (attributes,) if len(self.quantities) == 1 else attributes


MOTOR_STATE = Signal("motor_state", ("motor_speed", "applied_torque"), ("rad/s", "N m"),
                     "encoder speed omega_m and the torque T_m applied over the last period")
VELOCITY = Signal("velocity", ("vehicle_speed",), ("m/s",), "train speed v_t from the ground-speed radar")
ACCELERATION = Signal("acceleration", ("vehicle_acceleration",), ("m/s^2",), "train acceleration dv_t/dt")
DEMAND = Signal("demand", ("demand",), ("-",),
                "the driver's demand d over the coming period: +1 full traction, -1 full electric brake")
MU_HAT = Signal("mu_hat", ("adhesion_hat", "load_torque_hat"), ("-", "N m"),
                "observed adhesion coefficient mu hat and load torque T_L hat at the motor shaft")
CREEP_REF = Signal("creep_ref", ("creep_ref", "creep_ref_rate"), ("m/s", "m/s^2"),
                   "creep speed reference v_s* and its rate dv_s*/dt")
TORQUE_CMD = Signal("torque_cmd", ("torque",), ("N m",), "motor torque command T_m*")
SAND_CMD = Signal("sand_cmd", ("sand",), ("-",),
                  "sander valve of each bogie over the coming period: 1 sand, 0 not (one value per bogie)")

BUILTIN_SIGNALS = (MOTOR_STATE, VELOCITY, ACCELERATION, DEMAND, MU_HAT, CREEP_REF, TORQUE_CMD, SAND_CMD)
PLANT_SIGNALS = ("motor_state", "velocity", "acceleration", "demand")
"""Signals the plant writes at every step: what the axles' nodes measure."""
COMMAND = "torque_cmd"
"""The signal the plant applies: exactly one node of an axle writes it."""
SANDER = "sander"
"""The role of the locomotive's sander node, which alone writes SAND_COMMAND."""
SAND_COMMAND = "sand_cmd"
"""The signal of the sander's valve commands, one per bogie."""
AXLES_PER_BOGIE = 2


def bogie_count(axle_count: int) -> int:
    """Bogies of a locomotive of `axle_count` driven axles: axles 2b - 1 and 2b on bogie b."""
    return (axle_count + AXLES_PER_BOGIE - 1) // AXLES_PER_BOGIE

DERIVED = {"creep_speed": ("motor_speed", "vehicle_speed")}
"""Quantities computed for a step from others it reads: v_s = omega_m r / R_g - v_t [m/s]."""


def quantities_of(signal: Signal, value) -> tuple[float, ...]:
    """The floats of `signal` in a `step` result: a number (one quantity), a tuple in the
    signal's order, or an object with the quantities as attributes."""
    if isinstance(value, (int, float)):
        values = (value,)
    elif isinstance(value, tuple) and not hasattr(value, "_fields"):
        values = value
    else:
        values = signal.attributes(value)
    if len(values) != len(signal.quantities):
        raise ValueError(f"{signal.name}: expected {len(signal.quantities)} values {signal.quantities}, got {values!r}")
    return tuple(map(float, values))


@dataclass(frozen=True)
class ObserverEstimate:
    """An observer's output at t_k (signal mu_hat)."""

    adhesion_hat: float
    """mu hat [-] = T_L hat R_g / (r W g), eq (19)."""
    load_torque_hat: float
    """T_L hat [N m] at the motor shaft."""


@dataclass(frozen=True)
class CreepReference:
    """A seeker's output at t_k (signal creep_ref)."""

    creep_ref: float
    """v_s* [m/s]."""
    creep_ref_rate: float
    """d v_s*/dt [m/s^2] over the step that produced v_s*."""


@dataclass(frozen=True)
class TorqueCommand:
    """A commanding node's output at t_k (signal torque_cmd), and what the reference runner
    records besides it."""

    torque: float
    """T_m* [N m]."""
    creep_error: float = math.nan
    """e_2 = v_s - v_s* [m/s] (NaN for a controller without a creep reference)."""
    outside_barrier: bool = False
    """e_2 was outside (-k_a, k_b), the admissible set D."""
