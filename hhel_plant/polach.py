"""Polach's creep force model, longitudinal direction, no spin: the second rail-surface model.

O. Polach, "Creep forces in simulations of traction vehicles running on adhesion limit",
Wear 258 (2005) 992-1000. The creep force of one wheel with wheel load Q [N] is

    F = 2 Q mu / pi * (k_A eps / (1 + (k_A eps)^2) + arctan(k_S eps))    [N]     (eq 2 with k_A, k_S)
    eps = (2/3) C pi a^2 b / (Q mu) * s,   s = w / V                      [-]     (eq 3)
    mu = mu0 ((1 - A) exp(-B w) + A)                                      [-]     (falling friction)

eps is the gradient of the tangential stress in the area of adhesion, s the longitudinal creep,
w [m/s] the slip (creep) velocity (our v_s), V [m/s] the vehicle speed (our v_t), a, b [m] the
contact ellipse's longitudinal and lateral semi-axes, C [N/m^3] the contact shear stiffness,
mu0 the friction coefficient at zero slip velocity, A = mu_inf / mu0, B [s/m] the rate of its
exponential decrease, k_A and k_S the reductions of the initial slope in the areas of adhesion
and slip (wet or contaminated rail). Eq (2) of the paper is the case k_A = k_S = 1 and eq (3) is
quoted as printed; the friction law and the k_A, k_S form are the paper's following equations.
The adhesion coefficient is F / Q, the same for both wheels of an axle.

Recommended parameters (the paper's table for dry and wet rail):

    condition   k_A    k_S    mu0    A      B [s/m]
    dry         1.00   0.40   0.55   0.40   0.60
    wet         0.30   0.10   0.30   0.40   0.20

C and the ellipse are not rail conditions but the contact: we take the ellipse from Hertz for the
HXD1F's nominal wheel (Q = 30 t g / 2 = 147.15 kN, rolling radius 0.625 m, conical tread, rail
crown radius 300 mm as UIC 60 and CHN 60; E = 200 GPa, nu = 0.25): a = 9.70 mm, b = 5.95 mm.
C follows from Kalker's linear theory, which eq (3) must reproduce at small creep with
k_A = k_S = 1 (F -> (8/3) C a^2 b s = G a b c11 s): C = 3 G c11 / (8 a) = 1.469e13 N/m^3 with
G = 80 GPa and Kalker's c11 = 4.75 (nu = 0.25, b/a = 0.614, from his coefficient table).

Speed dependence and the limit V -> 0. Through s = w / V the curve steepens as the train slows:
its initial slope d mu / d w is (2/pi)(k_A + k_S) (2/3) C pi a^2 b / (Q V) = 104 s/m on dry rail at
V = 1 m/s and infinite at rest, where every w > 0 is full sliding (mu = friction law). The paper
scenario starts from rest, so the creep is regularised: s = w / max(|V|, V_min), i.e. below the
surface's `min_speed` V_min [m/s] the curve keeps its shape at V_min (presets: 1 m/s). The
steepest slope, at w = 0 and V <= V_min, sets the plant's stiffness (see docs/model.md).

v_opt and mu_max of a Polach surface are not fixed: `optimum(V)` finds the maximum of mu(w) at
vehicle speed V numerically (a log-spaced grid of w in [1e-6, 100] m/s, refined by golden
section to 1e-9 relative); the plant's truth reports them at the current train speed, which for
V <= V_min is the curve at V_min (`optimal_creep_speed`, `max_adhesion`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

SLIP_RANGE = (1e-6, 100.0)
"""Slip velocities [m/s] searched for the maximum of a Polach curve."""
SLIP_GRID = np.geomspace(*SLIP_RANGE, 801)
"""The log-spaced grid [m/s] of SLIP_RANGE on which the search starts (read-only)."""
SLIP_GRID.flags.writeable = False

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

RANGES = {"k_a": (1e-3, 1.0), "k_s": (1e-3, 1.0), "mu0": (1e-3, 2.0), "A": (1e-3, 1.0), "B": (1e-3, 100.0),
          "C": (1e6, 1e16), "semi_axis_a": (1e-4, 0.1), "semi_axis_b": (1e-4, 0.1), "min_speed": (0.01, 100.0)}
"""Accepted value of each parameter (A below 1: with mu_inf = mu0 the friction does not fall)."""


@dataclass(frozen=True)
class PolachParameters:
    """One rail condition and contact of Polach's model (units in the module docstring)."""

    k_a: float
    """k_A [-]: reduction factor in the area of adhesion."""
    k_s: float
    """k_S [-]: reduction factor in the area of slip."""
    mu0: float
    """mu0 [-]: friction coefficient at zero slip velocity."""
    A: float
    """A = mu_inf / mu0 [-]."""
    B: float
    """B [s/m]: rate of the exponential friction decrease with slip velocity."""
    C: float
    """C [N/m^3]: proportionality coefficient of the contact shear stiffness."""
    semi_axis_a: float
    """a [m]: contact ellipse semi-axis in the rolling direction."""
    semi_axis_b: float
    """b [m]: contact ellipse semi-axis across the rail."""
    min_speed: float
    """V_min [m/s]: creep s = w / max(|V|, V_min)."""

    def __post_init__(self) -> None:
        for name, (low, high) in RANGES.items():
            value = getattr(self, name)
            if not low <= value <= high or (name == "A" and value == high):
                raise ValueError(f"Polach {name} must lie in [{low:g}, {high:g}{')' if name == 'A' else ']'}, "
                                 f"got {value}")


CONTACT = {"C": 1.469e13, "semi_axis_a": 9.70e-3, "semi_axis_b": 5.95e-3, "min_speed": 1.0}
"""HXD1F wheel on a 300 mm rail crown, Hertz and Kalker (module docstring)."""

PRESETS = {
    "dry": PolachParameters(k_a=1.00, k_s=0.40, mu0=0.55, A=0.40, B=0.60, **CONTACT),
    "wet": PolachParameters(k_a=0.30, k_s=0.10, mu0=0.30, A=0.40, B=0.20, **CONTACT),
}
"""Polach's recommended dry and wet parameters with the HXD1F contact."""


@dataclass(frozen=True)
class PolachCurve:
    """mu(v_s, v_t) of one surface for wheel load Q; odd in v_s like the exponential law.

    stiffness = (2/3) C pi a^2 b / Q [-], so that eps = stiffness * s / mu; scale [-] multiplies
    the whole curve (1, or the rail-cleaning factor of a trailing axle).
    """

    name: str
    parameters: PolachParameters
    stiffness: float
    scale: float = 1.0

    def coefficient(self, creep_speed: np.ndarray | float, vehicle_speed: float = 0.0) -> np.ndarray | float:
        """Adhesion coefficient F/Q [-] at creep speed v_s [m/s] and train speed v_t [m/s]."""
        p = self.parameters
        w = np.abs(creep_speed)
        friction = p.mu0 * (1.0 - p.A) * np.exp(-p.B * w) + p.mu0 * p.A
        eps = self.stiffness * w / (max(abs(vehicle_speed), p.min_speed) * friction)
        y = p.k_a * eps
        return (np.sign(creep_speed) * (2.0 / math.pi * self.scale) * friction
                * (y / (1.0 + y * y) + np.arctan(p.k_s * eps)))

    def optimum(self, vehicle_speed: float) -> tuple[float, float]:
        """(v_opt [m/s], mu_max [-]) at train speed v_t [m/s] (see the module docstring)."""
        return _optimum(self, max(abs(float(vehicle_speed)), self.parameters.min_speed))

    @property
    def optimal_creep_speed(self) -> float:
        """v_opt [m/s] for v_t <= min_speed (from rest)."""
        return self.optimum(0.0)[0]

    @property
    def max_adhesion(self) -> float:
        """mu_max [-] for v_t <= min_speed (from rest)."""
        return self.optimum(0.0)[1]

    def scaled(self, factor: float) -> PolachCurve:
        """The same curve with mu multiplied by `factor`."""
        return PolachCurve(self.name, self.parameters, self.stiffness, self.scale * factor)


@lru_cache(maxsize=4096)
def _optimum(curve: PolachCurve, speed: float) -> tuple[float, float]:
    """Grid on log w, then golden section around the best grid point."""
    values = curve.coefficient(SLIP_GRID, speed)
    best = int(np.argmax(values))
    if best == len(SLIP_GRID) - 1:
        raise ValueError(f"surface {curve.name!r}: no adhesion maximum below {SLIP_RANGE[1]} m/s of slip")
    low, high = math.log(SLIP_GRID[max(best - 1, 0)]), math.log(SLIP_GRID[best + 1])

    def mu(log_w: float) -> float:
        return _slip_coefficient(curve, math.exp(log_w), speed)

    while high - low > 1e-9:
        left, right = high - GOLDEN * (high - low), low + GOLDEN * (high - low)
        if mu(left) >= mu(right):
            high = right
        else:
            low = left
    v_opt = math.exp(0.5 * (low + high))
    return v_opt, mu(math.log(v_opt))


def _slip_coefficient(curve: PolachCurve, slip: float, speed: float) -> float:
    """float(curve.coefficient(slip, speed)) [-] at one slip velocity w > 0 [m/s] and train speed
    V [m/s]: the same operations in the same order on Python floats (the same IEEE doubles as
    numpy's scalars), with numpy's exp and arctan as coefficient's, so the same bits; without
    the array machinery that made each point of the golden section cost a few microseconds."""
    p = curve.parameters
    friction = p.mu0 * (1.0 - p.A) * float(np.exp(-p.B * slip)) + p.mu0 * p.A
    eps = curve.stiffness * slip / (max(abs(speed), p.min_speed) * friction)
    y = p.k_a * eps
    return 2.0 / math.pi * curve.scale * friction * (y / (1.0 + y * y) + float(np.arctan(p.k_s * eps)))


def polach_curve(name: str, parameters: PolachParameters, wheel_load: float) -> PolachCurve:
    """The curve of `parameters` for wheel load Q [N]; ValueError if it has no finite maximum."""
    p = parameters
    stiffness = 2.0 / 3.0 * p.C * math.pi * p.semi_axis_a**2 * p.semi_axis_b / wheel_load
    if not (math.isfinite(stiffness) and stiffness > 0):
        raise ValueError(f"surface {name!r}: Polach stiffness (2/3) C pi a^2 b / Q is {stiffness}")
    curve = PolachCurve(name, p, stiffness)
    v_opt, mu_max = curve.optimum(0.0)
    if not (math.isfinite(v_opt) and math.isfinite(mu_max) and mu_max > 0):
        raise ValueError(f"surface {name!r}: Polach curve has no finite maximum ({v_opt} m/s, {mu_max})")
    return curve
